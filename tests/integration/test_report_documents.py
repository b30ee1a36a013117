"""The three labs' reports as documents: structure, MathML, PDF without split tables, the
numbers in the tables against results.json, hidden truth, and a rebuild from the folder."""

import json
import re
from dataclasses import replace

import pytest

from flexlab.labs.registry import load_lab
from flexlab.report.check import check_html, read_tables, split_tables
from flexlab.report.meta import ReportOptions, TitleBlock
from flexlab.report.outputs import write_lab_outputs
from flexlab.report.rebuild import load_results_folder, rebuild_report

LABS = ("rotary-flexible-link", "rotary-flexible-joint", "linear-flexible-joint")
TITLE = TitleBlock(student="Ada Lovelace", group="B3", course="MECH 467",
                   instructor="N. Wiener", date="2026-12-15")


@pytest.fixture(scope="module", params=LABS)
def lab(request, tmp_path_factory):
    result = load_lab(request.param).run()
    out = tmp_path_factory.mktemp(request.param) / "out"
    write_lab_outputs(result, out, options=ReportOptions(title_block=TITLE, pdf=True))
    return request.param, result, out


def test_report_passes_the_structural_checks_and_has_mathml(lab):
    _, _, out = lab
    page = (out / "report.html").read_text()
    check = check_html(page)
    assert check.problems == ()
    assert check.equations >= 2  # the state-space matrices at least
    assert "<dt>Student</dt><dd>Ada Lovelace</dd>" in page
    assert re.search(r"flexlab \d+\.\d+\.\d+ · [a-z-]+ · virtual rig, seed 0 · built ", page)


def test_pdf_opens_and_no_table_is_split(lab):
    from pypdf import PdfReader

    _, _, out = lab
    reader = PdfReader(str(out / "report.pdf"))
    assert len(reader.pages) > 3
    assert split_tables(out / "report.pdf") == []


def test_figures_are_200_dpi_png_and_svg(lab):
    from PIL import Image

    _, _, out = lab
    pngs = sorted((out / "figures").glob("*.png"))
    assert pngs and len(pngs) == len(list((out / "figures").glob("*.svg")))
    for p in pngs:
        dpi = Image.open(p).info["dpi"]
        assert round(dpi[0]) >= 200


def _number(cell: str) -> float:
    return float(cell.replace("−", "-"))


#: Where each lab's report shows the stiffness: (caption contains, first cell, value column).
STIFFNESS_ROW = {"rotary-flexible-link": ("modelling results", "stiffness", 2),
                 "rotary-flexible-joint": ("modelling results", "stiffness", 2),
                 "linear-flexible-joint": ("Identify(p1, p2, Period)", "Ks = Mc2 ω_n²", 1)}


def test_model_tables_show_the_identified_numbers(lab):
    """The stiffness and the A matrix against results.json: a wrong number in the page fails."""
    name, result, out = lab
    r = json.loads((out / "results.json").read_text())
    tables = read_tables((out / "report.html").read_text())
    caption, first, col = STIFFNESS_ROW[name]
    table = next(t for t in tables if caption in t.caption)
    assert _number(table.row(first)[col]) == pytest.approx(r["parameters"]["used"]["Ks"],
                                                            rel=5e-4)
    model = next(t for t in tables if any(row[1:2] == ("A",) for row in t.rows))
    a_cell = next(row[2] for row in model.rows if row[1:2] == ("A",))
    shown = [_number(v.replace(" ", "")) for v in re.findall(r"[−-]? ?\d+(?:\.\d+)?", a_cell)]
    expected = [v for row in r["model"]["A"] for v in row]
    assert len(shown) == len(expected)
    for v, e in zip(shown, expected, strict=True):
        assert v == pytest.approx(e, rel=5e-4, abs=1e-12)


def test_specification_table_shows_the_measured_values(lab):
    name, _, out = lab
    r = json.loads((out / "results.json").read_text())
    t = next(t for t in read_tables((out / "report.html").read_text())
             if t.caption.startswith(f"Table {t.id.split('-')[1]}: Specification checks"))
    shown = [row for row in t.rows if row[1] and row[3] not in ("", "n/a")]
    stages = [k for k in r if isinstance(r[k], dict) and "specs" in r[k]]
    expected = [v["value"] for s in stages for v in r[s]["specs"].values()
                if isinstance(v["value"], float)]
    values = [_number(row[3]) for row in shown]
    assert len(values) == len(expected)
    for v, e in zip(values, expected, strict=True):
        assert v == pytest.approx(e, rel=5e-4, abs=1e-9)


SENTINEL = 9.87654321


