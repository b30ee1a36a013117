"""``flexlab rig check``: a short guided check of a bench's wiring before its first run.

1. **At rest** (motor at 0 V, nothing touching): every encoder must stay within two
   counts; the gauge's voltage at rest is its offset (written to the wiring).
2. **By hand**: the person moves each sensed part a given way (the servo
   counter-clockwise, the arm across its springs, the link's tip, each cart away from
   the motor) during a 5 s recording.  The change must have the expected sign (a
   flipped encoder or gauge is corrected) and a plausible size (a quarter of the
   expected angle points at the quadrature mode or the counts per revolution).
3. **Motor**: +1 V for 0.4 s; with the encoder signs now right, the servo or cart must
   move the positive way (otherwise the motor's sign is corrected) and must move at
   all (otherwise the amplifier, its enable line or its gain is suspect).
4. **Ruler calibrations** (optional): the gauge's rad/V on the link, the load cart's
   encoder gain on the linear lab (:mod:`flexlab.bench.calibration`).

What can be corrected is, and the wiring file is rewritten with the corrections (the
previous one kept beside it); anything else is reported as a mismatch.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from flexlab.bench.calibration import calibrate_gauge, calibrate_load_cart_encoder
from flexlab.bench.prompt import Prompter, Step
from flexlab.bench.session import LabBench
from flexlab.bench.steps import motor_stage
from flexlab.control.state_feedback import OpenLoop
from flexlab.errors import DataError
from flexlab.params.catalog import FLEXGAGE_BEAM
from flexlab.rigs.hil.rig import HILRig
from flexlab.rigs.hil.wiring import Wiring
from flexlab.rigs.hil.wiring_file import update_wiring

__all__ = ["CheckReport", "Finding", "rig_check"]

_DEG = math.pi / 180.0
#: What the person does for each signal: (amount in SI, the instruction, unit shown).
_MOVES = {
    ("theta", False): (45 * _DEG, "turn the servo's load gear by hand counter-clockwise (seen "
                                  "from above) by about an eighth of a turn (45 deg)"),
    ("alpha", False): (20 * _DEG, "turn the arm counter-clockwise relative to the servo by "
                                  "about 20 deg, against its springs"),
    ("alpha", True): (0.03 / float(FLEXGAGE_BEAM["Ll"]),
                      "hold the servo and push the link's tip counter-clockwise by about 30 mm"),
    ("x_c", False): (0.05, "push the IP02 cart about 50 mm away from the motor end (the load "
                           "cart goes along)"),
    ("x_2", False): (0.02, "hold the IP02 cart still and push the load cart about 20 mm further "
                           "away from the motor end"),
}
_SPRINGS_BACK = ("alpha", "x_2")


@dataclass(frozen=True)
class Finding:
    """One item of the check: ``status`` is ``"ok"``, ``"fixed"`` or ``"mismatch"``."""

    item: str
    status: str
    detail: str

    def line(self) -> str:
        """``[ok] item: detail``."""
        return f"[{self.status}] {self.item}: {self.detail}"


@dataclass(frozen=True)
class CheckReport:
    """What the check found, the wiring before and after, and where it was written."""

    lab: str
    findings: tuple[Finding, ...]
    before: Wiring
    after: Wiring
    path: Path | None = None
    backup: Path | None = None
    calibrations: dict[str, Any] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """No mismatch (corrections are fine: they were written)."""
        return all(f.status != "mismatch" for f in self.findings)

    def lines(self) -> list[str]:
        """The report for the terminal."""
        out = [f.line() for f in self.findings]
        if self.path is not None and self.after != self.before:
            kept = f" (the previous one kept as {self.backup.name})" if self.backup else ""
            out.append(f"wrote the corrected wiring to {self.path}{kept}")
        out.append("rig check passed" if self.passed else
                   "rig check found mismatches: fix the wiring (or the file) and check again")
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain description (for ``--json``)."""
        return {"lab": self.lab, "passed": self.passed,
                "findings": [f.__dict__ for f in self.findings],
                "wiring_before": self.before.to_dict(), "wiring_after": self.after.to_dict(),
                "path": None if self.path is None else str(self.path),
                "backup": None if self.backup is None else str(self.backup),
                "calibrations": self.calibrations}


def _record(rig, controller, seconds, stage, bench: LabBench):
    return bench.run(rig, controller, stage=stage, duration_s=seconds, experiment="open_loop")


