"""The studio page: a lab's design loop as one Panel object (browser tab or Jupyter cell).

:class:`StudioPage` draws what a :class:`~flexlab.interactive.session.TuningSession`
computes: a control per knob of the lab's design space (log sliders with typed entry,
the error of a bad entry under its control), the presets, Bryson's rule, the response
of the design model with the specification lines and the setpoint, the band over the
plant's uncertainty, the specification table, the closed-loop poles, runs on the
virtual (or real) rig overlaid, and the tuning log as a CSV download.

Needs the ``studio`` extra (``pip install "flexlab[studio]"``: Panel, which brings Bokeh).
"""

from __future__ import annotations

import io
import math
import threading
import time
from typing import Any

from flexlab.errors import FlexlabError, MissingDependencyError
from flexlab.interactive.session import TuningSession
from flexlab.interactive.view import (
    PLOTS,
    band_columns,
    poles_columns,
    spec_rows,
    spec_segments,
    spec_table_html,
    trace_columns,
)
from flexlab.labs.design_space import Knob

try:
    import panel as pn
    from bokeh.models import ColumnDataSource, Range1d, Span
    from bokeh.plotting import figure
except ImportError as exc:  # pragma: no cover - exercised without the extra
    raise MissingDependencyError(
        'the studio needs Panel: pip install "flexlab[studio]"') from exc

__all__ = ["StudioPage", "studio"]

#: The page's styles, inlined in each HTML object: a stylesheet model per update would make
#: Bokeh recompute the document's models (about 50 ms each on a busy machine).
CSS = """
.spec-table { border-collapse: collapse; font-size: 13px; }
.spec-table th, .spec-table td { border-bottom: 1px solid #ddd; padding: 3px 8px; }
.spec-table td.num { text-align: right; font-variant-numeric: tabular-nums; }
.spec-table td.pass { color: #1a7f37; font-weight: 600; }
.spec-table td.fail { color: #c62828; font-weight: 700; }
.knob-error { color: #c62828; font-size: 12px; }
.status { color: #555; font-size: 12px; }
"""

ERROR_STYLE = "color: #c62828; font-size: 12px;"
STYLE = f"<style>{CSS}</style>"

COLORS = {"sim": "#1f77b4", "band": "#1f77b4", "rig": "#d62728", "setpoint": "#444444",
          "spec": "#e08a00"}


#: Button options Panel renamed (the old names warn, and go in Panel 2.0).
_RENAMED = {"button_type": "color", "button_style": "variant"}


def _widget(cls, text: str, **options):
    """A widget titled ``text`` (``label`` where Panel has it, ``name`` before), its
    button options under the names this Panel knows."""
    for old, new in _RENAMED.items():
        if old in options and new in cls.param:
            options[new] = options.pop(old)
    return cls(**({"label": text} if "label" in cls.param else {"name": text}), **options)


def _fmt(v: float) -> str:
    return f"{v:.4g}"


class KnobControl:
    """A slider (log or linear) with a typed entry and the error of a bad entry below."""

    def __init__(self, knob: Knob, value: float, on_change, *, live: bool) -> None:
        self.knob, self.on_change = knob, on_change
        self._syncing = False
        log = knob.scale == "log"
        lo, hi = (math.log10(knob.low), math.log10(knob.high)) if log else (knob.low, knob.high)
        self.slider = pn.widgets.FloatSlider(
            start=lo, end=hi, step=0.01 if log else (hi - lo) / 500, value=self._pos(value),
            show_value=False, width=150, margin=(12, 4, 0, 8), css_classes=["knob-slider"])
        self.entry = pn.widgets.FloatInput(value=float(value), width=118, margin=(4, 4),
                                           css_classes=["knob-entry"], format="0[.]0000")
        unit = f" [{knob.unit}]" if knob.unit else ""
        self.label = pn.pane.HTML(f"<b>{knob.label}</b>{unit}", margin=(0, 8), width=280)
        self.error = pn.pane.HTML("", css_classes=["knob-error"], margin=(0, 8), width=280)
        self.slider.param.watch(self._slid, "value" if live else "value_throttled")
        self.entry.param.watch(self._typed, "value")
        self.view = pn.Column(self.label, pn.Row(self.slider, self.entry), self.error,
                              margin=(2, 0), css_classes=[f"knob-{knob.name}"])

    def _pos(self, value: float) -> float:
        k = self.knob
        if k.scale == "log":
            return math.log10(min(max(value, k.low), k.high)) if value > 0 else math.log10(k.low)
        return min(max(value, k.low), k.high)

    def _slid(self, event) -> None:
        if self._syncing:
            return
        x = float(event.new)
        value = float(_fmt(10 ** x)) if self.knob.scale == "log" else float(_fmt(x))
        self._syncing = True
        try:
            self.entry.value = value
        finally:
            self._syncing = False
        self.on_change(self.knob.name, value)

    def _typed(self, event) -> None:
        if self._syncing or event.new is None:
            return
        self.set_value(float(event.new), notify=False)
        self.on_change(self.knob.name, float(event.new))

    def set_value(self, value: float, *, notify: bool = False) -> None:
        """Show ``value`` (no callback unless ``notify``)."""
        self._syncing = True
        try:
            self.entry.value = float(value)
            self.slider.value = self._pos(float(value))
        finally:
            self._syncing = False
        if notify:
            self.on_change(self.knob.name, float(value))

    def show_error(self, message: str | None) -> None:
        """The lab's message for a bad entry of this control (``None`` clears it)."""
        self.error.object = (f'<div class="knob-error" data-knob="{self.knob.name}" '
                             f'style="{ERROR_STYLE}">{message}</div>') if message else ""


