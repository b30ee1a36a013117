"""Step-response metrics for setpoint tracking (workbook 000, sec. 3.1).

A tracking run is cut into steps at the setpoint's switching instants.  For each
step from ``y0`` to ``y1`` (``y0`` need not be zero: the square wave steps from
-30 deg to +30 deg) the metrics are measured against the step itself:

* **settling time**: from the switching instant to the last time the output is
  outside ``y1 +- band * |y1 - y0|`` (band 2 % by default); infinite if the output
  is still outside the band at the end of the step;
* **percent overshoot**: the largest excursion past ``y1`` in the direction of the
  step, as a percentage of ``|y1 - y0|`` (0 when the output never passes ``y1``);
* **steady-state error**: ``y1`` minus the mean output over the last 10 % of the step;
* and, over the step, the largest ``|alpha|`` and ``|Vm|``.

All are relative to the commanded final value (not to where the output ended up),
so a steady-state offset shows as a longer settling time, as a specification
check should count it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from flexlab.display import frame, short_repr
from flexlab.signals import Step


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of one step (SI units; angles in radians)."""

    start_s: float
    initial: float
    final: float
    settling_time_s: float
    overshoot_percent: float
    steady_state_error: float
    max_abs_deflection: float
    max_abs_voltage_V: float
    band: float

    def to_dict(self) -> dict:
        """Plain-JSON description."""
        return asdict(self)


def step_metrics(time, output, *, step: Step, end_s: float | None = None,
                 band: float = 0.02, deflection=None, voltage=None) -> StepMetrics:
    """Metrics of one step of ``output``.

    Parameters
    ----------
    time, output : array_like
        The response.
    step : Step
        When the step begins and its initial and final values.
    end_s : float, optional
        End of the step's window (default: end of the record).
    band : float
        Settling band as a fraction of the step size (0.02 for 2 %).
    deflection, voltage : array_like, optional
        Signals whose largest magnitude over the step is reported.

    Returns
    -------
    StepMetrics

    Examples
    --------
    >>> import numpy as np
    >>> from flexlab.signals import Step
    >>> t = np.linspace(0, 5, 5001)
    >>> y = 1 - np.exp(-t)
    >>> m = step_metrics(t, y, step=Step(0.0, 0.0, 1.0))
    >>> round(m.settling_time_s, 2)  # ln(50)
    3.91
    """
    if not 0 < band < 1:
        raise ValueError(f"settling band must be a fraction in (0, 1), e.g. 0.02; got {band}")
    t = np.asarray(time, dtype=float)
    y = np.asarray(output, dtype=float)
    end = t[-1] + 1e-12 if end_s is None else end_s
    sel = (t >= step.time_s - 1e-12) & (t < end)
    ts, ys = t[sel], y[sel]
    size = step.size
    if ts.size < 2 or size == 0:
        raise ValueError("a step needs a non-zero size and at least two samples")
    err = ys - step.final
    outside = np.abs(err) > band * abs(size)
    if not outside.any():
        settling = 0.0
    elif outside[-1]:
        settling = float("inf")
    else:
        last = np.nonzero(outside)[0][-1]
        # interpolate the band crossing between the last outside and the first inside sample
        e0, e1 = abs(err[last]), abs(err[last + 1])
        lim = band * abs(size)
        frac = (e0 - lim) / (e0 - e1) if e0 != e1 else 0.0
        settling = float(ts[last] + frac * (ts[last + 1] - ts[last]) - step.time_s)
    over = float(max(0.0, np.max(np.sign(size) * err)) / abs(size) * 100.0)
    tail = ys[int(0.9 * ys.size):]
    sse = float(step.final - tail.mean())
    defl = float(np.max(np.abs(np.asarray(deflection)[sel]))) if deflection is not None else \
        float("nan")
    volt = float(np.max(np.abs(np.asarray(voltage)[sel]))) if voltage is not None else float("nan")
    return StepMetrics(step.time_s, step.initial, step.final, settling, over, sse, defl, volt, band)


@dataclass(frozen=True)
class TrackingMetrics:
    """Worst case over the steps of a tracking run, and each step."""

    settling_time_s: float
    overshoot_percent: float
    steady_state_error: float
    max_abs_deflection: float
    max_abs_voltage_V: float
    band: float
    steps: tuple[StepMetrics, ...]
    rule: str

    def __repr__(self) -> str:
        return short_repr(self, settling_time_s=self.settling_time_s,
                          overshoot_percent=self.overshoot_percent,
                          steady_state_error=self.steady_state_error,
                          max_abs_deflection=self.max_abs_deflection,
                          max_abs_voltage_V=self.max_abs_voltage_V, band=self.band,
                          n_steps=len(self.steps))

    def to_frame(self):
        """One row per step (SI units, as :class:`StepMetrics`), the first one included
        (pandas)."""
        names = [f for f in StepMetrics.__dataclass_fields__]
        return frame({n: [getattr(s, n) for s in self.steps] for n in names})

    def to_dict(self) -> dict:
        """Plain-JSON description."""
        d = asdict(self)
        d["steps"] = [s.to_dict() for s in self.steps]
        return d


def tracking_metrics(time, output, *, steps: Sequence[Step], band: float = 0.02,
                     deflection=None, voltage=None, skip_first: bool = True) -> TrackingMetrics:
    """Metrics of every complete step of a tracking run, and their worst case.

    Parameters
    ----------
    time, output : array_like
        The response.
    steps : sequence of Step
        Setpoint steps (e.g. ``SquareWave.steps(duration)``).
    band : float
        Settling band fraction.
    deflection, voltage : array_like, optional
        Signals whose largest magnitude is reported per step and overall.
    skip_first : bool
        Leave out the first step (from rest to the first level, half the size of
        the others) from the worst case; it is still listed.

    Returns
    -------
    TrackingMetrics
        The worst settling time, overshoot, |steady-state error|, deflection and
        voltage over the counted steps; only steps that last a whole level
        (the run did not end inside them) are measured, the last one included
        when the record covers as long a time after it as the step before lasted.
    """
    t = np.asarray(time, dtype=float)
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    lengths = [b.time_s - a.time_s for a, b in zip(steps[:-1], steps[1:], strict=True)]
    measured = []
    for i, st in enumerate(steps):
        if i + 1 < len(steps):
            end = steps[i + 1].time_s
            if end > t[-1] + dt + 1e-9:
                continue  # the record ends inside this step
        else:
            # the last step counts when the record covers a whole level after it
            end = t[-1] + dt
            if not lengths or end - st.time_s < lengths[-1] - 1.5 * dt:
                continue
        measured.append(step_metrics(t, output, step=st, end_s=end, band=band,
                                     deflection=deflection, voltage=voltage))
    counted = measured[1:] if skip_first and len(measured) > 1 else measured
    if not counted:
        raise ValueError("the run contains no complete step to measure; record longer")
    worst_sse = max(counted, key=lambda m: abs(m.steady_state_error)).steady_state_error
    rule = (f"worst case over {len(counted)} complete steps"
            + (" (the first step, from rest, is listed but not counted)" if skip_first and
               len(measured) > 1 else ""))
    return TrackingMetrics(
        settling_time_s=max(m.settling_time_s for m in counted),
        overshoot_percent=max(m.overshoot_percent for m in counted),
        steady_state_error=worst_sse,
        max_abs_deflection=max(m.max_abs_deflection for m in counted),
        max_abs_voltage_V=max(m.max_abs_voltage_V for m in counted),
        band=band, steps=tuple(measured), rule=rule)
