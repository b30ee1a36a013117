"""A builder of self-contained HTML lab reports that a student can hand in.

The page has a title block (student, group, course, instructor, date), a table of
contents that links every section, nested numbered-or-titled sections with headings
in order (one ``h1``), numbered tables, figures and equations with captions, an
appendix, and a footer naming the flexlab version, the build date, the rig and the
seed. Figures are inline SVG (vector; PNG still accepted), equations MathML converted
from LaTeX when the report is built; nothing is loaded from elsewhere when it is
viewed. The style sheet (:mod:`flexlab.report.css`) has print rules, so a browser's
print or :func:`flexlab.report.pdf.write_pdf` gives clean pages.

Content tagged ``truth=True`` (the virtual rig's true parameters and what is computed
from them) is left out when the report hides the truth (see
:mod:`flexlab.report.truth`).

Examples
--------
>>> r = Report("Demo")
>>> r.heading("Results")
>>> n = r.table(["a", "b"], [[1, 2]], caption="Numbers")
>>> "Table 1: Numbers" in r.to_html()
True
>>> with r.section("Model"):
...     k = r.equation(r"\\dot x = A x + B u")
>>> k, "<math" in r.to_html()
(1, True)
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Collection, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

from flexlab.report.css import stylesheet
from flexlab.report.mathml import latex_to_mathml, matrix_latex
from flexlab.report.meta import Footer, TitleBlock
from flexlab.report.svg import inline_svg

_MAX_DEPTH = 5  # h2 .. h6


@dataclass
class _Section:
    title: str
    depth: int
    appendix: bool
    anchor: str
    number: str = ""
    parts: list = field(default_factory=list)  # str (HTML) or _Section


class _FigureSlot:
    """A figure's markup, made when its image is ready (it may still be drawing)."""

    def __init__(self, number: int, png, svg: str | None, caption: str, alt: str) -> None:
        self.number, self._png, self._svg = number, png, svg
        self.caption, self.alt = caption, alt
        self._markup: str | None = None

    def markup(self) -> str:
        if self._markup is None:
            png, svg, n = self._png, self._svg, self.number
            if png is not None and hasattr(png, "result"):  # PendingFigure
                png = png.result()
            if png is not None and hasattr(png, "svg"):  # RenderedFigure
                png, svg = None, png.svg
            if svg is not None:
                body = inline_svg(svg, id_prefix=f"fig{n}", label=self.alt)
            else:
                data = base64.b64encode(png).decode("ascii")
                body = f'<img src="data:image/png;base64,{data}" alt="{html.escape(self.alt)}">'
            self._markup = (f'<figure id="fig-{n}">{body}<figcaption><b>Figure {n}:</b> '
                            f"{html.escape(self.caption)}</figcaption></figure>")
            self._png = self._svg = None
        return self._markup

    __str__ = markup