def _plot(title: str, y_label: str, x_range=None, height: int = 190):
    p = figure(height=height, sizing_mode="stretch_width", title=title, x_axis_label="time (s)",
               y_axis_label=y_label, tools="pan,box_zoom,wheel_zoom,reset,save",
               x_range=x_range or Range1d(0, 1))
    p.toolbar.logo = None
    p.title.text_font_size = "12px"
    return p


class StudioPage(pn.viewable.Viewer):
    """The studio of one lab; display it in Jupyter or serve it (:mod:`.server`).

    Parameters
    ----------
    lab : Lab or str
        A lab with a design space.
    session : TuningSession, optional
        The state to show (default: a new session with ``params`` and ``log_path``).
    params : ParameterSet, optional
        The design model's parameters (default: nominal).
    log_path : path, optional
        Also append every design to this CSV tuning log.
    """

    def __init__(self, lab=None, *, session: TuningSession | None = None, params=None,
                 log_path=None, **kwargs) -> None:
        super().__init__(**kwargs)
        self.session = session or TuningSession(lab, params=params, band=False,
                                                log_path=log_path)
        s = self.session
        self._doc = pn.state.curdoc
        self._generation = 0
        self.last_update_s = 0.0
        self.live = s.current.path != "Python loop"  # a compiled path: redraw while sliding
        self.controls = {k.name: KnobControl(k, s.values[k.name], self._knob_changed,
                                             live=self.live) for k in s.space.knobs}
        self.choices = {c.name: _widget(pn.widgets.Select, c.label, options=list(c.options),
                                                  value=s.values[c.name], width=280,
                                                  css_classes=[f"choice-{c.name}"])
                        for c in s.space.choices}
        for name, w in self.choices.items():
            w.param.watch(lambda e, n=name: self._do(lambda: s.set(**{n: e.new}), n), "value")
        self.status = pn.pane.HTML("", css_classes=["status"],
                                   sizing_mode="stretch_width")
        self.gain = pn.pane.HTML("", sizing_mode="stretch_width")
        self.table = pn.pane.HTML("", sizing_mode="stretch_width")
        self.log_view = pn.pane.HTML("", sizing_mode="stretch_width")
        self._build_plots()
        self.layout = pn.Row(self._sidebar(), self._main(), sizing_mode="stretch_width")
        self._band_note = ""
        self._sync_controls()
        self._show(s.current)
        self._start_band()

    def __panel__(self):
        return self.layout

    # -- building ------------------------------------------------------------------------

    def _build_plots(self) -> None:
        s = self.session
        setup = s.setup
        t_end = setup.duration_s
        x = Range1d(0, t_end)
        self.plots = {
            "position": _plot(f"{setup.position.label} ({setup.position.unit})",
                              setup.position.unit, x),
            "deflection": _plot(f"{setup.deflection.label} ({setup.deflection.unit})",
                                setup.deflection.unit, x),
            "voltage": _plot("motor voltage demand Vm (V)", "V", x)}
        empty = {k: [] for k in ("t", "setpoint", *PLOTS)}
        self.sources = {"sim": ColumnDataSource(dict(empty), name="sim"),
                        "rig": ColumnDataSource(dict(empty), name="rig"),
                        "band": ColumnDataSource({"t": [], **{f"{k}_{e}": [] for k in PLOTS
                                                             for e in ("lo", "hi")}},
                                                 name="band")}
        segments = spec_segments(setup)
        for plot, fig in self.plots.items():
            fig.varea("t", f"{plot}_lo", f"{plot}_hi", source=self.sources["band"],
                      fill_color=COLORS["band"], fill_alpha=0.25, legend_label="band")
            fig.segment("x0", "y0", "x1", "y1", source=ColumnDataSource(
                segments[plot], name=f"spec-{plot}"), line_color=COLORS["spec"],
                line_dash="dashed", line_width=1.2, legend_label="spec")
            if plot == "position":
                fig.line("t", "setpoint", source=self.sources["sim"], line_color=COLORS[
                    "setpoint"], line_dash="dotted", line_width=1.5, legend_label="setpoint")
            fig.line("t", plot, source=self.sources["sim"], line_color=COLORS["sim"],
                     line_width=2, legend_label="simulation")
            fig.line("t", plot, source=self.sources["rig"], line_color=COLORS["rig"],
                     line_width=1.5, alpha=0.8, legend_label="rig")
            legend = fig.legend[0]
            legend.label_text_font_size = "10px"
            legend.click_policy = "hide"
            legend.glyph_width = legend.glyph_height = 14
            legend.spacing = legend.padding = 2
            fig.add_layout(legend, "right")
        self.poles_source = ColumnDataSource({"re": [], "im": []}, name="poles")
        pf = figure(height=230, width=260, title="closed-loop poles (rad/s)",
                    tools="pan,wheel_zoom,reset", x_axis_label="Re", y_axis_label="Im")
        pf.toolbar.logo = None
        pf.title.text_font_size = "12px"
        pf.scatter("re", "im", source=self.poles_source, marker="x", size=11, line_width=2,
                   color=COLORS["sim"])
        pf.add_layout(Span(location=0, dimension="height", line_color="#999"))
        # the imaginary axis stays in view (the poles' distance to it is the point), and the
        # outermost markers are not cut at the frame
        pf.scatter([0.0], [0.0], alpha=0.0)
        pf.x_range.range_padding = pf.y_range.range_padding = 0.12
        self.poles_plot = pf

    def _sidebar(self):
        s = self.session
        presets = []
        for name in s.space.presets:
            b = _widget(pn.widgets.Button, name, button_type="primary", button_style="outline",
                                  width=280, css_classes=["preset"])
            b.on_click(lambda e, n=name: self._do(lambda: s.apply_preset(n), "preset"))
            presets.append(b)
        self.preset_error = pn.pane.HTML("", width=280)
        items: list[Any] = [pn.pane.HTML(f"<h3 style='margin:4px 0'>{s.space.method}</h3>"),
                            *presets, self.preset_error]
        items += [c.view for c in self.controls.values()]
        items += list(self.choices.values())
        if s.space.bryson_maxima:
            items.append(self._bryson())
        items.append(self._rigs())
        return pn.Column(*items, width=310, margin=(0, 10, 0, 0))

    def _bryson(self):
        s = self.session
        self.maxima = {n: _widget(pn.widgets.FloatInput, f"max |{n}|", value=float(v), width=88,
                                                format="0[.]000")
                       for n, v in s.space.bryson_maxima.items()}
        apply = _widget(pn.widgets.Button, "Bryson's rule → Q, R", button_type="primary",
                                  width=280, css_classes=["bryson"])
        self.bryson_error = pn.pane.HTML("", width=280)
        apply.on_click(lambda e: self._do(lambda: s.apply_bryson(
            {n: w.value for n, w in self.maxima.items()}), "bryson"))
        boxes = list(self.maxima.values())
        return pn.Card(pn.GridBox(*boxes, ncols=3), apply, self.bryson_error,
                       title="Bryson's rule (largest |x|, |Vm|)", collapsed=True, width=300)

    def _rigs(self):
        s = self.session
        self.seed = _widget(pn.widgets.IntInput, "twin seed", value=0, start=0, width=90)
        self.virtual = _widget(pn.widgets.Button, "Run on the virtual rig", button_type="success",
                                         width=180, css_classes=["run-virtual"])
        self.virtual.on_click(lambda e: self._run_rig("virtual"))
        ok, why = s.real_rig_available()
        self.real = _widget(pn.widgets.Button, "Run on the real rig", button_type="danger",
                                      width=280, disabled=not ok, css_classes=["run-real"])
        self.real.on_click(lambda e: self._real_clicked())
        self.rig_note = pn.pane.HTML("" if ok else f"<small>{why}</small>", width=280)
        self.rig_status = pn.pane.HTML("", width=280)
        download = pn.widgets.FileDownload(
            callback=lambda: io.StringIO(s.log_csv()), filename=f"{s.lab.id}-tuning-log.csv",
            label="Download the tuning log (CSV)", width=280,
            css_classes=["log-download"])
        return pn.Column(pn.pane.HTML("<h3 style='margin:8px 0 0'>Rigs</h3>"),
                         pn.Row(self.seed, self.virtual), self.real, self.rig_note,
                         self.rig_status, download)

    def _main(self):
        s = self.session
        title = pn.pane.HTML(f"<h2 style='margin:4px 0'>flexlab studio · {s.lab.title}</h2>"
                             f"<div style='color:#555;font-size:12px'>{s.lab.workbook}</div>")
        right = pn.Column(self.gain, self.poles_plot, width=290)
        return pn.Column(title, self.status, *self.plots.values(),
                         pn.Row(pn.Column(self.table, sizing_mode="stretch_width"), right,
                                sizing_mode="stretch_width"),
                         pn.pane.HTML("<h3 style='margin:6px 0 0'>Tuning log</h3>"),
                         self.log_view, sizing_mode="stretch_width")

    # -- updating ------------------------------------------------------------------------

    def _knob_changed(self, name: str, value: float) -> None:
        self._do(lambda: self.session.set(**{name: value}), name)

    def _do(self, change, knob: str) -> None:
        """Run ``change()`` (a session call) and show its outcome, timed from here."""
        t0 = time.perf_counter()
        self._apply(change(), knob, started=t0)

    def _apply(self, outcome, knob: str, *, started: float | None = None) -> None:
        """Show a change's outcome: the new design, or the error beside its control.

        ``started`` is when the change arrived: the status then gives the server-side time
        from it to the new numbers and plot data (the band included on a compiled path).
        """
        t0 = started if started is not None else time.perf_counter()
        for c in self.controls.values():
            c.show_error(None)
        self.preset_error.object = ""
        if getattr(self, "bryson_error", None) is not None:
            self.bryson_error.object = ""
        if not outcome.ok:
            self._show_error(outcome.knob or knob, outcome.message)
            return
        self._sync_controls()
        self._show(outcome.evaluation, status=False)
        self._start_band(status=False)
        self.last_update_s = time.perf_counter() - t0
        self._status(outcome.evaluation)

    def _show_error(self, knob: str, message: str) -> None:
        html = (f'<div class="knob-error" data-knob="{knob}" style="{ERROR_STYLE}">'
                f'{message}</div>')
        if knob in self.controls:
            self.controls[knob].show_error(message)
        elif knob == "bryson" and getattr(self, "bryson_error", None) is not None:
            self.bryson_error.object = html
        else:
            self.preset_error.object = html

    def _sync_controls(self) -> None:
        s = self.session
        active = s.space.active_knobs(s.values)
        for name, c in self.controls.items():
            if c.entry.value != s.values[name]:
                c.set_value(s.values[name])
            c.slider.disabled = c.entry.disabled = name not in active
        for name, w in self.choices.items():
            if w.value != s.values[name]:
                w.value = s.values[name]

    def _show(self, ev, *, status: bool = True) -> None:
        s = self.session
        self._generation += 1
        self.sources["sim"].data = trace_columns(ev.stage)
        self.sources["band"].data = {k: [] for k in self.sources["band"].data}
        self.poles_source.data = poles_columns(ev)
        rig = s.rig_runs[-1] if s.rig_runs else None
        self._table(ev, s.band, rig.stage if rig else None, rig.label if rig else None)
        ki = f", Ki = {ev.integral_gain:.5g}" if ev.integral_gain else ""
        poles = ", ".join(f"{p.real:.4g}{p.imag:+.4g}j" if abs(p.imag) > 1e-9 else f"{p.real:.4g}"
                          for p in ev.poles)
        self.gain.object = (f"<div id='gain' data-gain='{list(map(float, ev.design.gain))}'>"
                            f"<b>K</b> = [{', '.join(_fmt(v) for v in ev.design.gain)}]{ki}"
                            f"<br><small>{ev.design.rule}</small><br><b>poles</b>: {poles}</div>")
        self._band_note = ""
        if status:
            self._status(ev)
        self.log_view.object = self._log_html()

    def _table(self, ev, band, rig, rig_label) -> None:
        self.table.object = STYLE + spec_table_html(spec_rows(ev, band, rig), rig_label=rig_label)

    def _status(self, ev) -> None:
        t = ev.timings_s
        band_note = self._band_note
        update = f" · update {1e3 * self.last_update_s:.0f} ms" if self.last_update_s else ""
        verdict = "all specifications met" if ev.stage.passed else "specifications NOT met"
        self.status.object = (
            f"{STYLE}<div class='status' id='status' data-evaluation='{ev.number}'>"
            f"design #{ev.number}: {verdict} · design {1e3 * t['design']:.1f} ms · "
            f"simulation {1e3 * t['simulation']:.1f} ms ({ev.path}){update}{band_note}</div>")

    def _log_html(self) -> str:
        rows = self.session.log[-8:][::-1]
        if not rows:
            return ""
        cols = [c for c in rows[0] if c not in ("time_utc", "lab")]
        head = "".join(f"<th>{c}</th>" for c in cols)
        body = "".join("<tr>" + "".join(f"<td>{r[c]}</td>" for c in cols) + "</tr>"
                       for r in rows)
        return (f"{STYLE}<table class='spec-table' id='tuning-log' "
                f"data-rows='{len(self.session.log)}'>"
                f"<tr>{head}</tr>{body}</table>")

    # -- background work (the band on a slow path, the rig runs) -------------------------

    def _later(self, work, done) -> None:
        """``done(work())`` without holding up the page: the result is drawn when ready."""
        doc = self._doc

        def target():
            try:
                result = work()
            except FlexlabError as exc:
                result = exc
            if doc is not None and getattr(doc, "session_context", None) is not None:
                doc.add_next_tick_callback(lambda: done(result))
            else:
                done(result)

        threading.Thread(target=target, daemon=True).start()

    def _start_band(self, *, status: bool = True) -> None:
        s = self.session
        ev, generation = s.current, self._generation
        if not s.plants():
            return
        if self.live:  # a compiled path: the band is part of the update
            self._band_done(ev, generation, s.compute_band(ev), status=status)
        else:
            self._band_note = " · band: computing …"
            self._status(ev)
            self._later(lambda: s.compute_band(ev), lambda b: self._band_done(ev, generation, b))

    def _band_done(self, ev, generation: int, band, *, status: bool = True) -> None:
        s = self.session
        if generation != self._generation or band is None or isinstance(band, Exception):
            return
        self.sources["band"].data = band_columns(band, ev.stage)
        rig = s.rig_runs[-1] if s.rig_runs else None
        self._table(ev, band, rig.stage if rig else None, rig.label if rig else None)
        self._band_note = (f" · band {1e3 * band.elapsed_s:.0f} ms over {len(band.stages)} "
                           f"plants ({', '.join(band.labels)})")
        if status:
            self._status(ev)

    @staticmethod
    def _title(widget) -> str:
        return widget.label if "label" in widget.param else widget.name

    @staticmethod
    def _set_title(widget, text: str) -> None:
        setattr(widget, "label" if "label" in widget.param else "name", text)

    def _real_clicked(self) -> None:
        if self._title(self.real) != "Confirm: the motor will move":
            self._set_title(self.real, "Confirm: the motor will move")
            self.rig_status.object = "<small>The real rig's motor will move: clear the link and " \
                                     "click again to run.</small>"
            return
        self._set_title(self.real, "Run on the real rig")
        self._run_rig("real")

    def _run_rig(self, kind: str) -> None:
        s = self.session
        self.virtual.disabled = True
        self.rig_status.object = f"<small>running on the {kind} rig …</small>"

        def done(stage):
            self.virtual.disabled = False
            if isinstance(stage, Exception):
                self.rig_status.object = (f'<div class="knob-error" data-knob="rig" '
                                          f'style="{ERROR_STYLE}">{stage}</div>')
                return
            self.sources["rig"].data = trace_columns(stage)
            ev = s.current
            self._table(ev, s.band, stage, stage.name)
            verdict = "met" if stage.passed else "NOT met"
            note = f"; {stage.stop_reason}" if stage.stop_reason else ""
            self.rig_status.object = (f"<small id='rig-done' data-stage='{stage.name}'>"
                                      f"{stage.name}: specifications {verdict}{note}</small>")

        self._later(lambda: s.run_on_rig(kind, seed=int(self.seed.value or 0)), done)


def studio(lab, *, params=None, log_path=None) -> StudioPage:
    """The live tuning page of ``lab`` as one object (display it in Jupyter, or
    ``.show()`` it in a browser tab).

    Parameters
    ----------
    lab : Lab or str
        A lab with a design space (all three labs have one).
    params : ParameterSet, optional
        The design model's parameters (default: nominal; e.g. with an identified ``Ks``).
    log_path : path, optional
        Also append every design tried to this CSV tuning log.

    Returns
    -------
    StudioPage
        ``.session`` is its :class:`~flexlab.interactive.session.TuningSession`.
    """
    import sys

    if "ipykernel" in sys.modules:  # in Jupyter: load Panel's notebook extension once
        pn.extension()
    return StudioPage(lab, params=params, log_path=log_path)

