"""The lab's own controller as a policy inside a :class:`~flexlab.gym.env.TwinEnv`.

:class:`LabPolicy` maps observations to the voltage with exactly the controller
``flexlab run`` uses on the rig: the lab's design (:func:`flexlab.lab_design.lab_design`),
its velocity estimates (filtered derivatives; high-gain observers for the rotary flexible
joint), its zeroing of the strain gauge, and for the linear flexible joint its LQI with
the conditional integrator.  It is a baseline for learned policies and a check that an
environment poses the lab's problem.

Examples
--------
>>> from flexlab.gym.env import TwinEnv
>>> env = TwinEnv("rotary-flexible-joint", duration_s=0.5)
>>> policy = LabPolicy(env)
>>> obs, info = env.reset(seed=1)
>>> policy.reset()
>>> obs, reward, terminated, truncated, info = env.step(policy(obs))
>>> bool(terminated)
False
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexlab.lab_design import LabDesign, lab_design

__all__ = ["LabPolicy"]


class LabPolicy:
    """The lab's controller reading an environment's observations.

    Parameters
    ----------
    env : TwinEnv
        The environment (its scales and setpoint); a wrapped one is unwrapped.
    design : LabDesign, optional
        Default: the lab's design on its nominal parameters.
    params : ParameterSet, optional
        Parameters for the lab's design instead (e.g. those identified on the unit).
    integral : bool
        For a lab with an LQI stage: the LQI (default, the lab's final controller) or
        the plain LQR.
    """

    def __init__(self, env: Any, *, design: LabDesign | None = None, params: Any = None,
                 integral: bool = True) -> None:
        self.env = getattr(env, "unwrapped", env)
        self.design = design if design is not None else lab_design(self.env.lab, params=params)
        self.integral = bool(integral)
        self._controller = self._build()
        self._k = 0

    def _build(self):
        env = self.env
        return self.design.make_controller(env.setpoint_values, sample_time_s=env.sample_time_s,
                                           max_voltage_V=env.max_voltage_V,
                                           integral=self.integral)

    def reset(self) -> None:
        """Start a new episode (filters, observers, integrator and zeros)."""
        self._controller.reset()
        self._k = 0

    def __call__(self, observation) -> np.ndarray:
        """The voltage for this observation, shape ``(1,)`` (the demand, not clipped)."""
        readings = self.env.readings_from_observation(observation)
        u, _ = self._controller.step(self._k, readings)
        self._k += 1
        return np.array([u], dtype=np.float32)
