"""Trade studies: one full campaign per grid point and seed, in parallel, streamed and resumable.

Trade folder layout::

    DIR/
      trade_spec.toml     the resolved spec (the folder belongs to exactly this trade)
      trade.csv           one row per point and seed (see runs.trade.table), streamed
      points/<id>/        each point's run folder (runs.store), kept
      figures/*.png, trade_report.html   (runs.trade.report)

Rows are appended and flushed as points finish, and the table is rewritten sorted by point at
the end, so it is the same whatever order the workers finished in; rows of points a spec does
not run (a benchmark's chosen draws) stay.  Rerunning into the same folder skips every point
whose row is finished (``ok`` or ``failed``); a point stopped in the middle of its campaign
resumes from its run folder, where ``run_study`` replays the experiments already measured.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import Executor, Future, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import AbstractContextManager
from dataclasses import dataclass
from pathlib import Path

from runs.store import atomic_write, claim, exclusive
from runs.trade.execution import (
    dask_executor,
    default_workers,
    failed_row,
    local_executor,
    run_point,
)
from runs.trade.spec import Axis, TradePoint, TradeSpec, load_spec, parse_spec
from runs.trade.table import TradeTable, cell
from tomlconfig import dumps_toml

__all__ = [
    "Axis",
    "TradePoint",
    "TradeResult",
    "TradeSpec",
    "claim_folder",
    "dask_executor",
    "default_workers",
    "load_spec",
    "local_executor",
    "parse_spec",
    "run_trade",
    "trade_table",
]

SPEC_FILE = "trade_spec.toml"
TABLE_FILE = "trade.csv"


@dataclass(frozen=True)
class TradeResult:
    """The finished table of a trade and which points this call ran.

    Attributes
    ----------
    rows : list of dict
        The row of each of the spec's points (strings, as in ``trade.csv``), in point order.
    ran : list of str
        Ids of the points run by this call (the others were already finished).

    Examples
    --------
    >>> result = TradeResult([{"id": "p0-s0", "status": "ok"}], ran=[])
    >>> [row["id"] for row in result.rows], result.ran
    (['p0-s0'], [])
    """

    rows: list[dict[str, str]]
    ran: list[str]


def trade_table(spec: TradeSpec, out: str | Path) -> TradeTable:
    """The ``trade.csv`` of a trade folder, with this spec's columns.

    Examples
    --------
    >>> spec = parse_spec({"axis": [{"path": "run.plant", "values": ["spacecraft"]}]})
    >>> trade_table(spec, "out").columns[:4]
    ['id', 'point', 'seed', 'run.plant']
    """
    return TradeTable(Path(out) / TABLE_FILE, spec.columns())


def claim_folder(spec: TradeSpec, out: str | Path) -> None:
    """Make ``out`` hold this trade, or check that it already does.

    The requirements are not part of what a folder holds: the same trade with other
    ``[[requirement]]`` tables takes the folder (its spec file is rewritten with them), so
    the finished rows are sized again without running anything.

    Raises
    ------
    ValueError
        If ``out`` holds another trade (mixing two grids in one table would be wrong).

    Examples
    --------
    >>> import tempfile
    >>> folder = tempfile.mkdtemp()
    >>> spec = parse_spec({"axis": [{"path": "identification.na", "values": [4, 6]}]})
    >>> claim_folder(spec, folder)
    >>> claim_folder(parse_spec({"axis": [{"path": "identification.na", "values": [4]}]}),
    ...              folder)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: ... holds a different trade spec ...
    """
    path = Path(out) / SPEC_FILE
    if path.exists() and _campaigns_text(path) == spec.campaigns_toml():
        if path.read_text(encoding="utf-8") != spec.to_toml():  # new requirements: re-size
            atomic_write(path, spec.to_toml().encode("utf-8"))
        return
    claim(path, spec.to_toml(), "trade spec")


def _campaigns_text(path: Path) -> str | None:
    """The held spec's text without its requirements (None if it is not a readable spec)."""
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None
    document.pop("requirement", None)
    return dumps_toml(document)


