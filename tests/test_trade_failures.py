"""A trade survives its points: a worker that dies is a failed row, a slow point times out."""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import pytest

from runs.cli import main
from runs.store import FolderBusyError, exclusive
from runs.study import StudyConfig
from runs.trade.execution import run_point
from runs.trade.run import _run_tasks, run_trade
from runs.trade.spec import parse_spec
from runs.trade.table import TradeTable

COLUMNS = ["id", "point", "sample", "seed", "status", "reason", "wall_seconds"]


def _kill_p1(task: dict) -> dict:
    """Stands in for run_point: the point p1 kills its own worker (as the OOM killer would)."""
    if task["id"] == "p1-s0":
        os.kill(os.getpid(), signal.SIGKILL)
    return {"id": task["id"], "point": task["point"], "seed": 0, "status": "ok", "reason": "",
            "wall_seconds": 0.0}


@contextmanager
def _forked(workers: int):
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as pool:
        yield pool


def test_a_worker_that_dies_becomes_a_failed_row_and_the_others_finish(tmp_path):
    tasks = [{"id": f"p{n}-s0", "point": n, "sample": 10 + n, "seed": 0, "values": []}
             for n in range(4)]
    table = TradeTable(tmp_path / "trade.csv", COLUMNS)
    table.start([])
    rows: dict = {}
    with _forked(2) as pool:
        _run_tasks(pool, tasks, table, rows, None, work=_kill_p1, fresh=_forked)
    assert sorted(rows) == ["p0-s0", "p1-s0", "p2-s0", "p3-s0"]
    assert rows["p1-s0"]["status"] == "failed"
    assert "worker process died" in rows["p1-s0"]["reason"]
    assert rows["p1-s0"]["sample"] == "11"  # the failed point's draw is recorded
    assert all(rows[i]["status"] == "ok" for i in ("p0-s0", "p2-s0", "p3-s0"))
    assert sorted(table.finished()) == sorted(rows)  # streamed to trade.csv as well


def test_a_point_past_its_timeout_is_a_failed_row(tmp_path):
    row = run_point({"id": "p0-s0", "point": 0, "seed": 0, "study": StudyConfig().to_dict(),
                     "values": [], "folder": str(tmp_path / "p0"), "report": False,
                     "timeout": 0.5})
    assert row["status"] == "failed" and row["reason"].startswith("timed out after 0.5 s")
    assert row["wall_seconds"] < 30.0


def test_a_timeout_interrupt_swallowed_where_it_lands_is_raised_again():
    """The alarm's interrupt once landed in a weakref callback run by the garbage collector,
    which printed "Exception ignored" and went on: the point ran to its end and was "ok"
    past its timeout.  Here the first interrupt is swallowed the same way; the alarm repeats
    and the next one ends the point (within a few re-arm periods, not the 30 s sleep)."""
    from runs.trade.execution import PointTimeoutError, _deadline

    started = time.perf_counter()
    with pytest.raises(PointTimeoutError, match=r"timed out after 0\.2 s"), _deadline(0.2):
        with contextlib.suppress(KeyboardInterrupt):  # swallowed where it landed
            time.sleep(30.0)
        time.sleep(30.0)
    assert time.perf_counter() - started < 10.0


def test_a_timeout_that_surfaces_as_another_error_is_still_a_timeout(tmp_path, monkeypatch):
    """Before: an alarm landing while a compiled call converted its result (seen in Exudyn's
    ``GetODE2Coordinates``) surfaced as a SystemError, and the row read "SystemError: ..."."""
    def converting(*args, **kwargs):
        try:
            while True:
                time.sleep(0.01)
        except KeyboardInterrupt as err:
            raise SystemError("<built-in method> returned a result with an exception set") from err

    monkeypatch.setattr("runs.trade.execution.run_study", converting)
    row = run_point({"id": "p0-s0", "point": 0, "seed": 0, "study": StudyConfig().to_dict(),
                     "values": [], "folder": str(tmp_path / "p0"), "report": False,
                     "timeout": 0.2})
    assert row["status"] == "failed" and row["reason"].startswith("timed out after 0.2 s")


def test_a_bad_point_timeout_is_refused_before_anything_is_written(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text('[[axis]]\npath = "identification.na"\nvalues = [4]\n')
    out = tmp_path / "trade"
    assert main(["trade", str(spec), "--out", str(out), "--point-timeout", "-1"]) == 2
    assert "--point-timeout must be a finite number of seconds > 0, got -1.0" in (
        capsys.readouterr().err)
    assert not out.exists()


def test_point_timeout_works_on_a_dask_cluster_and_the_trade_goes_on(tmp_path):
    """Before: the alarm only works in a main thread, so a Dask worker's point ran on."""
    distributed = pytest.importorskip("dask.distributed")
    spec = parse_spec({"overrides": {"identification.white_noise_duration": 60.0,
                                     "identification.max_iterations": 1},
                       "axis": [{"path": "spacecraft.substeps", "values": [1, 400]}]})
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp", host="127.0.0.1",
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:
        result = run_trade(spec, tmp_path, executor=client.get_executor(pure=False),
                           point_timeout=3.0)
    rows = {r["spacecraft.substeps"]: r for r in result.rows}
    slow, fast = rows["400"], rows["1"]
    assert slow["status"] == "failed" and slow["reason"].startswith("timed out after 3 s")
    assert float(slow["wall_seconds"]) < 30.0  # stopped: its whole campaign takes minutes
    assert fast["status"] == "ok" and fast["iterations"] == "1"


ORPHAN_SCRIPT = """
import os, sys, time
from pathlib import Path
from runs.store import exclusive
from runs.trade.execution import local_executor

def point(folder):
    with exclusive(Path(folder) / "point"):  # held, as a point's run folder is, while it runs
        (Path(folder) / "started").write_text(str(os.getpid()))  # the point is under way
        time.sleep(4.0)
        (Path(folder) / "late").write_text("written by a worker of a killed trade")

if __name__ == "__main__":
    with local_executor(1) as pool:
        pool.submit(point, sys.argv[1])
        time.sleep(120)
"""


def _wait(condition, seconds: float) -> bool:
    """Poll ``condition()`` every 0.05 s for up to ``seconds``; its last value."""
    deadline = time.monotonic() + seconds
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.05)
    return condition()


def _free(folder: Path) -> bool:
    """Is ``folder`` held by no process (:func:`runs.store.exclusive`)?"""
    try:
        with exclusive(folder):
            return True
    except FolderBusyError:
        return False


def test_a_killed_trade_leaves_no_worker_writing_into_its_folders(tmp_path):
    """The trade process is killed (SIGKILL: no clean-up runs) while its worker is mid-point,
    4 s before the point writes: the worker ends within 2 s (the point's folder is free) and
    never writes, instead of finishing the point into a folder a later trade may have made at
    the same path."""
    script, started, late = tmp_path / "trade.py", tmp_path / "started", tmp_path / "late"
    script.write_text(ORPHAN_SCRIPT)
    environment = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    with subprocess.Popen([sys.executable, str(script), str(tmp_path)], env=environment) as trade:
        try:
            assert _wait(lambda: started.exists() and started.read_text(), 60.0), \
                "the trade's point did not start within 60 s"
            worker = int(started.read_text())
            assert not _free(tmp_path / "point")
        finally:
            trade.kill()
    ended = _wait(lambda: _free(tmp_path / "point"), 2.0)
    if not ended:
        os.kill(worker, signal.SIGKILL)
    assert ended, "the worker outlived its trade by 2 s"
    time.sleep(max(0.0, started.stat().st_mtime + 5.0 - time.time()))  # past the write's time
    assert not late.exists()
