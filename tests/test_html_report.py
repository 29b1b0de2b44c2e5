"""report.html: the report in one file, its figures embedded and its tables whole."""

import re
from html.parser import HTMLParser
from pathlib import Path

import quadsil
from run_analysis.html_report import to_html
from run_analysis.report import build_report


class Tags(HTMLParser):
    """Counts each start tag and collects the img sources; fails on a stray end tag."""

    def __init__(self) -> None:
        super().__init__()
        self.counts, self.sources, self.open = {}, [], []

    def handle_starttag(self, tag, attrs):
        self.counts[tag] = self.counts.get(tag, 0) + 1
        if tag == "img":
            self.sources.append(dict(attrs)["src"])
        if tag not in ("img", "meta", "br"):
            self.open.append(tag)

    def handle_endtag(self, tag):
        assert self.open.pop() == tag, f"</{tag}> closes another element"


def test_report_html_embeds_every_figure_and_holds_every_table_row(tmp_path):
    for controller in ("pid", "backstepping"):
        quadsil.campaign({"controllers": [controller], "noises": ["white", "brown"],
                          "scales": [1.0], "injections": ["actuator"], "seeds": 2,
                          "duration": 2.0, "params": ["quad_plant:reference_times=[0.0,0.5]"]},
                         out=tmp_path / controller, engine="batch", progress=lambda line: None)
    md = build_report(tmp_path, tmp_path / "report")
    page = (md.parent / "report.html").read_text()
    tags = Tags()
    tags.feed(page)
    assert tags.open == []
    text = md.read_text()
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(figures) == 2 and len(tags.sources) == len(figures)
    assert all(src.startswith("data:image/png;base64,") for src in tags.sources)
    rows = [line for line in text.splitlines() if line.startswith("|")
            and not re.fullmatch(r"\|(---\|)+", line)]
    assert tags.counts["tr"] == len(rows)
    assert "href=" not in page.replace('href="http', "")   # no link to a file left behind
    for heading in re.findall(r"^#+ (.*)$", text, re.M):
        assert heading.replace("&", "&amp;") in page


def test_the_report_s_markdown_constructs_each_become_html():
    page = to_html("# T\n\nline one\nline two\n\n- **a** `x` [w.md](w.md)\n  more\n\n"
                   "| h1 | h2 |\n|---|---|\n| 1 < 2 | [x](https://e.org) |\n", None, "t")
    assert "<h1>T</h1>" in page and "<p>line one line two</p>" in page
    assert "<li><strong>a</strong> <code>x</code> w.md more</li>" in page
    assert "<td>1 &lt; 2</td><td><a href=\"https://e.org\">x</a></td>" in page
    # a figure that was not drawn: said, not a failed report
    assert "<em>(figure gone.png is missing)</em>" in to_html("![g](gone.png)", Path("/nonexistent"), "t")
