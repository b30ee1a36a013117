"""What the results of a single state-feedback design (LQR, LQI, pole placement) share."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from flexlab.errors import DesignError
from flexlab.linear import LinearModel

__all__ = ["FeedbackDesign", "require_model"]


def require_model(design) -> LinearModel:
    """The model ``design`` was made on, or a :class:`DesignError` if it does not know it."""
    if design.model is None:
        raise DesignError(f"this {type(design).__name__} does not know its model; design it "
                          "with a LinearModel or a control.StateSpace")
    return design.model


class FeedbackDesign:
    """Base of a design result with a gain ``K`` and a ``closed_loop`` method.

    It gives the gain as a 1-D array and the closed loop as a python-control
    ``StateSpace``; the subclass (a dataclass) holds ``K`` and defines ``closed_loop``.
    """

    K: np.ndarray

    def closed_loop(self, *, reference_states: Sequence[str] | None = None) -> LinearModel:
        """The design model with the loop closed (defined by each design)."""
        raise NotImplementedError

    def to_control(self, *, reference_states: Sequence[str] | None = None):
        """:meth:`closed_loop` as a python-control ``StateSpace``."""
        return self.closed_loop(reference_states=reference_states).to_control()

    @property
    def gain(self) -> np.ndarray:
        """``K`` as a 1-D array."""
        return self.K.ravel()
