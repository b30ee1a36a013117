"""Linear-quadratic regulator with integral action (LQI) on one output.

The plant ``x' = Ax + Bu`` is augmented with ``xi' = y - y_d``, ``y = c x`` (for the
linear flexible joint ``c = [0 1 0 0]``: the integral of the load-cart position error,
lab 004 in-lab step 11).  An LQR on the augmented model ``[[A, 0], [c, 0]], [B; 0]``
with the ``(n+1) x (n+1)`` weight ``Q`` gives ``[K, Ki]``; the controller applies

``u = K (x_ref - x) + Ki * integral(y_d - y) dt``.

``K`` and ``Ki`` are returned separately.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexlab.design.feedback_design import FeedbackDesign, require_model
from flexlab.design.lqr import LQRDesign, lqr
from flexlab.display import short_repr
from flexlab.errors import DesignError
from flexlab.linear import LinearModel, as_linear_model, poles_to_pairs


@dataclass(frozen=True, eq=False)
class LQIDesign(FeedbackDesign):
    """The result of an LQI design.

    Attributes
    ----------
    K : ndarray
        State gain, shape ``(1, n)``.
    Ki : float
        Gain on the integral of the output error.
    output : str
        The integrated output.
    augmented : LQRDesign
        The LQR on the augmented model (Riccati solution, weights, poles).
    model : LinearModel or None
        The plant model (not augmented) the design was made on.
    """

    K: np.ndarray
    Ki: float
    output: str
    augmented: LQRDesign
    states: tuple[str, ...]
    meta: dict = field(default_factory=dict)
    model: LinearModel | None = None

    def __repr__(self) -> str:
        return short_repr(self, K=self.gain, Ki=self.Ki, output=self.output,
                          closed_loop_poles=self.closed_loop_poles, q=np.diag(self.Q),
                          R=np.diag(self.R))

    def closed_loop(self, *, reference_states: Sequence[str] | None = None) -> LinearModel:
        """The plant with the LQI loop closed, from the setpoint ``r`` of the output.

        ``u = K (x_ref - x) - Ki xi``, ``xi' = y - r`` (so ``-Ki xi = Ki * integral(r - y)``)
        with ``x_ref = r * sum(e_i)`` over ``reference_states`` (default none: the
        integral alone brings ``y`` to ``r``; the linear flexible joint's controller uses
        ``("x_c", "x_2")``).  States: the plant's and ``integral_<output>``; input
        ``reference``; outputs: the plant's outputs and the control input.  The example
        of :func:`lqi` checks its DC gain.
        """
        plant = require_model(self)
        aug = augment(plant, self.output)
        n = plant.n_states
        g = np.zeros(n + 1)
        for s in reference_states or ():
            if s not in plant.states:
                raise DesignError(f"reference_states must name states of the model "
                                  f"({', '.join(plant.states)}); got {s!r}")
            g[plant.states.index(s)] = 1.0
        K_full = self.augmented.K
        G = K_full @ g.reshape(-1, 1)  # u's share of the reference through x_ref
        A = aug.A - aug.B @ K_full
        B = aug.B @ G
        B[n, 0] -= 1.0  # xi' = y - r
        C = np.vstack([np.hstack([plant.C - plant.D @ K_full[:, :n], -plant.D @ K_full[:, n:]]),
                       -K_full])
        D = np.vstack([plant.D @ G, G])
        return LinearModel(A, B, C, D, aug.states,
                           ("reference",), (*plant.outputs, *plant.inputs),
                           name=f"{plant.name or 'model'} LQI closed loop")

    @property
    def closed_loop_poles(self) -> np.ndarray:
        """The ``n + 1`` poles of the augmented closed loop."""
        return self.augmented.closed_loop_poles

    @property
    def Q(self) -> np.ndarray:
        """The augmented state weight."""
        return self.augmented.Q

    @property
    def R(self) -> np.ndarray:
        """The input weight."""
        return self.augmented.R

    def to_dict(self) -> dict:
        """Plain-JSON description."""
        return {"Q": self.Q.tolist(), "R": self.R.tolist(), "K": self.gain.tolist(),
                "Ki": self.Ki, "integrated_output": self.output,
                "closed_loop_poles": poles_to_pairs(self.closed_loop_poles),
                "states": list(self.states) + [f"integral_{self.output}_error"],
                "method": "LQR on the model augmented with the output's error integral "
                          "(scipy.linalg.solve_continuous_are)"}


def augment(model: LinearModel | Any, output: str) -> LinearModel:
    """The model with one more state, the integral of ``output``."""
    model = as_linear_model(model)
    if model.dt is not None:
        raise DesignError("lqi() designs a continuous-time gain; pass the continuous model")
    if output not in model.outputs:
        raise DesignError(f"unknown output {output!r} to integrate; the model's outputs are "
                          f"{', '.join(model.outputs)}")
    n, m = model.B.shape
    c = model.C[model.outputs.index(output)]
    A = np.zeros((n + 1, n + 1))
    A[:n, :n] = model.A
    A[n, :n] = c
    B = np.vstack([model.B, np.zeros((1, m))])
    C = np.eye(n + 1)
    return LinearModel(A, B, C, np.zeros((n + 1, m)), (*model.states, f"integral_{output}"),
                       model.inputs, (*model.states, f"integral_{output}"),
                       name=f"{model.name} with the integral of {output}")


def lqi(model: LinearModel | Any, *, Q, R, output: str = "x_2") -> LQIDesign:
    """Design an LQI gain: state feedback plus integral action on ``output``.

    Parameters
    ----------
    model : LinearModel or control.StateSpace
        Continuous-time plant model (a ``StateSpace`` with ``dt == 0``; its output
        labels name the outputs, e.g. ``output="y[1]"``).
    Q : array_like
        ``(n+1) x (n+1)`` weight on ``[x, integral of the output]``, symmetric PSD.
    R : array_like or float
        Input weight, positive definite.
    output : str
        Name of the output whose error is integrated (default ``x_2``).

    Returns
    -------
    LQIDesign
        ``K``, ``Ki`` and the augmented LQR.

    Raises
    ------
    DesignError
        Malformed weights, an unknown output, an augmented pair that is not
        controllable (the output has a zero at the origin), or no stabilizing solution.

    Examples
    --------
    >>> from flexlab.params.ip02 import linear_flexible_joint_nominal
    >>> from flexlab.plants.linear_flexible_joint import linear_model
    >>> d = lqi(linear_model(linear_flexible_joint_nominal()),
    ...         Q=np.diag([100, 1000, 0, 0, 1000]), R=1.0)
    >>> bool(d.Ki > 0), d.gain.shape
    (True, (4,))
    >>> cl = d.closed_loop(reference_states=("x_c", "x_2"))
    >>> i = cl.outputs.index("x_2")
    >>> round(float(-(cl.C @ np.linalg.solve(cl.A, cl.B))[i, 0]), 9)  # DC gain r -> x_2
    1.0
    """
    model = as_linear_model(model)
    aug = augment(model, output)
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    if Q.shape != (aug.n_states, aug.n_states):
        raise DesignError(f"Q must be {aug.n_states}x{aug.n_states} (the states and the integral "
                          f"of {output}); got shape {Q.shape}")
    if not aug.is_controllable():
        raise DesignError(f"the model augmented with the integral of {output} is not "
                          "controllable (the output has a zero at the origin); integrate "
                          "another output")
    design = lqr(aug, Q=Q, R=R)
    K = design.K
    n = model.n_states
    return LQIDesign(K=K[:, :n].copy(), Ki=float(K[0, n]), output=output, augmented=design,
                     states=model.states, model=model)
