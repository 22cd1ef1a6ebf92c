"""``satid trade SPEC [--out DIR] [--workers N] [--scheduler tcp://host:port]``: a trade study.

With ``[[requirement]]`` tables in the spec it also prints the sizing answer (the smallest grid
point meeting every requirement and how many rows support each there, :mod:`runs.trade.sizing`).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from runs.progress import TradeProgress
from runs.store import exclusive
from runs.trade.execution import check_workers, default_workers
from runs.trade.report import SUMMARY_METRICS, grid_summary, write_trade_report
from runs.trade.run import (
    TradeResult,
    TradeSpec,
    claim_folder,
    dask_executor,
    load_spec,
    run_trade,
    trade_table,
)
from runs.trade.sizing import SIZING_FILE, size, sizing_lines
from runs.trade.spec import check_grid

__all__ = ["add_arguments", "execute", "format_trade_summary"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the arguments of ``satid trade``.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> args = parser.parse_args(["spec.toml", "--workers", "2"])
    >>> args.spec, args.out, args.workers, args.scheduler, args.point_reports
    (PosixPath('spec.toml'), PosixPath('out/trade'), 2, None, False)
    """
    parser.add_argument("spec", type=Path, help="trade spec TOML file (study, seeds, [[axis]])")
    parser.add_argument("--out", type=Path, default=Path("out/trade"),
                        help="trade folder; rerunning into it resumes (default: out/trade)")
    parser.add_argument("--workers", type=int,
                        help="local worker processes (default: the number of cores)")
    parser.add_argument("--scheduler", metavar="tcp://host:port",
                        help="run the points on this Dask distributed scheduler instead; the "
                             "trade folder must be on a file system the workers share")
    parser.add_argument("--point-reports", action="store_true",
                        help="write each point's figures and report.html (slower)")
    parser.add_argument("--point-timeout", type=float, metavar="S",
                        help="stop a point's campaign after S seconds and record it as failed "
                             "(local workers and Dask)")


def execute(args: argparse.Namespace) -> int:
    """Run (or resume) the trade, write its report, print the summary table and return 0.

    Examples
    --------
    A trade runs whole campaigns, too slow for an example (see :func:`runs.trade.run.run_trade`
    for a one-point one); asking for local workers and a Dask cluster at once is refused
    before anything runs:

    >>> import tempfile
    >>> spec = Path(tempfile.mkdtemp()) / "spec.toml"
    >>> _ = spec.write_text('[[axis]]\\npath = "identification.na"\\nvalues = [4, 6]\\n')
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> execute(parser.parse_args([str(spec), "--workers", "1",
    ...                            "--scheduler", "tcp://localhost:8786"]))
    Traceback (most recent call last):
    ...
    ValueError: --workers is for local processes; a Dask cluster has its own workers
    """
    spec = load_spec(args.spec)
    if args.workers is not None:
        check_workers(args.workers)
    if args.scheduler is not None and args.workers is not None:
        raise ValueError("--workers is for local processes; a Dask cluster has its own workers")
    check_grid(spec)
    timeout = _timeout(getattr(args, "point_timeout", None))
    with exclusive(args.out, "trade folder"):
        claim_folder(spec, args.out)
        workers = 1 if args.scheduler is not None else (args.workers or default_workers())
        progress = TradeProgress(len(spec.points()), workers=workers,
                                 already=len(trade_table(spec, args.out).finished()))
        kwargs = {"point_reports": args.point_reports, "on_row": progress,
                  "point_timeout": timeout}
        if args.scheduler is None:
            result = run_trade(spec, args.out, workers=args.workers, **kwargs)
        else:
            with dask_executor(args.scheduler) as executor:
                result = run_trade(spec, args.out, executor=executor, **kwargs)
        page = write_trade_report(args.out)
    print(format_trade_summary(spec, result))
    for row in result.rows:
        if row.get("status") == "failed":
            print(f"failed point {row['id']}: {row.get('reason', '')}")
    if spec.requirements:
        print("\n" + "\n".join(sizing_lines(size(spec, result.rows))))
    sized = f", sizing: {args.out / SIZING_FILE}" if spec.requirements else ""
    print(f"\ntrade folder: {args.out}  (table: {args.out / 'trade.csv'}, report: {page}"
          f"{sized})")
    return 0


def _timeout(seconds: float | None) -> float | None:
    if seconds is not None and not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"--point-timeout must be a finite number of seconds > 0, got "
                         f"{seconds!r}")
    return seconds


def format_trade_summary(spec: TradeSpec, result: TradeResult) -> str:
    """The final table of ``satid trade``: per grid point, the seed means of the key metrics.

    Examples
    --------
    >>> from runs.trade.run import parse_spec
    >>> spec = parse_spec({"axis": [{"path": "identification.na", "values": [4, 6]}]})
    >>> rows = [{"point": "0", "status": "ok", "max_weighted_uncertainty_db": "-21.5",
    ...          "reached_threshold": "yes", "iterations": "3", "wheel_speed_fraction": "0.5",
    ...          "pole1_error_percent": "-0.01"},
    ...         {"point": "1", "status": "failed"}]
    >>> print(format_trade_summary(spec, TradeResult(rows, [])))
    identification.na      ok max unc. dB reached frac      iter. speed/limit |pole1 err| %
                    4     1/1       -21.5            1          3         0.5          0.01
                    6     0/1           -            -          -           -             -
    """
    paths = [axis.path for axis in spec.axes]
    widths = [max(len(p), 8) for p in paths]
    metric_widths = [max(len(m.label), 10) for m in SUMMARY_METRICS]
    header = [f"{p:>{w}}" for p, w in zip(paths, widths, strict=True)]
    header += [f"{'ok':>7}"] + [f"{m.label:>{w}}" for m, w in zip(SUMMARY_METRICS, metric_widths,
                                                                   strict=True)]
    lines = [" ".join(header)]
    for combo, ok, total, entries in grid_summary(result.rows, spec, SUMMARY_METRICS):
        cells = [f"{_text(v):>{w}}" for v, w in zip(combo, widths, strict=True)]
        cells.append(f"{f'{ok}/{total}':>7}")
        for entry, width in zip(entries, metric_widths, strict=True):
            cells.append(f"{f'{entry[0]:.3g}' if entry is not None else '-':>{width}}")
        lines.append(" ".join(cells))
    return "\n".join(lines)


def _text(value: object) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)
