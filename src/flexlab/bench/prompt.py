"""The person in the loop: say what to do, wait for Enter.

A :class:`Prompter` is asked before every stage that drives a motor or needs a hand
(push, release, hold, clamp, ruler).  It writes the instruction to stderr (stdout
stays one JSON object under ``--json``) and waits for Enter.  ``yes=True`` (the CLI's
``--yes``) answers by itself, for an unattended run on the twin or on a scripted
bench; without it, a standard input that is not a terminal is refused before
anything moves.

*Responders* are callables that receive each confirmed :class:`Step` (and may return
the answer to a question): a scripted bench plugs its actuators in there, the tests
their simulated person.

A confirmed step marked ``before_run`` stays *pending* until the next experiment
takes it (:meth:`Prompter.take_pending`): a rig that asks before every run
(:class:`flexlab.rigs.hil.HILRig` with ``prompter=``) does not ask again for a stage
whose procedure already asked in its own words.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, TextIO

from flexlab.errors import RigError
from flexlab.rigs.interrupts import stop_signals

__all__ = ["Prompter", "Step"]


@dataclass(frozen=True)
class Step:
    """One thing a person is asked to do.

    Attributes
    ----------
    key : str
        Stable id (``"link.free_oscillation"``, ``"check.move"``, ...): what a scripted
        bench reacts to.
    text : str
        The instruction, for people.
    moves_motor, needs_hand : bool
        What the step involves (shown with the text).
    before_run : bool
        The step prepares the next experiment (it is pending until a run takes it).
    data : mapping
        Details for scripted benches (``{"location": "tip"}``, ``{"distance_mm": 100}``).
    """

    key: str
    text: str
    moves_motor: bool = False
    needs_hand: bool = False
    before_run: bool = True
    data: Mapping[str, Any] = field(default_factory=dict)


Responder = Callable[[Step], Any]


def _is_terminal(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


class Prompter:
    """Asks a person (or answers for them with ``yes``).

    Parameters
    ----------
    yes : bool
        Answer every step by itself (``--yes``).
    stdin, stdout : text streams, optional
        Where answers come from (default ``sys.stdin``) and where instructions go
        (default ``sys.stderr``).
    responders : iterable of callables
        Called with every confirmed step; a value returned answers a question.

    Raises
    ------
    RigError
        Without ``yes``, when ``stdin`` is not a terminal (no one could answer).

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> p = Prompter(yes=True, stdout=out)
    >>> p.ask(Step("demo", "Keep clear of the servo.", moves_motor=True))
    >>> out.getvalue().splitlines()
    ['[flexlab] Keep clear of the servo. (the motor moves)', '  --yes: going on']
    >>> p.take_pending().key
    'demo'
    """

    def __init__(self, *, yes: bool = False, stdin: TextIO | None = None,
                 stdout: TextIO | None = None, responders: Iterable[Responder] = ()) -> None:
        self.yes = bool(yes)
        self.stdin = stdin if stdin is not None else sys.stdin
        self.stdout = stdout if stdout is not None else sys.stderr
        self.responders = list(responders)
        self.log: list[dict[str, Any]] = []
        self._pending: Step | None = None
        if not self.yes and not _is_terminal(self.stdin):
            raise RigError("flexlab needs a person at the rig (the motor moves, and some steps "
                           "are done by hand) but standard input is not a terminal; run it from "
                           "a terminal, or pass --yes for an unattended run (the virtual rig or "
                           "a scripted bench)")

    # --- asking -------------------------------------------------------------------------
    def ask(self, step: Step) -> None:
        """Say what to do and wait for Enter (or go on at once with ``yes``)."""
        self._show(step)
        self._confirm(step, "press Enter when ready (Ctrl-C stops)")
        self._respond(step)
        if step.before_run:
            self._pending = step

    def ask_number(self, step: Step, *, unit: str, low: float, high: float) -> float:
        """Ask for a measured value (e.g. a ruler reading) within ``[low, high]``.

        With ``yes`` the value must come from a responder (a scripted bench that
        measures); nothing is made up.
        """
        self._show(step)
        answer = self._respond(step)
        if self.yes:
            if answer is None:
                raise RigError(f"{step.key}: a measured value ({unit}) is needed and --yes "
                               "cannot provide one; run without --yes and type it")
            value = float(answer)
        else:
            value = None
            for _ in range(3):
                text = self._readline(f"  type the value in {unit}, then Enter: ", step)
                try:
                    value = float(text.strip().replace(",", "."))
                except ValueError:
                    value = None
                if value is not None and low <= value <= high:
                    break
                self._say(f"  a number from {low:g} to {high:g} {unit}, please")
                value = None
            if value is None:
                raise RigError(f"{step.key}: no valid value in {unit} after three tries")
        if not low <= value <= high:
            raise RigError(f"{step.key}: {value:g} {unit} is outside {low:g}..{high:g} {unit}")
        self._record(step, value)
        return value

    def ask_text(self, step: Step) -> str:
        """Ask for a free answer (e.g. node positions seen by eye); ``""`` if none."""
        self._show(step)
        answer = self._respond(step)
        if self.yes:
            text = "" if answer is None else str(answer)
        else:
            text = self._readline("  type your answer (or just Enter): ", step).strip()
        self._record(step, text)
        return text

    def take_pending(self) -> Step | None:
        """The confirmed step waiting for its run, consumed (``None`` if there is none)."""
        step, self._pending = self._pending, None
        return step

    # --- internals ---------------------------------------------------------------------------
    def _say(self, line: str) -> None:
        print(line, file=self.stdout, flush=True)

    def _show(self, step: Step) -> None:
        what = [w for w, on in (("the motor moves", step.moves_motor),
                                ("by hand", step.needs_hand)) if on]
        self._say(f"[flexlab] {step.text}" + (f" ({', '.join(what)})" if what else ""))

    def _confirm(self, step: Step, hint: str) -> None:
        if self.yes:
            self._say("  --yes: going on")
        else:
            self._readline(f"  {hint}... ", step)
        self._record(step, None)

    def _readline(self, prompt: str, step: Step) -> str:
        print(prompt, end="", file=self.stdout, flush=True)
        with stop_signals(mode="raise"):  # Ctrl-C, SIGTERM, SIGHUP end the wait at once
            line = self.stdin.readline()
        if not line:
            raise RigError(f"standard input was closed while waiting at the step {step.key!r}")
        return line

    def _respond(self, step: Step) -> Any:
        answer = None
        for responder in self.responders:
            value = responder(step)
            if value is not None and answer is None:
                answer = value
        return answer

    def _record(self, step: Step, value: Any) -> None:
        entry = {"key": step.key, "answered_by": "--yes" if self.yes else "person",
                 "time": time.strftime("%Y-%m-%dT%H:%M:%S")}
        if value is not None:
            entry["value"] = value
        self.log.append(entry)
