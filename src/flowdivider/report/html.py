"""A self-contained HTML report: figures embedded as data URIs, no network needed.

:class:`Report` collects numbered sections (:meth:`Report.section`; a reference to a
section by its anchor, :meth:`Report.ref`, is resolved when the page is written, so
sections can be added or reordered without renumbering any text), paragraphs, figures
and tables.  Every table sits in its own horizontally scrolling box, so a wide table
never pushes the page past its width.  A table given a ``name`` is also kept as data
(:attr:`Report.tables`, the cells as displayed), and the sentences generated from it
are kept as :class:`~flowdivider.report.claims.Claim` (:attr:`Report.claims`): the
report's JSON carries both, so each statement can be checked against its table.
"""

from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass, field
from pathlib import Path

from flowdivider.files import write_text
from flowdivider.report.claims import Claim
from flowdivider.report.numbers import fmt

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto;
       padding: 0 1em; color: #222; line-height: 1.45; }
h1 { border-bottom: 2px solid #345; } h2 { margin-top: 2em; color: #234; }
h3 { margin: 1.2em 0 0.3em; font-size: 1em; color: #234; }
.scroll { max-width: 100%; overflow-x: auto; margin: 0.8em 0; }
table { border-collapse: collapse; font-size: 0.92em; }
caption { caption-side: top; text-align: left; font-weight: 600; padding: 0.2em 0; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right;
         white-space: nowrap; }
th { background: #eef2f6; } td.l, th.l { text-align: left; }
td.wrap, th.wrap { white-space: normal; min-width: 12em; }
td.off { background: #fbe3e3; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #555; }
.paper { color: #7a3d00; } .sim { color: #0b4f8a; } .assumed { color: #5b6b00; }
.ok { color: #176b2c; font-weight: bold; } .bad { color: #a01010; font-weight: bold; }
.note { background: #f6f6ee; border-left: 4px solid #bb9; padding: 0.5em 1em; }
.warn { background: #fbeee6; border-left: 4px solid #c74; padding: 0.5em 1em; }
pre { max-width: 100%; overflow-x: auto; background: #f7f7f7; padding: 0.5em; }
code { background: #f2f2f2; padding: 0 0.2em; }
"""

# records script errors, image failures and the page's width in the page itself, so a
# headless browser test can read them from the DOM (window.onerror catches uncaught
# errors; a page wider than its window means something runs past the page edge)
_CHECK = """
window.__errors = [];
window.addEventListener('error', function (e) {
  window.__errors.push(String(e.message || (e.target && e.target.src) || e));
}, true);
(function () {
  var orig = console.error;
  console.error = function () {
    window.__errors.push(Array.prototype.join.call(arguments, ' '));
    return orig.apply(console, arguments);
  };
})();
window.addEventListener('load', function () {
  var imgs = document.images, bad = 0;
  for (var i = 0; i < imgs.length; i++) {
    if (!imgs[i].complete || imgs[i].naturalWidth === 0) { bad++; }
  }
  var s = document.getElementById('report-status');
  s.setAttribute('data-images', String(imgs.length));
  s.setAttribute('data-broken', String(bad));
  s.setAttribute('data-errors', String(window.__errors.length));
  s.setAttribute('data-error-text', window.__errors.join(' | '));
  s.setAttribute('data-page-width', String(document.documentElement.scrollWidth));
  s.setAttribute('data-view-width', String(document.documentElement.clientWidth));
  s.setAttribute('data-loaded', 'yes');
});
"""

_REF = re.compile(r"\{\{section:([A-Za-z0-9_-]+)\}\}")


def esc(x: object) -> str:
    return html.escape(str(x))


@dataclass(frozen=True)
class Cell:
    """A table cell with its own CSS class (beside the column's)."""

    text: str
    cls: str = ""

    def __str__(self) -> str:
        return self.text


@dataclass(frozen=True)
class TableData:
    """A named table as displayed: header and cells (text)."""

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    title: str = ""

    def to_dict(self) -> dict:
        return {"title": self.title, "header": list(self.header),
                "rows": [list(r) for r in self.rows]}


@dataclass
class Report:
    """Accumulates sections; :meth:`write` produces one HTML file."""

    title: str
    parts: list[str] = field(default_factory=list)
    n_figures: int = 0
    sections: dict[str, int] = field(default_factory=dict)
    tables: dict[str, TableData] = field(default_factory=dict)
    claims: list[Claim] = field(default_factory=list)

    def section(self, text: str, anchor: str) -> int:
        """A numbered section heading ``N. text``; returns ``N``."""
        if anchor in self.sections:
            raise ValueError(f"section anchor {anchor!r} used twice")
        n = len(self.sections) + 1
        self.sections[anchor] = n
        self.parts.append(f'<h2 id="{esc(anchor)}">{n}. {esc(text)}</h2>')
        return n

    @staticmethod
    def ref(anchor: str) -> str:
        """``Section N`` of the section ``anchor``, resolved when the page is written
        (the section may come later)."""
        return f"{{{{section:{anchor}}}}}"

    def h2(self, text: str, anchor: str | None = None) -> None:
        """An unnumbered heading."""
        a = f' id="{esc(anchor)}"' if anchor else ""
        self.parts.append(f"<h2{a}>{esc(text)}</h2>")

    def h3(self, text: str) -> None:
        self.parts.append(f"<h3>{esc(text)}</h3>")

    def p(self, text: str, cls: str | None = None, raw: bool = False) -> None:
        c = f' class="{cls}"' if cls else ""
        self.parts.append(f"<p{c}>{text if raw else esc(text)}</p>")

    def raw(self, markup: str) -> None:
        self.parts.append(markup)

    def claim(self, *claims: Claim) -> str:
        """Record ``claims`` (checked against their tables); returns their texts joined
        by spaces, for the paragraph that prints them."""
        self.claims.extend(claims)
        return " ".join(c.text for c in claims if c.text)

    def claims_paragraph(self, items: list[Claim | str], cls: str | None = None) -> None:
        """A paragraph of claims (recorded, :meth:`claim`; printed as their text) and
        plain sentences, in order; a claim without text adds nothing to the page."""
        parts = [self.claim(x) if isinstance(x, Claim) else x for x in items]
        self.p(" ".join(t for t in parts if t), cls)

    def figure(self, path: Path, caption: str) -> None:
        path = Path(path)
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        mime = "image/svg+xml" if path.suffix.lower() == ".svg" else "image/png"
        self.n_figures += 1
        self.parts.append(
            f'<figure><img alt="{esc(caption)}" src="data:{mime};base64,{data}">'
            f"<figcaption>Figure {self.n_figures}. {esc(caption)}</figcaption></figure>")

    def table(self, header: list[str], rows: list[list[object]],
              left_cols: int = 1, classes: list[str] | None = None, *,
              name: str | None = None, title: str | None = None) -> None:
        """A table in its own scrolling box.  ``classes``: a CSS class per column;
        a :class:`Cell` adds its own.  ``name`` keeps it as :attr:`tables` [name]
        (claims refer to it by that name); ``title`` is its caption."""
        out = ['<div class="scroll"><table>']
        if title:
            out.append(f"<caption>{esc(title)}</caption>")
        out.append("<tr>")
        for j, h in enumerate(header):
            c = ' class="l"' if j < left_cols else ""
            out.append(f"<th{c}>{esc(h)}</th>")
        out.append("</tr>")
        for row in rows:
            out.append("<tr>")
            for j, v in enumerate(row):
                cl = ["l"] if j < left_cols else []
                if classes and j < len(classes) and classes[j]:
                    cl.append(classes[j])
                if isinstance(v, Cell) and v.cls:
                    cl.append(v.cls)
                c = f' class="{" ".join(cl)}"' if cl else ""
                out.append(f"<td{c}>{esc(v)}</td>")
            out.append("</tr>")
        out.append("</table></div>")
        self.parts.append("".join(out))
        if name is not None:
            if name in self.tables:
                raise ValueError(f"table name {name!r} used twice")
            self.tables[name] = TableData(tuple(map(str, header)),
                                          tuple(tuple(map(str, r)) for r in rows), title or "")

    def _resolve(self, text: str) -> str:
        def sub(m: re.Match) -> str:
            if m.group(1) not in self.sections:
                raise ValueError(f"reference to an unknown section {m.group(1)!r}")
            return f"Section {self.sections[m.group(1)]}"

        return _REF.sub(sub, text)

    def resolved_claims(self) -> list[Claim]:
        """:attr:`claims` with section references resolved; each names known tables."""
        out = []
        for c in self.claims:
            missing = [t for t in c.tables if t not in self.tables]
            if missing:
                raise ValueError(f"claim {c.text!r} refers to unknown table(s) {missing}")
            out.append(Claim(self._resolve(c.text), c.tables, c.kind, c.args, c.holds))
        return out

    def write(self, path: Path) -> Path:
        """The page, written atomically (:func:`flowdivider.files.write_text`)."""
        self.resolved_claims()  # every claim refers to a table of this page
        body = self._resolve("\n".join(self.parts))
        doc = (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
               f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
               f"<title>{esc(self.title)}</title><script>{_CHECK}</script>"
               f"<style>{_STYLE}</style></head><body><h1>{esc(self.title)}</h1>\n{body}\n"
               f'<div id="report-status" data-loaded="no"></div></body></html>\n')
        return write_text(Path(path), doc)


__all__ = ["Cell", "Report", "TableData", "esc", "fmt"]
