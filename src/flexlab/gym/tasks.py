"""What each lab's environment observes, tracks, scores and stops on.

A :class:`TwinTask` gathers, for one lab, what its :class:`~flexlab.gym.env.TwinEnv`
needs: the twin (a factory, so another implementation of the twin can be plugged in),
the sensors and their scales, the lab's square-wave setpoint, episode length, software
limits and the scales of the reward terms (the lab's specifications).  The values come
from the lab modules, so an environment tracks what ``flexlab run`` tracks.

=========================  ==========================  ============================  =========
lab                        observation (scaled)        reward scales                 limit
=========================  ==========================  ============================  =========
rotary-flexible-link       theta / 30 deg,             tracking 30 deg, deflection    |alpha|
                           alpha / 25 deg, setpoint    10 deg, voltage 10 V           25 deg
rotary-flexible-joint      theta / 20 deg,             tracking 20 deg, deflection    |alpha|
                           alpha / 30 deg, setpoint    12.5 deg, voltage 10 V         30 deg
linear-flexible-joint      x_c / 150 mm, x_2 / 20 mm,  tracking 20 mm, (no            |x_c|
                           setpoint                    deflection spec), voltage 10 V 150 mm
=========================  ==========================  ============================  =========
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.rigs.loop import SafetyLimits
from flexlab.signals import SquareWave

__all__ = ["TASKS", "TwinTask", "task"]

RigFactory = Callable[[int, float], Any]


@dataclass(frozen=True)
class TwinTask:
    """One lab's environment settings (SI units).

    Attributes
    ----------
    lab : str
        Lab id.
    rig_factory : callable
        ``rig_factory(unit_seed, sample_time_s) -> Rig``: a twin with the true parameters
        drawn from ``unit_seed`` (the twin's own draw).
    sensors : tuple of str
        The readings, in observation order.
    sensor_scales : tuple of float
        Each reading is divided by its scale in the observation.
    position : str
        The tracked reading (the setpoint is for it).
    deflection : tuple of str
        ``(name,)`` for a reading, or ``(a, b)`` for the difference ``b - a``.
    setpoint : SquareWave
        The lab's setpoint.
    duration_s : float
        Episode length (the lab's tracking run).
    settling_band : float
        The lab's settling band (for the metrics; the reward does not use it).
    limits : SafetyLimits
        Readings beyond these end the episode (terminated).
    tracking_scale, deflection_scale, voltage_scale : float
        Scales of the reward terms: the setpoint amplitude, the deflection spec (``inf``
        when the lab has none) and the voltage spec.
    specs : tuple
        The lab's specifications (:class:`flexlab.analysis.specs.Spec`).
    """

    lab: str
    rig_factory: RigFactory
    sensors: tuple[str, ...]
    sensor_scales: tuple[float, ...]
    position: str
    deflection: tuple[str, ...]
    setpoint: SquareWave
    duration_s: float
    settling_band: float
    limits: SafetyLimits
    tracking_scale: float
    deflection_scale: float
    voltage_scale: float
    specs: tuple

    def deflection_of(self, readings: dict[str, float]) -> float:
        """The deflection the reward scores, from the readings."""
        if len(self.deflection) == 1:
            return readings[self.deflection[0]]
        return readings[self.deflection[1]] - readings[self.deflection[0]]


def _rotary(lab, rig_class, limit_rad: float) -> TwinTask:
    """The task of a rotary lab: theta over the setpoint amplitude, alpha over its limit."""
    config = lab.LabConfig()
    setup = config.tracking_setup()
    amplitude = np.radians(config.amplitude_deg)
    return TwinTask(
        lab=lab.LAB_ID,
        rig_factory=lambda seed, dt: rig_class(seed=seed, sample_time_s=dt),
        sensors=("theta", "alpha"), sensor_scales=(amplitude, limit_rad),
        position="theta", deflection=("alpha",), setpoint=setup.setpoint,
        duration_s=setup.duration_s, settling_band=setup.settling_band, limits=setup.limits,
        tracking_scale=amplitude,
        deflection_scale=np.radians(_limit(lab.SPECS, "link_deflection")),
        voltage_scale=_limit(lab.SPECS, "voltage"), specs=tuple(lab.SPECS))


def _link() -> TwinTask:
    from flexlab.labs import rotary_flexible_link as lab
    from flexlab.rigs.virtual_link import VirtualFlexibleLinkRig

    return _rotary(lab, VirtualFlexibleLinkRig, lab.LINK_LIMIT_RAD)


def _joint() -> TwinTask:
    from flexlab.labs import rotary_flexible_joint as lab
    from flexlab.rigs.virtual_joint import VirtualFlexibleJointRig

    return _rotary(lab, VirtualFlexibleJointRig, lab.ARM_LIMIT_RAD)


def _cart() -> TwinTask:
    from flexlab.labs import linear_flexible_joint as lab
    from flexlab.rigs.virtual_linear import VirtualLinearFlexibleJointRig

    config = lab.LabConfig()
    amplitude = config.amplitude_mm / 1e3
    return TwinTask(
        lab=lab.LAB_ID,
        rig_factory=lambda seed, dt: VirtualLinearFlexibleJointRig(seed=seed, sample_time_s=dt),
        sensors=("x_c", "x_2"), sensor_scales=(lab.X_C_LIMIT_M, amplitude),
        position="x_2", deflection=("x_c", "x_2"), setpoint=config.setpoint(),
        duration_s=config.tracking_duration_s, settling_band=config.settling_band,
        limits=SafetyLimits({"x_c": lab.X_C_LIMIT_M}), tracking_scale=amplitude,
        deflection_scale=float("inf"), voltage_scale=_limit(lab.SPECS, "voltage"),
        specs=tuple(lab.SPECS))


def _limit(specs, key: str) -> float:
    return float(next(s.limit for s in specs if s.key == key))


#: Task builders by lab id.
TASKS: dict[str, Callable[[], TwinTask]] = {"rotary-flexible-link": _link,
                                            "rotary-flexible-joint": _joint,
                                            "linear-flexible-joint": _cart}


def task(lab_id: str) -> TwinTask:
    """The task of a lab.

    Raises
    ------
    ParameterError
        For an unknown lab id.
    """
    from flexlab.labs import get_lab

    get_lab(lab_id)  # the registry's message for an unknown id
    return TASKS[lab_id]()
