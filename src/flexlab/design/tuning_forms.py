"""The tuner's runs with a lab's own runtime controller, on the compiled form engine.

A lab whose controller is not the filtered-derivative state feedback of
:class:`~flexlab.sim.engine.ClosedLoopEngine` (high-gain observers, an integrator, a
reference on several states) gives the tuner its runtime controller instead
(``TuningProblem.controller``).  Every such controller offers ``linear_form(n)``
(:mod:`flexlab.control.linear_form`), and :class:`~flexlab.sim.form_engine.FormEngine`
runs a batch of forms on a batch of exact-ZOH plants and measures the same step metrics
as :func:`flexlab.tracking.run_tracking` on a
:class:`~flexlab.rigs.model_rig.LinearModelRig`.

Building a controller object per candidate costs milliseconds; a controller's form is
usually affine in its gains (the gains enter only the demand), so :func:`gain_forms`
builds the forms of ``1 + g`` gain vectors through the controller and every other one as
their affine combination, after checking that combination against the controller's own
form for one more gain.  A controller whose form is not affine in its gains (an
estimator fed with the state-feedback demand, say) gets one controller object per
candidate instead.

A tracking setup's derived signals (the cart's spring deflection ``dx = x_2 - x_c``)
become extra outputs of the models (:func:`with_derived_outputs`), so the deflection
metric is measured as ``run_tracking`` measures it.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from flexlab.control.linear_form import LinearControllerForm
from flexlab.errors import DesignError
from flexlab.linear import LinearModel
from flexlab.signals import sample_times
from flexlab.tracking import TrackingSetup

__all__ = ["gain_forms", "run_forms", "with_derived_outputs"]

#: Relative agreement required between the affine forms and the controller's own form.
AFFINE_RTOL = 1e-9

_GAIN_FIELDS = ("C", "Dy", "Dr")
_FIXED_FIELDS = ("A", "By", "Br", "Bu", "z0", "Z0y")
#: The basis forms of the last few controllers (a tuning calls the same one several times).
_BASES: OrderedDict = OrderedDict()
_BASES_KEPT = 4


def with_derived_outputs(model: LinearModel, derived: Mapping[str, tuple[str, str]]
                         ) -> LinearModel:
    """``model`` with one more output per derived signal ``name = a - b``.

    Examples
    --------
    >>> from flexlab.labs.registry import load_lab
    >>> lab = load_lab("linear-flexible-joint")
    >>> m = with_derived_outputs(lab.linear_model(lab.nominal_parameters()),
    ...                          {"dx": ("x_2", "x_c")})
    >>> m.outputs[-1], m.C[-1].tolist()
    ('dx', [-1.0, 1.0, 0.0, 0.0])
    """
    if not derived:
        return model
    C, D, outputs = [model.C], [model.D], list(model.outputs)
    for name, (a, b) in derived.items():
        if a not in model.outputs or b not in model.outputs:
            raise DesignError(f"derived signal {name!r} = {a} - {b} needs outputs of the model "
                              f"({', '.join(model.outputs)})")
        ia, ib = model.outputs.index(a), model.outputs.index(b)
        C.append(model.C[ia:ia + 1] - model.C[ib:ib + 1])
        D.append(model.D[ia:ia + 1] - model.D[ib:ib + 1])
        outputs.append(name)
    return LinearModel(model.A, model.B, np.vstack(C), np.vstack(D), model.states,
                       model.inputs, tuple(outputs), name=model.name)


def _form(controller: Callable[..., Any], gain: np.ndarray, setpoint, dt: float, n: int,
          integral: bool) -> LinearControllerForm:
    g = np.asarray(gain, dtype=float)
    kw = {"integral_gain": float(g[-1])} if integral else {}
    ctrl = controller(g[:-1] if integral else g, setpoint, sample_time_s=dt, **kw)
    form = ctrl.linear_form(n)
    if form is None:
        raise DesignError(f"the tuner simulates linear controllers only; "
                          f"{type(ctrl).__name__} with these options has no linear form")
    return form


def gain_forms(controller: Callable[..., Any], gains: np.ndarray, *, setpoint,
               sample_time_s: float, n_samples: int, integral: bool = False
               ) -> list[LinearControllerForm]:
    """The controller's form for each row of ``gains`` (``[K]`` or ``[K, Ki]``).

    Parameters
    ----------
    controller : callable
        ``controller(K, setpoint, *, sample_time_s[, integral_gain]) -> controller`` with
        ``linear_form(n)`` (a lab's runtime controller).
    gains : ndarray, shape (N, g)
        One gain vector per row; with ``integral`` the last column is ``Ki``.
    setpoint : array_like
        The setpoint samples the controller tracks.

    Raises
    ------
    DesignError
        When the controller has no linear form.
    """
    G = np.atleast_2d(np.asarray(gains, dtype=float))
    g = G.shape[1]
    base = np.ones(g)
    sp = np.ascontiguousarray(setpoint, dtype=float)
    key = (controller, sp.tobytes(), float(sample_time_s), int(n_samples), g, bool(integral))
    try:
        f0, basis = _BASES[key]
        _BASES.move_to_end(key)
    except (KeyError, TypeError):  # TypeError: a controller that cannot be a key
        f0 = _form(controller, base, sp, sample_time_s, n_samples, integral)
        basis = [_form(controller, base + np.eye(g)[i], sp, sample_time_s, n_samples,
                       integral) for i in range(g)]
        try:
            _BASES[key] = (f0, basis)
            while len(_BASES) > _BASES_KEPT:
                _BASES.popitem(last=False)
        except TypeError:
            pass
    def one_by_one() -> list[LinearControllerForm]:
        return [_form(controller, row, sp, sample_time_s, n_samples, integral) for row in G]

    if any(not np.array_equal(getattr(f, name), getattr(f0, name)) for f in basis
           for name in _FIXED_FIELDS):
        return one_by_one()  # the gains reach beyond the demand: not affine
    names = list(f0.signals)
    d_fields = {k: np.array([getattr(f, k) - getattr(f0, k) for f in basis]) for k in
                _GAIN_FIELDS}
    d_sig = {s: [np.array([f.signals[s][i] - f0.signals[s][i] for f in basis])
                 for i in range(3)] for s in names}

    def combine(row: np.ndarray) -> LinearControllerForm:
        w = row - base
        fields = {k: getattr(f0, k) + w @ d_fields[k] for k in _GAIN_FIELDS}
        sig = {s: tuple(f0.signals[s][i] + w @ d_sig[s][i] for i in range(3)) for s in names}
        return LinearControllerForm(f0.positions, f0.zero_at_start, f0.A, f0.By, f0.Br, f0.Bu,
                                    fields["C"], fields["Dy"], fields["Dr"], f0.z0, f0.Z0y,
                                    f0.reference, sig, f0.description)

    check = base + np.linspace(0.5, 1.5, g) * np.maximum(1.0, np.abs(G).max(axis=0))
    own, made = _form(controller, check, sp, sample_time_s, n_samples, integral), combine(check)
    for k in _GAIN_FIELDS:
        a, b = getattr(own, k), getattr(made, k)
        if not np.allclose(a, b, rtol=AFFINE_RTOL, atol=AFFINE_RTOL * np.abs(a).max()):
            return one_by_one()
    return [combine(row) for row in G]


def run_forms(models: Sequence[LinearModel], setup: TrackingSetup, forms, *,
              sample_time_s: float, max_voltage_V: float = 10.0):
    """Every form on every plant for ``setup``: a :class:`~flexlab.sim.engine.BatchResult`.

    The metric windows follow the setup's steps, band and band rule; the safety limits
    and the deflection (a derived signal included) are the setup's.
    """
    from flexlab.sim.engine import MetricWindows
    from flexlab.sim.form_engine import FormEngine

    t = sample_times(setup.duration_s, sample_time_s)
    windows = MetricWindows.from_steps(t, setup.setpoint.steps(setup.duration_s),
                                       band=setup.settling_band,
                                       band_rule=getattr(setup, "band_rule", "step"))
    plants = [with_derived_outputs(m, setup.derived) for m in models]
    engine = FormEngine(plants, sample_time_s=sample_time_s, max_voltage_V=max_voltage_V,
                        limits=dict(setup.limits.max_abs))
    return engine.run(forms, windows=windows, signal=setup.position.signal,
                      deflection=setup.deflection.signal)
