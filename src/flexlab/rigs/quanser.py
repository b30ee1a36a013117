"""The rotary flexible link on a Quanser board: :class:`flexlab.rigs.hil.HILRig` with its wiring.

The name flexlab 0.1.0 gave the link's real rig, kept for code that uses it.  The labs
build their rig through their contract (``lab.real_rig_factory(wiring, prompter=...)``,
:func:`flexlab.rigs.hil.hil_rig_factory`).
"""

from __future__ import annotations

from flexlab.bench.prompt import Prompter
from flexlab.params.catalog import ROTARY_FLEXIBLE_LINK
from flexlab.rigs.hil.board import import_hardware
from flexlab.rigs.hil.rig import HILRig
from flexlab.rigs.hil.wiring import Wiring, default_wiring

__all__ = ["QuanserRig", "require_sdk"]


def require_sdk() -> None:
    """Raise :class:`~flexlab.errors.MissingDependencyError` unless ``quanser.hardware`` imports."""
    import_hardware()


class QuanserRig(HILRig):
    """The link lab's HIL rig: the default wiring unless one is given.

    It asks the person before every experiment (standard input must be a terminal);
    pass ``prompter=Prompter(yes=True)`` for a scripted bench.
    """

    def __init__(self, *, wiring: Wiring | None = None, prompter: Prompter | None = None,
                 **options) -> None:
        super().__init__(wiring or default_wiring(ROTARY_FLEXIBLE_LINK),
                         prompter=prompter if prompter is not None else Prompter(), **options)
