"""The Monte Carlo part of a trade report: outcome distributions and rank-correlation sensitivity.

For a trade with ``[[dispersion]]`` tables, over the successful rows:

* ``figures/dispersion_outcomes.png``: a histogram of every outcome metric (identified mode
  errors, experiment time, final uncertainty, ...; the share of campaigns reaching the
  threshold as a yes/no bar), with its median and 5-95 % range;
* ``figures/dispersion_sensitivity.png`` and a table: Spearman's rank correlation of every
  outcome with every dispersed field.  Rank correlation measures a monotonic dependence of any
  shape and is not moved by outliers; with ``n`` rows, ``|rho| > 2 / sqrt(n)`` is roughly the
  two-sided 5 % level of no dependence, and cells below it are drawn pale.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from scipy import stats

from runs.trade.spec import TradeSpec

__all__ = ["CONSTANT", "dispersion_section", "rank_correlations"]

CONSTANT = 1e-4
"""An outcome whose values all lie within this fraction of their median is drawn as one value."""


def _values(rows: list[dict[str, str]], column: str) -> np.ndarray:
    out = []
    for row in rows:
        text = row.get(column, "")
        out.append(1.0 if text == "yes" else 0.0 if text == "no" else
                   float(text) if text else math.nan)
    return np.array(out)


def rank_correlations(rows: list[dict[str, str]], spec: TradeSpec,
                      metrics: list) -> dict[str, dict[str, tuple[float, int]]]:
    """Spearman's rho and the row count of each metric against each dispersed field.

    Parameters
    ----------
    rows : list of dict
        Table rows (strings); only ``ok`` rows with both values count.
    spec : TradeSpec
    metrics : list of runs.trade.report.Metric

    Returns
    -------
    dict
        ``{metric column: {dispersion path: (rho, n)}}``; rho is NaN with fewer than 3 rows
        or a constant column.

    Examples
    --------
    >>> from runs.trade.report import Metric
    >>> from runs.trade.spec import parse_spec
    >>> spec = parse_spec({"samples": 4, "dispersion": [{"path": "spacecraft.bus.mass",
    ...     "distribution": "uniform", "low": 18.0, "high": 22.0}]})
    >>> rows = [{"status": "ok", "spacecraft.bus.mass": str(m), "iterations": str(i)}
    ...         for m, i in ((18.5, 2), (19.0, 3), (21.0, 5), (20.0, 4))]
    >>> rank_correlations(rows, spec, [Metric("iterations", "iterations")])
    {'iterations': {'spacecraft.bus.mass': (1.0, 4)}}
    """
    ok = [r for r in rows if r.get("status") == "ok"]
    result: dict[str, dict[str, tuple[float, int]]] = {}
    for metric in metrics:
        y = _values(ok, metric.column)
        y = np.abs(y) if metric.absolute else y
        entry = {}
        for dispersion in spec.dispersions:
            x = _values(ok, dispersion.path)
            keep = np.isfinite(x) & np.isfinite(y)
            n = int(keep.sum())
            rho = math.nan
            if n >= 3 and np.ptp(x[keep]) > 0 and np.ptp(y[keep]) > 0:
                rho = float(stats.spearmanr(x[keep], y[keep]).statistic)
            entry[dispersion.path] = (rho, n)
        result[metric.column] = entry
    return result


def dispersion_section(out: Path, spec: TradeSpec, rows: list[dict[str, str]], metrics: list,
                       save_png) -> str:
    """Write the two dispersion figures into ``out / "figures"``; return the report's HTML.

    ``save_png(figure, path)`` writes a figure (the report's own writer).

    Examples
    --------
    >>> import tempfile
    >>> from runs.report.html import save_png
    >>> from runs.trade.report import Metric
    >>> from runs.trade.spec import parse_spec
    >>> spec = parse_spec({"samples": 5, "dispersion": [{"path": "spacecraft.bus.mass",
    ...     "distribution": "normal", "mean": 20.0, "sd": 1.0}]})
    >>> rows = [{"status": "ok", "spacecraft.bus.mass": str(19 + k), "iterations": str(k)}
    ...         for k in range(5)]
    >>> out = Path(tempfile.mkdtemp())
    >>> text = dispersion_section(out, spec, rows, [Metric("iterations", "iterations")],
    ...                           save_png)
    >>> sorted(p.name for p in (out / "figures").iterdir()), "1.00" in text
    (['dispersion_outcomes.png', 'dispersion_sensitivity.png'], True)
    """
    ok = [r for r in rows if r.get("status") == "ok"]
    shown = [m for m in metrics if np.isfinite(_values(ok, m.column)).any()]
    if not shown:
        return "<h2>Dispersions</h2><p>No successful campaign to show.</p>"
    save_png(_outcome_figure(ok, shown), out / "figures" / "dispersion_outcomes.png")
    correlations = rank_correlations(rows, spec, shown)
    save_png(_sensitivity_figure(spec, shown, correlations),
             out / "figures" / "dispersion_sensitivity.png")
    drawn = "".join(
        f"<li><code>{html.escape(d.path)}</code>: {d.distribution}("
        f"{', '.join(f'{k} = {v:g}' for k, v in d.parameters)})</li>"
        for d in spec.dispersions)
    header = "".join(f"<th>{html.escape(d.path)}</th>" for d in spec.dispersions)
    body = "".join(
        f"<tr><td>{html.escape(m.label)}</td>" + "".join(
            f"<td>{_rho_text(*correlations[m.column][d.path])}</td>" for d in spec.dispersions)
        + "</tr>" for m in shown)
    return (f"<h2>Dispersions ({spec.samples} draws per grid point)</h2><ul>{drawn}</ul>"
            f"<h3>Outcome distributions</h3><img src='figures/dispersion_outcomes.png' "
            "alt='outcome distributions'>"
            "<h3>Sensitivity: Spearman rank correlation (n rows)</h3>"
            f"<table><tr><th>outcome</th>{header}</tr>{body}</table>"
            "<img src='figures/dispersion_sensitivity.png' alt='rank correlations'>")


def _rho_text(rho: float, n: int) -> str:
    return "n/a" if not math.isfinite(rho) else f"{rho:+.2f} ({n})"


def _outcome_figure(ok: list[dict[str, str]], metrics: list) -> Figure:
    columns = min(3, len(metrics))
    lines = math.ceil(len(metrics) / columns)
    figure = Figure(figsize=(4.2 * columns, 3.0 * lines), layout="constrained")
    for k, metric in enumerate(metrics):
        ax = figure.add_subplot(lines, columns, k + 1)
        values = _values(ok, metric.column)
        values = values[np.isfinite(values)]
        values = np.abs(values) if metric.absolute else values
        if metric.fraction:
            share = float(values.mean())
            ax.bar(["no", "yes"], [1 - share, share], color=["#b0b0b0", "#1f5fa8"])
            ax.set_ylim(0, 1)
            ax.set_ylabel("share of campaigns")
            ax.set_title(f"{metric.label}: {share:.0%}", fontsize=9)
            continue
        low, median, high = np.percentile(values, [5, 50, 95])
        ax.set_xlabel(metric.label, fontsize=9)
        ax.set_ylabel("campaigns")
        if np.ptp(values) <= CONSTANT * max(abs(median), np.finfo(float).tiny):
            # one value (a design limit, a fixed duration): a histogram of rounding noise
            # would only draw its tick offset over the label
            ax.bar([0], [len(values)], width=0.5, color="#1f5fa8", alpha=0.8)
            ax.set_xticks([0], [f"{median:.4g}"])
            ax.set_xlim(-1, 1)
            same = "equal" if np.ptp(values) == 0 else f"within {100 * CONSTANT:g} % of"
            ax.set_title(f"all {len(values)} {same} {median:.4g}", fontsize=9)
            continue
        ax.hist(values, bins=max(5, min(30, len(values) // 3)), color="#1f5fa8", alpha=0.8)
        ax.axvline(median, color="black", lw=1.2)
        ax.axvspan(low, high, color="#1f5fa8", alpha=0.08)
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.ticklabel_format(axis="x", useOffset=False)  # no offset text over the label
        ax.set_title(f"median {median:.3g}, 5-95 % {low:.3g} .. {high:.3g}", fontsize=9)
    return figure


def _sensitivity_figure(spec: TradeSpec, metrics: list,
                        correlations: dict[str, dict[str, tuple[float, int]]]) -> Figure:
    paths = [d.path for d in spec.dispersions]
    rho = np.array([[correlations[m.column][p][0] for p in paths] for m in metrics])
    counts = np.array([[correlations[m.column][p][1] for p in paths] for m in metrics])
    figure = Figure(figsize=(2.2 + 1.6 * len(paths), 1.2 + 0.45 * len(metrics)),
                    layout="constrained")
    ax = figure.add_subplot()
    image = ax.imshow(np.nan_to_num(rho), cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    for i in range(len(metrics)):
        for j in range(len(paths)):
            value, n = rho[i, j], counts[i, j]
            strong = math.isfinite(value) and abs(value) > 2 / math.sqrt(max(n, 1))
            ax.text(j, i, "n/a" if not math.isfinite(value) else f"{value:+.2f}",
                    ha="center", va="center", fontsize=8,
                    color="black" if strong else "#909090",
                    fontweight="bold" if strong else "normal")
    ax.set_xticks(range(len(paths)), [p.replace("spacecraft.", "") for p in paths],
                  rotation=25, ha="right", fontsize=8)
    ax.set_yticks(range(len(metrics)), [m.label for m in metrics], fontsize=8)
    figure.colorbar(image, ax=ax, label="Spearman rank correlation")
    ax.set_title("outcome sensitivity to each dispersed field (bold: |rho| > 2/sqrt(n))",
                 fontsize=9)
    return figure
