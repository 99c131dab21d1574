"""A self-contained HTML page: inline CSS, figures as base64 PNG ``data:`` URIs, no external
resource of any kind (it opens offline, from a mail attachment, from a CI artifact).

A small inline script records, once the page has loaded, each image's ``naturalWidth`` in a
``data-natural-width`` attribute and the count of images that failed to decode in
``<div id="img-status" data-total=.. data-broken=..>``: a headless browser's DOM dump then
shows whether every figure really rendered.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from matplotlib.figure import Figure

__all__ = ["Cell", "HtmlReport"]


@dataclass(frozen=True)
class Cell:
    """A table cell with a CSS class (``neg``: green, ``pos``: red) and line breaks at ``\n``.

    Plain values are never coloured: the caller decides what is significant."""

    text: str
    cls: str = ""


_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:2em auto;max-width:72em;
padding:0 1em;color:#222}
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ddd;padding-bottom:.2em;
margin-top:2em}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}.wide{overflow-x:auto}
th,td{border:1px solid #ccc;padding:.25em .5em;text-align:right}td{white-space:nowrap}
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #eee}
figcaption{font-size:.85em;color:#555}
.note{font-size:.9em;color:#444}.neg{color:#1a7f37}.pos{color:#b42318}
code{background:#f5f5f5;padding:0 .2em}
"""

_SCRIPT = """
window.addEventListener('load', function () {
  var imgs = document.querySelectorAll('img'), broken = 0;
  imgs.forEach(function (im) {
    im.setAttribute('data-natural-width', String(im.naturalWidth));
    if (!im.complete || im.naturalWidth === 0) { broken += 1; }
  });
  var s = document.getElementById('img-status');
  s.setAttribute('data-total', String(imgs.length));
  s.setAttribute('data-broken', String(broken));
  s.setAttribute('data-page-width', String(document.documentElement.scrollWidth));
  s.textContent = imgs.length + ' figures, ' + broken + ' failed to load';
});
"""


class HtmlReport:
    """Build a page section by section, then :meth:`write` it."""

    def __init__(self, title: str) -> None:
        self.title = title
        self._parts: list[str] = [f"<h1>{html.escape(title)}</h1>"]

    def heading(self, text: str) -> None:
        self._parts.append(f"<h2>{html.escape(text)}</h2>")

    def paragraph(self, text: str, *, cls: str = "note") -> None:
        self._parts.append(f'<p class="{cls}">{html.escape(text)}</p>')

    def table(self, header: Sequence[str], rows: Sequence[Sequence[object]]) -> None:
        head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
        body = []
        for row in rows:
            cells = []
            for c in row:
                if isinstance(c, Cell):
                    text = "<br>".join(html.escape(part) for part in c.text.split("\n"))
                    cls = f' class="{c.cls}"' if c.cls else ""
                else:
                    text, cls = html.escape(str(c)), ""
                cells.append(f"<td{cls}>{text}</td>")
            body.append("<tr>" + "".join(cells) + "</tr>")
        self._parts.append(
            f'<div class="wide"><table><thead><tr>{head}</tr></thead>'
            f"<tbody>{''.join(body)}</tbody></table></div>"
        )

    def image(self, png: bytes, caption: str, *, alt: str | None = None) -> None:
        """Embed PNG bytes (base64 data URI) with a caption."""
        data = base64.b64encode(png).decode("ascii")
        alt_text = html.escape(alt or caption)
        self._parts.append(
            f'<figure><img alt="{alt_text}" src="data:image/png;base64,{data}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        )

    def figure(self, fig: Figure, caption: str, *, dpi: int = 80) -> None:
        """Render a matplotlib figure to PNG in memory and embed it."""
        from io import BytesIO

        buf = BytesIO()
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight", metadata={"Software": None})
        self.image(buf.getvalue(), caption)

    def render(self) -> str:
        return (
            '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f"<title>{html.escape(self.title)}</title><style>{_CSS}</style></head><body>\n"
            + "\n".join(self._parts)
            + '\n<div id="img-status" class="note"></div>'
            + f"\n<script>{_SCRIPT}</script>\n</body></html>\n"
        )

    def write(self, path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.render(), encoding="utf-8")
        return path
