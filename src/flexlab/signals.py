"""Setpoints and excitations, as functions of time with known switching instants.

Each signal is a small frozen object: ``signal(t)`` gives the value at an array
of times, and :meth:`edges` lists the instants where a step begins (used by the
step-response analysis to cut a run into steps).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Step:
    """One step of a setpoint: when it starts, from which value, to which value."""

    time_s: float
    initial: float
    final: float

    @property
    def size(self) -> float:
        """Signed step size."""
        return self.final - self.initial


def _require_positive(value: float, what: str) -> None:
    """A :class:`ValueError` naming ``what`` unless ``value > 0`` (NaN is refused too)."""
    if not value > 0:
        raise ValueError(f"{what} must be positive; got {value}")


def _rate_limit(t: np.ndarray, raw: np.ndarray, rate: float, start: float) -> np.ndarray:
    """Pass ``raw`` (sampled at ``t``) through a rate limiter of slope ``rate`` per second."""
    out = np.empty_like(raw)
    y = start
    prev_t = t[0]
    for i, (ti, target) in enumerate(zip(t, raw, strict=True)):
        max_step = rate * (ti - prev_t)
        y += min(max(target - y, -max_step), max_step)
        out[i] = y
        prev_t = ti
    return out


@dataclass(frozen=True)
class SquareWave:
    """A square wave ``+-amplitude`` about ``offset``, optionally rate limited.

    The rotary workbooks build their setpoint from three blocks: a square wave of
    amplitude 1, a rate limiter, then the amplitude gain (seed 003 gives the limiter's
    slew, 100 per second on the unit wave, so 3000 deg/s at +-30 deg).  ``slew_per_s``
    is that slew, on the unit wave; ``rate_limit_per_s`` is the same limit stated on
    the output instead (units per second).  Give at most one of them.

    Parameters
    ----------
    amplitude : float
        Half the peak-to-peak value (rad for an angle setpoint).
    frequency_Hz : float
        Frequency of the wave; each level lasts half a period.
    rate_limit_per_s : float or None
        Largest slope of the output (units per second), like a rate-limiter
        block after the generator; ``None`` for sharp edges.
    offset : float
        Centre value.
    start_high : bool
        Whether the wave starts at ``offset + amplitude``.
    initial_value : float
        Value the rate limiter starts from (the plant's rest position).
    slew_per_s : float or None
        Slew of a rate limiter acting on the unit (+-1) wave before the amplitude
        gain, per second; the output then slews at ``slew_per_s * |amplitude|``.

    Examples
    --------
    >>> import numpy as np
    >>> w = SquareWave(amplitude=np.radians(30), frequency_Hz=0.33)
    >>> [round(s.time_s, 4) for s in w.steps(4.0)]
    [0.0, 1.5152, 3.0303]
    >>> wb = SquareWave(amplitude=np.radians(30), frequency_Hz=0.33, slew_per_s=100.0)
    >>> round(float(np.degrees(wb.output_rate_per_s)), 6)  # deg/s
    3000.0
    """

    amplitude: float
    frequency_Hz: float
    rate_limit_per_s: float | None = None
    offset: float = 0.0
    start_high: bool = True
    initial_value: float = 0.0
    slew_per_s: float | None = None

    def __post_init__(self) -> None:
        _require_positive(self.frequency_Hz, "square wave frequency")
        if self.rate_limit_per_s is not None:
            _require_positive(self.rate_limit_per_s, "rate limit")
        if self.slew_per_s is not None:
            if not self.slew_per_s > 0:
                raise ValueError(f"slew must be positive (per second, on the unit wave); got "
                                 f"{self.slew_per_s}")
            if self.rate_limit_per_s is not None:
                raise ValueError("give either slew_per_s (on the unit wave) or "
                                 "rate_limit_per_s (on the output), not both")
            if self.amplitude == 0:
                raise ValueError("a slew on the unit wave needs a non-zero amplitude")

    @property
    def output_rate_per_s(self) -> float | None:
        """Largest slope of the output (units per second), ``None`` for sharp edges."""
        if self.slew_per_s is not None:
            return self.slew_per_s * abs(self.amplitude)
        return self.rate_limit_per_s

    def describe(self) -> dict:
        """The setpoint's settings, for results: amplitude, frequency, slew and output rate."""
        return {"shape": "square wave", "amplitude": self.amplitude,
                "frequency_Hz": self.frequency_Hz, "offset": self.offset,
                "slew_per_s_on_unit_wave": self.slew_per_s,
                "rate_limit_per_s": self.rate_limit_per_s,
                "output_rate_per_s": self.output_rate_per_s,
                "start_high": self.start_high, "initial_value": self.initial_value}

    @property
    def half_period_s(self) -> float:
        """Duration of one level."""
        return 0.5 / self.frequency_Hz

    def raw(self, t) -> np.ndarray:
        """The square wave before the rate limiter."""
        t = np.asarray(t, dtype=float)
        k = np.floor(t / self.half_period_s + 1e-9).astype(int)
        high = (k % 2 == 0) == self.start_high
        return self.offset + np.where(high, self.amplitude, -self.amplitude)

    def __call__(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        raw = self.raw(t)
        if self.slew_per_s is not None:
            # the workbook's order: unit wave -> rate limiter -> amplitude gain
            unit = (raw - self.offset) / self.amplitude
            start = (self.initial_value - self.offset) / self.amplitude
            return self.offset + self.amplitude * _rate_limit(t, unit, self.slew_per_s, start)
        if self.rate_limit_per_s is None:
            return raw
        return _rate_limit(t, raw, self.rate_limit_per_s, self.initial_value)

    def steps(self, duration_s: float) -> list[Step]:
        """The steps that begin before ``duration_s``, the first from ``initial_value``."""
        out = []
        level = self.initial_value
        k = 0
        while k * self.half_period_s < duration_s - 1e-12:
            t0 = k * self.half_period_s
            new = float(self.raw(t0 + 1e-9)[()])
            out.append(Step(t0, level, new))
            level = new
            k += 1
        return out


@dataclass(frozen=True)
class StepInput:
    """A step from 0 to ``amplitude`` at ``start_s``."""

    amplitude: float
    start_s: float = 0.0

    def __call__(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.where(t >= self.start_s, self.amplitude, 0.0)

    def steps(self, duration_s: float) -> list[Step]:
        """The single step (if it begins before ``duration_s``)."""
        return [Step(self.start_s, 0.0, self.amplitude)] if self.start_s < duration_s else []


@dataclass(frozen=True)
class Pulse:
    """A rectangular pulse of ``amplitude`` from ``start_s`` lasting ``width_s``."""

    amplitude: float
    start_s: float = 0.0
    width_s: float = 0.1

    def __post_init__(self) -> None:
        _require_positive(self.width_s, "pulse width")

    def __call__(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        on = (t >= self.start_s) & (t < self.start_s + self.width_s)
        return np.where(on, self.amplitude, 0.0)

    def steps(self, duration_s: float) -> list[Step]:
        """The rising and the falling edge."""
        edges = [Step(self.start_s, 0.0, self.amplitude),
                 Step(self.start_s + self.width_s, self.amplitude, 0.0)]
        return [s for s in edges if s.time_s < duration_s]


@dataclass(frozen=True)
class Chirp:
    """A sine whose frequency rises linearly from ``start_Hz`` to ``stop_Hz``.

    ``y(t) = offset + amplitude * sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T)))`` for
    ``0 <= t < T`` (the instantaneous frequency is ``f0 + (f1 - f0) t / T``), and
    ``offset`` outside.  Used as a sine sweep of the servo angle or of the voltage.

    Examples
    --------
    >>> c = Chirp(amplitude=1.0, start_Hz=1.0, stop_Hz=5.0, duration_s=15.0)
    >>> round(c.frequency_at(7.5), 6)
    3.0
    """

    amplitude: float
    start_Hz: float
    stop_Hz: float
    duration_s: float
    offset: float = 0.0
    start_s: float = 0.0

    def __post_init__(self) -> None:
        _require_positive(self.duration_s, "chirp duration")
        if self.start_Hz < 0 or self.stop_Hz < 0:
            raise ValueError(f"chirp frequencies must be zero or positive; got {self.start_Hz} "
                             f"and {self.stop_Hz}")

    def frequency_at(self, t: float) -> float:
        """Instantaneous frequency (Hz) at time ``t``."""
        tau = min(max(t - self.start_s, 0.0), self.duration_s)
        return self.start_Hz + (self.stop_Hz - self.start_Hz) * tau / self.duration_s

    def __call__(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tau = t - self.start_s
        rate = (self.stop_Hz - self.start_Hz) / self.duration_s
        phase = 2.0 * np.pi * (self.start_Hz * tau + 0.5 * rate * tau**2)
        on = (tau >= 0) & (tau < self.duration_s)
        return self.offset + np.where(on, self.amplitude * np.sin(phase), 0.0)


def workbook_square_wave(amplitude: float, *, frequency_Hz: float = 0.33,
                         slew_per_s: float | None = 100.0,
                         rate_limit_per_s: float | None = None) -> SquareWave:
    """The rotary workbooks' setpoint: a unit square wave, a rate limiter, the amplitude gain.

    Defaults from workbooks 000 sec. 3.4.1 and 001 sec. 3.4.2 (0.33 Hz, amplitude 1) and
    seed 003 part C (the rate limiter's rising and falling slew, 100 and -100 per second).
    ``slew_per_s=None`` gives the plain square wave; a ``rate_limit_per_s`` (on the output)
    replaces the slew.

    Examples
    --------
    >>> import numpy as np
    >>> w = workbook_square_wave(np.radians(20))
    >>> t = np.arange(0, 0.02, 1e-3)
    >>> round(float(np.degrees(w(t)[5])), 6)  # 5 ms at 2000 deg/s
    10.0
    """
    if rate_limit_per_s is not None:
        return SquareWave(amplitude=amplitude, frequency_Hz=frequency_Hz,
                          rate_limit_per_s=rate_limit_per_s)
    return SquareWave(amplitude=amplitude, frequency_Hz=frequency_Hz, slew_per_s=slew_per_s)


def measured_slew_per_s(time, values) -> float:
    """Largest ``|dv/dt|`` between consecutive samples of a recorded signal (units/s).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0, 0.1, 1e-3)
    >>> measured_slew_per_s(t, np.minimum(50.0 * t, 1.0))
    50.0
    """
    t = np.asarray(time, dtype=float)
    v = np.asarray(values, dtype=float)
    if t.shape != v.shape or t.size < 2:
        raise ValueError("need a time and a signal of the same length, at least two samples")
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise ValueError("time must increase strictly")
    return float(np.round(np.max(np.abs(np.diff(v)) / dt), 9))


def sample_times(duration_s: float, sample_time_s: float) -> np.ndarray:
    """Sample instants ``0, dt, 2 dt, ...`` strictly before ``duration_s``."""
    n = int(round(duration_s / sample_time_s))
    return np.arange(n) * sample_time_s
