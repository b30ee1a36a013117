"""The labs: each workbook's procedure as code, behind one contract, found in the registry.

``import flexlab.labs`` imports only the registry; the contract's classes
(:class:`~flexlab.labs.base.Lab`, :class:`~flexlab.labs.base.LabConfig`,
:class:`~flexlab.labs.base.LabResult`, :class:`~flexlab.labs.base.OscillatingBody`) are
imported from :mod:`flexlab.labs.base` when first used.
"""

from flexlab.labs.registry import LABS, LabInfo, get_lab, load_lab

__all__ = ["LABS", "Lab", "LabConfig", "LabInfo", "LabResult", "OscillatingBody", "get_lab",
           "load_lab"]

_CONTRACT = ("Lab", "LabConfig", "LabResult", "OscillatingBody")


def __getattr__(name: str):
    if name in _CONTRACT:
        from flexlab.labs import base

        return getattr(base, name)
    raise AttributeError(f"module 'flexlab.labs' has no attribute {name!r}")
