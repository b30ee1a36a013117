"""A real Quanser rig through the HIL Python API, safe by construction (see docs/hardware.md).

* :class:`HILRig` -- the driver, one for the three labs;
* :class:`Wiring`, :func:`default_wiring`, :func:`load_wiring`, :func:`rig_init`,
  :func:`update_wiring` -- the bench as data (``flexlab rig init``, ``--wiring FILE``);
* :func:`rig_check` -- ``flexlab rig check``;
* :func:`hil_rig_factory` -- what ``--rig quanser [--wiring FILE] [--yes]`` needs.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable

from flexlab.bench.prompt import Prompter, Responder
from flexlab.rigs.hil.board import import_hardware
from flexlab.rigs.hil.check import CheckReport, Finding, rig_check
from flexlab.rigs.hil.rig import EXPERIMENTS, HILRig
from flexlab.rigs.hil.timing import DeadlinePolicy
from flexlab.rigs.hil.wiring import Wiring, default_wiring
from flexlab.rigs.hil.wiring_file import (
    load_wiring,
    rig_init,
    update_wiring,
    wiring_toml,
    write_wiring,
)

__all__ = ["EXPERIMENTS", "CheckReport", "DeadlinePolicy", "Finding", "HILRig", "Wiring",
           "default_wiring", "hil_rig_factory", "load_wiring", "rig_check", "rig_init",
           "update_wiring", "wiring_toml", "write_wiring"]


def hil_rig_factory(lab: str, wiring: str | os.PathLike | None = None, *, yes: bool = False,
                    prompter: Prompter | None = None,
                    responders: Iterable[Responder] = ()) -> Callable[[], HILRig]:
    """``--rig quanser [--wiring FILE] [--yes]``: check everything now, build the rig later.

    The SDK is imported, the wiring file read and checked, and the prompter made (a
    non-terminal standard input without ``yes`` is refused) before any experiment, so
    bad input is one line and exit 2 before anything moves.

    Parameters
    ----------
    lab : str
        Lab id.
    wiring : path-like, optional
        The wiring file (default: the lab's default wiring).
    yes : bool
        Answer the prompts by themselves.
    prompter : Prompter, optional
        Use this one instead of making one.
    responders : iterable
        Passed to the prompter made here (a scripted bench's hooks).

    Returns
    -------
    callable
        ``() -> HILRig`` asking the person before every experiment.
    """
    import_hardware()
    w = load_wiring(wiring, lab=lab) if wiring is not None else default_wiring(lab)
    ask = prompter if prompter is not None else Prompter(yes=yes, responders=responders)
    return lambda: HILRig(w, prompter=ask)
