"""The link lab's real-rig factory: the HIL rig with the default wiring, asking before each run."""

import io
import sys

import numpy as np
import pytest

from flexlab.bench.prompt import Prompter
from flexlab.cli import main
from flexlab.control import OpenLoop
from flexlab.errors import MissingDependencyError, RigError
from flexlab.rigs.loop import run_experiment
from flexlab.rigs.quanser import QuanserRig, require_sdk


def test_the_factory_rig_is_the_hil_rig_and_asks_before_each_experiment(fake_quanser):
    bench = fake_quanser.install(lab="rotary-flexible-link", seed=1)
    out = io.StringIO()
    rig = QuanserRig(prompter=Prompter(yes=True, stdout=out, responders=[bench.person]),
                     host_clock=bench.host_clock)
    run = run_experiment(rig, OpenLoop(np.zeros(3000)), duration_s=3.0,
                         experiment="free_oscillation", prepare_options={"location": "middle"})
    assert out.getvalue().startswith("[flexlab] Free oscillation, push at the middle: hold the "
                                     "servo's load gear still")
    assert bench.plant.experiments[-1] == ("free_oscillation", {"location": "middle"})
    assert run.meta["rig"]["by_hand"] == {"location": "middle"}
    assert np.ptp(run["alpha"]) > np.radians(5)  # the link oscillated
    assert np.all(run["voltage"] == 0.0)


def test_without_a_terminal_and_without_yes_nothing_moves(fake_quanser, monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.StringIO(""))
    with pytest.raises(RigError, match="standard input is not a terminal; run it from a terminal, "
                                       "or pass --yes"):
        QuanserRig()


def test_missing_sdk_is_a_one_line_instruction(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "quanser", None)
    monkeypatch.setitem(sys.modules, "quanser.hardware", None)
    with pytest.raises(MissingDependencyError, match=r"the Quanser HIL Python API \(quanser."
                                                     r"hardware\) is not installed"):
        require_sdk()
    assert main(["run", "rotary-flexible-link", "--rig", "quanser", "--out",
                 "/tmp/flexlab-never-written"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexlab: error: the Quanser HIL Python API (quanser.hardware) is not "
                          "installed")
    assert err.count("\n") == 1
