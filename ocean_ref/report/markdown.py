"""``report.md``: the report as Markdown, referencing the PNG files written next to it."""

from __future__ import annotations

from .model import HeadlineRow, Report, Section, Table, format_value


def _cell(x) -> str:
    return format_value(x).replace("|", "\\|").replace("\n", " ")


def table_md(t: Table) -> list[str]:
    out = []
    if t.caption:
        out += [f"*{t.caption}*", ""]
    out.append("| " + " | ".join(_cell(c) for c in t.columns) + " |")
    out.append("|" + "|".join("---" for _ in t.columns) + "|")
    out += ["| " + " | ".join(_cell(c) for c in r) + " |" for r in t.rows]
    return out + [""]


def _verdict(text: str, ok: bool | None) -> str:
    mark = {True: "PASS", False: "FAIL", None: "INFO"}[ok]
    return f"**{mark}**: {text}"


def section_md(s: Section) -> list[str]:
    out = [f"## {s.title}", ""]
    if s.verdict:
        out += [_verdict(s.verdict, s.ok), ""]
    if s.isolates:
        out += [f"Isolates: {s.isolates}", ""]
    for t in s.tables:
        out += table_md(t)
    for im in s.images:
        out += [f"![{im.name.removesuffix('.png')}]({im.name})", ""]
        if im.caption:
            out += [f"*{im.caption}*", ""]
    out += [f"- {n}" for n in s.notes]
    return out + ([""] if s.notes else [])


def render_markdown(report: Report) -> str:
    out = [f"# {report.title}", ""]
    if report.summary:
        out += [report.summary, ""]
    if report.headline:
        rows = [r.cells() for r in report.headline]
        out += table_md(Table(list(HeadlineRow.COLUMNS), rows, "Headline: one line per experiment"))
    for s in report.sections:
        out += section_md(s)
    if report.meta:
        out += ["## Provenance", ""]
        out += table_md(Table(["key", "value"], [[k, v] for k, v in report.meta.items()]))
    return "\n".join(out).rstrip() + "\n"
