"""The HTML report of a robustness study: pass fractions, worst cases, histograms."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from flexlab.plotting.robustness import spec_histogram_png
from flexlab.report.html import Report
from flexlab.robustness import RobustnessResult


def _title(result: RobustnessResult) -> tuple[str, str]:
    """Title (lab, design, runs, seeds) and subtitle (the gain and where it comes from)."""
    from flexlab.labs.registry import get_lab

    d = result.to_dict()
    first, last = d["twin_seeds"]
    title = (f"Robustness of a {get_lab(result.lab).title} design over {result.runs} twin "
             f"units (seeds {first} to {last}), {d['feedback']} feedback")
    gain = f"K = [{', '.join(f'{k:.4g}' for k in result.gain)}]"
    if result.integral_gain:
        gain += f", Ki = {result.integral_gain:.4g}"
    return title, f"{gain}; {result.design}"


def robustness_report(result: RobustnessResult) -> Report:
    """The report of ``result`` (headings, tables, one histogram per specification).

    Examples
    --------
    >>> from flexlab.robustness import run_robustness
    >>> study = run_robustness("rotary-flexible-joint", runs=2, seed=4,
    ...                        gain=(27.5, -12.5, 2.69, 1.73))
    >>> html = robustness_report(study).to_html()
    >>> "2 twin units (seeds 4 to 5)" in html, html.count("<figure ")
    (True, 4)
    """
    d = result.to_dict()
    title, subtitle = _title(result)
    r = Report(title, subtitle=subtitle)
    dist = d["distributions"]
    where = dist if isinstance(dist, str) else "drawn from the given distributions (Table 3)"
    r.paragraph(f"Each unit is a twin the lab's twin could be: twin seed N is the unit "
                f"'flexlab run {result.lab} --seed N' meets; its true parameters are "
                f"{where}. Each ran the lab's tracking experiment with the gain above, and "
                "passes a specification when the value measured on its recorded data is "
                "within the limit; a run stopped by a safety limit fails every specification. "
                f"{d['stopped_runs']} of {result.runs} runs were stopped. Ran on "
                f"{result.scheduler} in {result.elapsed_s:.2f} s.")
    r.heading("Specifications")
    rows = [[s["label"], f"≤ {s['limit']:g} {s['unit']}", round(100 * s["pass_fraction"], 2),
             s["median"], s["p95"], s["worst"], s["worst_twin_seed"]]
            for s in d["specs"].values()]
    rows.append(["every specification", "", round(100 * d["all_specs_pass_fraction"], 2),
                 "", "", "", ""])
    r.table(["specification", "limit", "units passing (%)", "median", "95th percentile",
             "worst", "worst unit (twin seed)"], rows,
            caption=f"Fraction of the {result.runs} units passing each specification, and "
                    "the spread of the values (in the limit's unit)")
    specs = result.specs
    r.heading("Worst cases")
    r.table(["twin seed", *[f"{s.key.replace('_', ' ')} ({s.unit})" for s in specs],
             "largest value / limit", "failed"],
            [[w["twin_seed"], *[w[s.metric] for s in specs], w["worst_ratio_to_limit"],
              (", ".join(w["failed"]) or "none") + (" (stopped)" if w["stopped"] else "")]
             for w in d["worst_cases"]],
            caption="The units furthest beyond (or nearest to) a limit; 'flexlab run "
                    f"{result.lab} --seed N' runs the whole lab on one of them")
    if not isinstance(dist, str):
        r.table(["parameter", "distribution"],
                [[k, json.dumps(v)] for k, v in dist.items()],
                caption="Distributions of the true parameters")
    r.heading("Distributions of the results")
    stopped = int(np.sum(result.stopped_at >= 0))
    for s in specs:
        png = spec_histogram_png(result.values[s.metric], limit=s.limit, label=s.label,
                                 unit=s.unit, stopped=stopped)
        beyond = int(np.sum(~(result.values[s.metric] <= s.limit)))
        red = f"; red: units beyond it ({beyond} of {result.runs})" if beyond else ""
        r.figure(png, caption=f"{s.label} over the {result.runs} units; dashed: the limit "
                 f"{s.limit:g} {s.unit}{red}",
                 alt=f"histogram of {s.metric} with the limit {s.limit:g} {s.unit}")
    return r


def write_robustness_report(result: RobustnessResult, path: str | os.PathLike) -> Path:
    """Write the HTML report to ``path`` (a file; its folder is created)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(robustness_report(result).to_html(), encoding="utf-8")
    os.replace(tmp, p)
    return p
