"""``flexlab report DIR``: a lab's report again from its results folder, and the report
options ``flexlab run`` shares (title block, ``--hide-truth``, ``--pdf``)."""

from __future__ import annotations

import argparse

from flexlab.cli.common import emit

__all__ = ["add_parsers", "add_report_options", "cmd_report", "report_options_of"]


def add_report_options(sp: argparse.ArgumentParser) -> None:
    """The title block, ``--hide-truth`` and ``--pdf`` options of a report."""
    g = sp.add_argument_group("report", "the report's title block, truth and PDF")
    g.add_argument("--pdf", action="store_true", help="also write report.pdf (needs the pdf "
                   "extra: pip install 'flexlab[pdf]')")
    g.add_argument("--hide-truth", dest="hide_truth", action="store_true",
                   help="leave the virtual rig's true parameters and the identification "
                   "errors out of the report (results.json keeps them)")
    g.add_argument("--title-file", dest="title_file", metavar="FILE",
                   help="TOML file with student, group, course, instructor, date (the "
                   "options below win over it)")
    for name in ("student", "group", "course", "instructor", "date"):
        g.add_argument(f"--{name}", metavar="TEXT", help=f"{name} in the title block")


def report_options_of(args):
    """The :class:`~flexlab.report.meta.ReportOptions` of the command line, checked (the
    title file read, the PDF writer found) before anything runs."""
    from flexlab.report.assemble import report_options

    return report_options(student=args.student, group=args.group, course=args.course,
                          instructor=args.instructor, date=args.date,
                          title_file=args.title_file, hide_truth=args.hide_truth,
                          pdf=args.pdf)


def cmd_report(args) -> int:
    """Rebuild report.html (and report.pdf) and the figures of a results folder."""
    from flexlab.report.rebuild import rebuild_report

    options = report_options_of(args)
    paths = rebuild_report(args.folder, options=options)
    lines = [f"wrote {paths['report']}"] + ([f"wrote {paths['pdf']}"] if "pdf" in paths else [])
    emit(args, {k: str(v) for k, v in paths.items()}, "\n".join(lines))
    return 0


def add_parsers(sub) -> None:
    """Register ``report``."""
    sp = sub.add_parser("report", help="rebuild the report of a results folder written by "
                        "'flexlab run' (nothing is run again)")
    sp.add_argument("folder", metavar="DIR", help="the folder 'flexlab run --out' wrote")
    add_report_options(sp)
    sp.add_argument("--json", action="store_true", help="print one JSON object")
    sp.set_defaults(func=cmd_report)
