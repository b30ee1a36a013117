"""Checks of a finished report: its HTML structure, its tables, and its rendered PDF.

* :func:`check_html` — one ``h1``; headings in order (never a level skipped); every
  figure with a ``figcaption``; every table with a caption and a header row; MathML
  present; ids unique; every in-page link resolving; the table of contents linking
  every section heading.
* :func:`read_tables` — the tables as text (caption, header, rows), so that a test can
  compare what a table shows with results.json.
* :func:`split_tables` — on the PDF, the tables whose caption and last row fall on
  different pages (read from the named destinations ``tab-N`` and ``tab-N-end`` that
  the PDF writer makes of the report's ids).

Examples
--------
>>> page = ('<html><body><h1>R</h1><nav class="toc"><a href="#s">S</a></nav><main>'
...         '<h2 id="s">S</h2><table><caption>T</caption><thead><tr><th>a</th></tr>'
...         '</thead><tbody><tr><td>1</td></tr></tbody></table></main></body></html>')
>>> check_html(page, require_math=False).problems
()
>>> read_tables(page)[0].rows
(('1',),)
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from html.parser import HTMLParser

_SPACED = {"mtd", "mtr", "mo", "br", "li", "td", "th"}
_VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source",
         "track", "wbr"}


@dataclass
class _Node:
    tag: str
    attrs: dict[str, str]
    parent: _Node | None
    children: list = field(default_factory=list)  # _Node or str

    def text(self) -> str:
        parts = []
        for c in self.children:
            if isinstance(c, str):
                parts.append(c)
            elif c.tag in _SPACED:  # keep the entries of a matrix apart
                parts.append(f" {c.text()} ")
            else:
                parts.append(c.text())
        return "".join(parts)

    def iter(self, tag: str | None = None):
        for c in self.children:
            if isinstance(c, _Node):
                if tag is None or c.tag == tag:
                    yield c
                yield from c.iter(tag)

    def ancestor(self, tag: str) -> _Node | None:
        p = self.parent
        while p is not None and p.tag != tag:
            p = p.parent
        return p


class _TreeBuilder(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.root = _Node("#root", {}, None)
        self.cur = self.root

    def handle_starttag(self, tag, attrs):
        node = _Node(tag, {k: v or "" for k, v in attrs}, self.cur)
        self.cur.children.append(node)
        if tag not in _VOID:
            self.cur = node

    def handle_startendtag(self, tag, attrs):
        self.cur.children.append(_Node(tag, {k: v or "" for k, v in attrs}, self.cur))

    def handle_endtag(self, tag):
        node = self.cur
        while node is not None and node.tag != tag:
            node = node.parent
        if node is not None and node.parent is not None:
            self.cur = node.parent

    def handle_data(self, data):
        self.cur.children.append(data)


def _parse(page: str) -> _Node:
    builder = _TreeBuilder()
    builder.feed(page)
    builder.close()
    return builder.root


@dataclass(frozen=True)
class HtmlCheck:
    """What :func:`check_html` found: ``problems`` is empty for a good report."""

    problems: tuple[str, ...]
    headings: tuple[tuple[int, str], ...]
    figures: int
    tables: int
    equations: int

    @property
    def ok(self) -> bool:
        """No problem found."""
        return not self.problems

    def to_dict(self) -> dict[str, object]:
        """The findings as plain data."""
        return {"problems": list(self.problems), "headings": [list(h) for h in self.headings],
                "figures": self.figures, "tables": self.tables, "equations": self.equations}


def check_html(page: str, *, require_math: bool = True) -> HtmlCheck:
    """The structural checks of a report page (see the module doc).

    Parameters
    ----------
    page : str
        The HTML document.
    require_math : bool
        Count a page without any ``<math>`` element as a problem.
    """
    root = _parse(page)
    problems: list[str] = []
    heads = [n for n in root.iter() if re.fullmatch(r"h[1-6]", n.tag)
             and n.ancestor("svg") is None]
    levels = [int(n.tag[1]) for n in heads]
    if levels.count(1) != 1:
        problems.append(f"{levels.count(1)} h1 elements (one expected)")
    for prev, (lvl, node) in zip([0, *levels], zip(levels, heads, strict=True), strict=False):
        if lvl > prev + 1:
            problems.append(f"heading h{lvl} {node.text().strip()!r} follows h{prev} "
                            "(a level is skipped)")
    figures = list(root.iter("figure"))
    for i, f in enumerate(figures, start=1):
        if not any(True for _ in f.iter("figcaption")):
            problems.append(f"figure {i} has no figcaption")
        if not any(True for n in f.iter() if n.tag in ("svg", "img")):
            problems.append(f"figure {i} has no image")
    tables = [t for t in root.iter("table") if t.ancestor("svg") is None]
    for i, t in enumerate(tables, start=1):
        caps = [c for c in t.iter("caption")]
        if not caps or not caps[0].text().strip():
            problems.append(f"table {i} has no caption")
        thead = next(t.iter("thead"), None)
        if thead is None or not any(True for _ in thead.iter("th")):
            problems.append(f"table {i} ({caps[0].text().strip() if caps else ''!r}) has no "
                            "header row")
    n_math = sum(1 for _ in root.iter("math"))
    if require_math and n_math == 0:
        problems.append("no MathML (<math>) in the page")
    ids: dict[str, int] = {}
    for n in root.iter():
        if "id" in n.attrs:
            ids[n.attrs["id"]] = ids.get(n.attrs["id"], 0) + 1
    problems += [f"id {k!r} is used {v} times" for k, v in ids.items() if v > 1]
    links = [n.attrs["href"][1:] for n in root.iter("a") if n.attrs.get("href", "")
             .startswith("#")]
    problems += [f"link to #{a} has no target" for a in links if a not in ids]
    toc = next((n for n in root.iter("nav") if "toc" in n.attrs.get("class", "").split()), None)
    sections = [n for n in heads if int(n.tag[1]) > 1 and n.ancestor("nav") is None]
    if toc is None:
        problems.append("no table of contents (nav class=\"toc\")")
    else:
        linked = {n.attrs.get("href", "")[1:] for n in toc.iter("a")}
        for h in sections:
            if h.attrs.get("id") not in linked:
                problems.append(f"section {h.text().strip()!r} is not in the table of contents")
    return HtmlCheck(problems=tuple(problems),
                     headings=tuple((int(n.tag[1]), n.text().strip()) for n in heads),
                     figures=len(figures), tables=len(tables), equations=n_math)


@dataclass(frozen=True)
class TableText:
    """A table as text: its id, caption, header and body rows (cell text, stripped)."""

    id: str | None
    caption: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]

    def row(self, first_cell: str) -> tuple[str, ...]:
        """The first body row whose first cell is ``first_cell`` (``KeyError`` if none)."""
        for r in self.rows:
            if r and r[0] == first_cell:
                return r
        raise KeyError(f"table {self.caption!r} has no row {first_cell!r}")


def read_tables(page: str) -> list[TableText]:
    """Every table of the page (outside figures) as :class:`TableText`."""
    out = []
    for t in _parse(page).iter("table"):
        if t.ancestor("svg") is not None:
            continue
        cap = next(t.iter("caption"), None)
        thead = next(t.iter("thead"), None)
        header = tuple(" ".join(c.text().split()) for c in thead.iter("th")) if thead else ()
        body = next(t.iter("tbody"), t)
        rows = tuple(tuple(" ".join(c.text().split()) for c in tr.iter() if c.tag in ("td", "th"))
                     for tr in body.iter("tr"))
        out.append(TableText(id=t.attrs.get("id"), caption=" ".join(cap.text().split())
                             if cap else "", header=header, rows=rows))
    return out


def table_pages(pdf: str | os.PathLike) -> dict[str, tuple[int, int]]:
    """Page (0-based) of each table's start and last row in a PDF of the report.

    Read from the named destinations ``tab-N`` and ``tab-N-end``.
    """
    from pypdf import PdfReader

    reader = PdfReader(str(pdf))
    dest = {name: reader.get_destination_page_number(d)
            for name, d in reader.named_destinations.items()}
    return {name: (page, dest[f"{name}-end"]) for name, page in dest.items()
            if re.fullmatch(r"tab-\d+", name) and f"{name}-end" in dest}


def split_tables(pdf: str | os.PathLike) -> list[str]:
    """The tables of the PDF whose caption and last row are on different pages.

    Returns
    -------
    list of str
        ``"tab-4: caption on page 3, last row on page 4"`` for each split table.
    """
    return [f"{name}: caption on page {a + 1}, last row on page {b + 1}"
            for name, (a, b) in sorted(table_pages(pdf).items(), key=lambda kv: int(
                kv[0].split("-")[1])) if a != b]
