"""SVG documents made fit to sit inline in an HTML page, several to a page.

Matplotlib writes a stand-alone SVG file: an XML declaration, a DOCTYPE, metadata,
fixed ids (``figure_1``, ``axes_1``) and a global ``*{...}`` style. Inline, the ids
of two figures would collide and the style would reach the whole page, so every id
gets a prefix, every reference follows, and the style is scoped to its own figure.

Examples
--------
>>> doc = ('<?xml version="1.0"?><svg xmlns="http://www.w3.org/2000/svg" width="10pt" '
...        'height="5pt" viewBox="0 0 10 5"><style>*{stroke-linecap: butt}</style>'
...        '<g id="a"><use xlink:href="#a"/></g></svg>')
>>> out = inline_svg(doc, id_prefix="f1", label="demo")
>>> 'id="f1-a"' in out and 'href="#f1-a"' in out and "#f1 *{" in out
True
"""

from __future__ import annotations

import html
import re

_PROLOG = re.compile(r"^\s*(<\?xml[^>]*\?>\s*)?(<!DOCTYPE[^>]*>\s*)?", re.S)
_METADATA = re.compile(r"<metadata>.*?</metadata>\s*", re.S)
_ID = re.compile(r'\bid="([^"]+)"')
_HREF = re.compile(r'((?:xlink:)?href)="#([^"]+)"')
_URL = re.compile(r"url\(#([^)]+)\)")
_ROOT = re.compile(r"<svg\b([^>]*)>", re.S)
_SIZE = re.compile(r'\s(width|height)="[^"]*"')


def inline_svg(svg: str, *, id_prefix: str, label: str, css_class: str = "plot") -> str:
    """``svg`` as an element for an HTML page (ids prefixed, style scoped, size fluid).

    Parameters
    ----------
    svg : str
        An SVG document.
    id_prefix : str
        Prefix of every id (unique in the page); also the root element's id.
    label : str
        Accessible name (``aria-label``) of the image.
    css_class : str
        Class of the root element.
    """
    text = _METADATA.sub("", _PROLOG.sub("", svg, count=1))
    text = _ID.sub(lambda m: f'id="{id_prefix}-{m.group(1)}"', text)
    text = _HREF.sub(lambda m: f'{m.group(1)}="#{id_prefix}-{m.group(2)}"', text)
    text = _URL.sub(lambda m: f"url(#{id_prefix}-{m.group(1)})", text)
    text = re.sub(r"(<style[^>]*>\s*(?:<!\[CDATA\[)?\s*)\*\s*\{", rf"\1#{id_prefix} *{{",
                  text, count=1)
    root = _ROOT.search(text)
    if root is None:
        raise ValueError("not an SVG document: no <svg> element")
    attrs = _SIZE.sub("", root.group(1))
    new_root = (f'<svg{attrs} id="{id_prefix}" class="{css_class}" role="img" '
                f'aria-label="{html.escape(label, quote=True)}">')
    return text[:root.start()] + new_root + text[root.end():]
