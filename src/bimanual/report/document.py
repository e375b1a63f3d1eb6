"""The reproduction report: one self-contained HTML file and a Markdown summary.

Both are written from the same :class:`Report` (built by
:func:`bimanual.experiments.reproduction.reproduce`): sections of text, tables and figures,
the parameters and the software versions (the figures embedded in the HTML as base64 PNG, so
that the file opens offline and alone).
"""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bimanual.rundir import write_atomic


@dataclass(frozen=True)
class Table:
    """A table: its header, its rows (floats shown with 4 significant digits), a caption."""

    header: Sequence[str]
    rows: Sequence[Sequence[Any]]
    caption: str = ""


@dataclass(frozen=True)
class Figure:
    """A figure's PNG file and its caption."""

    path: Path
    caption: str


@dataclass(frozen=True)
class Section:
    """A titled section: paragraphs, then tables, then figures."""

    title: str
    text: Sequence[str] = ()
    tables: Sequence[Table] = ()
    figures: Sequence[Figure] = ()


@dataclass(frozen=True)
class Report:
    """A whole report: title, introduction, verdict, sections, parameters and a footer."""

    title: str
    intro: str
    verdict: str
    sections: Sequence[Section]
    parameters: Mapping[str, Any] = field(default_factory=dict)
    footer: str = ""


def _fmt(x: Any, digits: int = 3) -> str:
    if isinstance(x, float):
        return "nan" if x != x else f"{x:.{digits}e}"
    return str(x)


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A GitHub-flavoured Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _html_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(_fmt(c))}</td>" for c in row) + "</tr>" for row in rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _img(path: Path, caption: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return (
        f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
        f"<figcaption>{html.escape(caption)}</figcaption></figure>"
    )


_STYLE = """
body{font-family:system-ui,sans-serif;max-width:980px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
table{border-collapse:collapse;margin:1em 0;font-size:.9em}
td,th{border:1px solid #bbb;padding:.25em .6em;text-align:right}
th{background:#eee}td:first-child,th:first-child{text-align:left}
figure{margin:1.5em 0}img{max-width:100%}figcaption{font-size:.9em;color:#555}
.verdict{padding:.6em 1em;background:#f6f6e8;border-left:4px solid #c90}
pre{background:#f4f4f4;padding:.8em;overflow-x:auto;font-size:.8em}
"""


def write_html(report: Report, path: Path) -> Path:
    """The self-contained HTML report."""
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>{html.escape(report.title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{html.escape(report.title)}</h1>",
        f"<p>{html.escape(report.intro)}</p>",
        f"<p class='verdict'>{html.escape(report.verdict)}</p>",
    ]
    for section in report.sections:
        parts.append(f"<h2>{html.escape(section.title)}</h2>")
        for text in section.text:
            parts.append(f"<p>{html.escape(text)}</p>")
        for table in section.tables:
            if table.caption:
                parts.append(f"<p><b>{html.escape(table.caption)}</b></p>")
            parts.append(_html_table(table.header, table.rows))
        for fig in section.figures:
            parts.append(_img(fig.path, fig.caption))
    parts.append("<h2>Parameters and software</h2>")
    parts.append(f"<pre>{html.escape(json.dumps(report.parameters, indent=2))}</pre>")
    parts.append(f"<p>{html.escape(report.footer)}</p></body></html>")
    text = "\n".join(parts)
    return write_atomic(path, lambda p: p.write_text(text, encoding="utf-8"))


def write_markdown(report: Report, path: Path) -> Path:
    """The Markdown summary (tables and figure links, no embedded images)."""
    lines = [f"# {report.title}", "", report.intro, "", f"> {report.verdict}", ""]
    for section in report.sections:
        lines += [f"## {section.title}", ""]
        for text in section.text:
            lines += [text, ""]
        for table in section.tables:
            if table.caption:
                lines += [f"**{table.caption}**", ""]
            lines += [markdown_table(table.header, table.rows), ""]
        for fig in section.figures:
            rel = fig.path.relative_to(path.parent)
            lines += [f"![{fig.caption}]({rel.as_posix()})", ""]
    lines += [report.footer, ""]
    text = "\n".join(lines)
    return write_atomic(path, lambda p: p.write_text(text, encoding="utf-8"))
