"""The three labs, whole, through ``flexlab run LAB --rig quanser --yes`` on the fake board.

The fake Quanser board (``tests/fakes``) is where ``quanser.hardware`` is, with each
lab's twin behind its channels; the simulated person does what each prompt asks
(``--responder fakebench:respond``).  What must hold on a real bench: a step asked
before every experiment, the loop paced by the board's reader task (one ``task_read`` a
sample, no sleep), the watchdog armed on every open and reloaded every sample, 0 V at
the end, each stage written the moment it ended with the deadline policy in its files,
nothing left streaming, and the workbooks' by-hand procedures done (the link pushed at
three places, the mode shapes from the measured frequencies, the load cart's encoder
from a ruler, the spring released, the push with a finger).
"""

import contextlib
import io
import json
import math
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from flexlab.cli import main
from flexlab.datafiles import read_run
from flexlab.params import FLEXGAGE_BEAM

FAKES = Path(__file__).parents[1] / "fakes"
LINK, JOINT, CART = "rotary-flexible-link", "rotary-flexible-joint", "linear-flexible-joint"
#: The experiments each lab does on the rig, in order (the workbooks' procedures).
RIG_STAGES = {
    LINK: ["free_oscillation", "validation_step", "validation_pulse",
           "full_state_simulation_design", *(f"rig_tuning_trial_{i}" for i in range(1, 9)),
           "full_state", "partial_state", "full_state_filtered_derivative",
           "free_oscillation_tip", "free_oscillation_middle", "free_oscillation_base", "chirp",
           "mode_shape_1", "mode_shape_2"],
    JOINT: ["sine_sweep", "validation_step", "validation_pulse", "full_state", "partial_state",
            "full_state_high_gain_observer", "full_state_filtered_derivative",
            "workbook_design_full_state"],
    CART: ["ruler_load_cart", "free_oscillation", "lqr_rig", "lqi_rig", "disturbance_lqr",
           "disturbance_lqi"],
}
POLICY = "# flexlab: deadline policy: stop after 10 late samples in a row or one sample more " \
         "than 20 ms late; this run: 0 late samples of "


def _forget_fakes():
    for name in [n for n in sys.modules if n.split(".")[0] in ("quanser", "fakebench")]:
        del sys.modules[name]


@pytest.fixture(scope="module", params=list(RIG_STAGES))
def lab_run(request, tmp_path_factory):
    lab_id = request.param
    out = tmp_path_factory.mktemp(lab_id) / "out"
    with pytest.MonkeyPatch.context() as mp:
        import flexlab.rigs.hil.rig as driver

        _forget_fakes()
        mp.syspath_prepend(str(FAKES))
        mp.setattr(driver, "HOST_CLOCK", driver.HOST_CLOCK)
        import fakebench
        import quanser.hardware as hw

        calls = {"task_read": 0, "watchdog_reload": 0, "watchdog_start": 0, "task_start": 0}
        for name in calls:
            original = getattr(hw.HIL, name)

            def counted(self, *args, _name=name, _f=original):
                calls[_name] += 1
                return _f(self, *args)

            mp.setattr(hw.HIL, name, counted)
        slept, real_sleep, main_thread = [], time.sleep, threading.main_thread()

        def sleep(seconds):  # the writer threads may wait; the loop must not
            if threading.current_thread() is main_thread:
                slept.append(seconds)
            real_sleep(seconds)

        mp.setattr(time, "sleep", sleep)
        bench = fakebench.install(lab=lab_id, seed=1)
        stdout, stderr = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            code = main(["run", lab_id, "--rig", "quanser", "--yes", "--responder",
                         "fakebench:respond", "--out", str(out)])
        yield lab_id, code, out, bench, calls, slept, stdout.getvalue(), stderr.getvalue()
    _forget_fakes()


