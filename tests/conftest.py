"""Shared fixtures: GNU Octave, to check what flexlab writes for MATLAB users."""

import os
import shutil
import subprocess

import pytest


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

