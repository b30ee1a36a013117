"""flexlab: the flexible-structure servo labs in Python.

Model the plant, identify its stiffness and damping, design a controller,
simulate it, run it on a virtual or real rig, check the specifications and
write the report.  ``import flexlab`` stays light: plotting, the Quanser HIL
API and the report builder are imported only when used.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__", "simulate", "simulate_batch", "studio"]

#: Functions made available lazily (``import flexlab`` imports none of their modules).
_LAZY = {"simulate": "flexlab.simulation", "simulate_batch": "flexlab.simulation",
         "studio": "flexlab.interactive.page"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'flexlab' has no attribute {name!r}")