def test_the_lab_runs_to_the_end_paced_by_the_board_with_the_watchdog_armed(lab_run):
    lab_id, code, out, bench, calls, slept, stdout, stderr = lab_run
    assert code == 0, stderr[-2000:]
    title = {LINK: "Rotary Flexible Link", JOINT: "Rotary Flexible Joint",
             CART: "Linear Flexible Joint"}[lab_id]
    assert stdout.startswith(f"{title} lab on the quanser rig")
    hil = {p.stem: p for p in sorted((out / "data").glob("*.csv"))
           if p.read_text().startswith(POLICY)}  # every rig stage's file carries the policy
    assert sorted(hil) == sorted(RIG_STAGES[lab_id])
    samples = sum(read_run(p).time.size for p in hil.values())
    assert calls["task_start"] == len(hil)  # one reader task per experiment, nothing else
    assert calls["task_read"] == samples  # the board's clock paced every sample
    assert calls["watchdog_start"] == len(hil)  # armed on every open
    assert calls["watchdog_reload"] == samples + len(hil)  # every sample, and after setup
    assert slept == []  # nothing slept on the loop's thread
    assert bench.motor_writes[-1][2] == 0.0 and bench.violations == []
    assert bench.open_cards == {}


def test_someone_was_asked_before_every_experiment_and_each_stage_written_as_it_ended(lab_run):
    lab_id, code, out, bench, *_ = lab_run
    asked = [e[2]["steps_asked"] for e in bench.events if e[1] == "task_start"]
    assert all(b > a for a, b in zip([0, *asked], asked, strict=False))
    marker = json.loads((out / ".flexlab-output").read_text())
    assert marker["state"] == "complete"
    rig_order = [s for s in marker["stages"] if s in RIG_STAGES[lab_id]]
    assert rig_order == RIG_STAGES[lab_id]  # written in the order they were measured
    assert not list((out / "data").glob("*.stream.*"))  # each stream went once written
    results = json.loads((out / "results.json").read_text())
    assert results["rig"]["kind"] == "quanser" and "summary" in results
    assert results["rig"]["deadline"]["rule"].startswith("stop after 10 late samples")
    assert (out / "report.html").stat().st_size > 10_000


def test_the_identification_on_the_board_matches_the_unit(lab_run):
    lab_id, code, out, bench, *_ = lab_run
    tp = bench.plant.twin.true_parameters
    ident = json.loads((out / "results.json").read_text())["identification"]
    found = ident.get("stiffness_Nm_per_rad", ident.get("stiffness_N_per_m"))
    assert found == pytest.approx(tp.Ks, rel=0.03)


def test_the_by_hand_procedures_of_the_workbook(lab_run):
    lab_id, code, out, bench, *_ = lab_run
    results = json.loads((out / "results.json").read_text())
    hands = [e for e in bench.plant.experiments if e[0] == "free_oscillation"]
    if lab_id == LINK:  # pushed at the tip (identification), then at tip, middle and base
        assert [o["location"] for _, o in hands] == ["tip", "tip", "middle", "base"]
        assert bench.person.asked.count("link.free_oscillation") == 4
        v = FLEXGAGE_BEAM.as_dict()
        peaks = results["modes"]["chirp"]["peaks_Hz"]
        for shape, f_Hz in zip(results["modes"]["mode_shapes"], peaks, strict=True):
            # lab 003's experimental shape: eq. 1.26 solved for beta L at the measured frequency
            w = 2 * math.pi * f_Hz
            assert shape["basis"] == "measured frequency"
            assert shape["beta_L"] == pytest.approx(
                math.sqrt(w / math.sqrt(v["E"] * v["I"] / (v["ml"] * v["Ll"] ** 3))), rel=1e-9)
            assert shape["response"]["alpha_amplitude_deg"] > 0.5
        assert results["modes"]["twin"] is None  # nothing from a twin's hidden state
        assert [k for k in bench.person.asked if k.startswith("link.mode_nodes")] == [
            "link.mode_nodes_1", "link.mode_nodes_2"]
    elif lab_id == CART:
        enc = results["load_cart_encoder"]
        # the person slid the carts 97 mm (the ruler read 97.0): 4264 counts of 22.7485 um
        assert enc["calibrated"] is True and enc["distance_mm"] == 97.0
        assert enc["um_per_count"] == pytest.approx(22.7485, rel=2e-4)
        assert hands == [("free_oscillation", {"initial_x2_m": -0.025})]
        pushes = [o for e, o in bench.plant.experiments if o.get("disturbance_N")]
        assert len(pushes) == 2 and bench.person.asked.count("linear.disturbance") == 2
        assert results["disturbance"]["lqr"]["peak_displacement_mm"] > 1.0
    else:
        assert bench.person.asked[0] == "joint.sweep" and hands == []
        assert np.isfinite(results["identification"]["natural_frequency_rad_s"])
