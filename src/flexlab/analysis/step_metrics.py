"""Step-response metrics for setpoint tracking (workbook 000, sec. 3.1).

A tracking run is cut into steps at the setpoint's switching instants.  For each
step from ``y0`` to ``y1`` (``y0`` need not be zero: the square wave steps from
-30 deg to +30 deg) the metrics are measured against the step itself:

* **settling time**: from the switching instant of the step (the square wave's edge,
  where a rate limiter starts to move) to the last time the output is outside
  ``y1 +- b``; infinite if the output is still outside the band at the end of the
  step.  The half-width ``b`` follows the ``band_rule``:

  - ``"level"``: ``b = band * |y1|``, a fraction of the commanded steady-state level,
    as workbook 001 sec. 3.1 defines it ("20 +- 0.8 degrees" for 4 % at 20 deg);
  - ``"step"``: ``b = band * |y1 - y0|``, a fraction of the step size (twice as wide
    for a square wave about zero);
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
    band_rule: str = "step"
    band_half_width: float = float("nan")

    def to_dict(self) -> dict:
        """Plain-JSON description."""
        return asdict(self)


#: The settling-band rules: what ``band`` is a fraction of.
BAND_RULES = {"level": "a fraction of the commanded level |y1| of the step",
              "step": "a fraction of the step size |y1 - y0|"}


def band_half_width(step: Step, *, band: float, band_rule: str = "step") -> float:
    """Half-width of the settling band of ``step`` (in the output's unit).

    Examples
    --------
    >>> import numpy as np
    >>> from flexlab.signals import Step
    >>> s = Step(1.5, np.radians(-20), np.radians(20))
    >>> round(float(np.degrees(band_half_width(s, band=0.04, band_rule="level"))), 9)
    0.8
    >>> round(float(np.degrees(band_half_width(s, band=0.04, band_rule="step"))), 9)
    1.6
    """
    if not 0 < band < 1:
        raise ValueError(f"settling band must be a fraction in (0, 1), e.g. 0.02; got {band}")
    if band_rule not in BAND_RULES:
        raise ValueError(f"unknown band rule {band_rule!r}; choose 'level' (a fraction of the "
                         "commanded level, the workbooks') or 'step' (a fraction of the step size)")
    if band_rule == "level":
        if step.final == 0:
            raise ValueError(f"the level band rule needs a non-zero commanded level; the step at "
                             f"t = {step.time_s:g} s goes to 0 (use band_rule='step')")
        return band * abs(step.final)
    return band * abs(step.size)


def step_metrics(time, output, *, step: Step, end_s: float | None = None,
                 band: float = 0.02, band_rule: str = "step", deflection=None,
                 voltage=None) -> StepMetrics:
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
        Settling band as a fraction (0.02 for 2 %).
    band_rule : {"step", "level"}
        What ``band`` is a fraction of: the step size (default) or the commanded level
        of the step (the workbooks' rule), see :func:`band_half_width`.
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
    lim = band_half_width(step, band=band, band_rule=band_rule)
    t = np.asarray(time, dtype=float)
    y = np.asarray(output, dtype=float)
    end = t[-1] + 1e-12 if end_s is None else end_s
    sel = (t >= step.time_s - 1e-12) & (t < end)
    ts, ys = t[sel], y[sel]
    size = step.size
    if ts.size < 2 or size == 0:
        raise ValueError("a step needs a non-zero size and at least two samples")
    err = ys - step.final
    outside = np.abs(err) > lim
    if not outside.any():
        settling = 0.0
    elif outside[-1]:
        settling = float("inf")
    else:
        last = np.nonzero(outside)[0][-1]
        # interpolate the band crossing between the last outside and the first inside sample
        e0, e1 = abs(err[last]), abs(err[last + 1])
        frac = (e0 - lim) / (e0 - e1) if e0 != e1 else 0.0
        settling = float(ts[last] + frac * (ts[last + 1] - ts[last]) - step.time_s)
    over = float(max(0.0, np.max(np.sign(size) * err)) / abs(size) * 100.0)
    tail = ys[int(0.9 * ys.size):]
    sse = float(step.final - tail.mean())
    defl = float(np.max(np.abs(np.asarray(deflection)[sel]))) if deflection is not None else \
        float("nan")
    volt = float(np.max(np.abs(np.asarray(voltage)[sel]))) if voltage is not None else float("nan")
    return StepMetrics(step.time_s, step.initial, step.final, settling, over, sse, defl, volt, band,
                       band_rule, float(lim))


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
    band_rule: str = "step"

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


def complete_steps(time, steps: Sequence[Step]) -> list[tuple[Step, float]]:
    """The steps of a record that last a whole level, each with the end of its window.

    A step counts when the record does not end inside it; the last one when the record
    covers as long a time after it as the step before lasted (to within 1.5 samples).

    Parameters
    ----------
    time : array_like
        Sample instants of the record (s).
    steps : sequence of Step
        Setpoint steps, in time order.

    Returns
    -------
    list of (Step, float)
        Each complete step and the end of its window (the next step's switching
        instant, or one sample past the record for the last one).

    Examples
    --------
    >>> import numpy as np
    >>> from flexlab.signals import Step
    >>> t = np.arange(300) * 0.01
    >>> steps = [Step(0.0, 0.0, 1.0), Step(1.0, 1.0, -1.0), Step(2.0, -1.0, 1.0)]
    >>> [(s.time_s, round(float(end), 2)) for s, end in complete_steps(t, steps)]
    [(0.0, 1.0), (1.0, 2.0), (2.0, 3.0)]
    >>> [s.time_s for s, _ in complete_steps(t[:250], steps)]
    [0.0, 1.0]
    """
    t = np.asarray(time, dtype=float)
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    lengths = [b.time_s - a.time_s for a, b in zip(steps[:-1], steps[1:], strict=True)]
    complete = []
    for i, st in enumerate(steps):
        if i + 1 < len(steps):
            end = steps[i + 1].time_s
            if end > t[-1] + dt + 1e-9:
                continue  # the record ends inside this step
        else:
            end = t[-1] + dt
            if not lengths or end - st.time_s < lengths[-1] - 1.5 * dt:
                continue
        complete.append((st, end))
    return complete


def tracking_metrics(time, output, *, steps: Sequence[Step], band: float = 0.02,
                     band_rule: str = "step", deflection=None, voltage=None,
                     skip_first: bool = True) -> TrackingMetrics:
    """Metrics of every complete step of a tracking run, and their worst case.

    Parameters
    ----------
    time, output : array_like
        The response.
    steps : sequence of Step
        Setpoint steps (e.g. ``SquareWave.steps(duration)``).
    band : float
        Settling band fraction.
    band_rule : {"step", "level"}
        What ``band`` is a fraction of (see :func:`band_half_width`); recorded in the
        result and in its ``rule`` text.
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
    measured = [step_metrics(t, output, step=st, end_s=end, band=band, band_rule=band_rule,
                             deflection=deflection, voltage=voltage)
                for st, end in complete_steps(t, steps)]
    counted = measured[1:] if skip_first and len(measured) > 1 else measured
    if not counted:
        raise ValueError("the run contains no complete step to measure; record longer")
    worst_sse = max(counted, key=lambda m: abs(m.steady_state_error)).steady_state_error
    rule = (f"worst case over {len(counted)} complete steps"
            + (" (the first step, from rest, is listed but not counted)" if skip_first and
               len(measured) > 1 else "")
            + f"; settling band {band * 100:g} % of {BAND_RULES[band_rule].split(' of ', 1)[1]}"
            ", timed from each step's switching instant")
    return TrackingMetrics(
        settling_time_s=max(m.settling_time_s for m in counted),
        overshoot_percent=max(m.overshoot_percent for m in counted),
        steady_state_error=worst_sse,
        max_abs_deflection=max(m.max_abs_deflection for m in counted),
        max_abs_voltage_V=max(m.max_abs_voltage_V for m in counted),
        band=band, steps=tuple(measured), rule=rule, band_rule=band_rule)
