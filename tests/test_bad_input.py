"""Bad input and unlucky faults, as a careless or unlucky user meets them.

Every bad input gets exit status 2 and one line on stderr that says what was wrong,
before any experiment runs; never a traceback, never "Exception ignored", never a user's
file deleted.  The table calls the command line only (``flexlab.cli.main`` in-process,
and the installed ``flexlab`` command for the cases where C libraries could write to the
process's own stdout or stderr), so it keeps holding whatever the CLI's structure.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.io import savemat

from flexlab.cli import main

LINK, JOINT, CART = "rotary-flexible-link", "rotary-flexible-joint", "linear-flexible-joint"
FLEXLAB = shutil.which("flexlab", path=str(Path(sys.executable).parent)) or "flexlab"
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0


# --- the records the table reads ------------------------------------------------------
def _csv(path: Path, header: str, *columns) -> None:
    np.savetxt(path, np.column_stack(columns), delimiter=",", header=header, comments="",
               fmt="%.10g")


@pytest.fixture(scope="module")
def d(tmp_path_factory) -> Path:
    """A folder of good and bad records, one per case."""
    root = tmp_path_factory.mktemp("corpus")
    t = np.arange(5000) * 1e-3
    x = 0.1 * np.exp(-0.36 * t) * np.cos(17.8 * t)
    rng = np.random.default_rng(5)
    _csv(root / "ok.csv", "time_s,alpha_rad", t, x)
    _csv(root / "copy.csv", "time_s,alpha_rad", t, x)
    _csv(root / "big.csv", "time_s,alpha_rad", t, x * 1e300)
    _csv(root / "ms.csv", "time_s,alpha_rad", t * 1000, x)
    keep = (t < 2) | (t >= 3)
    _csv(root / "gap.csv", "time_s,alpha_rad", t[keep], x[keep])
    _csv(root / "both.csv", "time_s,alpha_deg,alpha_rad", t, np.degrees(x), x)
    _csv(root / "twice.csv", "time_s,alpha_rad,alpha_rad", t, x, x)
    _csv(root / "plain.csv", "time_s,alpha", t, x)
    _csv(root / "furlong.csv", "time_s,alpha (furlong)", t, x)
    _csv(root / "volt.csv", "time_s,alpha_V", t, x)
    _csv(root / "notime.csv", "when,alpha_rad", t, x)
    _csv(root / "beta.csv", "time_s,beta_rad", t, x)
    _csv(root / "back.csv", "time_s,alpha_rad", t[::-1], x)
    _csv(root / "nan.csv", "time_s,alpha_rad", t, np.where(t > 4, np.nan, x))
    _csv(root / "flat.csv", "time_s,alpha_rad", t, np.zeros_like(t))
    _csv(root / "noise.csv", "time_s,alpha_rad", t, rng.standard_normal(t.size))
    (root / "empty.csv").write_text("")
    (root / "noheader.csv").write_text("".join(f"{i},{i}\n" for i in range(20)))
    (root / "short.csv").write_text("time_s,alpha_rad\n0,1\n0.001,2\n0.002,3\n")
    lines = "".join(f"{i / 1000},{i}\n" for i in range(20))
    (root / "word.csv").write_text("time_s,alpha_rad\n" + lines + "0.02,x\n")
    (root / "fields.csv").write_text("time_s,alpha_rad\n" + lines + "0.02,1,2\n")
    (root / "binary.csv").write_bytes(b"\xff\xfe\x00garbage\x00\xff" * 50)
    (root / "rec.txt").write_text("time_s,alpha_rad\n")
    (root / "folder.csv").mkdir()
    savemat(root / "complex.mat", {"data_alpha": np.column_stack([t, x + 1j * x])})
    savemat(root / "several.mat", {"rec1": np.vstack([t, x]), "rec2": np.vstack([t, x])})
    savemat(root / "ans.mat", {"ans": np.vstack([t, x, x])})
    (root / "v73.mat").write_bytes(b"MATLAB 7.3 MAT-file, Platform: x, HDF5 schema" + bytes(200))
    (root / "text.mat").write_text("not a mat file at all" * 20)
    (root / "text.npz").write_text("hello")
    np.savez(root / "notime.npz", alpha=x)
    np.savez(root / "badlen.npz", time=t, alpha=x[:10])
    np.savez(root / "badmeta.npz", time=t, alpha=x, meta=np.array("{not json"))
    np.savez(root / "t2d.npz", time=np.zeros((3, 3)), alpha=x)
    np.savez(root / "objects.npz", time=t, alpha=np.array([object()] * t.size))
    sweep_t = np.arange(15000) * 1e-3
    _csv(root / "sweepnoise.csv", "time_s,alpha_rad", sweep_t, rng.standard_normal(15000))
    (root / "thesis").mkdir()
    (root / "thesis" / "results.json").write_text("{}")
    (root / "thesis" / "chapter1.tex").write_text("precious")
    (root / "a_file").write_text("x")
    (root / "title.toml").write_text('student = "Ada"\nname = "x"\n')
    (root / "dangling").symlink_to(root / "nowhere")
    from flexlab.rigs.hil import rig_init

    wiring = rig_init(LINK, root / "link.toml").read_text()
    (root / "badsign.toml").write_text(wiring.replace("[encoders.theta]  # servo (load gear) "
                                                      "angle\nchannel = 0\nsign = 1",
                                                      "[encoders.theta]\nchannel = 0\nsign = 2"))
    (root / "joint-results.json").write_text(json.dumps(
        {"lab": JOINT, "design": {"K": [27.5, -12.5, 2.69, 1.73]}}))
    (root / "no-gain.json").write_text(json.dumps({"lab": LINK}))
    (root / "bad.toml").write_text("[parameters.Ks\nuniform = [1, 2]\n")
    (root / "unknown.toml").write_text("[parameters.stiffness]\nuniform = [1, 2]\n")
    (root / "reversed.toml").write_text("[parameters.Ks]\nuniform = [2, 1]\n")
    return root


def free(*files: str, extra=("--inertia", "0.0038")) -> list[str]:
    return ["identify", "free-oscillation", *(f"{{d}}/{f}" for f in files), *extra]


# (id, argv with {d} for the records folder, a fragment of the one stderr line)
CASES = [
    # parameters (every command that builds a model)
    ("Ks huge", ["model", "--lab", LINK, "--set", "Ks=1e308"],
     "Ks (link stiffness, N*m/rad) must lie between 1e-06 and 10000 N*m/rad"),
    ("Jeq tiny", ["model", "--lab", LINK, "--set", "Jeq=1e-300"],
     "must lie between 1e-10 and 10 kg*m^2 for a lab-scale rig; got 1e-300"),
    ("ml huge", ["model", "--lab", LINK, "--set", "ml=1e200"],
     "ml (link mass, kg) must lie between 1e-05 and 1000 kg"),
    ("Ll huge", ["model", "--lab", LINK, "--set", "Ll=1e200"],
     "Ll (link length, m) must lie between 1e-05 and 100 m"),
    ("ml and Ll huge", ["design", "lqr", "--lab", LINK, "--set", "ml=1e200", "--set",
                        "Ll=1e200", "--q", "1,1,1,1", "--r", "1"], "must lie between"),
    ("Ks nan", ["model", "--lab", LINK, "--set", "Ks=nan"], "must be finite; got nan"),
    ("Ks inf", ["model", "--lab", LINK, "--set", "Ks=inf"], "must be finite; got inf"),
    ("Ks text", ["model", "--lab", LINK, "--set", "Ks=abc"], "value must be a number"),
    ("set no value", ["model", "--lab", LINK, "--set", "Ks"], "--set expects NAME=VALUE"),
    ("unknown parameter", ["model", "--lab", LINK, "--set", "Kss=1"], "unknown parameter 'Kss'"),
    ("unknown lab", ["model", "--lab", "nope"], "unknown lab 'nope'"),
    ("negative stiffness", ["model", "--lab", CART, "--set", "Ks=-5"], "must be positive"),
    ("efficiency", ["model", "--lab", LINK, "--set", "eta_m=1.2"], "must lie in (0, 1]"),
    ("derived inertia", ["model", "--lab", JOINT, "--set", "m1=1000"],
     "Jarm (arm inertia about the pivot, kg*m^2) must lie between"),
    ("Ks huge in lqr", ["design", "lqr", "--lab", LINK, "--set", "Ks=1e308", "--q", "1,1,1,1",
                        "--r", "1"], "must lie between 1e-06 and 10000"),
    # LQR weights
    ("three weights", ["design", "lqr", "--lab", LINK, "--q", "1,1,1", "--r", "1"],
     "expected 4 state weights q1..q4, got 3"),
    ("negative weight", ["design", "lqr", "--lab", LINK, "--q", "1,-1,1,1", "--r", "1"],
     "state weight q2 must be zero or positive"),
    ("zero R", ["design", "lqr", "--lab", LINK, "--q", "1,1,1,1", "--r", "0"],
     "input weight R must be positive"),
    ("weight text", ["design", "lqr", "--lab", LINK, "--q", "1,a,1,1", "--r", "1"],
     "--q expects comma-separated numbers"),
    ("no q1", ["design", "lqr", "--lab", LINK, "--q", "0,1,1,1", "--r", "1"],
     "no stabilizing LQR solution"),
    ("weight 1e300", ["design", "lqr", "--lab", LINK, "--q", "1e300,1,1,1", "--r", "1"],
     "the weights span 1e+300"),
    ("R 1e-300", ["design", "lqr", "--lab", CART, "--q", "1,1,1,1", "--r", "1e-300"],
     "the weights span 1e+300"),
    ("bryson incomplete", ["design", "lqr", "--lab", LINK, "--bryson", "theta=0.1"],
     "Bryson's rule needs a maximum for every state and input"),
    ("log folder missing", ["design", "lqr", "--lab", LINK, "--q", "1,1,1,1", "--r", "1",
                            "--log", "{d}/no/such/log.csv"], "does not exist"),
    # pole placement
    ("right half-plane", ["design", "place", "--lab", JOINT, "--poles", "1,2,-3,-4"],
     "pole 1 is in the right half-plane: the closed loop would not be stable"),
    ("imaginary axis", ["design", "place", "--lab", JOINT, "--poles=-1,-2,-3,0"],
     "pole 0 is on the imaginary axis"),
    ("unstable extra pole", ["design", "place", "--lab", JOINT, "--zeta", "0.6", "--wn", "20",
                             "--extra-poles=5,-40"], "pole 5 is in the right half-plane"),
    ("pole far out", ["design", "place", "--lab", JOINT, "--poles=-1e7,-2,-3,-4"],
     "is beyond 1e+06 rad/s from the origin"),
    ("no conjugate", ["design", "place", "--lab", JOINT, "--poles=-12+16j,-30,-40,-50"],
     "has no conjugate"),
    ("three poles", ["design", "place", "--lab", JOINT, "--poles=-1,-2,-3"],
     "give 4 poles; got 3"),
    ("zeta above one", ["design", "place", "--lab", JOINT, "--zeta", "1.5", "--wn", "20",
                        "--extra-poles=-30,-40"], "damping ratio must lie in"),
    # data files
    ("missing file", free("missing.csv"), "data file not found"),
    ("file type", free("rec.txt"), "unsupported file type '.txt'"),
    ("empty file", free("empty.csv"), "empty.csv is empty"),
    ("no header", free("noheader.csv"), "has no header row"),
    ("few rows", free("short.csv"), "has only 3 data rows; at least 10 needed"),
    ("non-numeric", free("word.csv"), "word.csv, line 22: non-numeric value 'x' in column "
     "'alpha_rad'"),
    ("field count", free("fields.csv"), "fields.csv, line 22: 3 fields, the header has 2"),
    ("binary", free("binary.csv"), "cannot read binary.csv"),
    ("a folder", free("folder.csv"), "is a folder, not a data file"),
    ("no time column", free("notime.csv"), "has no time column"),
    ("no alpha column", free("beta.csv"), "has no column for 'alpha'; columns found: time_s, "
     "beta_rad"),
    ("no unit", free("plain.csv"), "column 'alpha' has no unit; rename it alpha_rad"),
    ("unknown unit", free("furlong.csv"), "unknown unit 'furlong'"),
    ("wrong quantity", free("volt.csv"), "but alpha is an angle"),
    ("two columns", free("both.csv"), "has 2 columns for 'alpha' ('alpha_deg', 'alpha_rad'): "
     "ambiguous; choose one with --units deg or --units rad"),
    ("column twice", free("twice.csv"), "column 'alpha_rad' appears twice in the header"),
    ("time backwards", free("back.csv"), "time is not increasing at sample 1"),
    ("nan values", free("nan.csv"), "NaN or infinite values"),
    ("rows missing", free("gap.csv"), "a gap of 1001 ms at t = 1.999 s (1000 missing samples, "
     "at most 10 allowed); the record is too irregular to resample"),
    ("milliseconds", free("ms.csv"), "is the time column in milliseconds under a seconds "
     "header (time_s)?"),
    ("near 1e300", free("big.csv"), "'alpha' reaches 1e+299"),
    ("flat", free("flat.csv"), "no free oscillation found in 'alpha': the record is flat"),
    ("noise", free("noise.csv"), "no free oscillation found in 'alpha'"),
    ("same file twice", free("ok.csv", "ok.csv"), "ok.csv is given twice"),
    ("a copy", free("ok.csv", "copy.csv"), "holds the same samples as"),
    ("complex MAT", free("complex.mat"), "data_alpha holds complex numbers"),
    ("several MAT variables", free("several.mat"), "it has several that could hold alpha: "
     "rec1 (2 x 5000), rec2 (2 x 5000); choose one with --var NAME"),
    ("ans with two rows", free("ans.mat"), "ans holds 2 signals besides time (rows 2-3) and "
     "does not say which is alpha; choose one with --var ans:2, ans:3"),
    ("var on a CSV", free("ok.csv", extra=("--inertia", "0.0038", "--var", "ans")),
     "--var chooses a variable of a MAT file"),
    ("var row 1", free("ans.mat", extra=("--inertia", "0.0038", "--var", "ans:1")),
     "row 1 is time"),
    ("var unknown", free("ans.mat", extra=("--inertia", "0.0038", "--var", "nope")),
     "has no variable 'nope'; variables found: ans"),
    ("MAT v7.3", free("v73.mat"), "is a MATLAB v7.3 (HDF5) file"),
    ("not MAT", free("text.mat"), "cannot read text.mat as a MAT file"),
    ("NPZ not zip", free("text.npz"), "is not an NPZ file"),
    ("NPZ no time", free("notime.npz"), "has no 'time' array"),
    ("NPZ lengths", free("badlen.npz"), "alpha has 10 samples, time has 5000"),
    ("NPZ meta", free("badmeta.npz"), "its 'meta' array is not JSON"),
    ("NPZ 2-D time", free("t2d.npz"), "time has shape (3, 3); expected one value per sample"),
    ("NPZ objects", free("objects.npz"), "holds Python objects (pickled arrays)"),
    ("zero inertia", free("ok.csv", extra=("--inertia", "0")), "must be positive and finite"),
    ("negative mass", free("ok.csv", extra=("--mass", "-1", "--signal", "alpha")),
     "the mass (kg) must be positive and finite"),
    ("no inertia", free("ok.csv", extra=()), "give exactly one of --inertia"),
    ("one peak", free("ok.csv", extra=("--inertia", "0.0038", "--n-peaks", "1")),
     "n_peaks must be at least 2"),
    ("too many peaks", free("ok.csv", extra=("--inertia", "0.0038", "--n-peaks", "50")),
     "usable peaks in 'alpha', 50 requested"),
    # two peaks
    ("peaks grow", ["identify", "two-peaks", "--p1", "1", "--p2", "2", "--period", "0.4",
                    "--mass", "1"], "the peaks do not decay"),
    ("zero period", ["identify", "two-peaks", "--p1", "2", "--p2", "1", "--period", "0",
                     "--mass", "1"], "the period must be positive and finite"),
    ("zero mass", ["identify", "two-peaks", "--p1", "2", "--p2", "1", "--period", "0.4",
                   "--mass", "0"], "the mass (kg) must be positive and finite"),
    # sweep
    ("beyond Nyquist", ["identify", "sweep", "{d}/sweepnoise.csv", "--inertia", "0.0038",
                        "--min-hz", "100", "--max-hz", "1000"],
     "the band 100-1000 Hz reaches beyond the Nyquist frequency 500 Hz"),
    ("band reversed", ["identify", "sweep", "{d}/sweepnoise.csv", "--inertia", "0.0038",
                       "--min-hz", "5", "--max-hz", "1"], "0 <= low < high"),
    ("no resonance", ["identify", "sweep", "{d}/sweepnoise.csv", "--inertia", "0.0038"],
     "no clear resonance"),
    ("sweep in ms", ["identify", "sweep", "{d}/ms.csv", "--inertia", "0.0038"],
     "is the time column in milliseconds"),
    ("sweep gap", ["identify", "sweep", "{d}/gap.csv", "--inertia", "0.0038"],
     "the record is too irregular to resample"),
    # beam and frequency analysis
    ("beam plot folder", ["beam", "--lab", LINK, "--plot", "{d}/no/such/modes.png"],
     "does not exist"),
    ("beam of the joint", ["beam", "--lab", JOINT], "the beam modes are defined for"),
    ("beam set", ["beam", "--lab", LINK, "--set", "Ks=1"], "--set for the beam accepts"),
    ("gain 1e300", ["analyze", "frequency", "--lab", LINK, "--gain", "1e300,1e300,1e300,1e300"],
     "the gain has an entry of 1e+300, beyond 1e+06"),
    ("gain size", ["analyze", "frequency", "--lab", LINK, "--gain", "1,2,3"], "needs 4 entries"),
    ("gain zero", ["analyze", "frequency", "--lab", LINK, "--gain", "0,0,0,0"], "all zeros"),
    ("gain nan", ["analyze", "frequency", "--lab", LINK, "--gain", "nan,1,1,1"],
     "must be finite"),
    ("partial odd", ["analyze", "frequency", "--lab", LINK, "--gain", "1,2,3,4,5", "--partial"],
     "even number of entries"),
    # run: options and output folders, refused before any experiment
    ("negative seed", ["run", LINK, "--seed", "-1", "--out", "{d}/o1"],
     "--seed must be a whole number from 0 to"),
    ("band zero", ["run", LINK, "--band", "0", "--out", "{d}/o2"], "--band is a percentage"),
    ("run Ks huge", ["run", LINK, "--set", "Ks=1e308", "--out", "{d}/o3"], "must lie between"),
    ("run three weights", ["run", LINK, "--q", "1,1,1", "--out", "{d}/o4"],
     "expected 4 state weights"),
    ("run unknown lab", ["run", "nope", "--out", "{d}/o5"], "unknown lab 'nope'"),
    ("out is cwd", ["run", LINK, "--out", "."], "is the current folder"),
    ("out is a file", ["run", LINK, "--out", "{d}/a_file"], "exists and is not a folder"),
    ("out under a file", ["run", LINK, "--out", "{d}/a_file/out"], "is a file, not a folder"),
    ("out dangling", ["run", LINK, "--out", "{d}/dangling"], "is a broken symbolic link"),
    ("out holds results.json", ["run", LINK, "--out", "{d}/thesis"],
     "is not empty and holds no earlier flexlab results"),
    # the report's options and rebuilding a report
    ("run title file missing", ["run", LINK, "--title-file", "{d}/no.toml", "--out", "{d}/o16"],
     "title block file {d}/no.toml does not exist"),
    ("run title file not TOML", ["run", LINK, "--title-file", "{d}/ok.csv", "--out",
                                 "{d}/o17"], "is not valid TOML"),
    ("run title file binary", ["run", LINK, "--title-file", "{d}/binary.csv", "--out",
                               "{d}/o19"], "cannot read title block file"),
    ("run title file field", ["run", CART, "--title-file", "{d}/title.toml", "--out", "{d}/o18"],
     "unknown field(s) name; the title block has student, group, course, instructor, date"),
    ("report no folder", ["report", "{d}/nowhere"], "results folder {d}/nowhere does not exist"),
    ("report a file", ["report", "{d}/a_file"], "is a file, not a results folder"),
    ("report no results", ["report", "{d}"], "is not a flexlab results folder: it has no "
                                             "results.json"),
    ("report no lab", ["report", "{d}/thesis"], "names no lab; it was not written by"),
    ("report title file", ["report", "{d}/thesis", "--title-file", "{d}/no.toml"],
     "title block file {d}/no.toml does not exist"),
    # a real bench's options: meaningless on the twin; the wiring file; the SDK first
    ("wiring on the twin", ["run", LINK, "--wiring", "{d}/link.toml", "--out", "{d}/o6"],
     "--wiring is for a real bench (--rig quanser); the virtual rig needs no wiring"),
    ("yes on the twin", ["run", JOINT, "--yes", "--out", "{d}/o7"],
     "--yes is for a real bench (--rig quanser)"),
    ("responder on the twin", ["run", CART, "--responder", "x:y", "--out", "{d}/o8"],
     "--responder is for a real bench"),
    ("seed on a real bench", ["run", LINK, "--rig", "quanser", "--seed", "3", "--out",
                              "{d}/o10"],
     "--seed chooses a unit of the virtual rig; a real bench (--rig quanser) has none"),
    ("no SDK", ["run", CART, "--rig", "quanser", "--yes", "--out", "{d}/o9"],
     "the Quanser HIL Python API (quanser.hardware) is not installed"),
    ("rig init board", ["rig", "init", "--lab", LINK, "--board", "q3", "--out", "{d}/w1.toml"],
     "unknown board 'q3'; use one of q2_usb, q8_usb, qpid_e"),
    ("rig init amplifier", ["rig", "init", "--lab", JOINT, "--amplifier", "X9", "--out",
                            "{d}/w2.toml"], "unknown amplifier 'X9'"),
    ("rig init over a file", ["rig", "init", "--lab", LINK, "--out", "{d}/a_file"],
     "a_file already exists; choose another --out"),
    ("rig init lab", ["rig", "init", "--lab", "nope", "--out", "{d}/w3.toml"],
     "unknown lab 'nope'"),
    ("rig check no file", ["rig", "check", "--lab", JOINT, "--wiring", "{d}/none.toml"],
     "none.toml not found; write one with 'flexlab rig init --lab rotary-flexible-joint"),
    ("rig check bad sign", ["rig", "check", "--lab", LINK, "--wiring", "{d}/badsign.toml"],
     "badsign.toml: [encoders.theta] sign must be 1 or -1; got 2"),
    ("rig check other lab", ["rig", "check", "--lab", CART, "--wiring", "{d}/link.toml"],
     "is the wiring of the rotary-flexible-link lab, not of linear-flexible-joint"),
    ("rig check no SDK", ["rig", "check", "--lab", LINK, "--wiring", "{d}/link.toml", "--yes"],
     "the Quanser HIL Python API (quanser.hardware) is not installed"),
    # robustness: the lab, the gain or its results.json, the study, where it runs
    ("robustness unknown lab", ["robustness", "--lab", "nope", "--runs", "2"],
     "flexlab: error: unknown lab 'nope'; available: rotary-flexible-link, "
     "rotary-flexible-joint, linear-flexible-joint (see 'flexlab labs')\n"),
    ("robustness no runs", ["robustness", "--lab", LINK],
     "flexlab robustness: error: the following arguments are required: --runs\n"),
    ("robustness zero runs", ["robustness", "--lab", LINK, "--runs", "0"],
     "flexlab: error: --runs must be a positive integer; got 0\n"),
    ("robustness runs text", ["robustness", "--lab", LINK, "--runs", "many"],
     "flexlab robustness: error: argument --runs: invalid int value: 'many'\n"),
    ("robustness seed", ["robustness", "--lab", LINK, "--runs", "2", "--seed", "-1"],
     "flexlab: error: --seed must be a whole number from 0 to 9223372036854775807; got -1\n"),
    ("robustness gain length", ["robustness", "--lab", LINK, "--runs", "2", "--gain", "1,2,3"],
     "flexlab: error: the gain needs 4 finite entries (theta, alpha, theta_dot, alpha_dot); "
     "got [1, 2, 3]\n"),
    ("robustness cart gain length", ["robustness", "--lab", CART, "--runs", "2", "--gain",
                                     "1,2,3,4,5,6"],
     "flexlab: error: the gain needs 4 finite entries (x_c, x_2, x_c_dot, x_2_dot), or 5 with "
     "the integral gain Ki last; got [1, 2, 3, 4, 5, 6]\n"),
    ("robustness gain nan", ["robustness", "--lab", JOINT, "--runs", "2", "--gain", "nan,1,1,1"],
     "flexlab: error: the gain needs 4 finite entries (theta, alpha, theta_dot, alpha_dot); "
     "got [nan, 1, 1, 1]\n"),
    ("robustness gain text", ["robustness", "--lab", LINK, "--runs", "2", "--gain", "1,x,3,4"],
     "flexlab: error: --gain expects comma-separated numbers (e.g. 400,1000,3,0); got "
     "'1,x,3,4'\n"),
    ("robustness gain and from", ["robustness", "--lab", LINK, "--runs", "2", "--gain",
                                  "1,2,3,4", "--from", "{d}/joint-results.json"],
     "flexlab robustness: error: argument --from: not allowed with argument --gain\n"),
    ("robustness results missing", ["robustness", "--lab", LINK, "--runs", "2", "--from",
                                    "{d}/no-results.json"],
     "flexlab: error: no results file '{d}/no-results.json'\n"),
    ("robustness results without gain", ["robustness", "--lab", LINK, "--runs", "2", "--from",
                                         "{d}/no-gain.json"],
     "flexlab: error: '{d}/no-gain.json' is not a lab's results.json with a design gain "
     "(design.K): it has no 'design' entry\n"),
    ("robustness results of a folder", ["robustness", "--lab", LINK, "--runs", "2", "--from",
                                        "{d}/thesis"],
     "flexlab: error: '{d}/thesis' is a folder; give its results.json\n"),
    ("robustness results of another lab", ["robustness", "--lab", LINK, "--runs", "2",
                                           "--from", "{d}/joint-results.json"],
     "flexlab: error: --from {d}/joint-results.json holds a result of rotary-flexible-joint, "
     "not of rotary-flexible-link; give --lab rotary-flexible-joint or a results.json of "
     "rotary-flexible-link\n"),
    ("robustness set with a gain", ["robustness", "--lab", LINK, "--runs", "2", "--gain",
                                    "1,2,3,4", "--set", "Ks=1.2"],
     "flexlab: error: --set changes the model the lab's default design is made on; with "
     "--gain or --from there is no design to make\n"),
    ("robustness TOML malformed", ["robustness", "--lab", LINK, "--runs", "2",
                                   "--distributions", "{d}/bad.toml"],
     "flexlab: error: cannot read the distributions file '{d}/bad.toml': "),
    ("robustness TOML missing", ["robustness", "--lab", LINK, "--runs", "2",
                                 "--distributions", "{d}/none.toml"],
     "flexlab: error: no distributions file '{d}/none.toml'\n"),
    ("robustness TOML parameter", ["robustness", "--lab", JOINT, "--runs", "2",
                                   "--distributions", "{d}/unknown.toml"],
     "flexlab: error: unknown twin parameter 'stiffness'; known: "),
    ("robustness TOML reversed", ["robustness", "--lab", LINK, "--runs", "2",
                                  "--distributions", "{d}/reversed.toml"],
     "flexlab: error: parameter Ks: uniform [2, 1] is not a distribution (uniform needs "
     "low < high, normal a sd >= 0)\n"),
    ("robustness cart partial", ["robustness", "--lab", CART, "--runs", "2", "--partial"],
     "flexlab: error: the linear flexible joint has no partial-state feedback stage\n"),
    ("robustness dask and scheduler", ["robustness", "--lab", LINK, "--runs", "2", "--dask",
                                       "--scheduler", "tcp://127.0.0.1:1"],
     "flexlab robustness: error: argument --scheduler: not allowed with argument --dask\n"),
    ("robustness scheduler scheme", ["robustness", "--lab", JOINT, "--runs", "2", "--gain",
                                     "27.5,-12.5,2.69,1.73", "--scheduler", "nonsense://x"],
     "flexlab: error: cannot reach the Dask scheduler 'nonsense://x': unknown address scheme "
     "'nonsense'"),
    ("robustness scheduler unreachable", ["robustness", "--lab", JOINT, "--runs", "2", "--gain",
                                          "27.5,-12.5,2.69,1.73", "--scheduler",
                                          "tcp://127.0.0.1:1"],
     "flexlab: error: cannot reach the Dask scheduler 'tcp://127.0.0.1:1': Timed out trying "
     "to connect to tcp://127.0.0.1:1 after 10 s\n"),
    ("robustness out holds results.json", ["robustness", "--lab", JOINT, "--runs", "2",
                                           "--out", "{d}/thesis"],
     "is not empty and holds no earlier flexlab results"),
    ("robustness out is a file", ["robustness", "--lab", JOINT, "--runs", "2", "--out",
                                  "{d}/a_file"],
     "flexlab: error: output path {d}/a_file exists and is not a folder; choose another --out "
     "(nothing was written)\n"),
    # tune
    ("tune seed", ["tune", "--lab", LINK, "--seed", "-3"], "--seed must be a whole number"),
    ("tune plot folder", ["tune", "--lab", LINK, "--sweep", "q2", "--plot",
                          "{d}/no/such/q2.png"], "does not exist"),
    ("tune q without sweep", ["tune", "--lab", LINK, "--q", "1,2,3,4"],
     "--q sets the other weights of a --sweep; give --sweep WEIGHT with it"),
    ("tune link no integrator", ["tune", "--lab", LINK, "--no-integrator"],
     "rotary-flexible-link takes no --no-integrator: its controller has no integral action "
     "(its design: LQR)"),
    ("tune link zeta", ["tune", "--lab", LINK, "--zeta", "0.7"],
     "rotary-flexible-link takes no --zeta: it tunes no pole placement (its design: LQR)"),
    ("tune joint sweep q4", ["tune", "--lab", JOINT, "--sweep", "q4"],
     "unknown parameter 'q4' to sweep; choose one of zeta, wn"),
    ("tune joint sweep r", ["tune", "--lab", JOINT, "--sweep", "r"],
     "unknown parameter 'r' to sweep; choose one of zeta, wn"),
    ("tune joint weights", ["tune", "--lab", JOINT, "--sweep", "wn", "--q", "1,2,3,4"],
     "rotary-flexible-joint takes no --q: it tunes pole placement parameters (zeta, wn); "
     "set the reference with --zeta, --wn"),
    ("tune joint no integrator", ["tune", "--lab", JOINT, "--no-integrator"],
     "rotary-flexible-joint takes no --no-integrator: its controller has no integral action "
     "(its design: pole placement)"),
    ("tune joint zeta above one", ["tune", "--lab", JOINT, "--zeta", "1.2"],
     "the damping ratio must lie in (0, 1) for a complex pair; got 1.2"),
    ("tune joint zeta word", ["tune", "--lab", JOINT, "--zeta", "abc"],
     "--zeta expects comma-separated numbers (e.g. 0.7); got 'abc'"),
    ("tune joint unstable extra pole", ["tune", "--lab", JOINT, "--extra-poles", "30,-40"],
     "every pole must lie in the left half-plane"),
    ("tune cart zeta", ["tune", "--lab", CART, "--zeta", "0.7"],
     "linear-flexible-joint takes no --zeta: it tunes no pole placement (its design: LQR and "
     "LQI)"),
    ("tune cart lqr sweep q5", ["tune", "--lab", CART, "--no-integrator", "--sweep", "q5"],
     "unknown weight 'q5' to sweep; choose one of q1, q2, q3, q4, r"),
    ("tune cart base weights", ["tune", "--lab", CART, "--sweep", "q1", "--q", "1,2,3,4"],
     "expected 5 base weights; got 4"),
]

#: Cases also run through the installed command: C libraries could print there.
SUBPROCESS = ("Ks huge", "near 1e300", "gain 1e300", "weight 1e300", "NPZ objects",
              "negative seed", "robustness results of another lab")


def _argv(argv, d):
    return [a.replace("{d}", str(d)) for a in argv]


def _call(argv):
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's own errors
        return exc.code


def test_the_corpus_is_large_and_names_are_unique():
    assert len(CASES) >= 60
    assert len({c[0] for c in CASES}) == len(CASES)
    assert set(SUBPROCESS) <= {c[0] for c in CASES}


@pytest.mark.parametrize("name, argv, fragment", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_and_exit_2(name, argv, fragment, d, capsys, monkeypatch):
    monkeypatch.chdir(d)
    before = sorted(p.relative_to(d).as_posix() for p in d.rglob("*"))
    code = _call(_argv(argv, d))
    out, err = capsys.readouterr()
    assert code == 2, err
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("flexlab"), err
    assert fragment.replace("{d}", str(d)) in err, err
    assert "Traceback" not in err and "Exception ignored" not in err
    after = sorted(p.relative_to(d).as_posix() for p in d.rglob("*"))
    assert after == before  # nothing written, nothing removed


@pytest.mark.parametrize("name", SUBPROCESS)
def test_through_the_command_stderr_is_one_line_and_stdout_clean(name, d):
    _, argv, fragment = next(c for c in CASES if c[0] == name)
    argv = _argv(argv, d)
    if argv[0] in ("identify", "analyze", "design", "model"):
        argv.append("--json")  # stdout must stay clean (LAPACK writes there when unguarded)
    proc = subprocess.run([FLEXLAB, *argv], capture_output=True, text=True, cwd=d,
                          timeout=300)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert fragment.replace("{d}", str(d)) in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and "Exception ignored" not in proc.stderr


# --- what is not an error: warnings and a soft but legal plant ----------------------------
def test_an_unstable_loop_is_analysed_with_a_warning(capsys):
    assert main(["analyze", "frequency", "--lab", LINK, "--gain=-10,0,0,0", "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["stable"] is False
    assert err.startswith("flexlab: warning: the closed loop (full-state) is unstable")
    assert err.count("\n") == 1


def test_a_very_soft_link_runs_and_writes_its_report(tmp_path, capsys):
    """Ks = 0.01 is plausible (in range): the lab runs, metrics may be infinite, the report
    is written all the same (formatting -inf crashed it)."""
    out = tmp_path / "soft"
    code = main(["run", LINK, "--set", "Ks=0.01", "--out", str(out), "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    printed = json.loads(captured.out)
    assert printed["overrides"] == {"Ks": 0.01}
    html = (out / "report.html").read_text()
    assert "<html" in html.lower() and "Ks" in html
    assert "output_failures" not in json.loads((out / "results.json").read_text())


# --- faults: the output folder --------------------------------------------------------
def test_a_folder_with_a_results_json_beside_the_users_files_is_left_alone(d, capsys):
    target = d / "thesis"
    before = {p.name: p.read_bytes() for p in target.iterdir()}
    assert _call(["run", CART, "--out", str(target)]) == 2
    assert "holds no earlier flexlab results" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in target.iterdir()} == before


def test_read_only_folders_are_refused_before_any_experiment(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o555)
    try:
        for out in (ro, ro / "out"):
            start = time.monotonic()
            assert _call(["run", LINK, "--out", str(out)]) == 2
            assert time.monotonic() - start < 10  # refused up front, not after the lab
            err = capsys.readouterr().err
            assert "is read-only (mode 0555)" in err and err.count("\n") == 1
    finally:
        ro.chmod(0o755)
    assert list(ro.iterdir()) == []


@pytest.mark.skipif(not IS_ROOT, reason="giving a folder to another user needs root")
def test_a_folder_of_another_user_is_refused(tmp_path, capsys):
    theirs = tmp_path / "theirs"
    theirs.mkdir()
    os.chown(theirs, 65534, 65534)
    assert _call(["run", LINK, "--out", str(theirs)]) == 2
    assert "belongs to another user (uid 65534)" in capsys.readouterr().err


def _mount_tmpfs(where: Path, size: str, *options: str) -> bool:
    where.mkdir(parents=True, exist_ok=True)
    opts = ",".join((f"size={size}", *options))
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(where)],
                          capture_output=True)
    return proc.returncode == 0


def _umount(where: Path) -> None:
    subprocess.run(["umount", "-l", str(where)], capture_output=True)


@pytest.fixture
def small_disk(tmp_path):
    disk = tmp_path / "disk"
    if not _mount_tmpfs(disk, "48m"):
        pytest.skip("cannot mount a tmpfs here (needs root); see the injected failure tests "
                    "of tests/report/test_outputs.py")
    yield disk
    _umount(disk)


def test_a_mount_point_and_a_read_only_file_system_are_refused(small_disk, capsys):
    assert _call(["run", LINK, "--out", str(small_disk)]) == 2
    assert "is a mount point" in capsys.readouterr().err
    subprocess.run(["mount", "-o", "remount,ro", str(small_disk)], check=True)
    assert _call(["run", LINK, "--out", str(small_disk / "out")]) == 2
    assert "is read-only" in capsys.readouterr().err


def _wait_for(predicate, timeout_s=120.0, proc=None):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        if proc is not None and proc.poll() is not None:
            return predicate()
        time.sleep(0.002)
    return False


def test_a_disk_that_fills_during_the_run_keeps_what_was_written(small_disk):
    out = small_disk / "out"
    proc = subprocess.Popen([FLEXLAB, "run", CART, "--out", str(out), "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # the pre-flight checks passed and the run holds its folder: now the disk fills up
    assert _wait_for(lambda: (out / ".flexlab-reserve").exists(), proc=proc), proc.stderr.read()
    ballast = small_disk / "ballast"
    with open(ballast, "wb") as f:
        try:
            while True:
                f.write(bytes(1 << 20))
                f.flush()
        except OSError:
            pass
    os.truncate(ballast, max(0, ballast.stat().st_size - 600_000))  # room for a file or two
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 2, stderr
    assert stdout == ""
    assert stderr.count("\n") == 1 and "Traceback" not in stderr
    assert "no space left on the disk" in stderr and "files written before are kept" in stderr
    marker = json.loads((out / ".flexlab-output").read_text())
    assert marker["state"] == "failed"
    for rel in marker["files"]:  # what was written is there, whole
        assert (out / rel).is_file()
        if rel.endswith(".csv"):
            rows = np.loadtxt(out / rel, delimiter=",", skiprows=1)
            assert rows.shape[0] > 1000
    # each stage is written as it ends: the first write that fails ends the run there, and
    # results.json says what failed and which stages are whole (never a judged result)
    saved = json.loads((out / "results.json").read_text())
    assert saved["lab"] == CART and saved["status"] == "failed" and "summary" not in saved
    assert saved["output_failures"][0]["what"].startswith("data/")
    assert saved["stages_written"] == marker["stages"]


def _lock_pid(out: Path):
    try:
        return json.loads((out / ".flexlab-lock").read_text()).get("pid")
    except (OSError, ValueError):
        return None


def test_concurrent_runs_kill_9_and_a_rerun_beside_the_users_files(tmp_path, capsys):
    out = tmp_path / "shared"
    first = subprocess.Popen([FLEXLAB, "run", CART, "--out", str(out), "--json"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    assert _wait_for(lambda: _lock_pid(out) == first.pid, proc=first)
    # a second run into the same folder while the first one runs: refused at once
    assert _call(["run", CART, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"another flexlab run (pid {first.pid}" in err and err.count("\n") == 1
    # kill -9 while it writes
    assert _wait_for(lambda: any((out / "data").glob("*.csv")) if (out / "data").exists()
                     else False, proc=first)
    first.send_signal(signal.SIGKILL)
    first.wait()
    left = json.loads((out / ".flexlab-output").read_text())
    (out / "my notes.txt").write_text("precious")
    (out / "data" / "my_run.csv").write_text("mine")
    assert _call(["run", CART, "--out", str(out), "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["lab"] == CART
    assert "flexlab: note: kept the " in captured.err and "Traceback" not in captured.err
    kept = next((out / "earlier-runs").iterdir())
    if left["state"] == "running":  # killed while writing (the usual case)
        assert kept.name.endswith("-interrupted")
    for rel in left["files"]:
        assert (kept / rel).is_file()
    assert (out / "my notes.txt").read_text() == "precious"
    assert (out / "data" / "my_run.csv").read_text() == "mine"
    assert json.loads((out / ".flexlab-output").read_text())["state"] == "complete"


# --- the output pipe --------------------------------------------------------------------
@pytest.mark.parametrize("argv", [["labs"], ["model", "--lab", LINK, "--json"]])
def test_a_closed_stdout_ends_quietly(argv):
    r, w = os.pipe()
    os.close(r)  # the reader is gone, as with `flexlab labs | head -0`
    proc = subprocess.run([FLEXLAB, *argv], stdout=w, stderr=subprocess.PIPE, timeout=120)
    os.close(w)
    assert proc.returncode != 0
    assert b"Traceback" not in proc.stderr and b"Exception ignored" not in proc.stderr
    assert proc.stderr == b""
