"""Shared fixtures: GNU Octave (to check what flexlab writes for MATLAB users) and the fake
Quanser board (``tests/fakes``) put where ``quanser.hardware`` is."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

FAKES = Path(__file__).parent / "fakes"
#: The fake SDK is imported by the fixture, not collected (its modules import each other).
collect_ignore = ["fakes"]


def _forget_fakes() -> None:
    for name in list(sys.modules):
        if name == "quanser" or name.startswith("quanser.") or name == "fakebench":
            del sys.modules[name]


@pytest.fixture
def fake_quanser(monkeypatch):
    """``import quanser.hardware`` gives the fake board; returns the ``fakebench`` module.

    Install a bench with ``fakebench.install(lab=..., seed=..., faults=[...])``.
    """
    import flexlab.rigs.hil.rig as driver

    _forget_fakes()
    monkeypatch.syspath_prepend(str(FAKES))
    monkeypatch.setattr(driver, "HOST_CLOCK", driver.HOST_CLOCK)  # a bench may replace it
    import fakebench

    fakebench.install()
    yield fakebench
    _forget_fakes()


@pytest.fixture(scope="session")
def octave():
    """``run(folder, code) -> stdout`` of ``octave-cli --eval code`` in ``folder``.

    CI installs Octave (``.ci/run``) and the tests that use it must run there; elsewhere
    they are skipped with the install line when Octave is missing.
    """
    exe = shutil.which("octave-cli") or shutil.which("octave")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("GNU Octave is missing in CI: .ci/run installs it (apt-get install -y "
                        "octave)")
        pytest.skip("GNU Octave not installed (apt-get install -y octave)")

    def run(folder, code: str) -> str:
        done = subprocess.run([exe, "--no-gui", "--quiet", "--no-init-file", "--eval", code],
                              cwd=folder, capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        return done.stdout

    return run



@pytest.fixture
def exported_run_in_octave(octave, tmp_path):
    """``check(results_path, lab)``: a run's results exported as a .m script, run in
    Octave, give the K and A of the file to 1e-9."""
    import json

    import numpy as np

    from flexlab.export import export_from_results, write_export

    def check(results_path, lab: str) -> None:
        results = json.loads(results_path.read_text())
        e = export_from_results(results_path, lab=lab)
        write_export(e, tmp_path / "run_design.m")
        got = octave(tmp_path, "run_design; printf('%.17g\\n', K); printf('%.17g\\n', A);")
        values = np.array(got.split(), dtype=float)
        np.testing.assert_allclose(values[:4], results["design"]["K"], rtol=1e-9, atol=0)
        np.testing.assert_allclose(values[4:].reshape(4, 4).T, results["model"]["A"],
                                   rtol=1e-9, atol=0)

    return check
