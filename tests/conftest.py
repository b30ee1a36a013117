"""Shared fixtures: the fake Quanser board (``tests/fakes``) put where ``quanser.hardware`` is."""

import sys
from pathlib import Path

import pytest

FAKES = Path(__file__).parent / "fakes"


def _forget_fakes() -> None:
    for name in list(sys.modules):
        if name == "quanser" or name.startswith("quanser.") or name == "fakebench":
            del sys.modules[name]


@pytest.fixture
def fake_quanser(monkeypatch):
    """``import quanser.hardware`` gives the fake board; returns the ``fakebench`` module.

    Install a bench with ``fakebench.install(lab=..., seed=..., faults=[...])``.
    """
    _forget_fakes()
    monkeypatch.syspath_prepend(str(FAKES))
    import fakebench

    fakebench.install()
    yield fakebench
    _forget_fakes()