def run_trade(
    spec: TradeSpec,
    out: str | Path,
    *,
    executor: Executor | None = None,
    workers: int | None = None,
    point_reports: bool = False,
    on_row: Callable[[Mapping[str, str]], None] | None = None,
    point_timeout: float | None = None,
) -> TradeResult:
    """Run (or resume) every point of the trade into the folder ``out``.

    Parameters
    ----------
    spec : TradeSpec
    out : str or Path
        Trade folder (see the module text); rerunning into it resumes.
    executor : concurrent.futures.Executor, optional
        Where points run, e.g. from :func:`dask_executor`; by default a local process pool of
        ``workers`` processes (default: the cores), shut down at the end (a script calling
        this needs the ``if __name__ == "__main__":`` guard, see :func:`local_executor`).
    point_reports : bool
        Write each point's figures and ``report.html`` (slower).
    point_timeout : float, optional
        Seconds a point's campaign may take before it is stopped and recorded as a failed row
        (its run folder keeps what it measured); enforced in local worker processes and on
        Dask workers alike.
    on_row : callable, optional
        Called with each new row as it is written; an exception from it stops the trade
        (already written rows stay, so a rerun resumes).  On a stop or an interrupt the points
        not yet started are cancelled; those a local worker already holds still run (their
        run folders are then complete and a rerun only replays them).

    Returns
    -------
    TradeResult

    Raises
    ------
    ValueError
        If ``out`` holds another trade.
    A point whose worker process dies becomes a failed row (the trade goes on).

    Examples
    --------
    A one-point trade of a tiny campaign (one 60 s experiment), run in a thread; running it
    again finds the point finished and runs nothing:

    >>> import tempfile
    >>> from concurrent.futures import ThreadPoolExecutor
    >>> spec = parse_spec({"overrides": {"identification.white_noise_duration": 60.0,
    ...                                  "identification.max_iterations": 1},
    ...                    "axis": [{"path": "identification.na", "values": [8]}]})
    >>> out = tempfile.mkdtemp()
    >>> with ThreadPoolExecutor(1) as pool:
    ...     result = run_trade(spec, out, executor=pool)
    >>> result.ran, [(r["id"], r["status"], r["iterations"]) for r in result.rows]
    (['p0-s0'], [('p0-s0', 'ok', '1')])
    >>> run_trade(spec, out, executor=None).ran
    []
    """
    out = Path(out).resolve()
    with exclusive(out, "trade folder"):
        claim_folder(spec, out)
        table = trade_table(spec, out)
        finished = table.finished()
        points = spec.points()
        table.start(_in_table_order(finished.values()))
        todo = [p for p in points if p.id not in finished]
        rows = dict(finished)
        if todo:
            tasks = [{**_task(spec, p, out, point_reports), "timeout": point_timeout}
                     for p in todo]
            if executor is None:
                with local_executor(workers) as pool:
                    _run_tasks(pool, tasks, table, rows, on_row)
            else:
                _run_tasks(executor, tasks, table, rows, on_row)
        ordered = [rows[p.id] for p in points]
        table.start(_in_table_order(rows.values()))
    return TradeResult(ordered, [p.id for p in todo])


def _in_table_order(rows: Iterable[Mapping[str, str]]) -> list[Mapping[str, str]]:
    """The rows in the order of the trade's points: grid point, draw, seed (from the ids).

    The ids read ``p<point>[-d<draw>]-s<seed>``.  A spec may run only some of its folder's
    points (the generalization benchmark's chosen draws); the rows of the others stay in the
    table, in their places.

    Examples
    --------
    >>> [r["id"] for r in _in_table_order([{"id": "p10-s0"}, {"id": "p2-s1"}, {"id": "p2-s0"}])]
    ['p2-s0', 'p2-s1', 'p10-s0']
    """
    def key(row: Mapping[str, str]) -> tuple[int, ...]:
        return tuple(int(n) for n in re.findall(r"\d+", row["id"]))

    return sorted(rows, key=key)


def _task(spec: TradeSpec, point: TradePoint, out: Path, report: bool) -> dict:
    return {"id": point.id, "point": point.index, "sample": point.sample, "seed": point.seed,
            "study": spec.study.to_dict(), "values": [list(v) for v in point.values],
            "folder": str(out / "points" / point.id), "report": report}


def _run_tasks(executor: Executor, tasks: list[dict], table: TradeTable,
               rows: dict[str, dict[str, str]],
               on_row: Callable[[Mapping[str, str]], None] | None,
               work: Callable[[dict], dict] = run_point,
               fresh: Callable[[int], AbstractContextManager[Executor]] = local_executor
               ) -> None:
    """Run ``work`` on every task and record its row; a worker's death is a failed row.

    When a local worker process dies (killed, out of memory), its pool is broken and every
    point still in it fails with ``BrokenProcessPool`` without saying which one killed it.
    Those points then run again one at a time, each in a fresh one-process pool: the point
    that kills its worker again becomes a failed row, the others their own rows.
    """
    def record(row: dict) -> None:
        text = {c: cell(row.get(c)) for c in table.columns}
        table.append(text)
        rows[text["id"]] = text
        if on_row is not None:
            on_row(text)

    futures: dict[Future, dict] = {executor.submit(work, t): t for t in tasks}
    suspects: list[dict] = []
    try:
        for future in as_completed(futures):
            try:
                row = future.result()
            except BrokenProcessPool:
                suspects.append(futures[future])
                continue
            except Exception as err:  # the worker machinery failed (e.g. a Dask worker died)
                row = failed_row(futures[future], f"its worker failed: {type(err).__name__}: "
                                                  f"{err}")
            record(row)
    finally:
        for future in futures:
            future.cancel()
    for task in sorted(suspects, key=lambda t: t["id"]):
        with fresh(1) as alone:
            try:
                row = alone.submit(work, task).result()
            except BrokenProcessPool:
                row = failed_row(task, "its worker process died (killed by a signal or out "
                                       "of memory)")
        record(row)
