"""The trade report: each metric against each axis as PNGs, and ``trade_report.html``.

Built from the trade folder alone (``trade_spec.toml`` and ``trade.csv``).  Every metric is
averaged over the seeds of a grid point, with one standard deviation over the seeds as error
bars; failed points are left out (and counted in the table).  One axis: line plots.  Two axes:
heat maps, each cell labelled with its mean and spread.  More axes: one line plot per axis,
averaging over all the other axes and the seeds.  Log-scale axes are drawn on log axes.

With ``[[requirement]]`` tables the report sizes the trade (:mod:`runs.trade.sizing`, written
to ``sizing.json``): a sizing section with the smallest feasible grid point and how many rows
support each requirement there, a figure of which requirements each grid point meets, and the
feasible region outlined on every metric's figure (hatched cells of a heat map, a green span
on a line plot) with the smallest point marked.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from runs.report.html import escape, save_png
from runs.store import atomic_write
from runs.trade.identified import identified_section
from runs.trade.sensitivity import dispersion_section
from runs.trade.sizing import Sizing, sizing_lines, write_sizing
from runs.trade.spec import Axis, TradeSpec, load_spec

__all__ = ["SUMMARY_METRICS", "Metric", "aggregate", "axis_label", "grid_summary",
           "metrics_for", "read_table", "write_trade_report"]

DPI = 130
_FAILED_COLOUR = "#d0d0d0"
_THRESHOLD_COLOUR = "#c62828"
_LINE_COLOUR = "#1f5fa8"
_FEASIBLE_COLOUR = "#2e7d32"
_WHEEL_LABELS = {
    "momentum_capacity": "wheel momentum capacity [N m s]",
    "spin_inertia": "wheel spin inertia [kg m²]",
    "torque_limit": "wheel torque limit [N m]",
    "speed_limit": "wheel speed limit [rad/s]",
}


@dataclass(frozen=True)
class Metric:
    """A plotted quantity: a table column, its label with unit, and whether to plot |value|.

    Examples
    --------
    >>> Metric("iterations", "iterations").column
    'iterations'
    """

    column: str
    label: str
    absolute: bool = False
    log: bool = False
    fraction: bool = False  # a yes/no column: its mean is a fraction, drawn without spread

    def value(self, row: dict[str, str]) -> float:
        """The metric of one table row (NaN where the row has no value)."""
        text = row.get(self.column, "")
        if text in ("yes", "no"):
            return 1.0 if text == "yes" else 0.0
        number = float(text) if text else math.nan
        return abs(number) if self.absolute else number


def metrics_for(columns: list[str], rows: list[dict[str, str]] = ()) -> list[Metric]:
    """The metrics a table with these columns can show, in report order.

    Mode metrics name the mode's truth frequency, taken from the first row that has it.

    Examples
    --------
    >>> metrics = metrics_for(["iterations", "pole1_error_percent"],
    ...                       [{"pole1_truth_hz": "1.4376"}])
    >>> [m.label for m in metrics]
    ['iterations', '|pole 1 (1.44 Hz) frequency error| [%]']
    """
    fixed = [
        Metric("max_weighted_uncertainty_db", "final max weighted relative uncertainty [dB]"),
        Metric("reached_threshold", "fraction of campaigns reaching the threshold",
               fraction=True),
        Metric("iterations", "iterations"),
        Metric("experiment_seconds", "simulated experiment time [s]"),
        Metric("wheel_speed_fraction", "peak wheel speed / speed limit"),
        Metric("max_applied_torque_nm", "peak applied wheel torque [N m]"),
        Metric("certified", "fraction of certified controllers", fraction=True),
        Metric("crossover_hz", "controller crossover [Hz]"),
        Metric("phase_margin_deg", "phase margin on the identified model [deg]"),
        Metric("gain_margin_db", "gain margin on the identified model [dB]"),
        Metric("overshoot_percent", "validation slew overshoot [%]"),
        Metric("settling_s", "validation slew settling time (2 %) [s]"),
        Metric("slew_torque_fraction", "validation slew peak torque / torque limit"),
        Metric("slew_momentum_fraction", "validation slew peak momentum / capacity"),
    ]
    found = [m for m in fixed if m.column in columns]
    for column in columns:
        match = re.fullmatch(r"(pole|zero)(\d+)_(error_percent|damping_error_percent)", column)
        if match:
            kind, rank, what = match.groups()
            quantity = "frequency" if what == "error_percent" else "damping ratio"
            truth = next((r[f"{kind}{rank}_truth_hz"] for r in rows
                          if r.get(f"{kind}{rank}_truth_hz")), "")
            name = f"{kind} {rank} ({float(truth):.3g} Hz)" if truth else f"{kind} {rank}"
            found.append(Metric(column, f"|{name} {quantity} error| [%]", absolute=True,
                                log=True))
    return found


def read_table(path: str | Path) -> tuple[list[str], list[dict[str, str]]]:
    """The columns and rows of a ``trade.csv``.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "trade.csv"
    >>> _ = path.write_text("id,status,iterations\\np0-s0,ok,3\\np1-s0,failed,\\n")
    >>> columns, rows = read_table(path)
    >>> columns, rows[1]
    (['id', 'status', 'iterations'], {'id': 'p1-s0', 'status': 'failed', 'iterations': ''})
    """
    with Path(path).open(newline="", encoding="utf-8") as stream:
        reader = csv.DictReader(stream)
        rows = list(reader)
        return list(reader.fieldnames or []), rows


def aggregate(rows: list[dict[str, str]], spec: TradeSpec, metric: Metric,
              axes: tuple[int, ...]) -> dict[tuple[Any, ...], tuple[float, float, int]]:
    """Mean, standard deviation and count of a metric over ok rows, grouped by some axes.

    Parameters
    ----------
    rows : list of dict
        Table rows (strings).
    spec : TradeSpec
    metric : Metric
    axes : tuple of int
        Indices of the axes to group by; everything else (other axes, seeds) is averaged.

    Returns
    -------
    dict
        Keys are tuples of the grouping axes' values (as in the spec); groups without an ok
        row are absent.  The deviation is the sample one (``ddof=1``), 0 for one row.

    Examples
    --------
    >>> from runs.trade.spec import parse_spec
    >>> spec = parse_spec({"seeds": 2, "axis": [{"path": "identification.na", "values": [4, 6]}]})
    >>> rows = [{"point": "0", "status": "ok", "iterations": "2"},
    ...         {"point": "0", "status": "ok", "iterations": "4"},
    ...         {"point": "1", "status": "failed", "iterations": ""}]
    >>> aggregate(rows, spec, Metric("iterations", "iterations"), (0,))
    {(4,): (3.0, 1.4142135623730951, 2)}
    """
    grid = spec.grid()
    groups: dict[tuple[Any, ...], list[float]] = {}
    for row in rows:
        value = metric.value(row)
        if row["status"] != "ok" or not math.isfinite(value):
            continue
        combo = grid[int(row["point"])]
        groups.setdefault(tuple(combo[i] for i in axes), []).append(value)
    ordered = {}
    for key in sorted(groups, key=lambda k: _grid_order(spec, axes, k)):
        values = np.array(groups[key])
        spread = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
        ordered[key] = (float(np.mean(values)), spread, len(values))
    return ordered


SUMMARY_METRICS = (
    Metric("max_weighted_uncertainty_db", "max unc. dB"),
    Metric("reached_threshold", "reached frac", fraction=True),
    Metric("iterations", "iter."),
    Metric("wheel_speed_fraction", "speed/limit"),
    Metric("pole1_error_percent", "|pole1 err| %", absolute=True),
)
"""The short-labelled metrics of the per-grid-point summary (CLI table and report)."""


def grid_summary(rows: list[dict[str, str]], spec: TradeSpec, metrics: tuple[Metric, ...]
                 ) -> list[tuple[tuple[Any, ...], int, int, list[tuple[float, float, int] | None]]]:
    """Per grid point: its axis values, ok and total campaigns, and each metric's statistics.

    Examples
    --------
    >>> from runs.trade.spec import parse_spec
    >>> spec = parse_spec({"axis": [{"path": "identification.na", "values": [4, 6]}]})
    >>> rows = [{"point": "0", "status": "ok", "iterations": "3"},
    ...         {"point": "1", "status": "failed", "iterations": ""}]
    >>> grid_summary(rows, spec, (Metric("iterations", "iter."),))
    [((4,), 1, 1, [(3.0, 0.0, 1)]), ((6,), 0, 1, [None])]
    """
    every = tuple(range(len(spec.axes)))
    stats = [aggregate(rows, spec, metric, every) for metric in metrics]
    summary = []
    for index, combo in enumerate(spec.grid()):
        mine = [r for r in rows if int(r["point"]) == index]
        ok = sum(r["status"] == "ok" for r in mine)
        summary.append((tuple(combo), ok, len(mine), [found.get(tuple(combo)) for found in stats]))
    return summary


def _grid_order(spec: TradeSpec, axes: tuple[int, ...], key: tuple[Any, ...]) -> list[int]:
    return [spec.axes[i].values.index(v) for i, v in zip(axes, key, strict=True)]


def axis_label(spec: TradeSpec, axis: Axis) -> str:
    """Axis title with unit: the field's documented meaning and its path.

    Examples
    --------
    >>> from runs.trade.spec import parse_spec
    >>> spec = parse_spec({"axis": [{"path": "spacecraft.wheels[0].torque_limit",
    ...                              "values": [0.005]}]})
    >>> axis_label(spec, spec.axes[0])
    'wheel torque limit [N m]\\nspacecraft.wheels[0].torque_limit'
    >>> spec = parse_spec({"axis": [{"path": "identification.na", "values": [4]}]})
    >>> axis_label(spec, spec.axes[0])
    'ARMAX order of A\\nidentification.na'
    """
    name = axis.path.rsplit(".", 1)[-1]
    if ".wheels[" in axis.path and name in _WHEEL_LABELS:
        return f"{_WHEEL_LABELS[name]}\n{axis.path}"
    doc = _field_doc(spec.study, axis.path)
    return f"{doc}\n{axis.path}" if doc else axis.path


def _field_doc(obj: Any, path: str) -> str:
    steps = re.findall(r"([A-Za-z_]\w*)|\[(\d+)\]", path)
    for position, (name, index) in enumerate(steps):
        if index:
            obj = obj[int(index)]
            continue
        if position == len(steps) - 1:
            field = {f.name: f for f in dataclasses.fields(obj)}[name]
            return field.metadata.get("tomlconfig", {}).get("doc", "")
        obj = getattr(obj, name)
    return ""


def write_trade_report(out: str | Path) -> Path:
    """Write ``figures/*.png`` and ``trade_report.html`` of a trade folder; return the page.

    A metric that no successful point has (e.g. every point failed) gets no figure.

    Raises
    ------
    OSError
        If the folder has no ``trade_spec.toml`` or ``trade.csv``.

    Examples
    --------
    A trade folder with a hand-written table of one ok and one failed point:

    >>> import tempfile
    >>> from runs.trade.run import claim_folder, parse_spec, trade_table
    >>> out = Path(tempfile.mkdtemp())
    >>> spec = parse_spec({"axis": [{"path": "identification.na", "values": [4, 6]}]})
    >>> claim_folder(spec, out)
    >>> trade_table(spec, out).start([
    ...     {"id": "p0-s0", "point": 0, "seed": 0, "identification.na": 4, "status": "ok",
    ...      "iterations": 2},
    ...     {"id": "p1-s0", "point": 1, "seed": 0, "identification.na": 6, "status": "failed",
    ...      "reason": "diverged"}])
    >>> write_trade_report(out).name
    'trade_report.html'
    >>> sorted(p.name for p in (out / "figures").iterdir())
    ['trade_iterations.png']
    """
    out = Path(out)
    spec = load_spec(out / "trade_spec.toml")
    columns, rows = read_table(out / "trade.csv")
    threshold = spec.study.identification.threshold_db
    sizing = write_sizing(out, spec, rows)
    shown = []
    metrics = metrics_for(columns, rows)
    for metric in metrics if spec.axes else ():
        if not aggregate(rows, spec, metric, ()):
            continue  # no successful point has this metric
        figure = _metric_figure(rows, spec, metric, threshold, sizing)
        name = f"trade_{metric.column}.png"
        _save_png(figure, out / "figures" / name)
        shown.append((metric, f"figures/{name}"))
    dispersed = (dispersion_section(out, spec, rows, metrics, _save_png)
                 if spec.dispersions else "")
    dispersed += identified_section(out, columns, rows, _save_png)
    sized = _sizing_section(out, spec, sizing) if sizing is not None else ""
    page = out / "trade_report.html"
    atomic_write(page, _render_html(spec, columns, rows, shown, dispersed + sized
                                    ).encode("utf-8"))
    return page


def _sizing_section(out: Path, spec: TradeSpec, sizing: Sizing) -> str:
    """The report's sizing section: the answer, the requirements and the per-point support."""
    answer = "".join(f"<li>{escape(line.strip())}</li>" for line in sizing_lines(sizing)[1:])
    header = "".join(f"<th>{escape(h)}</th>" for h in
                     [*(a.path for a in spec.axes),
                      *(r.text for r in sizing.requirements), "feasible"])
    lines = []
    for point in sizing.points:
        cells = [f"<td>{escape(_tick(v))}</td>" for _, v in point.values]
        cells += [f"<td class='{'' if s.met else 'failed'}'>{s.meeting}/{s.rows}"
                  f"{'' if s.met else f' (needs {s.needed})'}</td>" for s in point.support]
        mark = " (smallest)" if point is sizing.smallest_point else ""
        cells.append(f"<td>{'yes' if point.feasible else 'no'}{mark}</td>")
        lines.append(f"<tr>{''.join(cells)}</tr>")
    figure = ""
    if 1 <= len(spec.axes) <= 2:
        _save_png(_sizing_figure(spec, sizing), out / "figures" / "trade_sizing.png")
        figure = ('<img src="figures/trade_sizing.png" alt="requirements met per grid point">'
                  "<p>Green: the grid point meets every requirement; a red cell lists the "
                  "requirements it misses with its rows meeting each; the smallest feasible point "
                  "is boxed.</p>")
    return (f"<h2>Sizing</h2><p><b>{escape(sizing_lines(sizing)[0])}</b></p><ul>{answer}</ul>"
            "<p>A requirement is met at a grid point when at least ceil(share x rows) of its "
            f"{spec.seeds * spec.samples} rows (seeds x samples) meet it; failed rows count "
            "against. Smallest: the feasible point with the smallest first-axis value, then "
            "the second's (see sizing.json for every feasible point, the smallest value of "
            "each axis and the points no other undercuts on every axis). The lower bound is "
            "the one-sided 95 % Clopper-Pearson bound on the share of campaigns meeting "
            "the requirement.</p>"
            f"{figure}<table><tr>{header}</tr>{''.join(lines)}</table>\n")


def _sizing_figure(spec: TradeSpec, sizing: Sizing) -> Figure:
    """Per grid point, which requirements its rows miss; feasible points green."""
    two = len(spec.axes) == 2
    first = spec.axes[0]
    second = spec.axes[1] if two else None
    shape = (len(first.values), len(second.values) if second else 1)
    width = max(7.5, 1.9 * shape[1] + 2.0 if two else 1.9 * shape[0] + 1.0)
    figure = Figure(figsize=(width, 1.6 + 0.9 * shape[0] if two else 3.2),
                    layout="constrained")
    ax = figure.add_subplot()
    feasible = np.zeros(shape)
    for point in sizing.points:
        feasible[divmod(point.index, shape[1])] = 1.0 if point.feasible else 0.0
    colours = ListedColormap(["#f3d6d6", "#c8e6c9"])
    ax.imshow(feasible if two else feasible.T, origin="lower", aspect="auto", cmap=colours,
              vmin=0.0, vmax=1.0)
    for point in sizing.points:
        r, c = divmod(point.index, shape[1])
        x, y = (c, r) if two else (r, 0)
        missed = [s for s in point.support if not s.met]
        text = (f"all met\neach by {min(s.meeting for s in point.support)}/{point.support[0].rows}"
                " rows or more" if not missed else
                "\n".join(f"{s.requirement.metric} {s.meeting}/{s.rows}" for s in missed))
        ax.text(x, y, text, ha="center", va="center", fontsize=7.5,
                color=_FEASIBLE_COLOUR if not missed else "#8b1a1a")
        if point is sizing.smallest_point:
            ax.add_patch(Rectangle((x - 0.47, y - 0.47), 0.94, 0.94, fill=False, lw=2.5,
                                   edgecolor="black"))
    if two:
        ax.set_xticks(range(shape[1]), [_tick(v) for v in second.values])
        ax.set_xlabel(axis_label(spec, second))
        ax.set_yticks(range(shape[0]), [_tick(v) for v in first.values])
        ax.set_ylabel(axis_label(spec, first))
    else:
        ax.set_xticks(range(shape[0]), [_tick(v) for v in first.values])
        ax.set_xlabel(axis_label(spec, first))
        ax.set_yticks([])
    smallest = ("smallest feasible (boxed): " + ", ".join(
        f"{p.rsplit('.', 1)[-1]} = {_tick(v)}" for p, v in sizing.smallest_point.values)
        if sizing.smallest_point is not None else "no feasible grid point")
    ax.set_title("Sizing: green meets every requirement, red lists those missed (rows "
                 f"meeting / rows)\n{smallest}", fontsize=10)
    return figure


def _save_png(figure: Figure, path: Path) -> None:
    save_png(figure, path, dpi=DPI)


def _metric_figure(rows: list[dict[str, str]], spec: TradeSpec, metric: Metric,
                   threshold: float, sizing: Sizing | None = None) -> Figure:
    if len(spec.axes) == 2:
        figure = Figure(figsize=(7.0, 5.2), layout="constrained")
        _heat_map(figure.add_subplot(), rows, spec, metric, threshold)
        if sizing is not None:
            _outline_feasible(figure.axes[0], spec, sizing)
    else:
        count = len(spec.axes)
        figure = Figure(figsize=(5.6 * min(count, 3), 4.2 * math.ceil(count / 3)),
                        layout="constrained")
        for index in range(count):
            ax = figure.add_subplot(math.ceil(count / 3), min(count, 3), index + 1)
            _line(ax, rows, spec, metric, index, threshold)
            if sizing is not None and count == 1:
                _shade_feasible(ax, spec, sizing)
    sized = ("\nhatched green: meets every requirement; boxed: the smallest such"
             if sizing is not None and len(spec.axes) == 2 else "")
    figure.suptitle(f"{metric.label}\n({_spread_note(spec, metric)}){sized}",
                    fontsize=11 if sized else None)
    return figure


def _outline_feasible(ax: Any, spec: TradeSpec, sizing: Sizing) -> None:
    """Hatch the feasible cells of a heat map and box the smallest feasible one."""
    columns = len(spec.axes[1].values)
    for point in sizing.feasible:
        r, c = divmod(point.index, columns)
        ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1.0, 1.0, fill=False, hatch="//",
                               edgecolor=_FEASIBLE_COLOUR, lw=1.5, alpha=0.9))
    if sizing.smallest_point is not None:
        r, c = divmod(sizing.smallest_point.index, columns)
        ax.add_patch(Rectangle((c - 0.46, r - 0.46), 0.92, 0.92, fill=False, lw=3.0,
                               edgecolor="black"))


def _shade_feasible(ax: Any, spec: TradeSpec, sizing: Sizing) -> None:
    """Shade the feasible values of a one-axis line plot and mark the smallest."""
    positions, _ = _positions(spec.axes[0])
    where = dict(zip(spec.axes[0].values, positions, strict=True))
    for point in sizing.feasible:
        ax.axvline(where[point.values[0][1]], color=_FEASIBLE_COLOUR, lw=10, alpha=0.15)
    if sizing.smallest_point is not None:
        ax.axvline(where[sizing.smallest_point.values[0][1]], color=_FEASIBLE_COLOUR, lw=1.5,
                   ls="--", label="smallest meeting every requirement")
        ax.legend(loc="best", fontsize=8)


def _spread_note(spec: TradeSpec, metric: Metric) -> str:
    over = "the seeds and the other axes" if len(spec.axes) > 2 else f"{spec.seeds} seeds"
    if metric.fraction:
        return f"over {over}"
    if spec.seeds == 1 and len(spec.axes) <= 2:
        return "1 seed"
    return f"{'cells: ' if len(spec.axes) == 2 else ''}mean ± 1 sd over {over}"


def _positions(axis: Axis) -> tuple[list[Any], bool]:
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in axis.values)
    return (list(axis.values) if numeric else list(range(len(axis.values)))), numeric


def _line(ax: Any, rows: list[dict[str, str]], spec: TradeSpec, metric: Metric, index: int,
          threshold: float) -> None:
    axis = spec.axes[index]
    stats = aggregate(rows, spec, metric, (index,))
    positions, numeric = _positions(axis)
    where = {v: p for v, p in zip(axis.values, positions, strict=True)}
    x = [where[key[0]] for key in stats]
    mean = [s[0] for s in stats.values()]
    spread = [s[1] for s in stats.values()]
    ax.errorbar(x, mean, yerr=None if metric.fraction else spread, color=_LINE_COLOUR,
                marker="o", capsize=4, lw=1.5, ls="-" if numeric else "none")
    if metric.fraction:
        ax.set_ylim(-0.05, 1.05)
    if metric.column == "max_weighted_uncertainty_db":
        ax.axhline(threshold, color=_THRESHOLD_COLOUR, ls="--", label=f"threshold {threshold:g} dB")
        ax.legend(loc="best")
    if metric.column == "wheel_speed_fraction":
        ax.axhline(1.0, color=_THRESHOLD_COLOUR, ls="--", label="speed limit")
        ax.legend(loc="best")
    failed = [v for v in axis.values if (v,) not in stats]
    for value in failed:
        ax.axvline(where[value], color=_FAILED_COLOUR, lw=6, alpha=0.8)
    if failed:
        ax.text(0.01, 0.01, f"grey: no successful point ({len(failed)})",
                transform=ax.transAxes, fontsize=8, color="#666666")
    if axis.scale == "log":
        ax.set_xscale("log")
    if metric.log and mean and all(m > 0 for m in mean):
        ax.set_yscale("log")
    if not numeric:
        ax.set_xticks(positions, [str(v) for v in axis.values])
        ax.margins(x=0.2)
    else:
        ax.set_xticks(positions, [f"{v:.3g}" for v in axis.values])
        ax.minorticks_off()
    ax.set_xlabel(axis_label(spec, axis))
    ax.set_ylabel(metric.label)
    ax.grid(True, which="major", alpha=0.3)


def _heat_map(ax: Any, rows: list[dict[str, str]], spec: TradeSpec, metric: Metric,
              threshold: float) -> None:
    rows_axis, cols_axis = spec.axes
    stats = aggregate(rows, spec, metric, (0, 1))
    grid = np.full((len(rows_axis.values), len(cols_axis.values)), np.nan)
    for (first, second), (mean, _, _) in stats.items():
        grid[rows_axis.values.index(first), cols_axis.values.index(second)] = mean
    cmap = "viridis_r" if metric.column == "max_weighted_uncertainty_db" else "viridis"
    ax.set_facecolor(_FAILED_COLOUR)
    image = ax.imshow(grid, origin="lower", aspect="auto", cmap=cmap)
    colourbar = ax.figure.colorbar(image, ax=ax)
    colourbar.set_label(metric.label)
    if metric.column == "max_weighted_uncertainty_db":
        colourbar.ax.axhline(threshold, color=_THRESHOLD_COLOUR, lw=2.5)
        colourbar.set_label(f"{metric.label}\nred line: threshold {threshold:g} dB")
    low, high = np.nanmin(grid) if stats else 0.0, np.nanmax(grid) if stats else 1.0
    for r, first in enumerate(rows_axis.values):
        for c, second in enumerate(cols_axis.values):
            entry = stats.get((first, second))
            if entry is None:
                ax.text(c, r, "failed", ha="center", va="center", fontsize=9, color="#444444")
                continue
            mean, spread, count = entry
            light = high > low and (mean - low) / (high - low) > 0.5
            if cmap.endswith("_r"):
                light = not light
            show_spread = count > 1 and not metric.fraction
            text = f"{mean:.3g}" + (f"\n± {spread:.2g}" if show_spread else "")
            ax.text(c, r, text, ha="center", va="center", fontsize=9,
                    color="black" if light else "white")
    ax.set_xticks(range(len(cols_axis.values)), [_tick(v) for v in cols_axis.values])
    ax.set_yticks(range(len(rows_axis.values)), [_tick(v) for v in rows_axis.values])
    scale_note = {"log": " (log-spaced)", "linear": ""}
    ax.set_xlabel(axis_label(spec, cols_axis) + scale_note[cols_axis.scale])
    ax.set_ylabel(axis_label(spec, rows_axis) + scale_note[rows_axis.scale])


def _tick(value: Any) -> str:
    return f"{value:.3g}" if isinstance(value, float) else str(value)


_STYLE = """
body { font-family: sans-serif; margin: 2em; max-width: 1200px; color: #222; }
table { border-collapse: collapse; font-size: 12px; }
th, td { border: 1px solid #ccc; padding: 2px 6px; text-align: right; }
th { background: #f0f0f0; }
td.failed { color: #b00020; text-align: left; }
.scroll { overflow-x: auto; }
img { max-width: 100%; }
"""


def _render_html(spec: TradeSpec, columns: list[str], rows: list[dict[str, str]],
                 shown: list[tuple[Metric, str]], dispersed: str = "") -> str:
    ok = sum(r["status"] == "ok" for r in rows)
    axes = "".join(
        f"<li><code>{escape(a.path)}</code> ({a.scale}): "
        f"{escape(', '.join(_tick(v) for v in a.values))}</li>" for a in spec.axes)
    figures = "".join(f'<h3>{escape(m.label)}</h3><img src="{escape(src)}" alt="{escape(m.label)}">'
                      for m, src in shown)
    header = "".join(f"<th>{escape(c)}</th>" for c in columns)
    body = "".join(
        "<tr>" + "".join(_html_cell(c, r.get(c, "")) for c in columns) + "</tr>" for r in rows)
    return (
        "<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>satid trade report</title>"
        f"<style>{_STYLE}</style></head><body>\n<h1>Trade study</h1>\n"
        f"<p>{len(spec.grid())} grid points x "
        f"{f'{spec.samples} draws x ' if spec.dispersions else ''}{spec.seeds} seed(s) "
        f"(seeds {spec.seed_start}..{spec.seed_start + spec.seeds - 1}): {len(rows)} campaigns, "
        f"{ok} ok, {len(rows) - ok} failed. Threshold "
        f"{spec.study.identification.threshold_db:g} dB; band "
        f"{'-'.join(f'{b:g}' for b in spec.study.identification.band_hz)} Hz.</p>\n"
        f"<h2>Axes</h2><ul>{axes}</ul>\n"
        f"<h2>Per grid point (mean ± 1 sd over the seeds)</h2>{_summary_table(spec, rows)}\n"
        f"<h2>Metrics</h2>{figures}\n{dispersed}\n"
        f"<h2>Table</h2><div class='scroll'><table><tr>{header}</tr>{body}</table></div>\n"
        "</body></html>\n")


def _summary_table(spec: TradeSpec, rows: list[dict[str, str]]) -> str:
    header = "".join(f"<th>{escape(h)}</th>" for h in
                     [*(a.path for a in spec.axes), "ok", *(m.label for m in SUMMARY_METRICS)])
    lines = []
    for combo, ok, total, entries in grid_summary(rows, spec, SUMMARY_METRICS):
        cells = [_tick(v) for v in combo] + [f"{ok}/{total}"]
        for metric, entry in zip(SUMMARY_METRICS, entries, strict=True):
            if entry is None:
                cells.append("-")
            elif entry[2] > 1 and not metric.fraction:
                cells.append(f"{entry[0]:.3g} ± {entry[1]:.2g}")
            else:
                cells.append(f"{entry[0]:.3g}")
        lines.append("<tr>" + "".join(f"<td>{escape(c)}</td>" for c in cells) + "</tr>")
    return f"<table><tr>{header}</tr>{''.join(lines)}</table>"


def _html_cell(column: str, text: str) -> str:
    if column == "reason" and text:
        return f"<td class='failed'>{escape(text)}</td>"
    try:
        number = float(text)
    except ValueError:
        return f"<td>{escape(text)}</td>"
    shown = text if column in ("point", "seed", "iterations") else f"{number:.4g}"
    return f"<td>{escape(shown)}</td>"


