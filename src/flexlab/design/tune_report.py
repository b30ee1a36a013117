"""Text and figures of ``flexlab tune``: the tuning summary and the weight sweep."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flexlab.errors import FlexlabError


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "inf" if np.isinf(v) else f"{v:.4g}"
    return str(v)


def _design_line(r) -> str:
    """The chosen design: its weights, or its dominant pair and poles."""
    d = r.design
    if "Q_diagonal" in d or not d:
        return f"  Q = diag({', '.join(f'{v:.4g}' for v in r.q)}), R = {r.r:g}"
    poles = ", ".join(f"{re:.4g}" if im == 0 else f"{re:.4g} {'+' if im > 0 else '-'} "
                      f"{abs(im):.4g}j" for re, im in d.get("poles", []))
    extra = ", ".join(f"{v:.4g}" for v in d.get("extra_poles", []))
    scale = f" (x{d['extra_scale']:.3g})" if "extra_scale" in d else ""
    return (f"  zeta = {d['zeta']:.4g}, wn = {d['wn_rad_s']:.4g} rad/s, extra poles "
            f"{extra}{scale}: poles {poles}")


def tuning_text(lab: str, result, rig: dict | None, notes=None) -> str:
    """What ``flexlab tune`` prints (``notes``: the problem's ``{spec: why}``)."""
    r = result
    notes = notes or {}
    what = "pole sets" if "poles" in r.design and "Q_diagonal" not in r.design else \
        "weight sets"
    ki = "" if r.integral_gain is None else f", Ki = {r.integral_gain:.5g}"
    lines = [f"{r.family} tuning of {lab}: criterion {r.criterion}, margin "
             f"{100 * r.margin:g} % inside each limit",
             f"  {r.rule}",
             f"  evaluated {r.evaluated} {what} ({r.simulated_runs} simulated runs, "
             f"{r.kernel} kernel) in {r.elapsed_s:.2f} s",
             _design_line(r),
             f"  K = [{', '.join(f'{v:.5g}' for v in r.K)}]{ki}  ({r.control_law})",
             "  in simulation (design model):"]
    for s in r.specs.values():
        verdict = "pass" if s["pass_with_margin"] else "FAIL"
        lines.append(f"    {s['label']:32s} {_fmt(s['value']):>8s} {s['unit']:3s} "
                     f"(limit {s['limit']:g}, target {s['target']:.4g}) {verdict}")
    wc = r.worst_case
    if wc:
        lines.append(f"  worst case over {', '.join(wc['plants'])}: margin "
                     f"{wc['worst_margin']:.3f} ({wc['worst_plant']})")
    if r.blocking:
        b = r.blocking
        lines.append(f"  cannot meet the specifications with a {100 * r.margin:g} % margin: "
                     f"{b['label']} blocks: best {_fmt(b['value'])} {b['unit']} against the "
                     f"target {b['target']:.4g} {b['unit']} "
                     f"({b['excess_percent_of_target']:.1f} % over)")
        offs = [a for a in b.get("trade_offs", []) if a["best_value"] > a["target"]]
        if offs:
            lines.append(f"    {b['candidates_meeting_it']} candidates meet it with the margin; "
                         "among them the best:")
        for a in offs:
            also = f" (also failing {', '.join(a['also_failing'])})" if a["also_failing"] \
                else ""
            lines.append(f"      {a['label']} {_fmt(a['best_value'])} {a['unit']} against the "
                         f"target {a['target']:.4g}{also}")
        if b.get("at_search_bounds"):
            lines.append(f"    at the edge of the search: {', '.join(b['at_search_bounds'])}")
        if b.get("note"):
            lines.append(f"    why: {b['note']}")
    if rig:
        verdict = ", ".join(f"{k} {'pass' if v['pass'] else 'FAIL'}" for k, v in
                            rig["specs"].items())
        vals = ", ".join(f"{k} {_fmt(v['value'])} {v['unit']}" for k, v in rig["specs"].items())
        lines.append(f"  on the rig ({rig['kind']}, seed {rig['seed']}, full-state feedback): "
                     f"{vals} [{verdict}]")
        if rig.get("stop_reason"):
            lines.append(f"    {rig['stop_reason']}")
        for k, v in rig["specs"].items():
            if not v["pass"] and k in notes and not (r.blocking and r.blocking["spec"] == k):
                lines.append(f"    {k} on the rig: {notes[k]}")
    return "\n".join(lines)


def sweep_text(lab: str, weight: str, rows: Sequence[dict], specs) -> str:
    """The sweep as a table."""
    n = len(rows[0]["K"]) if rows else 4
    ki = bool(rows) and "Ki" in rows[0]
    head = [weight, *[f"K{i + 1}" for i in range(n)], *(["Ki"] if ki else []),
            *[s.key for s in specs], "all"]
    table = []
    for row in rows:
        cells = [f"{row[weight]:.4g}", *[f"{k:.4g}" for k in row["K"]],
                 *([f"{row['Ki']:.4g}"] if ki else [])]
        for s in specs:
            cells.append(f"{_fmt(row[s.metric])}{'' if row[f'{s.key}_pass'] else '*'}")
        cells.append("pass" if row["all_pass"] else "FAIL")
        table.append(cells)
    widths = [max(len(h), *(len(c[i]) for c in table)) for i, h in enumerate(head)]
    units = ", ".join(f"{s.key} in {s.unit} (limit {s.limit:g})" for s in specs)
    other = "weights" if "q" in (rows[0] if rows else {"q": 0}) else "parameters"
    out = [f"{lab}: gains and simulated metrics versus {weight} (other {other} fixed); {units}; "
           "* marks a failed specification",
           "  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True))]
    out += ["  ".join(c.rjust(w) for c, w in zip(cells, widths, strict=True)) for cells in table]
    return "\n".join(out)


def sweep_plot(path, lab: str, weight: str, rows: Sequence[dict], specs, *,
               gain_labels: Sequence[str] = (), family: str = "LQR", log_x: bool = True
               ) -> Path:
    """Gains and metrics (as fractions of their limits) versus the swept parameter.

    The format follows the file's extension (``.png``, ``.svg``, ``.pdf``);
    ``gain_labels`` name the gains (default: the rotary link's four), ``family`` titles
    the figure and ``log_x`` sets the swept axis's scale.
    """
    from matplotlib.figure import Figure

    path = Path(path)
    if path.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise FlexlabError(f"--plot writes .png, .svg or .pdf; got {str(path)!r}")
    if not path.parent.exists():
        raise FlexlabError(f"the folder of --plot {str(path)!r} does not exist")
    x = np.array([r[weight] for r in rows])
    K = np.array([r["K"] for r in rows])
    names = tuple(gain_labels) or ("K1 (theta, V/rad)", "K2 (alpha, V/rad)",
                                   "K3 (theta_dot, V*s/rad)", "K4 (alpha_dot, V*s/rad)")
    if rows and "Ki" in rows[0]:
        K = np.column_stack([K, [r["Ki"] for r in rows]])
        names = (*names[:K.shape[1] - 1], "Ki")
    fig = Figure(figsize=(7.5, 8))
    a1, a2 = fig.subplots(2, 1, sharex=True)
    scale = "log" if log_x else "linear"
    other = "weights" if rows and "q" in rows[0] else "parameters"
    for i in range(K.shape[1]):
        a1.plot(x, K[:, i], marker="o", ms=3, label=names[i] if i < len(names) else f"K{i + 1}")
    a1.set_xscale(scale)
    a1.set_ylabel("gain")
    a1.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=8)
    a1.set_title(f"{lab}: {family} gains and simulated metrics versus {weight}")
    for s in specs:
        y = np.array([r[s.metric] for r in rows], dtype=float) / s.limit
        a2.plot(x, np.where(np.isfinite(y), y, np.nan), marker="o", ms=3,
                label=f"{s.label} / {s.limit:g} {s.unit}")
    a2.axhline(1.0, color="k", lw=1, ls="--", label="limit")
    ratios = [r[s.metric] / s.limit for r in rows for s in specs]
    top = max((v for v in ratios if np.isfinite(v)), default=0.0)
    if top > 20:
        a2.set_yscale("symlog", linthresh=1.0)  # linear below the limit, log above it
        a2.set_ylim(0.0, 2.0 * top)
    a2.set_xscale(scale)
    a2.set_xlabel(f"{weight} (other {other} fixed)")
    a2.set_ylabel("metric / limit")
    a2.grid(True, which="both", alpha=0.3)
    a2.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    return path
