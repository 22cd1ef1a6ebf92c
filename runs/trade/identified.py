"""Identified physical parameters in trades: the columns beside the drawn fields and their plot.

A trade that sets or draws a wing's hinge stiffness or damping (an axis or a dispersion on
``spacecraft.panels[i].hinge_stiffness`` or ``.hinge_damping``) records, beside the drawn value,
the grey-box estimate ``identified:<path>`` and its standard deviation ``identified_sd:<path>``
(the common value ``panels[*]`` when the data show identical wings); any trade on a mass
property (a bus or panel field, a wheel's mass or inertia) also records
``identified:inertia_xx``, its sd and ``truth:inertia_xx``.
The trade report then plots identified against drawn, with 95 % intervals and the line
identified = drawn: the build-to-build check.
"""

from __future__ import annotations

import html
import math
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from spacecraft import SpacecraftConfig
from spacecraft.config import clamped_panel_inertia

__all__ = ["identified_cells", "identified_columns", "identified_section"]

_WING = re.compile(r"spacecraft\.panels\[(\d+)\]\.(hinge_stiffness|hinge_damping)")
_MASS = re.compile(r"spacecraft\.(bus\..+|panels\[\d+\]\..+|wheels\[\d+\]\."
                   r"(mass|spin_inertia|transverse_inertia))")
_INERTIA = ("identified:inertia_xx", "identified_sd:inertia_xx", "truth:inertia_xx")


def identified_columns(paths: Sequence[str]) -> list[str]:
    """The identified columns a trade with these axis and dispersion paths has.

    Examples
    --------
    >>> identified_columns(["spacecraft.panels[0].hinge_stiffness", "identification.na"])
    ... # doctest: +NORMALIZE_WHITESPACE
    ['identified:spacecraft.panels[0].hinge_stiffness',
     'identified_sd:spacecraft.panels[0].hinge_stiffness', 'identified:inertia_xx',
     'identified_sd:inertia_xx', 'truth:inertia_xx']
    """
    out = []
    for path in paths:
        if _WING.fullmatch(path):
            out += [f"identified:{path}", f"identified_sd:{path}"]
    if any(_MASS.fullmatch(path) for path in paths):
        out += list(_INERTIA)
    return out


def identified_cells(physical: Sequence[Mapping[str, Any]], spacecraft: SpacecraftConfig
                     ) -> dict[str, Any]:
    """The identified values of a campaign's ``summary.json`` ``physical`` rows, by column.

    Every panel's field gets its own estimate, or the common ``panels[*]`` one.  Per-wing
    rows indexed by clamped-frequency rank (``"order": "clamped frequency"``: the data do not
    tell mirror-image wings apart) go to the study panel of the same rank in its drawn
    clamped frequency: the label-invariant pairing.

    Examples
    --------
    >>> rows = [{"name": "inertia_xx", "value": 0.57, "sd": 0.001, "truth": 0.572},
    ...         {"name": "spacecraft.panels[*].hinge_stiffness", "value": 3.0, "sd": 0.01,
    ...          "truth": None}]
    >>> cells = identified_cells(rows, SpacecraftConfig())
    >>> cells["identified:spacecraft.panels[1].hinge_stiffness"], cells["truth:inertia_xx"]
    (3.0, 0.572)
    """
    by_name = {row["name"]: row for row in physical}
    out: dict[str, Any] = {}
    if "inertia_xx" in by_name:
        row = by_name["inertia_xx"]
        out.update(dict(zip(_INERTIA, (row["value"], row["sd"], row.get("truth")), strict=True)))
    panels = spacecraft.panels
    ranked = sorted(range(len(panels)), key=lambda j: panels[j].hinge_stiffness
                    / clamped_panel_inertia(panels[j].mass, panels[j].size))
    by_rank = any(row.get("order") == "clamped frequency" for row in physical)
    for index in range(len(panels)):
        source = ranked.index(index) if by_rank else index
        for field in ("hinge_stiffness", "hinge_damping"):
            row = (by_name.get(f"spacecraft.panels[{source}].{field}")
                   or by_name.get(f"spacecraft.panels[*].{field}"))
            if row is not None:
                path = f"spacecraft.panels[{index}].{field}"
                out[f"identified:{path}"] = row["value"]
                out[f"identified_sd:{path}"] = row["sd"]
    return out


def _pairs(columns: Sequence[str]) -> list[tuple[str, str, str]]:
    """(drawn column, identified column, sd column) for every identified quantity."""
    out = []
    for column in columns:
        if column.startswith("identified:"):
            name = column.split(":", 1)[1]
            drawn = "truth:inertia_xx" if name == "inertia_xx" else name
            if drawn in columns:
                out.append((drawn, column, f"identified_sd:{name}"))
    return out


def _number(text: str) -> float:
    return float(text) if text not in ("", None) else math.nan


def identified_figure(rows: Sequence[Mapping[str, str]], pairs: Sequence[tuple[str, str, str]]
                      ) -> Figure:
    """Identified against drawn for each pair, with 95 % intervals and identified = drawn."""
    count = len(pairs)
    columns = min(count, 3)
    figure = Figure(figsize=(4.6 * columns, 4.0 * math.ceil(count / columns)),
                    layout="constrained")
    for index, (drawn, identified, sd) in enumerate(pairs):
        ax = figure.add_subplot(math.ceil(count / columns), columns, index + 1)
        x = np.array([_number(r.get(drawn, "")) for r in rows])
        y = np.array([_number(r.get(identified, "")) for r in rows])
        s = np.array([_number(r.get(sd, "")) for r in rows])
        ok = np.isfinite(x) & np.isfinite(y)
        ax.errorbar(x[ok], y[ok], yerr=1.96 * np.nan_to_num(s[ok]), fmt="o", markersize=4,
                    color="#1f5fa8", ecolor="#1f5fa8", alpha=0.8, capsize=2,
                    label="identified, 95 % interval")
        if ok.any():
            span = [min(x[ok].min(), y[ok].min()), max(x[ok].max(), y[ok].max())]
            ax.plot(span, span, color="#111111", linewidth=1.0, label="identified = drawn")
            inside = np.abs(y[ok] - x[ok]) <= 1.96 * s[ok]
            ax.set_title(f"{identified.split(':', 1)[1]}\n{inside.sum()} of {ok.sum()} "
                         "intervals cover the drawn value", fontsize=9)
        ax.set_xlabel("drawn (truth)" if drawn.startswith("truth:") else f"drawn {drawn}",
                      fontsize=8)
        ax.set_ylabel("identified", fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    return figure


def identified_section(out: Path, columns: Sequence[str], rows: Sequence[Mapping[str, str]],
                       save_png: Callable[[Figure, Path], None]) -> str:
    """Write ``figures/identified.png`` and return its report HTML ("" without such columns).

    Examples
    --------
    >>> import tempfile
    >>> identified_section(Path(tempfile.mkdtemp()), ["id"], [], None)
    ''
    """
    pairs = _pairs(columns)
    ok = [r for r in rows if r.get("status") == "ok"]
    if not pairs or not ok:
        return ""
    save_png(identified_figure(ok, pairs), out / "figures" / "identified.png")
    return ("<h2>Identified against drawn physical parameters</h2>"
            f"<p>{html.escape(__doc__.split(chr(10) + chr(10))[1].replace(chr(10), ' '))}</p>"
            '<img src="figures/identified.png" alt="identified against drawn">')
