"""What the simulated rigs do alike: the amplifier's clip, the context, the compiled run.

:class:`SimulatedRig` is the part of :class:`flexlab.rigs.base.Rig` every simulated
plant implements the same way (the linear-model rig and the three virtual twins);
:class:`TwinRig` adds what the twins share: the experiment check of ``prepare`` and
the simulated clock.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Self

__all__ = ["SimulatedRig", "TwinRig", "check_experiment"]


def check_experiment(experiment: str, options: Mapping[str, Any],
                     experiments: Mapping[str, Sequence[str]]) -> None:
    """Refuse an experiment not in ``experiments`` or an option it does not take.

    Parameters
    ----------
    experiment : str
        Name of the experiment ``prepare`` was asked for.
    options : mapping
        The options given with it.
    experiments : mapping
        The valid experiments and, for each, the names of the options it accepts.

    Raises
    ------
    ValueError
        Naming the unknown experiment and the valid ones, or the unknown options and
        the valid ones (``none`` when the experiment takes no option).

    Examples
    --------
    >>> check_experiment("open_loop", {"kick": 1}, {"open_loop": ()})
    Traceback (most recent call last):
        ...
    ValueError: unknown option(s) kick for 'open_loop'; valid options: none
    """
    if experiment not in experiments:
        raise ValueError(f"unknown experiment {experiment!r}; valid experiments: "
                         f"{', '.join(experiments)}")
    valid = experiments[experiment]
    unknown = sorted(set(options) - set(valid))
    if unknown:
        listed = ", ".join(valid) if valid else "none"
        raise ValueError(f"unknown option(s) {', '.join(unknown)} for {experiment!r}; "
                         f"valid options: {listed}")


class SimulatedRig:
    """A rig whose plant is simulated in this process.

    It leaves the motor unpowered on entering and on leaving its ``with`` block,
    whatever ended the block, clips commands to :attr:`max_voltage_V` as the
    amplifier does, and runs experiments compiled through
    :func:`flexlab.rigs.compiled.run_on_twin`.
    """

    #: Largest voltage magnitude the amplifier passes (V).
    max_voltage_V: float
    #: Which compiled loop steps this rig (:mod:`flexlab.rigs.compiled`).
    TWIN_KIND: str
    #: The clipped voltage applied over the current sample (V).
    voltage_V: float = 0.0
    #: The voltage last asked for, before the clip (V).
    commanded_voltage_V: float = 0.0

    def __enter__(self) -> Self:
        self.write(0.0)
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.voltage_V = 0.0
        self.commanded_voltage_V = 0.0

    def write(self, voltage_V: float) -> None:
        """Command the motor voltage, clipped to +/- :attr:`max_voltage_V` by the amplifier
        and held until the next sample.

        A non-finite command passes the clip, so the simulated state and the next
        reading turn NaN.
        """
        v = float(voltage_V)
        self.commanded_voltage_V = v
        vmax = self.max_voltage_V
        self.voltage_V = vmax if v > vmax else (-vmax if v < -vmax else v)

    def run_compiled(self, form, n_samples: int, limits):
        """Run the prepared experiment compiled with ``form`` in the loop (see
        :func:`flexlab.rigs.compiled.run_on_twin`); ``None`` if it cannot run compiled."""
        from flexlab.rigs.compiled import run_on_twin

        return run_on_twin(self, form, n_samples, limits)


class TwinRig(SimulatedRig):
    """A virtual unit (digital twin) whose hidden true parameters are drawn from a seed.

    Every twin takes the keywords ``seed`` (draws the unit's true parameters),
    ``sample_time_s`` (its clock period), ``true_parameters`` (used instead of
    drawing them) and ``compiled`` (lets :func:`flexlab.rigs.loop.run_experiment` run
    its experiments compiled).  The same seed and the same calls give identical
    readings.

    Examples
    --------
    >>> from flexlab.rigs.virtual_joint import VirtualFlexibleJointRig
    >>> from flexlab.rigs.virtual_linear import VirtualLinearFlexibleJointRig
    >>> from flexlab.rigs.virtual_link import VirtualFlexibleLinkRig
    >>> for twin in (VirtualFlexibleLinkRig, VirtualFlexibleJointRig,
    ...              VirtualLinearFlexibleJointRig):
    ...     with twin(seed=1) as rig:
    ...         rig.prepare("open_loop")
    ...         for _ in range(200):
    ...             y = rig.read()
    ...             rig.write(3.0)
    ...             rig.wait()
    ...     print(rig.voltage_V, rig.read()[rig.sensor_names[0]] > 0)
    0.0 True
    0.0 True
    0.0 True
    """

    #: The experiments ``prepare`` accepts and, for each, the options it takes.
    EXPERIMENTS: dict[str, tuple[str, ...]]
    sample_time_s: float
    _k: int

    @property
    def time_s(self) -> float:
        """Simulated time since :meth:`prepare` (s)."""
        return self._k * self.sample_time_s
