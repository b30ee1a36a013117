"""The HTML report of a robustness study: pass fractions, worst cases, histograms."""

from __future__ import annotations

import json
import os
from pathlib import Path

from flexlab.plotting.robustness import spec_histogram_png
from flexlab.report.html import Report
from flexlab.robustness import RobustnessResult


def robustness_report(result: RobustnessResult) -> Report:
    """The report of ``result`` (headings, tables, one histogram per specification)."""
    d = result.to_dict()
    r = Report(f"Robustness of the {result.lab} design over {result.runs} twin units")
    dist = d["distributions"]
    where = dist if isinstance(dist, str) else "drawn from the given distributions"
    r.paragraph(f"Twin seeds {d['twin_seeds'][0]} to {d['twin_seeds'][1]} (each the unit "
                f"'flexlab run {result.lab} --seed N' meets), {d['feedback']} feedback with "
                f"K = [{', '.join(f'{k:.4g}' for k in result.gain)}] ({result.design}); "
                f"parameters: {where}. "
                f"Ran on {result.scheduler} in {result.elapsed_s:.2f} s.")
    r.heading("Specifications")
    rows = [[s["label"], f"<= {s['limit']:g} {s['unit']}", 100 * s["pass_fraction"],
             s["median"], s["p95"], s["worst"], s["worst_twin_seed"]]
            for s in d["specs"].values()]
    rows.append(["every specification", "", 100 * d["all_specs_pass_fraction"], "", "", "", ""])
    r.table(["specification", "limit", "units passing (%)", "median", "95th percentile",
             "worst", "worst unit (seed)"], rows, caption="Fraction of units passing each "
            "specification (a run stopped by a safety limit fails every one)")
    if d["distributions"] != "the twin's own parameter draws":
        r.table(["parameter", "distribution"],
                [[k, json.dumps(v)] for k, v in d["distributions"].items()],
                caption="Distributions of the true parameters")
    r.heading("Worst cases")
    specs = result.specs
    r.table(["twin seed", *[f"{s.key.replace('_', ' ')} ({s.unit})" for s in specs],
             "largest value / limit", "failed"],
            [[w["twin_seed"], *[w[s.metric] for s in specs], w["worst_ratio_to_limit"],
              ", ".join(w["failed"]) or "none"] for w in d["worst_cases"]],
            caption="The units furthest beyond (or nearest to) a limit")
    r.heading("Distributions of the results")
    for s in specs:
        png = spec_histogram_png(result.values[s.metric], limit=s.limit, label=s.label,
                                 unit=s.unit)
        r.figure(png, caption=f"{s.label} over the {result.runs} units; dashed: the limit",
                 alt=f"histogram of {s.metric}")
    return r


def write_robustness_report(result: RobustnessResult, path: str | os.PathLike) -> Path:
    """Write the HTML report to ``path`` (a file; its folder is created)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(robustness_report(result).to_html(), encoding="utf-8")
    os.replace(tmp, p)
    return p
