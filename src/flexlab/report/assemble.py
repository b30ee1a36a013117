"""What every lab report gets around its sections: options in, title block and footer on.

:func:`prepare_result` gives the section builders what they may show (without the
twin's truth when it is hidden); :func:`finish_report` puts on the title block, the
footer and the truth option.

Examples
--------
>>> from flexlab.report.html import Report
>>> rep = finish_report(Report("Demo"), {"lab": "rotary-flexible-link",
...                     "rig": {"kind": "virtual", "seed": 3}}, ReportOptions(built="today"))
>>> rep.footer.text()
'flexlab 0.1.0 · rotary-flexible-link · virtual rig, seed 3 · built today'
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from flexlab.report.html import Report
from flexlab.report.meta import ReportOptions, footer_from_results
from flexlab.report.truth import redact_result


def prepare_result(result, options: ReportOptions | None = None):
    """``result`` as the report's sections may see it (truth removed if hidden)."""
    options = options or ReportOptions()
    return redact_result(result) if options.hide_truth else result


def finish_report(rep: Report, results: Mapping[str, Any],
                  options: ReportOptions | None = None) -> Report:
    """Put the title block, the footer and the truth option of ``options`` on ``rep``."""
    options = options or ReportOptions()
    rep.title_block = rep.title_block.merged(options.title_block)
    rep.hide_truth = rep.hide_truth or options.hide_truth
    rep.footer = footer_from_results(results, built=options.built)
    return rep


def report_options(*, student: str | None = None, group: str | None = None,
                   course: str | None = None, instructor: str | None = None,
                   date: str | None = None, title_file=None, hide_truth: bool = False,
                   pdf: bool = False) -> ReportOptions:
    """The report options of the command line, checked before anything runs.

    The title block is read from ``title_file`` (TOML, see
    :func:`~flexlab.report.meta.load_title_block`) and the fields given here replace the
    file's. With ``pdf`` the PDF writer is checked to be installed.

    Raises
    ------
    DataError
        The title file is missing or wrong (one line saying what).
    MissingDependencyError
        ``pdf`` without the PDF extra (one line saying what to install).

    Examples
    --------
    >>> report_options(student="Ada Lovelace", hide_truth=True).title_block.student
    'Ada Lovelace'
    """
    from flexlab.report.meta import TitleBlock, load_title_block

    block = load_title_block(title_file) if title_file is not None else TitleBlock()
    block = block.merged(TitleBlock(student=student, group=group, course=course,
                                    instructor=instructor, date=date))
    if pdf:
        from flexlab.report.pdf import check_pdf_available

        check_pdf_available()
    return ReportOptions(title_block=block, hide_truth=hide_truth, pdf=pdf)
