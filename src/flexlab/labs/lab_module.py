"""What every lab module does the same way: the first steps of its procedure and the
factory of its twin.

* :func:`start_run` -- the options checked, the rig made, the nominal parameters with the
  user's overrides (:class:`RunStart`);
* :func:`virtual_rig_factory` -- the ``make_virtual_rig`` of a twin class.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

from flexlab.bench.session import LabBench
from flexlab.labs.base import Lab, LabConfig
from flexlab.params.core import ParameterSet
from flexlab.rigs.base import Rig

__all__ = ["RunStart", "start_run", "virtual_rig_factory"]


class RunStart(NamedTuple):
    """What a lab procedure starts from (:func:`start_run`), in the order it unpacks.

    Attributes
    ----------
    config : LabConfig
        The checked options.
    say : callable
        Called with a short message before each stage.
    bench : LabBench
        The person and the disk (:class:`flexlab.bench.session.LabBench`).
    rig : Rig
        The rig the procedure runs on.
    parameters : ParameterSet
        The nominal parameters with the user's overrides.
    """

    config: Any
    say: Callable[[str], None]
    bench: LabBench
    rig: Rig
    parameters: ParameterSet


def start_run(lab: Lab, config: LabConfig | None = None, *,
              rig_factory: Callable[[], Rig] | None = None,
              progress: Callable[[str], None] | None = None,
              bench: LabBench | None = None) -> RunStart:
    """The first steps of every lab's procedure (:attr:`Lab.procedure`).

    The options (default: the workbook's) are checked before any experiment; the rig is
    ``rig_factory()`` or else the virtual twin of ``config.seed``; no ``progress`` says
    nothing and no ``bench`` asks nobody and writes nowhere.

    Returns
    -------
    RunStart
    """
    config = config or lab.config_type()
    lab.check_config(config)
    say = progress or (lambda msg: None)
    bench = bench if bench is not None else LabBench()
    rig = rig_factory() if rig_factory else lab.make_virtual_rig(config.seed)
    return RunStart(config, say, bench, rig, lab.parameters(config.overrides))


def virtual_rig_factory(rig_type: Callable[..., Rig]) -> Callable[..., Rig]:
    """The contract's ``make_virtual_rig`` for a twin class that takes keyword options.

    Parameters
    ----------
    rig_type : type
        The twin (``rig_type(seed=, sample_time_s=, true_parameters=)``).

    Returns
    -------
    callable
        ``(seed, sample_time_s=1e-3, *, true_parameters=None) -> Rig``: the twin's unit
        drawn from ``seed``, or the one of ``true_parameters``.
    """

    def make_virtual_rig(seed: int, sample_time_s: float = 1e-3, *,
                         true_parameters: Any = None) -> Rig:
        return rig_type(seed=seed, sample_time_s=sample_time_s, true_parameters=true_parameters)

    make_virtual_rig.__doc__ = f"The virtual twin {rig_type.__name__} of the unit of ``seed``."
    return make_virtual_rig
