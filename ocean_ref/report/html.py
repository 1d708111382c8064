"""``report.html``: one self-contained file (inline CSS, PNGs as base64 data URIs, no scripts)."""

from __future__ import annotations

import base64
from html import escape

from .model import HeadlineRow, Report, Section, Table, format_value

CSS = """
body{font:15px/1.45 system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1100px;margin:2em auto;
     padding:0 1em;color:#1d232a;background:#fff}
h1{font-size:1.6em;margin-bottom:.2em} h2{font-size:1.25em;border-bottom:1px solid #d8dde3;
     padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-variant-numeric:tabular-nums}
th,td{border:1px solid #d8dde3;padding:.25em .6em;text-align:right}
th{background:#f2f4f7} td:first-child,th:first-child{text-align:left}
caption{caption-side:top;text-align:left;font-style:italic;color:#56606b;padding-bottom:.3em}
.verdict{padding:.4em .7em;border-radius:4px;margin:.5em 0;display:inline-block}
.pass{background:#e3f4e6;color:#185c27} .fail{background:#fbe4e4;color:#8a1c1c}
.info{background:#eef1f5;color:#2d3a48}
figure{margin:.8em 0;display:inline-block;vertical-align:top;max-width:100%}
figure img{max-width:100%;min-width:320px;border:1px solid #d8dde3;image-rendering:pixelated}
figcaption{font-size:.9em;color:#56606b;max-width:640px}
.summary{font-size:1.05em;color:#2d3a48} .notes li{margin:.2em 0}
"""

_CLASS = {True: "pass", False: "fail", None: "info"}
_MARK = {True: "PASS", False: "FAIL", None: "INFO"}


def table_html(t: Table, ok_column: list[bool | None] | None = None) -> str:
    head = "".join(f"<th>{escape(str(c))}</th>" for c in t.columns)
    rows = []
    for i, r in enumerate(t.rows):
        cells = [f"<td>{escape(format_value(c))}</td>" for c in r]
        if ok_column is not None:  # colour the last cell (the verdict)
            cells[-1] = f'<td class="{_CLASS[ok_column[i]]}">{escape(format_value(r[-1]))}</td>'
        rows.append("<tr>" + "".join(cells) + "</tr>")
    cap = f"<caption>{escape(t.caption)}</caption>" if t.caption else ""
    return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"


def section_html(s: Section) -> str:
    out = [f"<section><h2>{escape(s.title)}</h2>"]
    if s.verdict:
        out.append(f'<div class="verdict {_CLASS[s.ok]}"><b>{_MARK[s.ok]}</b>: {escape(s.verdict)}</div>')
    if s.isolates:
        out.append(f"<p>Isolates: {escape(s.isolates)}</p>")
    out += [table_html(t) for t in s.tables]
    for im in s.images:
        data = base64.b64encode(im.png).decode("ascii")
        cap = f"<figcaption>{escape(im.caption)}</figcaption>" if im.caption else ""
        out.append(f'<figure><img alt="{escape(im.caption or im.name)}" src="data:image/png;base64,{data}">'
                   f"{cap}</figure>")
    if s.notes:
        out.append('<ul class="notes">' + "".join(f"<li>{escape(n)}</li>" for n in s.notes) + "</ul>")
    out.append("</section>")
    return "\n".join(out)


def render_html(report: Report) -> str:
    body = [f"<h1>{escape(report.title)}</h1>"]
    if report.summary:
        body.append(f'<p class="summary">{escape(report.summary)}</p>')
    if report.headline:
        t = Table(list(HeadlineRow.COLUMNS), [r.cells() for r in report.headline],
                  "Headline: one line per experiment")
        body.append(table_html(t, [r.ok for r in report.headline]))
    body += [section_html(s) for s in report.sections]
    if report.meta:
        body.append("<section><h2>Provenance</h2>"
                    + table_html(Table(["key", "value"], [[k, v] for k, v in report.meta.items()]))
                    + "</section>")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{escape(report.title)}</title><style>{CSS}</style></head>\n<body>\n"
            + "\n".join(body) + "\n</body></html>\n")
