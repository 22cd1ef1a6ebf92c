"""The report's physical-parameter table and figure, drawn from ``summary.json`` ``physical``.

The table lists every identified parameter with its standard deviation, its 95 % interval
``value +- 1.96 sd``, the truth where the run was simulated and whether the interval covers it;
the figure shows each parameter's deviation from the truth (or, without one, from its own
value) in percent, with the 95 % interval as an error bar, so a glance says which parameters
are known to what precision and whether the truth lies inside.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from runs.report.style import MODEL, TRUTH

__all__ = ["CAPTION", "HEADERS", "figure_plan", "physical_figure", "section_rows"]

Z95 = 1.959964
HEADERS = ["parameter", "value", "± sd", "95 % interval", "truth", "truth inside", "unit"]

CAPTION = ("Physical parameters of the grey-box fit (hub with hinged wings about x, the gyro's "
           "filter and delta-angle accumulation as known sensor): deviation of each estimate "
           "from the truth in percent of the truth, with its 95 % interval (1.96 sd) as an "
           "error bar; a parameter without truth is drawn about its own value (grey). Red "
           "marks a fit flagged in the warnings (not converged or at a bound).")


def section_rows(summary: dict[str, Any] | None) -> list[list[Any]]:
    """Table rows (text, or (text, css class)) for ``HEADERS``; empty without parameters.

    Examples
    --------
    >>> rows = section_rows({"physical": [{"name": "inertia_xx", "value": 0.5723,
    ...     "sd": 0.0002, "unit": "kg m^2", "truth": 0.5722, "flag": "ok"}]})
    >>> rows[0][:4], rows[0][5]
    (['inertia_xx', '0.5723', '0.0002', '[0.57191, 0.57269]'], ('yes', 'pass'))
    """
    out = []
    for row in (summary or {}).get("physical") or []:
        value, sd, truth = row["value"], row["sd"], row.get("truth")
        low, high = value - Z95 * sd, value + Z95 * sd
        if truth is None:
            inside: Any = "-"
        else:
            inside = ("yes", "pass") if low <= truth <= high else ("no", "fail")
        name = row["name"] if row.get("flag", "ok") == "ok" else (f"{row['name']} (check)",
                                                                  "fail")
        out.append([name, f"{value:.5g}", f"{sd:.2g}", f"[{low:.5g}, {high:.5g}]",
                    "-" if truth is None else f"{truth:.5g}", inside, row["unit"]])
    return out


def physical_figure(rows: Sequence[dict[str, Any]]) -> Figure:
    """Deviation from truth [%] with 95 % intervals, one line per parameter (module docstring).

    Examples
    --------
    >>> figure = physical_figure([{"name": "inertia_xx", "value": 0.5723, "sd": 0.0002,
    ...                            "unit": "kg m^2", "truth": 0.5722, "flag": "ok"}])
    >>> len(figure.axes)
    1
    """
    figure = Figure(figsize=(7.5, max(4.5, 0.55 * len(rows) + 1.6)), layout="constrained")
    axes = figure.add_subplot()
    positions = np.arange(len(rows))[::-1]
    for y, row in zip(positions, rows, strict=True):
        reference = row["truth"] if row.get("truth") not in (None, 0.0) else row["value"]
        centre = 100.0 * (row["value"] / reference - 1.0)
        half = 100.0 * Z95 * row["sd"] / abs(reference)
        colour = "tab:red" if row.get("flag", "ok") != "ok" else (
            MODEL if row.get("truth") is not None else "0.5")
        axes.errorbar(centre, y, xerr=half, fmt="o", color=colour, capsize=4, markersize=5)
    axes.axvline(0.0, color=TRUTH, linewidth=1.0, label="truth")
    axes.set_yticks(positions, [f"{r['name']} [{r['unit']}]" for r in rows], fontsize=8)
    axes.set_xlabel("identified - truth [% of truth], with 95 % interval")
    axes.set_ylim(-0.7, len(rows) - 0.3)
    axes.grid(True, axis="x", alpha=0.3)
    axes.legend(loc="lower right", fontsize=8)
    axes.set_title("Physical parameters: identified against truth", fontsize=10)
    return figure


def figure_plan(summary: dict[str, Any] | None) -> list[tuple[str, Callable[[], Figure], str]]:
    """The physical figure of a run (none without ``physical`` rows).

    Examples
    --------
    >>> figure_plan({"physical": []})
    []
    """
    rows = (summary or {}).get("physical") or []
    if not rows:
        return []
    return [("physical", lambda: physical_figure(rows), CAPTION)]
