"""The report as one HTML file to send: its tables, and its figures embedded (pure).

``to_html`` turns the Markdown the report writes into HTML: headings, paragraphs,
lists, pipe tables, bold, code, links and images. It is not a Markdown parser for any
text, only for the report's own, whose constructs these are (tests/test_html_report.py
holds every one of a real report). A figure's PNG is embedded as a data URI; a link to
a file beside the report (a table's CSV, a figure's SVG) keeps its name as text, since
the file travels without them.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

IMAGE = re.compile(r"!\[([^\]]*)\]\(([^)\s]+)\)")
LINK = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")
CODE = re.compile(r"`([^`]+)`")
BOLD = re.compile(r"\*\*([^*]+)\*\*")
STYLE = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}"
         "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
         "padding:.2em .5em;text-align:left}img{max-width:100%}code{background:#f3f3f3}")


def to_html(markdown: str, folder: Path, title: str) -> str:
    """The report's Markdown as one HTML page.

    Parameters
    ----------
    markdown : str
        report.md's text.
    folder : path
        Where its figures are (the report folder).
    title : str
        The page's title.

    Returns
    -------
    str
        A complete HTML5 document; every PNG it shows is embedded.
    """
    out, paragraph, items, rows = [], [], [], []

    def flush() -> None:
        if paragraph:
            out.append(f"<p>{' '.join(paragraph)}</p>")
            paragraph.clear()
        if items:
            out.append("<ul>" + "".join(f"<li>{i}</li>" for i in items) + "</ul>")
            items.clear()
        if rows:
            out.append(_table(rows, folder))
            rows.clear()

    for line in markdown.splitlines():
        heading = re.match(r"(#{1,6}) (.*)", line)
        if line.startswith("|"):
            if not rows:
                flush()
            rows.append(line)
            continue
        if rows:
            flush()
        if not line.strip():
            flush()
        elif heading:
            flush()
            level = len(heading[1])
            out.append(f"<h{level}>{_inline(heading[2], folder)}</h{level}>")
        elif line.startswith("- "):
            if paragraph:
                flush()
            items.append(_inline(line[2:], folder))
        elif items:   # a list item's continued line
            items[-1] += " " + _inline(line.strip(), folder)
        else:
            paragraph.append(_inline(line, folder))
    flush()
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>\n"
            + "\n".join(out) + "\n</body></html>\n")


def _table(rows: list[str], folder: Path) -> str:
    """A pipe table: its first row the header, the |---| row after it dropped."""
    cells = [[c.strip() for c in row.strip().strip("|").split("|")] for row in rows]
    body = [[_inline(c, folder) for c in r] for r in cells[1:]
            if not all(re.fullmatch(r":?-+:?", c) for c in r)]
    cells[0] = [_inline(c, folder) for c in cells[0]]
    head = "".join(f"<th>{c}</th>" for c in cells[0])
    return ("<table><thead><tr>" + head + "</tr></thead><tbody>"
            + "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in body)
            + "</tbody></table>")


def _inline(text: str, folder: Path) -> str:
    """Escape, then code, bold, images (embedded) and links; a cell's <br> stays one."""
    text = html.escape(text, quote=False).replace("&lt;br&gt;", "<br>")
    text = CODE.sub(lambda m: f"<code>{m[1]}</code>", text)
    text = BOLD.sub(lambda m: f"<strong>{m[1]}</strong>", text)
    text = IMAGE.sub(lambda m: _image(m[1], m[2], folder), text)
    return LINK.sub(lambda m: _link(m[1], m[2]), text)


def _image(alt: str, src: str, folder: Path) -> str:
    try:
        data = base64.b64encode((folder / src).read_bytes()).decode()
    except OSError:   # not drawn (or removed): the page says so rather than fail the report
        return f"<em>(figure {html.escape(src)} is missing)</em>"
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def _link(text: str, href: str) -> str:
    if re.match(r"https?://", href):
        return f'<a href="{html.escape(href)}">{text}</a>'
    return text   # a file beside the report: it does not travel with this one


def write_html(report_md: Path) -> Path:
    """report.html beside report.md.

    Parameters
    ----------
    report_md : path
        The report's Markdown file; its figures beside it.

    Returns
    -------
    Path
        The HTML file, written whole, then renamed.
    """
    report_md = Path(report_md)
    page = to_html(report_md.read_text(), report_md.parent, "quadsil campaign report")
    path = report_md.with_suffix(".html")
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(page)
    tmp.replace(path)
    return path
