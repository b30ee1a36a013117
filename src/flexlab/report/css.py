"""The report's style sheet: for the screen and for print (PDF, or a browser's print).

Print rules: A4 pages with page numbers and the footer line in the bottom margin, no
table split across pages, no heading left alone at the foot of a page, captions kept
with their figures and tables.
"""

from __future__ import annotations

SCREEN = """
:root{--ink:#222;--rule:#bbb;--soft:#f4f4f4}
body{font-family:'DejaVu Sans',system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;
max-width:980px;margin:2em auto;padding:0 1em;color:var(--ink);line-height:1.45}
h1{font-size:1.6em;margin:0 0 .3em 0}
h2{font-size:1.3em;margin-top:1.8em;border-bottom:1px solid var(--rule)}
h3{font-size:1.12em;margin-top:1.4em}
h4,h5,h6{font-size:1em;margin-top:1.2em}
header.title-block{border-bottom:2px solid #444;padding-bottom:.6em;margin-bottom:1.2em}
header.title-block .subtitle{font-size:1.05em;color:#444;margin:.1em 0 .7em 0}
dl.title-fields{display:grid;grid-template-columns:max-content 1fr;gap:.15em 1.2em;margin:0}
dl.title-fields dt{font-weight:600}
dl.title-fields dd{margin:0;min-width:16em}
dl.title-fields dd.blank{border-bottom:1px solid #888}
nav.toc{background:var(--soft);padding:.6em 1.2em;margin:1em 0 1.6em 0}
nav.toc h2{border:0;margin:.2em 0 .4em 0;font-size:1.1em}
nav.toc ol{margin:.1em 0;padding-left:0;list-style:none}
nav.toc ol ol{padding-left:1.3em}
nav.toc li{margin:.1em 0}
nav.toc a{text-decoration:none;color:#124}
table{border-collapse:collapse;margin:.6em 0 1.4em 0;font-size:.92em}
th,td{border:1px solid var(--rule);padding:.25em .6em;text-align:left;vertical-align:top}
th{background:#eee}
td.num{text-align:right;font-variant-numeric:tabular-nums;font-family:'DejaVu Sans Mono',
ui-monospace,monospace}
caption{caption-side:top;text-align:left;font-weight:600;padding:.3em 0}
figure{margin:1.2em 0}
figure img,figure svg.plot{max-width:100%;height:auto;display:block}
figure svg.plot{width:100%}
figcaption{font-size:.92em;color:#333;margin-top:.3em}
.pass{color:#17641b;font-weight:600}.fail{color:#b00020;font-weight:600}
p.question{margin:.9em 0 .25em 0}
p.answer{margin:.25em 0 .6em 1.4em}
ol.steps{margin:.3em 0 .8em 0}
.note{background:#f6f6f0;border-left:4px solid #c9c28a;padding:.5em .8em}
code,pre{font-family:'DejaVu Sans Mono',ui-monospace,monospace;font-size:.9em}
pre{background:var(--soft);padding:.5em;overflow-x:auto}
math{font-family:'STIX Two Math','Cambria Math','Latin Modern Math','DejaVu Math TeX Gyre',
math}
div.equation{display:flex;align-items:center;margin:.8em 0;overflow-x:auto}
div.equation .eq-body{flex:1;text-align:center}
div.equation .eq-number{flex:none;padding-left:1em}
section.appendix-start{border-top:2px solid #444;margin-top:2.5em}
footer.report-footer{margin-top:3em;border-top:1px solid var(--rule);padding-top:.4em;
font-size:.85em;color:#555}
"""

PRINT = """
@page{size:A4;margin:18mm 16mm 20mm 16mm;
@bottom-right{content:"page " counter(page) " of " counter(pages);font-size:8pt;color:#555;
font-family:'DejaVu Sans',sans-serif}
@bottom-left{content:var(--footer-text, "");font-size:8pt;color:#555;
font-family:'DejaVu Sans',sans-serif}}
@media print{
body{max-width:none;margin:0;padding:0;font-size:10pt;line-height:1.35}
table{font-size:8.5pt}
h1,h2,h3,h4,h5,h6{break-after:avoid;page-break-after:avoid;break-inside:avoid}
table,figure,div.equation,pre,.note{break-inside:avoid;page-break-inside:avoid}
tr,caption,figcaption{break-inside:avoid;page-break-inside:avoid}
caption{break-after:avoid}
figure svg.plot,figure img{break-inside:avoid;max-height:235mm}
nav.toc{break-after:page;background:none;padding:0}
nav.toc a::after{content:leader('.') target-counter(attr(href), page)}
a{color:inherit;text-decoration:none}
p{orphans:3;widows:3}
section.appendix-start{break-before:page}
}
"""


def stylesheet(footer_text: str = "") -> str:
    """The whole style sheet, with ``footer_text`` in the bottom-left page margin."""
    quoted = '"' + footer_text.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return SCREEN + PRINT.replace('var(--footer-text, "")', quoted)
