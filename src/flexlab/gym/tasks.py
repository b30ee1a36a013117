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

from flexlab.rigs.loop import SafetyLimits
from flexlab.signals import SquareWave

__all__ = ["TwinTask", "task"]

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
    band_rule : str
        What the band is a fraction of (``"level"``: the commanded level, the workbooks').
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
    band_rule: str = "step"

    def deflection_of(self, readings: dict[str, float]) -> float:
        """The deflection the reward scores, from the readings."""
        if len(self.deflection) == 1:
            return readings[self.deflection[0]]
        return readings[self.deflection[1]] - readings[self.deflection[0]]


def task(lab_id: str) -> TwinTask:
    """The task of a lab, from its contract (:class:`~flexlab.labs.base.Lab`).

    The tracked position is scaled by the setpoint's amplitude and every other reading by
    its software limit (by the amplitude when it has none); the reward's scales are the
    amplitude and the specifications on the deflection (``inf`` when the lab has none)
    and on the voltage.

    Raises
    ------
    ParameterError
        For an unknown lab id.
    """
    from flexlab.labs.registry import load_lab

    lab = load_lab(lab_id)
    setup = lab.config_type().tracking_setup()
    amplitude = float(setup.setpoint.amplitude)
    sensors = lab.linear_model(lab.nominal_parameters()).outputs
    limits = dict(setup.limits.max_abs)
    position = setup.position.signal
    scales = tuple(amplitude if name == position else float(limits.get(name, amplitude))
                   for name in sensors)
    defl = setup.deflection
    deflection = tuple(reversed(setup.derived[defl.signal])) if defl.signal in setup.derived \
        else (defl.signal,)
    spec = {s.metric: s for s in setup.specs}
    d_spec = spec.get(setup.deflection_key)
    return TwinTask(
        lab=lab.id,
        rig_factory=lambda seed, dt: lab.make_virtual_rig(seed, dt),
        sensors=tuple(sensors), sensor_scales=scales, position=position,
        deflection=deflection, setpoint=setup.setpoint, duration_s=setup.duration_s,
        settling_band=setup.settling_band, limits=setup.limits, tracking_scale=amplitude,
        deflection_scale=d_spec.limit / defl.scale if d_spec else float("inf"),
        voltage_scale=float(spec["max_abs_voltage_V"].limit), specs=tuple(setup.specs),
        band_rule=setup.band_rule)
