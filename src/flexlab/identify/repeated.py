"""Free-oscillation identification averaged over several records (lab 003, Part 1).

The lab perturbs the link three times (at the tip, around the middle, near the
base), measures the log decrement ``delta`` and the period ``T_osc`` of each record,
averages the two, and only then computes ``zeta = 1/sqrt(1 + (2 pi/delta)^2)``,
``omega_d = 2 pi / T_osc``, ``omega_n = omega_d / sqrt(1 - zeta^2)``,
``Ks = Jl omega_n^2`` and ``Bl = 2 zeta omega_n Jl`` (its table B.1).  Each record is
identified with :func:`flexlab.identify.free_oscillation.identify_free_oscillation`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.display import frame, short_repr
from flexlab.errors import DataError
from flexlab.identify.free_oscillation import (
    FreeOscillationResult,
    _result,
    identify_free_oscillation,
)

__all__ = ["RepeatedFreeOscillation", "average_free_oscillations", "identify_repeated"]


@dataclass(frozen=True, eq=False)
class RepeatedFreeOscillation:
    """Per-record identifications and the identification from their averages.

    Attributes
    ----------
    records : tuple of FreeOscillationResult
        One per record, in the order given.
    labels : tuple of str
        A name per record (e.g. the perturbation location).
    log_decrement, period_s : float
        The averages of the records' ``delta`` and ``T_osc``.
    average : FreeOscillationResult
        ``zeta, omega_d, omega_n, Ks, Bl`` computed from the averages
        (``method="average of N records"``; its peaks are empty).
    """

    records: tuple[FreeOscillationResult, ...]
    labels: tuple[str, ...]
    log_decrement: float
    period_s: float
    average: FreeOscillationResult

    def __repr__(self) -> str:
        a = self.average
        return short_repr(self, labels=self.labels, log_decrement=self.log_decrement,
                          period_s=self.period_s, damping_ratio=a.damping_ratio,
                          natural_frequency_rad_s=a.natural_frequency_rad_s,
                          stiffness=a.stiffness)

    def to_frame(self):
        """:meth:`table` as a ``pandas.DataFrame`` indexed by ``label``."""
        rows = self.table()
        return frame({k: [r[k] for r in rows] for k in rows[0]}, index="label")

    def table(self) -> list[dict[str, Any]]:
        """Rows of table B.1: one dict per record, then the average."""
        rows = []
        for label, r in zip(self.labels, self.records, strict=True):
            rows.append(_row(label, r, len(r.peak_times_s)))
        rows.append(_row("average", self.average, None))
        return rows

    def to_dict(self, kind: str | None = None) -> dict[str, Any]:
        """Plain description: every record, the averages and what follows from them."""
        return {"records": [{"label": lab, **r.to_dict(kind=kind)}
                            for lab, r in zip(self.labels, self.records, strict=True)],
                "average_log_decrement": self.log_decrement,
                "average_period_s": self.period_s,
                "average": self.average.to_dict(kind=kind),
                "rule": "delta and T_osc averaged over the records, then zeta, omega_d, "
                        "omega_n, Ks = J omega_n^2 and B = 2 zeta omega_n J from the averages"}


def _row(label: str, r: FreeOscillationResult, n_peaks: int | None) -> dict[str, Any]:
    return {"label": label, "n_peaks": n_peaks, "n_periods": r.n_periods if n_peaks else None,
            "first_peak": float(r.peak_values[0] - r.offset) if n_peaks else None,
            "last_peak": float(r.peak_values[-1] - r.offset) if n_peaks else None,
            "log_decrement": r.log_decrement, "period_s": r.period_s,
            "damping_ratio": r.damping_ratio, "damped_frequency_rad_s": r.damped_frequency_rad_s,
            "natural_frequency_rad_s": r.natural_frequency_rad_s, "stiffness": r.stiffness,
            "damping": r.damping}


def average_free_oscillations(results: Sequence[FreeOscillationResult], *,
                              labels: Sequence[str] | None = None) -> RepeatedFreeOscillation:
    """Average ``delta`` and ``T_osc`` over identified records and identify from the means.

    Parameters
    ----------
    results : sequence of FreeOscillationResult
        At least one, all with the same inertia and kind.
    labels : sequence of str, optional
        Names of the records (default "record 1", "record 2", ...).

    Raises
    ------
    DataError
        No records, a label count that does not match, the same record twice (equal
        peaks), or records with different inertias or kinds (they cannot be averaged
        into one stiffness).

    Examples
    --------
    >>> from flexlab.identify.free_oscillation import identify_two_peaks
    >>> a = identify_two_peaks(2.0, 1.8, 0.36, mass_or_inertia=3.8e-3, kind="rotary")
    >>> b = identify_two_peaks(2.0, 1.7, 0.34, mass_or_inertia=3.8e-3, kind="rotary")
    >>> round(average_free_oscillations([a, b]).period_s, 3)
    0.35
    """
    results = tuple(results)
    if not results:
        raise DataError("no free-oscillation records to average; give at least one")
    labels = tuple(labels) if labels is not None else tuple(
        f"record {i}" for i in range(1, len(results) + 1))
    if len(labels) != len(results):
        raise DataError(f"{len(labels)} labels for {len(results)} records")
    inertia, kind = results[0].inertia, results[0].kind
    for lab, r in zip(labels, results, strict=True):
        if not np.isclose(r.inertia, inertia, rtol=1e-12) or r.kind != kind:
            raise DataError(f"record {lab!r} was identified with inertia {r.inertia:g} "
                            f"({r.kind}), the first with {inertia:g} ({kind}); identify every "
                            "record with the same inertia before averaging")
    for i, a in enumerate(results):
        for j in range(i):
            b = results[j]
            same = np.array_equal(a.peak_times_s, b.peak_times_s) and \
                np.array_equal(a.peak_values, b.peak_values)
            if a.method != "two-peaks" and a.peak_times_s.size and same:
                raise DataError(f"records {labels[j]!r} and {labels[i]!r} have the same peaks: "
                                "one measurement given twice would count twice in the "
                                "average; give each record once")
    delta = float(np.mean([r.log_decrement for r in results]))
    period = float(np.mean([r.period_s for r in results]))
    n_periods = float(np.mean([float(r.n_periods) for r in results]))
    avg = _result(delta, period, inertia, n_periods, [], [], 0.0,
                  f"average of {len(results)} records", kind, results[0].polarity)
    return RepeatedFreeOscillation(results, labels, delta, period, avg)


def identify_repeated(records: Sequence[tuple[Any, Any]], *, inertia: float,
                      labels: Sequence[str] | None = None,
                      **options: Any) -> RepeatedFreeOscillation:
    """Identify every ``(time, signal)`` record, then average (see the module doc).

    Parameters
    ----------
    records : sequence of (time, signal)
        The free-oscillation records.
    inertia : float
        Moment of inertia (kg m^2) or mass (kg), as in ``identify_free_oscillation``.
    labels : sequence of str, optional
        Names of the records.
    **options
        Passed to ``identify_free_oscillation`` (``n_peaks``, ``kind``, ``name``, ...).

    Raises
    ------
    DataError
        A record without a usable oscillation; the message names the record.
    """
    records = list(records)
    labels = tuple(labels) if labels is not None else tuple(
        f"record {i}" for i in range(1, len(records) + 1))
    if len(labels) != len(records):
        raise DataError(f"{len(labels)} labels for {len(records)} records")
    for i, (t, y) in enumerate(records):
        for j in range(i):
            t0, y0 = records[j]
            if np.array_equal(np.asarray(t0), np.asarray(t)) and \
                    np.array_equal(np.asarray(y0), np.asarray(y)):
                raise DataError(f"records {labels[j]!r} and {labels[i]!r} hold the same "
                                "samples: one measurement given twice would count twice in "
                                "the average; give each record once")
    out = []
    for lab, (t, y) in zip(labels, records, strict=True):
        try:
            out.append(identify_free_oscillation(t, y, inertia=inertia, **options))
        except DataError as exc:
            raise DataError(f"{lab}: {exc}") from None
    return average_free_oscillations(out, labels=labels)
