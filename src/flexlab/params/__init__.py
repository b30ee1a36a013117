"""Typed, frozen plant parameter sets with units and sources, one nominal set per lab."""

from flexlab.params.catalog import FLEXGAGE_BEAM, rotary_flexible_link_nominal
from flexlab.params.core import Parameter, ParameterSet, parse_assignments
from flexlab.params.ip02 import linear_flexible_joint_nominal
from flexlab.params.rotflex import rotary_flexible_joint_nominal

__all__ = [
    "FLEXGAGE_BEAM",
    "Parameter",
    "ParameterSet",
    "linear_flexible_joint_nominal",
    "parse_assignments",
    "rotary_flexible_joint_nominal",
    "rotary_flexible_link_nominal",
]