class Report:
    """An HTML report under construction.

    Parameters
    ----------
    title : str
        The report's title (the page's only ``h1``).
    subtitle : str, optional
        A line under the title (e.g. the workbook).
    title_block : TitleBlock, optional
        Student, group, course, instructor, date (blank lines where not given).
    footer : Footer, optional
        What produced the report; no footer without it.
    hide_truth : bool
        Drop content tagged ``truth=True``.
    numbered : bool
        Number the sections (1, 1.1, ...; A, A.1 in the appendix). Titles given to
        :meth:`heading` with their own number (``"2. Model"``) are kept as they are.
    """

    def __init__(self, title: str, *, subtitle: str | None = None,
                 title_block: TitleBlock | None = None, footer: Footer | None = None,
                 hide_truth: bool = False, numbered: bool = False) -> None:
        self.title = title
        self.subtitle = subtitle
        self.title_block = title_block or TitleBlock()
        self.footer = footer
        self.hide_truth = hide_truth
        self.numbered = numbered
        self._preamble: list[str] = []
        self._main: list[_Section] = []
        self._appendix: list[_Section] = []
        self._stack: list[_Section] = []
        self._anchors: set[str] = set()
        self._n_fig = self._n_tab = self._n_eq = 0

    # --- structure ----------------------------------------------------------------
    def heading(self, text: str, level: int = 2, *, appendix: bool = False) -> None:
        """Start a section whose heading is ``h{level}``; it holds what follows.

        ``level=2`` starts a top-level section, ``level=3`` a subsection of the
        current one, and so on; a level deeper than the current section allows is a
        ``ValueError`` (headings stay in order). ``appendix=True`` puts a top-level
        section in the appendix, after the main sections, wherever it is added.
        """
        depth = level - 1
        if not 1 <= depth <= _MAX_DEPTH:
            raise ValueError(f"heading level must be 2..{_MAX_DEPTH + 1}; got {level}")
        if depth > len(self._stack) + 1:
            raise ValueError(f"heading level {level} ({text!r}) would skip a level: the "
                             f"current section is at level {len(self._stack) + 1}")
        if appendix and depth != 1:
            raise ValueError("only a top-level section (level 2) can start the appendix")
        del self._stack[depth - 1:]
        parent = self._stack[-1] if self._stack else None
        in_appendix = appendix or (parent is not None and parent.appendix)
        sec = _Section(title=text, depth=depth, appendix=in_appendix,
                       anchor=self._anchor(text))
        if parent is None:
            (self._appendix if in_appendix else self._main).append(sec)
        else:
            parent.parts.append(sec)
        self._stack.append(sec)

    @contextmanager
    def section(self, title: str, *, appendix: bool = False) -> Iterator[None]:
        """A section nested in the current one, for a ``with`` block.

        Examples
        --------
        >>> r = Report("Demo", numbered=True)
        >>> with r.section("Model"):
        ...     with r.section("Parameters"):
        ...         r.paragraph("...")
        >>> [(s[0], s[1]) for s in r.outline()]
        [(2, '1 Model'), (3, '1.1 Parameters')]
        """
        outer = list(self._stack)
        self.heading(title, level=(1 if appendix else len(self._stack) + 1) + 1,
                     appendix=appendix)
        try:
            yield
        finally:
            self._stack = outer

    def _anchor(self, text: str) -> str:
        base = "sec-" + (re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section")
        anchor, i = base, 2
        while anchor in self._anchors:
            anchor, i = f"{base}-{i}", i + 1
        self._anchors.add(anchor)
        return anchor

    def _add(self, markup, truth: bool) -> bool:
        if truth and self.hide_truth:
            return False
        (self._stack[-1].parts if self._stack else self._preamble).append(markup)
        return True

    # --- content --------------------------------------------------------------------
    def paragraph(self, text: str, *, css_class: str | None = None, raw: bool = False,
                  truth: bool = False) -> None:
        """A paragraph (escaped unless ``raw``)."""
        body = text if raw else html.escape(text)
        cls = f' class="{css_class}"' if css_class else ""
        self._add(f"<p{cls}>{body}</p>", truth)

    def preformatted(self, text: str, *, truth: bool = False) -> None:
        """A block of monospaced text."""
        self._add(f"<pre>{html.escape(text)}</pre>", truth)

    def raw_html(self, markup: str, *, truth: bool = False) -> None:
        """Markup added as it is (the caller keeps it well-formed)."""
        self._add(markup, truth)

    def table(self, header: Sequence[str], rows: Sequence[Sequence[object]], *,
              caption: str, raw_cells: bool = False, truth: bool = False,
              truth_rows: Collection[int] = ()) -> int | None:
        """A numbered table; returns its number (``None`` if hidden as truth).

        Numbers are right-aligned. Rows whose index is in ``truth_rows`` are dropped
        when the truth is hidden.
        """
        if truth and self.hide_truth:
            return None
        self._n_tab += 1
        n = self._n_tab
        head = "".join(f'<th scope="col">{html.escape(str(h))}</th>' for h in header)
        body = []
        kept = [row for i, row in enumerate(rows) if not (self.hide_truth and i in truth_rows)]
        for i, row in enumerate(kept):
            cells = []
            for v in row:
                is_num = isinstance(v, (int, float)) and not isinstance(v, bool)
                text = _fmt(v) if is_num else (str(v) if raw_cells else html.escape(str(v)))
                cells.append(f'<td class="num">{text}</td>' if is_num else f"<td>{text}</td>")
            last = f' id="tab-{n}-end"' if i == len(kept) - 1 else ""
            body.append(f"<tr{last}>" + "".join(cells) + "</tr>")
        self._add(f'<table id="tab-{n}"><caption>Table {n}: {html.escape(caption)}</caption>'
                  f"<thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>",
                  False)
        return n

    def figure(self, png=None, *, svg: str | None = None, caption: str, alt: str,
               truth: bool = False) -> int | None:
        """A numbered figure; returns its number (``None`` if hidden as truth).

        Parameters
        ----------
        png : bytes, RenderedFigure or PendingFigure, optional
            PNG bytes, or a :class:`~flexlab.plotting.render.RenderedFigure` or
            :class:`~flexlab.plotting.render.PendingFigure` (its SVG is embedded; a
            pending one when the page is made).
        svg : str, optional
            An SVG document, embedded inline (preferred over ``png``).
        caption, alt : str
            Caption under the figure and the image's text alternative.
        """
        if truth and self.hide_truth:
            return None
        if png is None and svg is None:
            raise ValueError("a figure needs png or svg")
        self._n_fig += 1
        slot = _FigureSlot(self._n_fig, png, svg, caption, alt)
        if not hasattr(png, "result"):  # not still being drawn: render the markup now
            slot.markup()
        self._add(slot, False)
        return self._n_fig

    def equation(self, latex: str, *, truth: bool = False) -> int | None:
        """A numbered display equation from LaTeX; returns its number."""
        if truth and self.hide_truth:
            return None
        self._n_eq += 1
        n = self._n_eq
        self._add(f'<div class="equation" id="eq-{n}"><div class="eq-body">'
                  f"{latex_to_mathml(latex, display=True)}</div>"
                  f'<div class="eq-number">({n})</div></div>', False)
        return n

    def matrix(self, symbol: str, matrix, *, digits: int = 4, truth: bool = False
               ) -> int | None:
        """A numbered equation ``symbol = [matrix]`` (``symbol`` is LaTeX)."""
        return self.equation(f"{symbol} = {matrix_latex(matrix, digits=digits)}", truth=truth)

    @staticmethod
    def math(latex: str) -> str:
        """Inline MathML for ``latex``, to put in a raw paragraph or a raw table cell."""
        return latex_to_mathml(latex, display=False)

    @property
    def next_figure(self) -> int:
        """Number the next figure will get."""
        return self._n_fig + 1

    @property
    def next_table(self) -> int:
        """Number the next table will get."""
        return self._n_tab + 1

    @property
    def next_equation(self) -> int:
        """Number the next equation will get."""
        return self._n_eq + 1

    # --- output ---------------------------------------------------------------------
    def _numbered(self) -> list[_Section]:
        """Assign numbers (1, 1.2, A, A.1) and return every section in page order."""
        order: list[_Section] = []

        def walk(secs, prefix, appendix):
            for i, s in enumerate((p for p in secs if isinstance(p, _Section)), start=1):
                label = (chr(ord("A") + i - 1) if appendix else str(i)) if not prefix else \
                    f"{prefix}.{i}"
                s.number = label
                order.append(s)
                walk(s.parts, label, appendix)

        walk(self._main, "", False)
        walk(self._appendix, "", True)
        return order

    def _title_of(self, s: _Section) -> str:
        if s.appendix and s.depth == 1:
            return f"Appendix {s.number}: {s.title}"
        return f"{s.number} {s.title}" if self.numbered else s.title

    def outline(self) -> list[tuple[int, str, str]]:
        """(heading level, heading text, anchor) of every section in page order."""
        return [(s.depth + 1, self._title_of(s), s.anchor) for s in self._numbered()]

    def _toc(self) -> str:
        def items(secs) -> str:
            subs = [p for p in secs if isinstance(p, _Section)]
            if not subs:
                return ""
            return "<ol>" + "".join(
                f'<li><a href="#{s.anchor}">{html.escape(self._title_of(s))}</a>'
                f"{items(s.parts)}</li>" for s in subs) + "</ol>"

        body = items(self._main)
        if self._appendix:
            body += items(self._appendix)
        return f'<nav class="toc" aria-labelledby="toc-title"><h2 id="toc-title">Contents</h2>' \
               f"{body}</nav>"

    def _render(self, s: _Section) -> str:
        tag = f"h{s.depth + 1}"
        inner = "\n".join(self._render(p) if isinstance(p, _Section) else str(p)
                          for p in s.parts)
        return (f'<section aria-labelledby="{s.anchor}"><{tag} id="{s.anchor}">'
                f"{html.escape(self._title_of(s))}</{tag}>\n{inner}</section>")

    def _title_html(self) -> str:
        rows = []
        for label, value in self.title_block.fields():
            if value:
                rows.append(f"<dt>{label}</dt><dd>{html.escape(value)}</dd>")
            else:
                rows.append(f'<dt>{label}</dt><dd class="blank">&#8203;</dd>')
        sub = f'<p class="subtitle">{html.escape(self.subtitle)}</p>' if self.subtitle else ""
        return (f'<header class="title-block"><h1>{html.escape(self.title)}</h1>{sub}'
                f'<dl class="title-fields">{"".join(rows)}</dl></header>')

    def wait_for_figures(self) -> None:
        """Make the markup of every figure (waits for figures still being drawn)."""
        def walk(parts):
            for p in parts:
                if isinstance(p, _Section):
                    walk(p.parts)
                elif isinstance(p, _FigureSlot):
                    p.markup()

        walk(self._preamble)
        walk(self._main)
        walk(self._appendix)

    def to_html(self) -> str:
        """The whole report as one HTML document."""
        self._numbered()
        main = "\n".join(self._render(s) for s in self._main)
        appendix = ""
        if self._appendix:
            appendix = ('<div class="appendix">' + "\n".join(
                self._render(s).replace("<section ", '<section class="appendix-start" ', 1)
                if i == 0 else self._render(s) for i, s in enumerate(self._appendix))
                + "</div>")
        footer_text = self.footer.text() if self.footer else ""
        footer = (f'<footer class="report-footer"><p>{html.escape(footer_text)}</p></footer>'
                  if self.footer else "")
        return ('<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
                '<meta name="viewport" content="width=device-width, initial-scale=1">'
                f'<meta name="generator" content="{html.escape(footer_text or "flexlab")}">'
                f"<title>{html.escape(self.title)}</title><style>{stylesheet(footer_text)}"
                "</style></head><body>"
                + self._title_html() + self._toc() + "<main>" + "\n".join(map(str, self._preamble))
                + main + appendix + "</main>" + footer + "</body></html>")


def _fmt(v: float) -> str:
    if isinstance(v, int):
        return str(v)
    if v != v:
        return "n/a"
    if v in (float("inf"), float("-inf")):
        return "&infin;" if v > 0 else "-&infin;"
    if v == 0:
        return "0"
    a = abs(v)
    if a >= 1e4 or a < 1e-3:
        return f"{v:.3e}"
    return f"{v:.4g}"


def pass_fail(ok: bool) -> str:
    """HTML for a pass/fail verdict."""
    return '<span class="pass">pass</span>' if ok else '<span class="fail">FAIL</span>'
