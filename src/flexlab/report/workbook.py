"""The shape of a workbook's report, shared by the three labs.

The workbooks' report templates (000 and 001 sec. 5, lab 004's report pages) ask for
the same parts in each experiment: procedure, results ("do not interpret"), analysis
(the questions, answered with this run's numbers), and conclusions.  This module has
the pieces that look the same in every lab: numbered procedure steps, questions with
their answers, the specification list, and the conclusions table that says by how much
a specification is met or missed.

Examples
--------
>>> from flexlab.report.html import Report
>>> rep = Report("Demo")
>>> rep.heading("Procedure")
>>> steps(rep, ["Hold the servo.", "Bend the link and let go."])
>>> "<ol class=\\"steps\\">" in rep.to_html()
True
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

from flexlab.report.html import Report, pass_fail
from flexlab.report.text import as_number, table_value

__all__ = ["answer", "conclusions", "conclusions_table", "described", "margin_text",
           "missed_paragraphs", "objectives", "question", "shortfalls", "specifications_list",
           "steps"]


def steps(rep: Report, items: Sequence[str], *, raw: bool = False) -> None:
    """A numbered list of procedure steps (escaped unless ``raw``)."""
    body = "".join(f"<li>{item if raw else html.escape(item)}</li>" for item in items)
    rep.raw_html(f'<ol class="steps">{body}</ol>')


def objectives(rep: Report, intro: str, items: Sequence[str]) -> None:
    """The objectives: a sentence and a bulleted list."""
    rep.paragraph(intro)
    rep.raw_html("<ul>" + "".join(f"<li>{html.escape(i)}</li>" for i in items) + "</ul>")


def question(rep: Report, label: str, text: str) -> None:
    """A question of the workbook, as it asks it (in our words)."""
    rep.raw_html(f'<p class="question"><b>{html.escape(label)}</b> {html.escape(text)}</p>')


def answer(rep: Report, text: str, *, raw: bool = False, truth: bool = False) -> None:
    """The answer to the question before it, from this run's numbers."""
    rep.paragraph(text, css_class="answer", raw=raw, truth=truth)


def specifications_list(rep: Report, specs: Mapping[str, Any], *, intro: str) -> None:
    """The specifications of a stage (results.json's ``specs``) as a list."""
    items = [f"{v['label']}: ≤ {v['limit']:g} {v['unit']}" for v in specs.values()]
    rep.paragraph(intro)
    rep.raw_html("<ul>" + "".join(f"<li>{html.escape(i)}</li>" for i in items) + "</ul>")


def margin_text(spec: Mapping[str, Any]) -> str:
    """How far a value is inside or beyond its limit: ``"0.083 s to spare (17 %)"``.

    Examples
    --------
    >>> margin_text({"limit": 0.5, "value": 0.6, "unit": "s", "pass": False})
    'over by 0.1 s (20 %)'
    >>> margin_text({"limit": 10.0, "value": "inf", "unit": "V", "pass": False})
    'not measured'
    """
    limit, value = float(spec["limit"]), as_number(spec["value"])
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        return "not measured"
    diff = limit - abs(value)
    pct = f" ({100 * abs(diff) / limit:.0f} %)" if limit > 0 else ""
    amount = f"{abs(diff):.3g} {spec['unit']}".strip()
    return f"{amount} to spare{pct}" if spec["pass"] else f"over by {amount}{pct}"


def conclusions_table(rep: Report, results: Mapping[str, Any], stages: Mapping[str, str], *,
                      caption: str) -> int | None:
    """Every specification of every stage: limit, value, verdict, and by how much.

    The caption starts with "Specification checks" (the tests find the table by it).
    """
    rows = []
    for name, title in stages.items():
        if name not in results:
            continue
        for key, v in results[name]["specs"].items():
            v = described(key, v)
            rows.append([title, v["label"], f"≤ {v['limit']:g} {v['unit']}",
                         table_value(v["value"]), pass_fail(v["pass"]), margin_text(v)])
    return rep.table(["experiment", "specification", "limit", "value", "verdict",
                      "margin"], rows, caption=f"Specification checks ({caption})",
                     raw_cells=True)


#: Label and unit of a specification recorded by its metric's name only.
_METRIC_NAMES = {"settling_time_s": ("Settling time", "s"),
                 "overshoot_percent": ("Percent overshoot", "%"),
                 "max_abs_deflection_deg": ("Maximum deflection", "deg"),
                 "max_abs_voltage_V": ("Maximum motor voltage", "V")}


def described(key: str, spec: Mapping[str, Any]) -> dict[str, Any]:
    """``spec`` with a label and a unit (from its metric's name when it has none).

    Examples
    --------
    >>> described("max_abs_voltage_V", {"limit": 10, "value": 3.0, "pass": True})["unit"]
    'V'
    """
    label, unit = _METRIC_NAMES.get(key, (key.replace("_", " "), ""))
    return {"label": label, "unit": unit, **spec}


def shortfalls(results: Mapping[str, Any], stages: Mapping[str, str]
               ) -> list[tuple[str, str, str]]:
    """``(stage, stage title, "specification over by ...")`` for each failed specification."""
    out = []
    for name, title in stages.items():
        for key, v in results.get(name, {}).get("specs", {}).items():
            v = described(key, v)
            if not v["pass"]:
                out.append((name, title, f"{v['label'].lower()} {margin_text(v)}"))
    return out


def missed_paragraphs(rep: Report, results: Mapping[str, Any], stages: Mapping[str, str],
                      why: Mapping[str, str], *, all_met: str) -> None:
    """One paragraph per stage that misses a specification: by how much, and why
    (``why[stage]``); ``all_met`` when none does."""
    by_stage: dict[str, list[str]] = {}
    titles = {}
    for name, title, text in shortfalls(results, stages):
        by_stage.setdefault(name, []).append(text)
        titles[name] = title
    if not by_stage:
        rep.paragraph(all_met)
    for name, texts in by_stage.items():
        rep.paragraph(f"{titles[name]}: {'; '.join(texts)}. Why: "
                      f"{why.get(name, 'see its figure')}.")


def conclusions(rep: Report, results: Mapping[str, Any], stages: Mapping[str, str],
                why: Mapping[str, str], *, caption: str, all_met: str) -> None:
    """The report's conclusions: every specification's verdict (:func:`conclusions_table`)
    and a paragraph for each stage that misses one (:func:`missed_paragraphs`)."""
    rep.heading("Conclusions")
    conclusions_table(rep, results, stages, caption=caption)
    missed_paragraphs(rep, results, stages, why, all_met=all_met)
