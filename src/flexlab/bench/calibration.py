"""Calibrations done with a ruler: the load cart's encoder (lab 004) and the link's gauge.

Both take a :class:`flexlab.rigs.hil.HILRig` (anything with a ``wiring``), record
with the motor at 0 V while the person moves or holds the part, and return what was
measured and the wiring corrected with it.

* :func:`calibrate_load_cart_encoder` -- lab 004 asks for the LFJC-E load cart's
  encoder gain ``K_EC_LFJC``, "a small experiment with your ruler": both carts held at
  a mark, slid together along the ruler (the spring between them unchanged) and held
  again; the distance read, divided by the load cart's counts between the two rests,
  is the gain (m/count), and the IP02's encoder, whose gain is known, reads the same
  move as a check of the ruler.
* :func:`calibrate_gauge` -- the FLEXGAGE constant (rad/V): the link's tip held a
  measured distance ``d`` off straight, ``alpha = atan(d / L)`` against the change of
  the gauge's voltage from rest.  This is the static tip angle per volt.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from flexlab.bench import steps
from flexlab.bench.prompt import Prompter, Step
from flexlab.bench.session import LabBench
from flexlab.control.state_feedback import OpenLoop
from flexlab.errors import DataError, RigError
from flexlab.params.catalog import FLEXGAGE_BEAM

__all__ = ["EncoderCalibration", "GaugeCalibration", "calibrate_gauge",
           "calibrate_load_cart_encoder", "load_cart_encoder_stage"]


@dataclass(frozen=True)
class EncoderCalibration:
    """The load cart's encoder gain from a ruler."""

    distance_mm: float
    counts: int
    m_per_count: float
    previous_m_per_count: float
    #: The same move read by the IP02's encoder (its gain is known): a check of the ruler.
    ip02_distance_mm: float = float("nan")

    @property
    def change_percent(self) -> float:
        """How far the measured gain is from the wiring's (%)."""
        return 100.0 * (self.m_per_count / self.previous_m_per_count - 1.0)

    def to_dict(self) -> dict[str, Any]:
        """Plain description."""
        return {"distance_mm": self.distance_mm, "counts": self.counts,
                "um_per_count": self.m_per_count * 1e6,
                "previous_um_per_count": self.previous_m_per_count * 1e6,
                "change_percent": self.change_percent,
                "ip02_distance_mm": self.ip02_distance_mm,
                "rule": "ruler distance / counts between the two rests (lab 004 K_EC_LFJC); "
                        "both carts slid together, the IP02's encoder reading the same move"}


@dataclass(frozen=True)
class GaugeCalibration:
    """The gauge's constant from the tip held a measured distance off straight."""

    tip_mm: float
    length_m: float
    rest_V: float
    held_V: float
    rad_per_V: float
    previous_rad_per_V: float

    def to_dict(self) -> dict[str, Any]:
        """Plain description."""
        return {"tip_mm": self.tip_mm, "link_length_m": self.length_m, "rest_V": self.rest_V,
                "held_V": self.held_V, "rad_per_V": self.rad_per_V,
                "previous_rad_per_V": self.previous_rad_per_V,
                "change_percent": 100.0 * (self.rad_per_V / self.previous_rad_per_V - 1.0),
                "rule": "atan(tip distance / link length) / (held - rest volts): the static tip "
                        "angle per volt"}


def _record(rig, seconds: float, stage: str, bench: LabBench) -> Any:
    return bench.run(rig, OpenLoop(np.zeros(int(round(seconds / rig.sample_time_s)))),
                     stage=stage, duration_s=seconds, experiment="open_loop")


def _bench(prompter: Prompter | None, out_dir, bench: LabBench | None
           ) -> tuple[LabBench, Prompter]:
    """The bench the calibration records through, and who is asked (``prompter``, else the
    bench's)."""
    if bench is None:
        bench = (LabBench.writing_to(out_dir, prompter=prompter) if out_dir is not None
                 else LabBench(prompter=prompter))
    ask = prompter if prompter is not None else bench.prompter
    if ask is None:
        raise RigError("a ruler calibration needs a person at the rig to hold the part and "
                       "read the ruler; no one can be asked here")
    return bench, ask


def _wiring(rig):
    w = getattr(rig, "wiring", None)
    if w is None:
        raise RigError("a ruler calibration needs the real rig (--rig quanser): the virtual "
                       "rig's sensors are exact")
    return w


