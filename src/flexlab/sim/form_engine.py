"""Many controller forms on many linear models, compiled: the engine for any estimator.

:class:`~flexlab.sim.engine.ClosedLoopEngine` knows one controller (state feedback on
filtered derivatives, optionally with an integrator) and is folded for speed;
:class:`FormEngine` runs any :class:`~flexlab.control.linear_form.LinearControllerForm`
-- high-gain observers, Kalman or Luenberger estimators, partial-state feedback -- on
the exact-ZOH models, every form on every plant, and measures the same step metrics
(:class:`~flexlab.sim.engine.BatchResult`), so a tuner can score estimator-based
controllers as fast as it scores the filtered derivatives.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence

import numpy as np

from flexlab.control.linear_form import LinearControllerForm
from flexlab.errors import DesignError
from flexlab.sim import form_model
from flexlab.sim.engine import (
    BatchResult,
    MetricWindows,
    batch_models,
    discretize_batch,
    finish_metrics,
)
from flexlab.sim.form_kernels import metric_arrays, pack_forms
from flexlab.sim.jit import call_compiled

__all__ = ["FormEngine"]


class FormEngine:
    """Controller forms in closed loop with exact-ZOH plants, as a compiled batch.

    Parameters
    ----------
    models : LinearModel or sequence of LinearModel
        Continuous single-input plants with the same states and outputs (no feedthrough).
    sample_time_s : float
        Controller sample time.
    max_voltage_V : float
        The clip of the command.
    limits : mapping, optional
        ``{output: max |reading|}``; a reading beyond it stops the run (its metrics fail).
    x0 : array_like, optional
        Initial state of every plant.

    Examples
    --------
    >>> import numpy as np
    >>> from flexlab.control.state_feedback import StateFeedback
    >>> from flexlab.labs import rotary_flexible_link as lab
    >>> from flexlab.signals import sample_times
    >>> setup = lab.LabConfig().tracking_setup()
    >>> model = lab.linear_model(lab.nominal_parameters())
    >>> t = sample_times(setup.duration_s, 1e-3)
    >>> c = StateFeedback([20, -40, 1.5, 0.5], positions=("theta", "alpha"),
    ...                   setpoint=setup.setpoint(t), sample_time_s=1e-3)
    >>> win = MetricWindows.from_steps(t, setup.setpoint.steps(setup.duration_s), band=0.02)
    >>> res = FormEngine(model, sample_time_s=1e-3).run([c.linear_form(t.size)], windows=win,
    ...                                                 signal="theta", deflection="alpha")
    >>> res.shape
    (1, 1)
    """

    def __init__(self, models, *, sample_time_s: float, max_voltage_V: float = 10.0,
                 limits: Mapping[str, float] | None = None, x0=None) -> None:
        models = batch_models(models)
        ref = models[0]
        self.models = models
        self.outputs = tuple(ref.outputs)
        self.dt = float(sample_time_s)
        Ad, Bd = discretize_batch(models, self.dt)
        self.plant = form_model.ModelPlant(np.ascontiguousarray(Ad), np.ascontiguousarray(Bd),
                                           np.ascontiguousarray([m.C for m in models]))
        lim = dict(limits or {})
        unknown = set(lim) - set(self.outputs)
        if unknown:
            raise DesignError(f"limits on unknown outputs: {', '.join(sorted(unknown))}")
        self.limit = np.array([float(lim.get(o, math.inf)) for o in self.outputs]
                              + [float(max_voltage_V)])
        n = ref.n_states
        x = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float).reshape(n)
        self.x0 = np.ascontiguousarray(np.broadcast_to(x, (len(models), n)))

    def run(self, forms: Sequence[LinearControllerForm], *, windows: MetricWindows,
            signal: str, deflection: str | None = None) -> BatchResult:
        """Run every form on every plant; metrics of ``signal`` (and ``deflection``).

        Returns
        -------
        BatchResult
            Shape ``(plants, forms)``; ``kernel`` names the compiled loop.
        """
        forms = list(forms)
        n = int(windows.time.size)
        F = pack_forms(forms, self.outputs, n_samples=n)
        P, G, W = len(self.models), len(forms), windows.start.size
        v_idx = np.repeat(np.arange(P, dtype=np.int64), G)
        c_idx = np.tile(np.arange(G, dtype=np.int64), P)
        for name in (signal, deflection):
            if name is not None and name not in self.outputs:
                raise DesignError(f"{name!r} is not an output of the model "
                                  f"({', '.join(self.outputs)})")
        M = metric_arrays(windows, self.outputs.index(signal),
                          self.outputs.index(deflection) if deflection is not None else -1)
        mout = np.zeros((7, W, P * G))
        mout[0], mout[3] = -1.0, -np.inf
        res = np.zeros((P * G, 3), dtype=np.int64)
        t0 = time.perf_counter()
        call_compiled(form_model.model_batch, self.plant, F, M, self.x0, v_idx, c_idx, n,
                      self.limit, mout, res, key="form_model_batch")
        elapsed = time.perf_counter() - t0
        stop = res[:, 1].reshape(P, G)
        sums = [mout[i].reshape(W, P, G) for i in range(7)]
        m = finish_metrics(windows, sums[0].astype(np.int64), *sums[1:], stop)
        return BatchResult(**m, stopped_at=stop, time=windows.time, elapsed_s=elapsed,
                           kernel="numba (forms)")
