"""What the person is asked to do at each stage of the three labs (the workbooks' hand steps).

Each function returns a :class:`~flexlab.bench.prompt.Step` whose ``key`` a scripted
bench can react to and whose ``data`` says the details.  :func:`default_step` is the
step a rig asks for an experiment when the lab's procedure did not ask itself.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from flexlab.bench.prompt import Step

__all__ = ["default_step", "joint_sweep", "link_free_oscillation", "link_gauge_ruler",
           "linear_disturbance", "linear_free_response", "linear_ruler", "linear_ruler_start",
           "mode_nodes", "motor_stage"]

_MOVER = {"rotary-flexible-link": "servo", "rotary-flexible-joint": "servo",
          "linear-flexible-joint": "cart"}
#: Tip deflection a person aims at per location (deg), as the twin's defaults.
_BEND_DEG = {"tip": 10.0, "middle": 6.0, "base": 3.5}


def motor_stage(lab: str, what: str, *, duration_s: float | None = None) -> Step:
    """A stage in which the motor drives the plant: hands and cables clear."""
    mover = _MOVER.get(lab, "motor")
    length = f" for {duration_s:g} s" if duration_s else ""
    start = ("Centre both carts on the track, then keep" if lab == "linear-flexible-joint"
             else "Keep")
    return Step("stage.motor", f"{what}: the {mover} will move{length}. {start} hands and "
                "cables clear of it, then press Enter to start.", moves_motor=True,
                data={"lab": lab, "what": what, "duration_s": duration_s})


def link_free_oscillation(location: str = "tip") -> Step:
    """Workbook 000 / lab 003: the servo held, the link bent at ``location`` and let go."""
    deg = _BEND_DEG.get(location, 10.0)
    return Step("link.free_oscillation",
                f"Free oscillation, push at the {location}: hold the servo's load gear still, "
                f"bend the link near its {location} by about {deg:g} deg and hold it there; "
                "press Enter, then let the link go within a second (keep holding the gear)",
                needs_hand=True, data={"location": location, "tip_deflection_deg": deg})


def joint_sweep(duration_s: float) -> Step:
    """Workbook 001: the servo tracks a sine sweep and the arm swings."""
    return Step("joint.sweep", f"Sine sweep: the servo will track a sweep for {duration_s:g} s "
                "and the arm will swing on its springs. Keep clear of both, then press Enter "
                "to start.", moves_motor=True, data={"duration_s": duration_s})


def linear_free_response(compression_mm: float = 25.0) -> Step:
    """Lab 004 sec. 7.2: the IP02 cart clamped, the spring compressed by hand and released."""
    return Step("linear.free_response",
                "Free response: clamp the IP02 cart to an end plate (or hold it firmly against "
                "it) and leave the load cart at rest; press Enter, then push the load cart to "
                f"compress the spring fully (about {compression_mm:g} mm) and let it go suddenly",
                needs_hand=True, data={"compression_mm": compression_mm})


def linear_disturbance(force_N: float, at_s: float, width_s: float) -> Step:
    """Lab 004 in-lab step 21: a push on the load cart with a finger, under control."""
    return Step("linear.disturbance",
                "Disturbance: the controller will hold the load cart still. About "
                f"{at_s:g} s after Enter, push the load cart with a finger (about {force_N:g} N, "
                f"for about {width_s:g} s) so that it moves, then take the finger away",
                moves_motor=True, needs_hand=True,
                data={"force_N": force_N, "at_s": at_s, "width_s": width_s})


def linear_ruler_start() -> Step:
    """Lab 004: the load cart's encoder gain with a ruler, the carts at a mark."""
    return Step("linear.ruler_start",
                "Load-cart encoder gain: lay a ruler along the track and put the load cart's "
                "edge on a graduation you can read; hold both carts there and press Enter",
                needs_hand=True)


def linear_ruler(distance_mm: float) -> Step:
    """Lab 004: both carts slid together by a measured distance."""
    return Step("linear.ruler",
                f"How far did the load cart move along the ruler (about {distance_mm:g} mm)?",
                needs_hand=True, before_run=False, data={"distance_mm": distance_mm})


def link_gauge_ruler(tip_mm: float) -> Step:
    """The gauge calibration: the link's tip held a measured distance off straight."""
    return Step("link.gauge_ruler",
                "Gauge calibration: hold the servo still and push the link's tip "
                f"counter-clockwise until it is about {tip_mm:g} mm off its straight position "
                "(measure at the tip with a ruler square to the link) and hold it; read the "
                "distance", needs_hand=True, before_run=False, data={"tip_mm": tip_mm})


def mode_nodes(mode: int, frequency_Hz: float) -> Step:
    """Lab 003 Part 3: the nodes of a mode seen by eye while the link is driven."""
    return Step(f"link.mode_nodes_{mode}",
                f"Mode {mode} ({frequency_Hz:.2f} Hz): where along the link did it stand still? "
                "Give each node as a fraction of the length from the hub (e.g. 0.78), "
                "separated by spaces", before_run=False, data={"mode": mode,
                                                                 "frequency_Hz": frequency_Hz})


def default_step(lab: str, experiment: str, options: Mapping[str, Any]) -> Step:
    """The step for an experiment whose procedure did not ask in its own words."""
    if experiment == "free_oscillation":
        if lab == "linear-flexible-joint":
            x0 = options.get("initial_x2_m")
            return linear_free_response(25.0 if x0 is None else abs(float(x0)) * 1e3)
        return link_free_oscillation(str(options.get("location", "tip")))
    if options.get("disturbance_N"):
        return linear_disturbance(float(options["disturbance_N"]),
                                  float(options.get("disturbance_start_s", 0.5)),
                                  float(options.get("disturbance_width_s", 0.2)))
    names = {"closed_loop": "closed-loop run", "open_loop": "open-loop run",
             "sine_sweep": "sine sweep"}
    return motor_stage(lab, names.get(experiment, experiment).capitalize())
