"""The title block from options and TOML, the footer, the options."""

import pytest

from flexlab.errors import DataError
from flexlab.report.meta import (
    ReportOptions,
    TitleBlock,
    footer_from_results,
    load_title_block,
)


def test_title_block_from_toml_top_level_or_table(tmp_path):
    p = tmp_path / "report.toml"
    p.write_text('student = "Ada Lovelace"\ngroup = 3\ndate = 2026-12-15\n')
    assert load_title_block(p) == TitleBlock(student="Ada Lovelace", group="3",
                                             date="2026-12-15")
    p.write_text('[title]\ncourse = "MECH 467"\ninstructor = "N. Wiener"\n')
    assert load_title_block(p).to_dict() == {"student": None, "group": None,
                                             "course": "MECH 467", "instructor": "N. Wiener",
                                             "date": None}


def test_options_win_over_the_file():
    file = TitleBlock(student="From file", group="B3")
    assert file.merged(TitleBlock(student="Option")).fields()[:2] == [
        ("Student", "Option"), ("Group", "B3")]


def test_bad_title_files_give_one_clear_line(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text('studnet = "typo"\n')
    with pytest.raises(DataError) as exc:
        load_title_block(p)
    assert str(exc.value) == (f"{p}: unknown field(s) studnet; the title block has student, "
                              "group, course, instructor, date")
    p.write_text("student = \n")
    with pytest.raises(DataError, match=r"^title block file .* is not valid TOML: "):
        load_title_block(p)
    with pytest.raises(DataError, match=r"does not exist$"):
        load_title_block(tmp_path / "missing.toml")
    p.write_text("student = [1, 2]\n")
    with pytest.raises(DataError, match=r"student must be text; got \[1, 2\]"):
        load_title_block(p)


def test_footer_from_results():
    f = footer_from_results({"lab": "rotary-flexible-joint", "flexlab_version": "0.1.0",
                             "rig": {"kind": "virtual", "seed": 1}}, built="2026-12-15 10:00")
    assert f.text() == ("flexlab 0.1.0 · rotary-flexible-joint · virtual rig, seed 1 · "
                        "built 2026-12-15 10:00")
    assert ReportOptions(hide_truth=True).to_dict()["hide_truth"] is True


def test_report_options_from_the_command_line(tmp_path):
    from flexlab.report.assemble import report_options

    p = tmp_path / "t.toml"
    p.write_text('student = "File"\ncourse = "MECH 467"\n')
    opts = report_options(student="Option", title_file=p, hide_truth=True, pdf=True)
    assert opts.title_block == TitleBlock(student="Option", course="MECH 467")
    assert opts.hide_truth and opts.pdf
    with pytest.raises(DataError, match="does not exist"):
        report_options(title_file=tmp_path / "none.toml")
