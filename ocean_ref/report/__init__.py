"""Report writer of the judge: HTML (self-contained) and Markdown from a list of sections.

Fill a :class:`Report` (headline rows, then :class:`Section` objects holding :class:`Table`,
:class:`Image` and notes; plots are matplotlib figures turned into images with
:func:`Image` + :func:`figure_png`) and call :func:`write_report`. Every file is written atomically
(temporary file + rename), images first and the reports last, so a report never points to a missing
picture.

Examples
--------
>>> from ocean_ref.report import Report, Section, Table, write_report
>>> rep = Report("demo", sections=[Section("one", verdict="fine", ok=True,
...              tables=[Table(["metric", "value"], [["mae", 1e-4]])])])
>>> paths = write_report(rep, "/tmp/ocean-ref-demo-report")   # doctest: +SKIP
"""

from __future__ import annotations

from pathlib import Path

from realtime.exr import atomic_write_bytes

from .figures import array_png, error_map_png, false_colour, figure_png, new_figure, preview_png
from .html import render_html
from .markdown import render_markdown
from .model import HeadlineRow, Image, Report, Section, Table, format_value

__all__ = ["Report", "Section", "Table", "Image", "HeadlineRow", "format_value", "write_report",
           "render_html", "render_markdown", "figure_png", "new_figure", "preview_png", "array_png",
           "error_map_png", "false_colour"]


def write_report(report: Report, out_dir: str | Path, *, html_name: str = "report.html",
                 md_name: str = "report.md") -> dict[str, Path]:
    """Write the PNGs, ``report.md`` and ``report.html`` into ``out_dir``; returns name -> path.

    Raises
    ------
    realtime.errors.ImageIOError
        The folder cannot be created or written (nothing partial is left behind by a failed file).
    ocean_ref.errors.UsageError
        Two images share a name.
    """
    out = Path(out_dir)
    images = report.images()
    html, md = render_html(report), render_markdown(report)
    written: dict[str, Path] = {}
    for im in images:
        atomic_write_bytes(out / im.name, im.png)
        written[im.name] = out / im.name
    atomic_write_bytes(out / md_name, md.encode("utf-8"))
    written[md_name] = out / md_name
    atomic_write_bytes(out / html_name, html.encode("utf-8"))
    written[html_name] = out / html_name
    return written
