"""The report page: title block, contents, ordered sections, appendix, figures, equations."""

import re

import numpy as np
import pytest

from flexlab.plotting.render import FigureRenderer, render_figure
from flexlab.plotting.style import styled_figure
from flexlab.report.check import check_html, read_tables
from flexlab.report.html import Report
from flexlab.report.meta import Footer, TitleBlock


def _figure(label="y"):
    fig, (ax,) = styled_figure()
    ax.plot([0, 1, 2], [0, 1, 0], label=label)
    ax.set_ylabel(label)
    return fig


def _report(**kw):
    rep = Report("Lab report", title_block=TitleBlock(student="Ada Lovelace", course="MECH 467"),
                 footer=Footer(flexlab_version="9.9", built="2026-12-15", lab="lab-x",
                               rig="virtual", seed=4), **kw)
    rep.paragraph("Preamble.")
    rep.heading("Summary")
    rep.table(["a", "b"], [[1, 2.5]], caption="Numbers")
    rep.heading("Method notes", appendix=True)
    rep.paragraph("How it was measured.")
    rep.heading("Model")  # a top-level section after the appendix's: it stays in the body
    rep.equation(r"\dot x = A x + B u")
    rep.matrix("A", [[0, 1], [-4, -0.5]])
    with rep.section("Parameters"):
        rep.figure(render_figure(_figure(), name="f1"), caption="First", alt="first")
        rep.figure(render_figure(_figure("z"), name="f2"), caption="Second", alt="second")
    return rep


def test_a_whole_page_passes_the_structural_checks():
    page = _report().to_html()
    check = check_html(page)
    assert check.problems == ()
    assert [lvl for lvl, _ in check.headings] == [1, 2, 2, 2, 3, 2]
    assert check.figures == 2 and check.tables == 1 and check.equations == 2


def test_title_block_footer_and_blank_fields():
    page = _report().to_html()
    assert "<dt>Student</dt><dd>Ada Lovelace</dd>" in page
    assert '<dt>Group</dt><dd class="blank">' in page  # a line to write on
    assert "flexlab 9.9 · lab-x · virtual rig, seed 4 · built 2026-12-15" in page
    assert page.count("<h1>") == 1


def test_appendix_comes_last_and_is_lettered_and_in_the_contents():
    rep = _report(numbered=True)
    outline = [text for _, text, _ in rep.outline()]
    assert outline == ["1 Summary", "2 Model", "2.1 Parameters", "Appendix A: Method notes"]
    page = rep.to_html()
    toc = page[page.index('<nav class="toc"'):page.index("</nav>")]
    for _, text, anchor in rep.outline():
        assert f'href="#{anchor}">{text}</a>' in toc
    assert page.index("Appendix A: Method notes</h2>") > page.index("2.1 Parameters</h3>")


def test_headings_cannot_skip_a_level():
    rep = Report("R")
    with pytest.raises(ValueError, match="heading level 3 .* would skip a level"):
        rep.heading("Orphan", level=3)
    rep.heading("Top")
    rep.heading("Sub", level=3)
    with pytest.raises(ValueError, match="only a top-level section"):
        rep.heading("x", level=3, appendix=True)


def test_numbers_of_tables_figures_equations_and_the_old_api():
    rep = Report("R")
    assert rep.next_table == rep.next_figure == rep.next_equation == 1
    rep.heading("S")
    assert rep.table(["x"], [[1]], caption="c") == 1
    assert rep.figure(b"\x89PNG fake", caption="png", alt="p") == 1  # PNG still accepted
    assert rep.equation("x = 1") == 1
    page = rep.to_html()
    assert 'src="data:image/png;base64,' in page and "<b>Figure 1:</b> png" in page
    with pytest.raises(ValueError, match="a figure needs png or svg"):
        rep.figure(caption="none", alt="none")


def test_figures_are_inline_svg_with_ids_unique_in_the_page():
    page = _report().to_html()
    assert page.count('<svg') == 2 and "<?xml" not in page and "<metadata>" not in page
    ids = re.findall(r'\bid="([^"]+)"', page)
    assert len(ids) == len(set(ids))
    refs = set(re.findall(r'href="#([^"]+)"', page)) | set(re.findall(r"url\(#([^)]+)\)", page))
    assert refs <= set(ids)
    assert "#fig1 *{" in page  # matplotlib's global style is kept to its own figure


def test_figures_drawn_in_worker_processes_land_in_order():
    rep = Report("R")
    rep.heading("S")
    with FigureRenderer(None, workers=2) as renderer:
        for i in range(3):
            rep.figure(renderer.submit(_figure(f"label{i}"), name=f"f{i}"), caption=f"c{i}",
                       alt=f"a{i}")
        rep.wait_for_figures()
    page = rep.to_html()
    positions = [page.index(f">label{i}<") for i in range(3)]
    assert positions == sorted(positions)


def test_truth_tagged_content_is_dropped_and_takes_no_number():
    rep = Report("R", hide_truth=True)
    rep.heading("S")
    rep.paragraph("true Ks 1.2345", truth=True)
    assert rep.table(["q"], [[1]], caption="truth", truth=True) is None
    n = rep.table(["q", "v"], [["identified", 1.0], ["true", 1.2345]], caption="mixed",
                  truth_rows={1})
    assert n == 1
    assert rep.figure(b"png", caption="truth", alt="t", truth=True) is None
    assert rep.equation("K_s = 1.2345", truth=True) is None
    page = rep.to_html()
    assert "1.2345" not in page and "1.234" not in page
    assert read_tables(page)[0].rows == (("identified", "1"),)


def test_numbers_in_tables_are_right_aligned_and_formatted():
    rep = Report("R")
    rep.heading("S")
    rep.table(["v"], [[1234.5678], [1e-5], [float("inf")], [float("nan")], [7]], caption="f")
    rows = [r[0] for r in read_tables(rep.to_html())[0].rows]
    assert rows == ["1235", "1.000e-05", "∞", "n/a", "7"]


def test_matrix_equation_shows_every_entry():
    rep = Report("R")
    rep.heading("S")
    rep.matrix("K", np.array([[22.36, -19.51, 2.259, 0.5514]]))
    page = rep.to_html()
    for v in ("22.36", "19.51", "2.259", "0.5514"):
        assert f"<mn>{v}</mn>" in page
    assert "<mtable>" in page and "(1)</div>" in page
