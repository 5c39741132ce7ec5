"""A self-contained HTML report: figures embedded as data URIs, no network needed."""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto;
       padding: 0 1em; color: #222; line-height: 1.45; }
h1 { border-bottom: 2px solid #345; } h2 { margin-top: 2em; color: #234; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.92em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eef2f6; } td.l, th.l { text-align: left; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #555; }
.paper { color: #7a3d00; } .sim { color: #0b4f8a; } .assumed { color: #5b6b00; }
.ok { color: #176b2c; font-weight: bold; } .bad { color: #a01010; font-weight: bold; }
.note { background: #f6f6ee; border-left: 4px solid #bb9; padding: 0.5em 1em; }
code { background: #f2f2f2; padding: 0 0.2em; }
"""

# records script errors and image failures in the page itself, so a headless browser
# test can read them from the DOM (window.onerror catches uncaught errors)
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
  s.setAttribute('data-loaded', 'yes');
});
"""


def esc(x: object) -> str:
    return html.escape(str(x))


@dataclass
class Report:
    """Accumulates sections; :meth:`write` produces one HTML file."""

    title: str
    parts: list[str] = field(default_factory=list)
    n_figures: int = 0

    def h2(self, text: str, anchor: str | None = None) -> None:
        a = f' id="{esc(anchor)}"' if anchor else ""
        self.parts.append(f"<h2{a}>{esc(text)}</h2>")

    def p(self, text: str, cls: str | None = None, raw: bool = False) -> None:
        c = f' class="{cls}"' if cls else ""
        self.parts.append(f"<p{c}>{text if raw else esc(text)}</p>")

    def raw(self, markup: str) -> None:
        self.parts.append(markup)

    def figure(self, path: Path, caption: str) -> None:
        path = Path(path)
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        mime = "image/svg+xml" if path.suffix.lower() == ".svg" else "image/png"
        self.n_figures += 1
        self.parts.append(
            f'<figure><img alt="{esc(caption)}" src="data:{mime};base64,{data}">'
            f"<figcaption>Figure {self.n_figures}. {esc(caption)}</figcaption></figure>")

    def table(self, header: list[str], rows: list[list[object]],
              left_cols: int = 1, classes: list[str] | None = None) -> None:
        out = ["<table><tr>"]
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
                c = f' class="{" ".join(cl)}"' if cl else ""
                out.append(f"<td{c}>{esc(v)}</td>")
            out.append("</tr>")
        out.append("</table>")
        self.parts.append("".join(out))

    def write(self, path: Path) -> Path:
        body = "\n".join(self.parts)
        doc = (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
               f"<title>{esc(self.title)}</title><script>{_CHECK}</script>"
               f"<style>{_STYLE}</style></head><body><h1>{esc(self.title)}</h1>\n{body}\n"
               f'<div id="report-status" data-loaded="no"></div></body></html>\n')
        path = Path(path)
        path.write_text(doc, encoding="utf-8")
        return path


def fmt(v: float | None, digits: int = 3) -> str:
    if v is None:
        return "-"
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    if f != f:
        return "n/a"
    return f"{f:.{digits}g}"
