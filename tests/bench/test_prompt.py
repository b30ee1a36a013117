"""The person in the loop: say what to do, wait for Enter; --yes; no terminal, no run."""

import io
import os
import signal
import threading

import pytest

from flexlab.bench.prompt import Prompter, Step
from flexlab.errors import RigError
from flexlab.rigs.interrupts import Interrupted


class Terminal(io.StringIO):
    """Typed lines, as from a terminal."""

    def isatty(self):
        return True


STEP = Step("link.free_oscillation", "Bend the link and let it go", needs_hand=True,
            data={"location": "tip"})


def test_yes_answers_and_responders_act():
    out, seen = io.StringIO(), []
    p = Prompter(yes=True, stdout=out, responders=[seen.append])
    p.ask(STEP)
    assert out.getvalue() == ("[flexlab] Bend the link and let it go (by hand)\n"
                              "  --yes: going on\n")
    assert seen == [STEP] and p.log[0]["answered_by"] == "--yes"
    assert p.take_pending() is STEP and p.take_pending() is None


def test_a_person_presses_enter_and_types_measurements():
    out = io.StringIO()
    p = Prompter(stdin=Terminal("\n98,5\nabc\n1000\n42\n0.78 0.5\n"), stdout=out)
    p.ask(STEP)
    assert "press Enter when ready (Ctrl-C stops)..." in out.getvalue()
    ruler = Step("linear.ruler", "read the ruler", before_run=False)
    assert p.ask_number(ruler, unit="mm", low=5, high=500) == 98.5
    assert p.ask_number(ruler, unit="mm", low=5, high=500) == 42.0  # after two bad answers
    assert out.getvalue().count("a number from 5 to 500 mm, please") == 2
    assert p.ask_text(Step("link.mode_nodes_2", "nodes?", before_run=False)) == "0.78 0.5"
    assert [e["key"] for e in p.log] == ["link.free_oscillation", "linear.ruler", "linear.ruler",
                                         "link.mode_nodes_2"]
    with pytest.raises(RigError, match="standard input was closed while waiting at the step "
                                       "'link.free_oscillation'"):
        p.ask(STEP)


def test_no_terminal_without_yes_is_refused_before_anything_moves():
    with pytest.raises(RigError) as err:
        Prompter(stdin=io.StringIO("\n"))
    assert str(err.value) == (
        "flexlab needs a person at the rig (the motor moves, and some steps are done by hand) "
        "but standard input is not a terminal; run it from a terminal, or pass --yes for an "
        "unattended run (the virtual rig or a scripted bench)")


def test_yes_never_makes_up_a_measurement():
    with pytest.raises(RigError, match="linear.ruler: a measured value .mm. is needed and --yes "
                                       "cannot provide one"):
        Prompter(yes=True, stdout=io.StringIO()).ask_number(
            Step("linear.ruler", "read it", before_run=False), unit="mm", low=5, high=500)
    p = Prompter(yes=True, stdout=io.StringIO(), responders=[lambda step: 97.5])
    assert p.ask_number(Step("linear.ruler", "read it"), unit="mm", low=5, high=500) == 97.5


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGHUP, 129),
                                              (signal.SIGINT, 130)])
def test_a_stop_signal_ends_the_wait_at_a_prompt(signum, code):
    read, write = os.pipe()

    class Pipe(io.TextIOWrapper):
        def isatty(self):
            return True

    stdin = Pipe(io.FileIO(read, "r"))
    timer = threading.Timer(0.2, os.kill, (os.getpid(), signum))
    timer.start()
    try:
        with pytest.raises(Interrupted) as err:
            Prompter(stdin=stdin, stdout=io.StringIO()).ask(STEP)
    finally:
        timer.join()
        os.close(write)
        stdin.close()
    assert err.value.exit_code == code
