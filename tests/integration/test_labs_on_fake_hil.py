"""The three labs, whole, on the HIL rig with the fake Quanser board and a simulated person.

What ``--rig quanser --yes`` does once wired: every experiment asked for first, the loop
paced by the board's reader task (one task_read per sample), the watchdog armed on open
and reloaded every sample, 0 V at the end.
"""

import io
import sys
from pathlib import Path

import numpy as np
import pytest

from flexlab.bench.prompt import Prompter
from flexlab.labs import load_lab
from flexlab.rigs.hil import HILRig, default_wiring

FAKES = Path(__file__).parents[1] / "fakes"
LABS = ("rotary-flexible-link", "rotary-flexible-joint", "linear-flexible-joint")


@pytest.fixture(scope="module", params=LABS)
def lab_run(request):
    lab_id = request.param
    with pytest.MonkeyPatch.context() as mp:
        for name in [n for n in sys.modules if n.split(".")[0] in ("quanser", "fakebench")]:
            mp.delitem(sys.modules, name)
        mp.syspath_prepend(str(FAKES))
        import fakebench
        import quanser.hardware as hw

        calls = {"task_read": 0, "watchdog_reload": 0, "watchdog_start": 0}
        for name in calls:
            original = getattr(hw.HIL, name)

            def counted(self, *args, _name=name, _f=original):
                calls[_name] += 1
                return _f(self, *args)

            mp.setattr(hw.HIL, name, counted)
        bench = fakebench.install(lab=lab_id, seed=1)
        out = io.StringIO()
        prompter = Prompter(yes=True, stdout=out, responders=[bench.person])
        lab = load_lab(lab_id)
        result = lab.run(lab.make_config(seed=1), rig_factory=lambda: HILRig(
            default_wiring(lab_id), host_clock=bench.host_clock, prompter=prompter))
        yield lab_id, result, bench, calls, out.getvalue()
        for name in [n for n in sys.modules if n.split(".")[0] in ("quanser", "fakebench")]:
            del sys.modules[name]


def test_the_lab_runs_to_the_end_on_the_hil_rig(lab_run):
    lab_id, result, bench, calls, asked = lab_run
    hil_runs = {k: r for k, r in result.runs.items() if r.meta["rig"].get("kind") == "quanser"}
    samples = sum(r.time.size for r in hil_runs.values())
    assert len(hil_runs) >= 5 and not any(r.meta["stop_reason"] for r in hil_runs.values())
    assert calls["task_read"] == samples  # the board's clock paced every sample
    assert calls["watchdog_reload"] == samples + len(hil_runs)  # + one after each setup
    assert calls["watchdog_start"] == len(hil_runs)  # armed on every open
    assert bench.motor_writes[-1][2] == 0.0 and bench.violations == []
    assert asked.count("[flexlab] ") == len(hil_runs)  # the person was asked before each
    assert result.results["rig"]["kind"] == "quanser"
    for r in hil_runs.values():
        assert np.array_equal(r.time, np.arange(r.time.size) * 1e-3)
        assert r.meta["rig"]["deadline"]["late_samples"] == 0


def test_the_identification_on_the_board_matches_the_unit(lab_run):
    lab_id, result, bench, *_ = lab_run
    tp = bench.plant.twin.true_parameters
    ident = result.results["identification"]
    found = ident.get("stiffness_Nm_per_rad", ident.get("stiffness_N_per_m"))
    assert found == pytest.approx(tp.Ks, rel=0.03)
