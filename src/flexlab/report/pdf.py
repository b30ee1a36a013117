"""``report.pdf`` from ``report.html`` with WeasyPrint (the optional extra ``flexlab[pdf]``).

WeasyPrint is a maintained HTML/CSS-to-PDF renderer installed from PyPI; it honours
the report's print rules (pages, page numbers and the footer line in the margins, no
table split across pages, headings kept with what follows) and turns every ``id`` into
a named destination, which :mod:`flexlab.report.check` uses to prove that no table
is split. It needs Pango (``libpango-1.0-0`` and ``libpangoft2-1.0-0`` on Debian and
Ubuntu, present on most desktops).

WeasyPrint does not lay out MathML, so for print each equation is typeset to SVG by
``ziamath`` (pure Python, with its own math font); plot SVGs go in as images, which
keeps their thousands of elements out of the page's style cascade.

Examples
--------
>>> print_html('<p><math><mi>x</mi></math></p>').count("<math")  # doctest: +SKIP
0
"""

from __future__ import annotations

import base64
import os
import re
from pathlib import Path

from flexlab.errors import MissingDependencyError

_MATH = re.compile(r"<math\b[^>]*>.*?</math>", re.S)
_PLOT = re.compile(r'<svg\b[^>]*\bclass="plot"[^>]*>.*?</svg>', re.S)
_LABEL = re.compile(r'aria-label="([^"]*)"')
_INSTALL = ('install the PDF extra: pip install "flexlab[pdf]" (WeasyPrint also needs Pango: '
            "apt-get install libpango-1.0-0 libpangoft2-1.0-0 on Debian/Ubuntu)")


def check_pdf_available() -> None:
    """Raise :class:`MissingDependencyError` (one line saying what to install) if the PDF
    writer cannot run; call it before an experiment so a missing extra costs nothing."""
    try:
        import weasyprint  # noqa: F401
        import ziamath  # noqa: F401
    except (ImportError, OSError) as exc:  # OSError: WeasyPrint found no Pango library
        raise MissingDependencyError(f"cannot write report.pdf ({exc}); {_INSTALL}") from None


def _math_svg(mathml: str) -> str:
    import warnings

    import ziamath

    display = 'display="block"' in mathml
    with warnings.catch_warnings():  # ziamath finds its font through a deprecated call
        warnings.simplefilter("ignore", DeprecationWarning)
        svg = ziamath.Math(mathml, size=15 if display else 13).svg()
    data = base64.b64encode(svg.encode("utf-8")).decode("ascii")
    cls = "math-block" if display else "math-inline"
    return f'<img class="{cls}" alt="equation" src="data:image/svg+xml;base64,{data}">'


def _plot_img(svg: str) -> str:
    label = _LABEL.search(svg)
    alt = label.group(1) if label else "figure"
    if "xmlns=" not in svg[:400]:
        svg = svg.replace("<svg", '<svg xmlns="http://www.w3.org/2000/svg"', 1)
    data = base64.b64encode(svg.encode("utf-8")).decode("ascii")
    return f'<img class="plot" alt="{alt}" src="data:image/svg+xml;base64,{data}">'


_PRINT_CSS = ("<style>img.math-block{display:block;margin:0 auto;max-width:100%}"
              "img.math-inline{vertical-align:middle}img.plot{width:100%;display:block}"
              "</style></head>")


def print_html(page: str) -> str:
    """``page`` made ready for WeasyPrint: MathML typeset to SVG, plots as SVG images."""
    out = _MATH.sub(lambda m: _math_svg(m.group(0)), page)
    out = _PLOT.sub(lambda m: _plot_img(m.group(0)), out)
    return out.replace("</head>", _PRINT_CSS, 1)


def write_pdf(page: str, path: str | os.PathLike, *, base_url: str | None = None) -> Path:
    """Render the HTML report ``page`` to a PDF file at ``path`` (written atomically).

    Parameters
    ----------
    page : str
        The report's HTML (``Report.to_html()`` or a ``report.html`` read back).
    path : path-like
        Target file.
    base_url : str, optional
        Where relative links would be resolved (the report has none).

    Returns
    -------
    Path
        The PDF written (``path``).

    Raises
    ------
    MissingDependencyError
        WeasyPrint, ziamath or Pango is missing (see :func:`check_pdf_available`).
    OutputError
        The PDF could not be written (:func:`flexlab.fileio.atomic_write`).
    """
    check_pdf_available()
    import logging

    import weasyprint

    from flexlab.runs import atomic_write

    logging.getLogger("weasyprint").setLevel(logging.ERROR)  # unknown CSS is not news
    document = weasyprint.HTML(string=print_html(page), base_url=base_url).render()
    return atomic_write(path, lambda f: document.write_pdf(f), binary=True)