def test_hide_truth_leaves_no_true_value_in_the_page(lab, tmp_path):
    """The twin's truth replaced by a sentinel: shown without --hide-truth, gone with it."""
    from flexlab.report.lab_report import build_report

    _, result, _ = lab
    marked = replace(result, rig={**result.rig, "true_parameters": {
        k: SENTINEL for k in result.rig["true_parameters"]}})
    shown = build_report(marked, figures_dir=tmp_path, options=ReportOptions()).to_html()
    hidden = build_report(marked, figures_dir=tmp_path,
                          options=ReportOptions(hide_truth=True)).to_html()
    def visible(page):  # the text a reader sees (figure labels included, path data not)
        return re.sub(r"<[^>]+>", " ", page)

    sentinel = r"(?<![\d.])9\.87"
    assert re.search(sentinel, visible(shown))  # the report does show the truth by default
    assert not re.search(sentinel + r"|true Ks|identification error", visible(hidden))


def test_rebuild_from_the_folder_gives_the_same_tables_and_text(lab):
    _, _, out = lab
    before = (out / "report.html").read_text()
    folder = load_results_folder(out)
    assert set(folder.runs) == {p.stem for p in (out / "data").glob("*.csv")}
    paths = rebuild_report(out, options=ReportOptions(title_block=TITLE))
    after = paths["report"].read_text()
    assert read_tables(after) == read_tables(before)

    def text(page):
        page = re.sub(r"<svg.*?</svg>", "", page, flags=re.S)
        return re.sub(r"built [^<·]*", "", re.sub(r"<[^>]+>", " ", page)).split()

    assert text(after) == text(before)
    assert not (out / "report.pdf").exists()  # the old PDF no longer matched: removed


def _mark_truth(value, *, inside=False):
    """Every number under a truth-tagged key replaced by the sentinel."""
    from flexlab.report.truth import is_truth_key

    if isinstance(value, dict):
        return {k: _mark_truth(v, inside=inside or is_truth_key(k)) for k, v in value.items()}
    if isinstance(value, list):
        return [_mark_truth(v, inside=inside) for v in value]
    if inside and isinstance(value, (int, float)) and not isinstance(value, bool):
        return SENTINEL
    return value


def test_hidden_truth_leaves_no_truth_tagged_value_anywhere_in_the_page(lab, tmp_path):
    """Every truth-tagged number of the results and of the runs' provenance (the twin's
    parameters, its modes, its true frequencies) set to a sentinel: shown by default where
    the report prints them, none of them with --hide-truth."""
    from flexlab.report.lab_report import build_report
    from flexlab.runs import Run

    _, result, out = lab
    recorded = _mark_truth(json.loads((out / "results.json").read_text()))
    runs = {k: Run(r.time, r.signals, _mark_truth(r.meta)) for k, r in result.runs.items()}
    marked = replace(result, recorded=recorded, runs=runs)
    hidden = build_report(marked, figures_dir=tmp_path,
                          options=ReportOptions(hide_truth=True)).to_html()
    assert not re.search(r"(?<![\d.])9\.87", re.sub(r"<[^>]+>", " ", hidden))


def test_the_report_command_rebuilds_the_folder_and_keeps_unchanged_pngs(lab, capsys):
    """``flexlab report DIR`` twice: the title block from the options, the same tables, the
    marker's file list up to date, and each figure drawn the same keeps its PNG."""
    from flexlab.cli import main
    from flexlab.report.folder_checks import read_marker

    _, _, out = lab
    capsys.readouterr()
    assert main(["report", str(out), "--json"]) == 0
    first = {p.name: p.read_bytes() for p in (out / "figures").glob("*.png")}
    tables = read_tables((out / "report.html").read_text())
    capsys.readouterr()
    assert main(["report", str(out), "--student", "Grace Hopper", "--json"]) == 0
    paths = json.loads(capsys.readouterr().out)
    assert paths["report"] == str(out / "report.html")
    page = (out / "report.html").read_text()
    assert "<dt>Student</dt><dd>Grace Hopper</dd>" in page
    assert read_tables(page) == tables
    assert {p.name: p.read_bytes() for p in (out / "figures").glob("*.png")} == first
    marker = read_marker(out / ".flexlab-output")
    figures = sorted(f for f in marker["files"] if f.startswith("figures/"))
    assert figures == sorted(f"figures/{p.name}" for p in (out / "figures").iterdir())
    assert "report.html" in marker["files"] and "report.pdf" not in marker["files"]


def test_report_rebuilds_a_folder_written_by_flexlab_run(tmp_path, capsys):
    """The command-line run writes each rig run as it ends, before the tracking stage adds
    its derived signals (the cart's dx = x_2 - x_c): the rebuild derives them again and
    reads the LQI's integral column (``integral_error_m_s``) by its own name."""
    from flexlab.cli import main
    from flexlab.datafiles import read_run

    out = tmp_path / "cart"
    assert main(["run", "linear-flexible-joint", "--out", str(out)]) == 0
    rig = read_run(out / "data" / "lqi_rig.csv")
    assert "integral_error" in rig.signals and "integral_error_m" not in rig.signals
    tables = read_tables((out / "report.html").read_text())
    capsys.readouterr()
    assert main(["report", str(out)]) == 0
    assert read_tables((out / "report.html").read_text()) == tables
