"""The examples in the docstrings of the interoperability modules run as written."""

import doctest
import importlib

import pytest

MODULES = ("flexlab.linear", "flexlab.display", "flexlab.export", "flexlab.lab_design",
           "flexlab.runs", "flexlab.design.lqr", "flexlab.design.lqi", "flexlab.design.place",
           "flexlab.design.bryson", "flexlab.gym.policy")


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0
    assert result.failed == 0
