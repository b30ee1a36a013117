"""The structural checks find each kind of fault (and pass a good page)."""

import pytest

from flexlab.report.check import check_html, read_tables

GOOD = ('<html><body><header><h1>R</h1></header><nav class="toc"><a href="#a">A</a>'
        '<a href="#b">B</a></nav><main><section><h2 id="a">A</h2><figure><svg></svg>'
        '<figcaption>F</figcaption></figure><table><caption>T</caption><thead><tr><th>x</th>'
        '</tr></thead><tbody><tr><td>1.5</td></tr></tbody></table><h3 id="b">B</h3>'
        '<math><mi>x</mi></math></section></main></body></html>')


def test_a_good_page_passes():
    c = check_html(GOOD)
    assert c.ok and (c.figures, c.tables, c.equations) == (1, 1, 1)


@pytest.mark.parametrize("change, problem", [
    (("<h3 id=\"b\">B</h3>", "<h4 id=\"b\">B</h4>"), "heading h4 'B' follows h2 (a level is "
                                                     "skipped)"),
    (("</header>", "<h1>again</h1></header>"), "2 h1 elements (one expected)"),
    (("<figcaption>F</figcaption>", ""), "figure 1 has no figcaption"),
    (("<caption>T</caption>", ""), "table 1 has no caption"),
    (("<thead><tr><th>x</th></tr></thead>", ""), "table 1 ('T') has no header row"),
    (("<math><mi>x</mi></math>", ""), "no MathML (<math>) in the page"),
    (('<a href="#b">B</a>', '<a href="#b">B</a><a href="#c">C</a>'), "link to #c has no "
                                                                    "target"),
    (('<a href="#b">B</a>', ""), "section 'B' is not in the table of contents"),
    (('<svg></svg>', '<svg id="a"></svg>'), "id 'a' is used 2 times"),
])
def test_each_fault_is_reported(change, problem):
    page = GOOD.replace(*change)
    assert page != GOOD
    assert problem in check_html(page).problems


def test_read_tables_gives_the_cells_as_shown():
    t = read_tables(GOOD)[0]
    assert (t.caption, t.header, t.rows) == ("T", ("x",), (("1.5",),))
    assert t.row("1.5") == ("1.5",)
    with pytest.raises(KeyError, match="table 'T' has no row 'zz'"):
        t.row("zz")
