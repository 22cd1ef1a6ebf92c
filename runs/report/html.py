"""The self-contained HTML pages' pieces: style sheet, escaping, tables, embedded PNGs.

The campaign report, the compare page and the trade report are built from these, so every
page escapes text, formats missing numbers and embeds its figures the same way.
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from runs.store import atomic_write

__all__ = ["DPI", "PAGE_CSS", "Cell", "embedded_png", "escape", "html_table", "number_text",
           "save_png"]

DPI = 150
"""Resolution of the report's PNG figures [dots per inch]."""

PAGE_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em;
       color: #1b1b1b; line-height: 1.45; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { font-size: 1.25em; margin-top: 1.8em;
     border-bottom: 1px solid #ccc; }
.sub { color: #555; margin-top: 0; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #f0f3f7; } td.text, th.text { text-align: left; }
td.pass { color: #1b5e20; font-weight: 600; } td.fail { color: #b71c1c; font-weight: 600; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #333; max-width: 60em; }
pre { background: #f7f7f7; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
details summary { cursor: pointer; font-weight: 600; }
.verdict { padding: 0.5em 1em; margin: 0.8em 0; border-left: 6px solid; font-size: 1.05em; }
.verdict ul { margin: 0.3em 0 0 0; } .verdict.accept { border-color: #1b5e20;
background: #edf7ee; } .verdict.check { border-color: #b71c1c; background: #fdeeee; }
"""
"""The report and compare pages' inline style sheet."""

Cell = str | tuple[str, str]
"""A table cell: its text, or (text, css class)."""


def escape(text: str) -> str:
    """``text`` escaped for HTML, quotes included.

    Examples
    --------
    >>> escape('a < b & "c"')
    'a &lt; b &amp; &quot;c&quot;'
    """
    return html.escape(text, quote=True)


def html_table(headers: Sequence[str], rows: Sequence[Sequence[Cell]], text_columns: int = 1
               ) -> str:
    """An HTML table; a cell is text, or (text, css class); the first columns are left-aligned.

    Examples
    --------
    >>> print(html_table(["mode", "f [Hz]"], [["pole", ("1.44", "pass")]]))
    <table>
    <tr><th class="text">mode</th><th>f [Hz]</th></tr>
    <tr><td class="text">pole</td><td class="pass">1.44</td></tr>
    </table>
    """
    def cell(tag: str, value: Cell, column: int) -> str:
        text, css = (value, "") if isinstance(value, str) else value
        classes = " ".join(c for c in (css, "text" if column < text_columns else "") if c)
        attribute = f' class="{classes}"' if classes else ""
        return f"<{tag}{attribute}>{escape(text)}</{tag}>"

    lines = ["<table>", "<tr>" + "".join(cell("th", h, i) for i, h in enumerate(headers))
             + "</tr>"]
    lines += ["<tr>" + "".join(cell("td", v, i) for i, v in enumerate(row)) + "</tr>"
              for row in rows]
    return "\n".join([*lines, "</table>"])


def number_text(value: Any, spec: str) -> str:
    """``value`` formatted by ``spec``, or ``-`` when it is missing or not finite.

    Examples
    --------
    >>> number_text(1.23456, ".2f"), number_text(None, ".2f"), number_text(float("nan"), "g")
    ('1.23', '-', '-')
    """
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return format(value, spec)


def save_png(figure: Figure, path: Path, dpi: int = DPI) -> bytes:
    """Write the figure as a PNG file (atomically) and return its bytes, to embed them too.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "empty.png"
    >>> save_png(Figure(figsize=(1, 1)), path, dpi=20)[:4], path.stat().st_size > 0
    (b'\x89PNG', True)
    """
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi)
    atomic_write(path, buffer.getvalue())
    return buffer.getvalue()


def embedded_png(png: bytes) -> str:
    """A ``data:`` URI holding a PNG, so a page shows its figures without their files.

    Examples
    --------
    >>> embedded_png(b"PNG")
    'data:image/png;base64,UE5H'
    """
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")