def calibrate_load_cart_encoder(rig, *, prompter: Prompter | None = None,
                                distance_mm: float = 100.0, move_s: float = 8.0,
                                out_dir: str | os.PathLike | None = None,
                                bench: LabBench | None = None
                                ) -> tuple[EncoderCalibration, Any]:
    """Lab 004's ruler experiment on the load cart; returns the result and the new wiring.

    The person holds the load cart at a mark, presses Enter, slides it about
    ``distance_mm`` along the ruler within ``move_s`` seconds and holds it; then types
    the distance read.  The recording is the stage ``ruler_load_cart``, through
    ``bench`` when given (a lab's bench: its prompter, its files), else asked through
    ``prompter`` and written into ``out_dir``.

    Raises
    ------
    DataError
        If the cart did not rest at both ends or moved fewer than 100 counts.
    """
    w = _wiring(rig)
    bench, prompter = _bench(prompter, out_dir, bench)
    enc = w.encoder("x_2")
    start = steps.linear_ruler_start()
    prompter.ask(Step(start.key, f"{start.text}. Then, within {move_s - 2:g} s, push the IP02 "
                      f"cart away from the motor by about {distance_mm:g} mm (the load cart goes "
                      "along on its spring) and hold both there until the recording ends",
                      needs_hand=True, data={"distance_mm": distance_mm}))
    run = _record(rig, move_s, "ruler_load_cart", bench)
    distance = prompter.ask_number(steps.linear_ruler(distance_mm), unit="mm", low=5.0,
                                   high=500.0)
    counts = np.rint(run["x_2"] / enc.unit_per_count)
    n = max(1, int(0.5 / rig.sample_time_s))
    head, tail = counts[:n], counts[-n:]
    if np.ptp(head) > 2 or np.ptp(tail) > 2:
        raise DataError("the load cart was not held still at the start and at the end of the "
                        "recording; repeat the ruler experiment")
    delta = int(abs(np.median(tail) - np.median(head)))
    if delta < 100:
        raise DataError(f"the load cart's encoder (channel {enc.channel}) changed by {delta} "
                        "counts only; is it on that channel, and did the cart move?")
    xc = run["x_c"]
    ip02 = abs(float(np.median(xc[-n:]) - np.median(xc[:n]))) * 1e3
    cal = EncoderCalibration(float(distance), delta, float(distance) / 1e3 / delta,
                             float(enc.m_per_count), ip02)
    return cal, w.with_encoder("x_2", m_per_count=cal.m_per_count)


def calibrate_gauge(rig, *, prompter: Prompter | None = None, tip_mm: float = 30.0,
                    length_m: float | None = None, out_dir: str | os.PathLike | None = None,
                    bench: LabBench | None = None) -> tuple[GaugeCalibration, Any]:
    """The gauge's rad/V with the tip held ``tip_mm`` off straight; returns it and the wiring.

    The recordings are the stages ``gauge_rest`` and ``gauge_held`` (through ``bench``
    when given, as for :func:`calibrate_load_cart_encoder`).
    """
    w = _wiring(rig)
    bench, prompter = _bench(prompter, out_dir, bench)
    g = w.gauge
    if g is None:
        raise RigError(f"the {w.lab} lab has no strain gauge to calibrate")
    L = float(length_m if length_m is not None else FLEXGAGE_BEAM["Ll"])
    prompter.ask(Step("check.rest", "Gauge calibration: leave the link straight and at rest; "
                      "press Enter to record 1 s", before_run=False))
    rest = _record(rig, 1.0, "gauge_rest", bench)
    tip = prompter.ask_number(steps.link_gauge_ruler(tip_mm), unit="mm", low=5.0, high=150.0)
    prompter.ask(Step("link.gauge_hold", "Keep holding it there; press Enter to record 1 s",
                      needs_hand=True, before_run=False))
    held = _record(rig, 1.0, "gauge_held", bench)
    prompter.ask(Step("check.release", "Let the link go; press Enter", before_run=False))
    # the readings are sign * (V - offset) * rad_per_V: back to volts
    to_V = g.sign * g.rad_per_V
    v_rest = float(np.mean(rest["alpha"])) / to_V + g.offset_V
    v_held = float(np.mean(held["alpha"])) / to_V + g.offset_V
    if abs(v_held - v_rest) < 0.05:
        raise DataError(f"the gauge's voltage changed by {v_held - v_rest:+.3f} V only; is it on "
                        f"analog input {g.analog_input} and was the tip held off?")
    angle = math.atan2(tip / 1e3, L)
    k = angle / abs(v_held - v_rest)
    cal = GaugeCalibration(float(tip), L, v_rest, v_held, float(k), float(g.rad_per_V))
    return cal, replace(w, gauge=replace(g, rad_per_V=float(f"{k:.4g}"), offset_V=
                                         float(f"{v_rest:.4g}")))


def load_cart_encoder_stage(rig, bench: LabBench) -> dict[str, Any] | None:
    """Lab 004's ruler experiment as a stage of the lab, on a rig that can be recalibrated.

    On a real rig (one with ``recalibrate``) and with a person to ask, the load cart's
    encoder gain is measured (:func:`calibrate_load_cart_encoder`) and the rig uses it
    from then on.  Returns what results.json records (``calibrated``, the gain in
    um/count, and the measurement or why the wiring's gain stays), or ``None`` on the
    virtual rig, whose sensors are exact.  A slip of the hand (a cart not held still) is
    recorded, not fatal: the lab goes on with the wiring's gain.
    """
    if not hasattr(rig, "recalibrate"):
        return None
    wired = rig.wiring.encoder("x_2").m_per_count * 1e6
    if not bench.has_person:
        return {"calibrated": False, "um_per_count": wired,
                "reason": "no one to hold the carts and read the ruler: the wiring's gain used"}
    try:
        cal, wiring = calibrate_load_cart_encoder(rig, bench=bench)
    except DataError as exc:
        return {"calibrated": False, "um_per_count": wired,
                "reason": f"{exc}; the wiring's gain used"}
    rig.recalibrate(wiring)
    return {"calibrated": True, **cal.to_dict()}
