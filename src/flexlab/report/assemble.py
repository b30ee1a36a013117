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
