"""report.pdf: pages, equations typeset, and no table split across pages (checked on the PDF)."""

import re

import pytest
from pypdf import PdfReader

from flexlab.report.check import split_tables, table_pages
from flexlab.report.html import Report
from flexlab.report.pdf import print_html, write_pdf


def _report(rows_per_table: int, tables: int = 6) -> str:
    rep = Report("PDF test")
    rep.heading("Tables")
    rep.equation(r"K_s = J_l \omega_n^2")
    for k in range(tables):
        rep.paragraph("Text before the table. " * 12)
        rep.table(["quantity", "value"], [[f"row {i} of table {k}", float(i)]
                                          for i in range(rows_per_table)],
                  caption=f"Table of {rows_per_table} rows")
    return rep.to_html()


def test_print_html_typesets_equations_as_svg_images():
    out = print_html(_report(2, tables=1))
    assert "<math" not in out and 'class="math-block"' in out
    assert "data:image/svg+xml;base64," in out


def test_tables_are_kept_whole_on_a_page(tmp_path):
    pdf = write_pdf(_report(14), tmp_path / "report.pdf")
    reader = PdfReader(str(pdf))
    assert len(reader.pages) >= 2  # six tables of 14 rows do not fit on one A4 page
    pages = table_pages(pdf)
    assert len(pages) == 6
    assert split_tables(pdf) == []
    text = reader.pages[0].extract_text()
    assert "page 1 of" in text  # page numbers in the margin


def test_a_table_longer_than_a_page_is_reported_as_split(tmp_path):
    pdf = write_pdf(_report(80, tables=1), tmp_path / "long.pdf")
    (split,) = split_tables(pdf)
    first, last = (int(n) for n in re.findall(r"page (\d+)", split))
    assert split.startswith("tab-1: caption on page ") and last == first + 1


def test_missing_extra_gives_one_line(monkeypatch):
    import builtins

    from flexlab.errors import MissingDependencyError
    from flexlab.report import pdf as pdf_mod

    real_import = builtins.__import__

    def no_weasyprint(name, *args, **kwargs):
        if name == "weasyprint":
            raise ImportError("No module named 'weasyprint'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_weasyprint)
    with pytest.raises(MissingDependencyError) as exc:
        pdf_mod.check_pdf_available()
    assert str(exc.value) == ("cannot write report.pdf (No module named 'weasyprint'); install "
                              'the PDF extra: pip install "flexlab[pdf]" (WeasyPrint also needs '
                              "Pango: apt-get install libpango-1.0-0 libpangoft2-1.0-0 on "
                              "Debian/Ubuntu)")
