"""A Gymnasium environment of one lab's virtual twin tracking the lab's setpoint.

Each step applies the action (motor voltage, ``Box(-10, 10, (1,))`` V, clipped by the
amplifier as on the rig) for one sample period of the twin (1 ms by default) and
observes what the lab's controller reads: the encoder (and strain-gauge) readings,
each divided by its scale (:mod:`flexlab.gym.tasks`), and the setpoint of the tracked
position on the same scale (``include_setpoint=False`` leaves it out).

Reward of a step, with ``e = setpoint - position``, ``d`` the deflection (link or arm
angle; none for the linear flexible joint, whose lab sets no limit on it) and ``u`` the
applied voltage, each over the lab's scale for it (setpoint amplitude, deflection
specification, voltage specification)::

    r = -(w_track (e / e_scale)^2 + w_defl (d / d_scale)^2 + w_volt (u / u_scale)^2)

with ``reward_weights = (w_track, w_defl, w_volt) = (1, 1, 0.1)`` by default, and
``-limit_penalty`` (100) more on the step a software limit ends the episode.

An episode ends **terminated** when a reading passes the lab's software limit (e.g.
``|alpha| > 25 deg`` on the link) or is not finite -- the motor is then set to 0 V, as
the experiment loop does on a rig -- and **truncated** after the lab's tracking run
(6.06 s: two periods of the 0.33 Hz square wave).  ``reset(seed=...)`` seeds the
environment's generator, which draws the unit: a new twin whose true parameters are the
twin's own random draw (:meth:`TwinParameters.draw` and its siblings) for that unit seed
(``randomize=False`` keeps ``unit_seed``).  ``reset(options={"unit_seed": n})`` picks a
unit.  :meth:`TwinEnv.episode_run` returns what was recorded as a :class:`~flexlab.runs.Run`.

The twin comes from ``task.rig_factory``: a faster implementation of the same twin can
be given as ``rig_factory=``; a batched one would be registered as the environments'
``vector_entry_point`` (see docs/gym.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from flexlab.gym.tasks import RigFactory, TwinTask, task
from flexlab.runs import Run
from flexlab.signals import sample_times

__all__ = ["TwinEnv"]


class TwinEnv(gym.Env):
    """One lab's virtual twin as a Gymnasium environment (see the module doc).

    Parameters
    ----------
    lab : str
        Lab id (``rotary-flexible-link``, ``rotary-flexible-joint``,
        ``linear-flexible-joint``).
    sample_time_s : float
        Step length (the twin's clock).
    include_setpoint : bool
        Observe the setpoint after the readings.
    randomize : bool
        Draw a new unit at every reset (domain randomization); else always ``unit_seed``.
    unit_seed : int
        The unit when not randomizing.
    reward_weights : sequence of 3 float
        ``w_track, w_defl, w_volt``.
    limit_penalty : float
        Subtracted on the step a software limit ends the episode.
    duration_s : float, optional
        Episode length (default: the lab's tracking run).
    rig_factory : callable, optional
        ``rig_factory(unit_seed, sample_time_s) -> Rig`` instead of the task's twin.
    """

    metadata = {"render_modes": []}

    def __init__(self, lab: str = "rotary-flexible-link", *, sample_time_s: float = 1e-3,
                 include_setpoint: bool = True, randomize: bool = True, unit_seed: int = 0,
                 reward_weights: Sequence[float] = (1.0, 1.0, 0.1),
                 limit_penalty: float = 100.0, duration_s: float | None = None,
                 rig_factory: RigFactory | None = None) -> None:
        super().__init__()
        self.task: TwinTask = task(lab)
        self.lab = lab
        self.sample_time_s = float(sample_time_s)
        self.include_setpoint = bool(include_setpoint)
        self.randomize = bool(randomize)
        self.unit_seed = int(unit_seed)
        weights = tuple(float(w) for w in reward_weights)
        if len(weights) != 3 or not all(math.isfinite(w) and w >= 0 for w in weights):
            raise ValueError(f"reward_weights are three weights >= 0 (tracking, deflection, "
                             f"voltage); got {tuple(reward_weights)}")
        self.reward_weights = weights
        self.limit_penalty = float(limit_penalty)
        self.duration_s = float(duration_s if duration_s is not None else self.task.duration_s)
        self._rig_factory = rig_factory or self.task.rig_factory
        self.max_steps = int(round(self.duration_s / self.sample_time_s))
        t = sample_times(self.duration_s + self.sample_time_s, self.sample_time_s)
        #: The setpoint of the tracked position at every sample (SI units).
        self.setpoint_values = np.asarray(self.task.setpoint(t), dtype=float)
        n_obs = len(self.task.sensors) + (1 if self.include_setpoint else 0)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float32)
        self._scales = np.array([*self.task.sensor_scales] + (
            [self.task.sensor_scales[self.task.sensors.index(self.task.position)]]
            if self.include_setpoint else []))
        self.rig = None
        self._k = 0
        self._log: dict[str, list[float]] = {}
        self.current_unit_seed: int | None = None
        self.stop_reason: str | None = None
        # the rig's amplifier limit; the task's twins all take +-10 V
        self.max_voltage_V = 10.0
        self.action_space = spaces.Box(-self.max_voltage_V, self.max_voltage_V, shape=(1,),
                                       dtype=np.float32)

    # --- observation scaling ------------------------------------------------------------
    @property
    def observation_scales(self) -> np.ndarray:
        """Scale of each observation entry (SI units per unit of observation)."""
        return self._scales.copy()

    def readings_from_observation(self, obs) -> dict[str, float]:
        """The SI readings an observation stands for (what a controller needs)."""
        values = np.asarray(obs, dtype=float)[:len(self.task.sensors)] * \
            self._scales[:len(self.task.sensors)]
        return dict(zip(self.task.sensors, values.tolist(), strict=True))

    def _observe(self, readings: dict[str, float]) -> np.ndarray:
        vals = [readings[s] for s in self.task.sensors]
        if self.include_setpoint:
            vals.append(self._setpoint())
        return (np.asarray(vals) / self._scales).astype(np.float32)

    def _setpoint(self) -> float:
        return float(self.setpoint_values[min(self._k, self.setpoint_values.size - 1)])

    # --- Gymnasium API -------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode on a (new) unit at rest; see the module doc for the seeds."""
        super().reset(seed=seed)
        options = dict(options or {})
        if "unit_seed" in options:
            unit = int(options.pop("unit_seed"))
        elif self.randomize:
            unit = int(self.np_random.integers(0, 2**31 - 1))
        else:
            unit = self.unit_seed
        if options:
            raise ValueError(f"unknown reset option(s): {', '.join(sorted(options))}; the only "
                             "one is unit_seed")
        self._release_rig()
        self.rig = self._rig_factory(unit, self.sample_time_s)
        self.max_voltage_V = float(self.rig.max_voltage_V)
        self.rig.__enter__()
        self.rig.prepare("closed_loop")
        self.current_unit_seed = unit
        self._k = 0
        self.stop_reason = None
        readings = self.rig.read()
        self._log = {"time": [], **{s: [] for s in self.task.sensors}, "setpoint": [],
                     "voltage_demand": [], "voltage": []}
        self._readings = readings
        info = {"unit_seed": unit, "readings": dict(readings), "setpoint": self._setpoint(),
                "true_parameters": self.rig.provenance().get("true_parameters", {})}
        return self._observe(readings), info

    def step(self, action):
        """Apply the voltage for one sample period and observe the next readings."""
        if self.rig is None:
            raise RuntimeError("call reset() before step()")
        demand = float(np.asarray(action, dtype=float).reshape(-1)[0])
        vmax = self.max_voltage_V
        applied = min(max(demand, -vmax), vmax) if math.isfinite(demand) else 0.0
        self._record(demand, applied)
        self.rig.write(applied)
        self.rig.wait()
        self._k += 1
        readings = self.rig.read()
        self._readings = readings
        problem = self.task.limits.violation(readings)
        if problem is None and not math.isfinite(demand):
            problem = f"the action is not finite ({demand})"
        terminated = problem is not None
        if terminated:
            self.rig.write(0.0)
            self.stop_reason = (f"stopped at t = {self._k * self.sample_time_s:.3f} s: "
                                f"{problem}; output set to 0 V")
        truncated = not terminated and self._k >= self.max_steps
        reward = self._reward(readings, applied, terminated)
        info = {"readings": dict(readings), "setpoint": self._setpoint(), "voltage_V": applied,
                "time_s": self._k * self.sample_time_s}
        if terminated:
            info["stop_reason"] = self.stop_reason
        obs = self._observe(readings)
        if not np.all(np.isfinite(obs)):
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        return obs, reward, terminated, truncated, info

    def _reward(self, readings: dict[str, float], applied: float, terminated: bool) -> float:
        t = self.task
        w_e, w_d, w_u = self.reward_weights
        e = (self._setpoint() - readings[t.position]) / t.tracking_scale
        d = t.deflection_of(readings) / t.deflection_scale
        u = applied / t.voltage_scale
        r = -(w_e * e * e + w_d * d * d + w_u * u * u)
        if not math.isfinite(r):
            r = -self.limit_penalty
        return float(r - (self.limit_penalty if terminated else 0.0))

    def _record(self, demand: float, applied: float) -> None:
        log = self._log
        log["time"].append(self._k * self.sample_time_s)
        for s in self.task.sensors:
            log[s].append(self._readings[s])
        log["setpoint"].append(self._setpoint())
        log["voltage_demand"].append(demand)
        log["voltage"].append(applied)

    def episode_run(self) -> Run:
        """The episode so far as a Run: readings, ``setpoint``, ``voltage_demand`` (the
        action) and ``voltage`` (applied) at every step; the linear flexible joint's run
        also has ``dx = x_2 - x_c``."""
        log = self._log
        signals = {k: np.asarray(v) for k, v in log.items() if k != "time"}
        if len(self.task.deflection) == 2:
            a, b = self.task.deflection
            signals["dx"] = signals[b] - signals[a]
        meta = {"lab": self.lab, "experiment": "closed_loop", "stage": "gym episode",
                "sample_time_s": self.sample_time_s, "unit_seed": self.current_unit_seed,
                "stop_reason": self.stop_reason,
                "rig": self.rig.provenance() if self.rig is not None else {}}
        return Run(np.asarray(log.get("time", [])), signals, meta)

    def _release_rig(self) -> None:
        if self.rig is not None:
            self.rig.write(0.0)
            self.rig.__exit__(None, None, None)
            self.rig = None

    def close(self) -> None:
        """Leave the motor at 0 V and release the twin."""
        self._release_rig()
        super().close()