def _rests(x: np.ndarray, dt: float) -> tuple[float, float]:
    head, tail = int(0.3 / dt), int(0.5 / dt)
    return float(np.median(x[:head])), float(np.median(x[-tail:]))


def _judge_move(name: str, delta: float, expected: float, unit: float) -> tuple[str, str, int]:
    """``(status, detail, new sign factor)`` for a hand movement of an encoder's part."""
    ratio = delta / expected
    shown = (lambda v: f"{v / _DEG:.1f} deg") if name in ("theta", "alpha") else (
        lambda v: f"{v * 1e3:.1f} mm")
    seen = f"read {shown(delta)} for about {shown(expected)} moved by hand"
    if abs(delta) < 3 * abs(unit):
        return "mismatch", f"did not change ({seen}): is the encoder on this channel?", 1
    if 0.5 <= ratio <= 2.0:
        return "ok", seen, 1
    if -2.0 <= ratio <= -0.5:
        return "fixed", f"{seen}: the sign was wrong; flipped", -1
    if 0.15 <= abs(ratio) <= 0.4:
        return "mismatch", (f"{seen}: about a quarter of the movement; is the quadrature 4X and "
                            "counts_per_rev right?"), 1
    return "mismatch", f"{seen}: the size is implausible; check the resolution and repeat", 1


def rig_check(wiring: Wiring, *, prompter: Prompter, path: str | os.PathLike | None = None,
              update: bool = True, calibrate: bool = True, test_voltage_V: float = 1.0,
              out_dir: str | os.PathLike | None = None,
              rig_factory: Callable[[Wiring], HILRig] | None = None,
              bench: LabBench | None = None) -> CheckReport:
    """Check a bench against its wiring with the person's help (see the module doc).

    Parameters
    ----------
    wiring : Wiring
        The wiring to check.
    prompter : Prompter
        Who does the moves (``yes`` only with a scripted bench that responds).
    path : path-like, optional
        The wiring file; rewritten with the corrections when ``update``.
    update : bool
        Write the corrections to ``path``.
    calibrate : bool
        Do the ruler calibrations too (gauge; load-cart encoder).
    test_voltage_V : float
        The motor test's voltage.
    out_dir : path-like, optional
        Where the check's records are written (a plain folder).
    rig_factory : callable, optional
        ``wiring -> rig`` (default :class:`HILRig`).
    bench : LabBench, optional
        Record through this bench instead of ``out_dir`` (e.g. into an output folder:
        each record as it ends, the samples streamed).

    Returns
    -------
    CheckReport
    """
    make = rig_factory or (lambda w: HILRig(w))
    if bench is None:
        bench = LabBench.writing_to(out_dir) if out_dir is not None else LabBench()
    before = wiring
    w = wiring
    dt = w.sample_time_s
    findings: list[Finding] = []
    calibrations: dict[str, Any] = {}

    # 1. at rest
    prompter.ask(Step("check.rest", "Rig check: leave the rig at rest, nothing touching it; "
                      "press Enter to record 1 s", before_run=False))
    rest = _record(make(w), OpenLoop(np.zeros(int(1.0 / dt))), 1.0, "check_rest", bench)
    for e in w.encoders:
        spread = int(round(np.ptp(rest[e.signal]) / abs(e.unit_per_count)))
        findings.append(Finding(f"{e.signal} at rest (encoder {e.channel})",
                                "ok" if spread <= 2 else "mismatch",
                                f"{spread} counts of change" + ("" if spread <= 2 else
                                                                 ": something moved it, or the "
                                                                 "signal is noisy")))
    if w.gauge is not None:
        g = w.gauge
        volts = rest[g.signal] / (g.sign * g.rad_per_V) + g.offset_V
        mean, noise = float(np.mean(volts)), float(np.std(volts))
        if abs(mean) > 2.0:
            findings.append(Finding(f"gauge at rest (analog input {g.analog_input})", "mismatch",
                                    f"{mean:+.3f} V with the link straight: turn the module's "
                                    "OFFSET towards 0 V"))
        else:
            w = replace(w, gauge=replace(g, offset_V=float(f"{mean:.4g}")))
            findings.append(Finding(f"gauge at rest (analog input {g.analog_input})", "fixed"
                                    if abs(mean - g.offset_V) > 1e-3 else "ok",
                                    f"offset {mean:+.4f} V (noise {noise * 1e3:.1f} mV rms) "
                                    "recorded in the wiring"))

    # 2. by hand
    sensed = [(e.signal, False, e.unit_per_count) for e in w.encoders]
    if w.gauge is not None:
        sensed.append((w.gauge.signal, True, None))
    for name, gauge, unit in sensed:
        amount, what = _MOVES[(name, gauge)]
        prompter.ask(Step("check.move", f"Within 3 s after Enter, {what}, and hold it until the "
                          "5 s recording ends", needs_hand=True,
                          data={"signal": name, "amount": amount}))
        run = _record(make(w), OpenLoop(np.zeros(int(5.0 / dt))), 5.0, f"check_{name}", bench)
        if name in _SPRINGS_BACK:
            prompter.ask(Step("check.release", "Let it go back; press Enter", before_run=False))
        if run.meta.get("stop_reason"):
            findings.append(Finding(f"{name} by hand", "mismatch", run.meta["stop_reason"]))
            continue
        first, last = _rests(run[name], dt)
        delta = last - first
        if gauge:
            g = w.gauge
            ok = delta > 0
            if abs(delta) < 0.05 * g.rad_per_V:
                findings.append(Finding(f"{name} by hand (gauge)", "mismatch",
                                        "the gauge did not change: is it on this analog input?"))
                continue
            findings.append(Finding(f"{name} by hand (gauge)", "ok" if ok else "fixed",
                                    f"read {delta / _DEG:+.2f} deg for a counter-clockwise push"
                                    + ("" if ok else ": the sign was wrong; flipped")))
            if not ok:
                w = replace(w, gauge=replace(g, sign=-g.sign))
            continue
        status, detail, flip = _judge_move(name, delta, amount, unit)
        enc = w.encoder(name)
        findings.append(Finding(f"{name} by hand (encoder {enc.channel})", status, detail))
        if flip < 0:
            w = w.with_encoder(name, sign=-enc.sign)

    # 3. motor
    mover = w.encoders[0]
    prompter.ask(motor_stage(w.lab, f"Motor check: +{test_voltage_V:g} V for 0.4 s"))
    u = np.r_[np.zeros(int(0.3 / dt)), np.full(int(0.4 / dt), test_voltage_V),
              np.zeros(int(0.8 / dt))]
    run = _record(make(w), OpenLoop(u), u.size * dt, "check_motor", bench)
    moved = float(run[mover.signal][-1] - run[mover.signal][0])
    if run.meta.get("stop_reason"):
        findings.append(Finding("motor", "mismatch", run.meta["stop_reason"]))
    elif abs(moved) < 20 * abs(mover.unit_per_count):
        findings.append(Finding("motor", "mismatch", f"+{test_voltage_V:g} V did not move the "
                                f"{mover.signal} encoder: is the amplifier on and enabled, its "
                                "gain and the motor's analog output right?"))
    elif moved > 0:
        findings.append(Finding("motor", "ok", f"+{test_voltage_V:g} V moved {mover.signal} the "
                                "positive way"))
    else:
        w = replace(w, motor=replace(w.motor, sign=-w.motor.sign))
        findings.append(Finding("motor", "fixed", f"+{test_voltage_V:g} V moved {mover.signal} "
                                "the negative way: the motor's sign was wrong; flipped"))

    # 4. ruler calibrations
    if calibrate and all(f.status != "mismatch" for f in findings):
        rig = make(w)
        try:
            if w.gauge is not None:
                cal, w = calibrate_gauge(rig, prompter=prompter, bench=bench)
                calibrations["gauge"] = cal.to_dict()
                findings.append(Finding("gauge constant", "fixed", f"{cal.rad_per_V:.4g} rad/V "
                                        f"(was {cal.previous_rad_per_V:.4g})"))
            if any(e.signal == "x_2" and e.m_per_count is not None for e in w.encoders):
                cal, w = calibrate_load_cart_encoder(rig, prompter=prompter, bench=bench)
                calibrations["load_cart_encoder"] = cal.to_dict()
                findings.append(Finding("load-cart encoder gain", "fixed",
                                        f"{cal.m_per_count * 1e6:.4g} um/count from "
                                        f"{cal.distance_mm:g} mm over {cal.counts} counts (was "
                                        f"{cal.previous_m_per_count * 1e6:.4g})"))
        except DataError as exc:
            findings.append(Finding("ruler calibration", "mismatch", str(exc)))

    written = backup = None
    if path is not None and update and w != before:
        written, backup = update_wiring(w, path)
    return CheckReport(w.lab, tuple(findings), before, w, written, backup, calibrations)
