"""Where trade points run: the worker function and the executors (local processes or Dask).

Exudyn systems cannot be pickled, so a point travels as a plain dict (the base study's
``to_dict()``, the point's ``(path, value)`` pairs, its seed and run folder) and comes back as a
plain dict row; the worker builds the study, plant and gyro itself.  Each point runs with BLAS
pinned to one thread (threadpoolctl), so that N workers use N cores and do not oversubscribe.

On a Dask cluster the trade folder must be on a file system the workers share: each worker
writes its point's run folder there.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import multiprocessing.connection
import os
import signal
import threading
import time
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from threadpoolctl import threadpool_limits

from identification import CampaignResult
from runs.campaign import run_study
from runs.console import recorded_verdict
from runs.study import StudyConfig
from runs.trade.identified import identified_cells
from runs.trade.paths import apply_values
from spacecraft.exudyn_model import DeadlineExpiredError, deadline

__all__ = ["PointTimeoutError", "check_workers", "control_row", "dask_executor",
           "default_workers", "failed_row", "local_executor", "point_row", "run_point",
           "verdict_status"]


class PointTimeoutError(Exception):
    """A trade point's campaign ran past its ``timeout``."""


def failed_row(task: dict[str, Any], reason: str) -> dict[str, Any]:
    """The row of a point that did not finish, with its one-line ``reason``.

    Examples
    --------
    >>> row = failed_row({"id": "p0-d3-s0", "point": 0, "sample": 3, "seed": 0,
    ...                   "values": [["run.seed", 1]]}, "its worker process died")
    >>> row["status"], row["sample"], row["reason"]
    ('failed', 3, 'its worker process died')
    """
    return {"id": task["id"], "point": task["point"], "sample": task.get("sample"),
            "seed": task["seed"],
            **{path: value for path, value in task["values"]}, "status": "failed",
            "reason": " ".join(reason.split())}


_REARM = 1.0
"""Seconds between the repeated alarms after a local worker's deadline (:func:`_deadline`)."""


@contextmanager
def _deadline(seconds: float | None) -> Iterator[None]:
    """Raise PointTimeoutError in this thread after ``seconds`` (None: no limit).

    In a process's main thread (a local worker) the alarm acts like a Ctrl-C (whatever SIGINT
    handler is in force: inside an Exudyn solve the interrupt is held until the solver
    returns, see :class:`spacecraft.exudyn_model.DeferredInterrupt`), then becomes the
    timeout; it repeats every ``_REARM`` seconds until one surfaces.  No signal reaches
    another thread (a Dask worker runs its tasks in threads): there the deadline is
    cooperative (:func:`spacecraft.exudyn_model.deadline`), checked before every integration
    step of every experiment; a campaign stops at the first step after it.
    """
    if seconds is None:
        yield
        return
    message = (f"timed out after {seconds:g} s (--point-timeout); its run folder keeps what "
               "it measured")
    if threading.current_thread() is not threading.main_thread():
        try:
            with deadline(seconds):
                yield
        except DeadlineExpiredError:
            raise PointTimeoutError(message) from None
        return
    expired: list[bool] = []

    def expire(signum: int, frame: Any) -> None:
        expired.append(True)
        handler = signal.getsignal(signal.SIGINT)
        if not callable(handler):
            raise KeyboardInterrupt
        handler(signal.SIGINT, frame)

    previous = signal.signal(signal.SIGALRM, expire)
    # After the deadline the alarm repeats every _REARM seconds: an interrupt that lands where
    # Python swallows exceptions (a weakref callback the garbage collector runs prints
    # "Exception ignored" and goes on) is raised again, instead of the point running on.
    signal.setitimer(signal.ITIMER_REAL, seconds, _REARM)
    try:
        yield
    except BaseException:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        # The interrupt may surface as another error where it lands, e.g. a SystemError when
        # a compiled call is converting its result: after the alarm, any error is the timeout.
        if not expired:
            raise
        raise PointTimeoutError(message) from None
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def run_point(task: dict[str, Any]) -> dict[str, Any]:
    """Run one trade point's campaign and return its table row (plain values).

    Parameters
    ----------
    task : dict
        ``id``, ``point``, ``seed``, ``study`` (a study dict), ``values`` (list of
        ``[path, value]``), ``folder`` (the point's run folder), ``report`` (bool) and
        optionally ``timeout`` (seconds, or None; in a local worker's main thread by an
        alarm, in any other thread, e.g. a Dask worker's, at the next integration step:
        :func:`_deadline`).

    Returns
    -------
    dict
        The row; ``status`` is ``"failed"`` with the one-line ``reason`` if the point's study
        is invalid or its campaign raised, so one bad point never stops a trade.

    Examples
    --------
    >>> row = run_point({"id": "p0-s0", "point": 0, "seed": 0, "study": StudyConfig().to_dict(),
    ...                  "values": [["spacecraft.wheels[0].torque_limit", -1.0]],
    ...                  "folder": "unused", "report": False})
    >>> row["status"], row["reason"]
    ('failed', 'spacecraft.wheels[0].torque_limit must be > 0, got -1.0')
    """
    started, cpu = time.perf_counter(), time.process_time()
    row: dict[str, Any] = {"id": task["id"], "point": task["point"],
                           "sample": task.get("sample"), "seed": task["seed"],
                           **{path: value for path, value in task["values"]}}
    with threadpool_limits(limits=1):
        try:
            study = apply_values(StudyConfig.from_dict(task["study"]), task["values"])
            study = study.with_value("run.seed", task["seed"])
            with _deadline(task.get("timeout")):
                result, summary = run_study(study, task["folder"], report=task["report"])
        except Exception as err:  # a failed point is recorded, never fatal to the trade
            plain = isinstance(err, ValueError | PointTimeoutError)
            message = str(err) if plain else f"{type(err).__name__}: {err}"
            row.update(status="failed", reason=" ".join(message.split()))
        else:
            row.update(status="ok", reason="", **point_row(study, result, summary),
                       **control_row(study, Path(task["folder"])))
    row["wall_seconds"] = time.perf_counter() - started
    row["cpu_seconds"] = time.process_time() - cpu
    return row


def point_row(study: StudyConfig, result: CampaignResult, summary: dict[str, Any]
              ) -> dict[str, Any]:
    """The outcome columns of a finished campaign (see :mod:`runs.trade.table`).

    Examples
    --------
    >>> import tempfile
    >>> study = StudyConfig.from_dict({"identification": {
    ...     "white_noise_duration": 60.0, "chirp_duration": 60.0, "max_iterations": 1}})
    >>> result, summary = run_study(study, tempfile.mkdtemp(), report=False)
    >>> row = point_row(study, result, summary)
    >>> row["iterations"], row["experiment_seconds"], row["torque_fraction"] <= 1.0
    (1, 60.0, True)
    """
    wheel = study.spacecraft.wheels[0]
    speed = max(e.metadata["max_wheel_speed"] for e in result.experiments)
    torque = max(e.metadata["max_applied_torque"] for e in result.experiments)
    row: dict[str, Any] = {
        "iterations": summary["iterations"],
        "experiment_seconds": summary["experiment_seconds"],
        "max_weighted_uncertainty_db": summary["max_weighted_uncertainty_db"],
        "reached_threshold": summary["reached_threshold"],
        "verdict": verdict_status(summary),
        "max_wheel_speed_rad_s": speed,
        "wheel_speed_fraction": speed / wheel.speed_limit,
        "max_applied_torque_nm": torque,
        "torque_fraction": torque / wheel.torque_limit,
    }
    row.update(identified_cells(summary.get("physical") or [], study.spacecraft))
    counts: dict[str, int] = {}
    for mode in summary["mode_errors"]:
        counts[mode["kind"]] = counts.get(mode["kind"], 0) + 1
        prefix = f"{mode['kind']}{counts[mode['kind']]}_"
        row[prefix + "truth_hz"] = mode["truth_hz"]
        row[prefix + "truth_damping"] = mode["truth_damping"]
        if mode["identified_hz"] is not None:
            row[prefix + "hz"] = mode["identified_hz"]
            row[prefix + "error_percent"] = mode["error_percent"]
            row[prefix + "damping"] = mode["identified_damping"]
            row[prefix + "damping_error_percent"] = _percent(mode["identified_damping"],
                                                             mode["truth_damping"])
    return row


def control_row(study: StudyConfig, folder: Path) -> dict[str, Any]:
    """The controller's columns (:data:`runs.trade.table.CONTROL`) from a point's
    ``controller.json``; empty when the study does not synthesise.

    Examples
    --------
    >>> control_row(StudyConfig(), Path("unused"))
    {}
    """
    if not study.control.synthesize:
        return {}
    document = json.loads((folder / "controller.json").read_text(encoding="utf-8"))
    margins, slew = document["margins"], document["validation"]["slew"]
    wheel = study.spacecraft.wheels[0]
    settling, gain = slew["settling_s"], margins["gain_margin_db"]
    return {"certified": document["certified"], "crossover_hz": margins["crossover_hz"],
            "gain_margin_db": math.inf if gain is None else gain,  # null: no phase crossover
            "phase_margin_deg": margins["phase_margin_deg"],
            "overshoot_percent": slew["overshoot_percent"],
            "settling_s": math.inf if settling is None else settling,  # null: never settled
            "slew_peak_torque_nm": slew["peak_torque"],
            "slew_torque_fraction": slew["peak_torque"] / wheel.torque_limit,
            "slew_momentum_fraction": slew["peak_momentum"] / wheel.momentum_capacity}


def verdict_status(summary: dict[str, Any]) -> str:
    """The campaign's verdict, ``"ACCEPT"`` or ``"CHECK"``: the one the console prints.

    :func:`runs.console.recorded_verdict` of the summary (``CHECK`` when it records none).

    Examples
    --------
    >>> verdict_status({"verdict": {"status": "CHECK", "reasons": ["threshold not reached"]}})
    'CHECK'
    >>> verdict_status({"reached_threshold": True, "fit_percent": 97.0})
    'ACCEPT'
    """
    found = recorded_verdict(summary)
    return "CHECK" if found is None else str(found["status"])


def _percent(value: float, truth: float) -> float | None:
    return 100.0 * (value / truth - 1.0) if truth != 0.0 and math.isfinite(truth) else None


def default_workers() -> int:
    """The number of cores this process may use (the default ``--workers``).

    Examples
    --------
    >>> default_workers() >= 1
    True
    """
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


def check_workers(workers: int) -> int:
    """Return ``workers`` if it is a valid number of local worker processes.

    Examples
    --------
    >>> check_workers(0)
    Traceback (most recent call last):
    ...
    ValueError: --workers must be a whole number >= 1, got 0
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"--workers must be a whole number >= 1, got {workers!r}")
    return workers


def _end_with_trade() -> None:
    """Worker initializer: end this process as soon as the trade process ends.

    A trade killed without clean-up (SIGKILL or SIGTERM) would otherwise leave its workers
    finishing their points and writing them into the points' folders, where a later trade at
    the same path would take them for its own finished points.  The worker's own parent is
    the fork server, which lives on while the workers do; ``parent_process()`` is the trade
    process, and its sentinel (a pipe's read end whose write end only the trade holds, with
    the fork server start method) becomes ready when the trade ends, however it ended.
    """
    sentinel = multiprocessing.parent_process().sentinel

    def watch() -> None:
        signal.pthread_sigmask(signal.SIG_BLOCK, signal.valid_signals())  # the main thread's
        multiprocessing.connection.wait([sentinel])
        os._exit(1)

    threading.Thread(target=watch, name="end-with-trade", daemon=True).start()


@contextmanager
def local_executor(workers: int | None = None) -> Iterator[Executor]:
    """A process pool of ``workers`` processes (default: the cores), shut down on exit.

    Workers start from a fork server that has imported the campaign code once, so starting a
    worker costs a fork, not the imports, and no thread of the caller is forked.  However the
    trade process ends, its workers end as soon as they next run Python code (at once in an
    Exudyn solve, whose pre-step function runs every step), so a killed trade's points are
    not written on after it.  As with any non-fork process pool, a script that uses it must
    guard its entry point with ``if __name__ == "__main__":`` (the workers import the main
    module).

    Examples
    --------
    >>> with local_executor(1) as pool:
    ...     pool.submit(abs, -2).result()
    2
    """
    workers = default_workers() if workers is None else check_workers(workers)
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["runs.trade.execution"])
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context,
                               initializer=_end_with_trade)
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@contextmanager
def dask_executor(address: str, timeout: float = 10.0) -> Iterator[Executor]:
    """A ``concurrent.futures`` executor on the Dask cluster whose scheduler is at ``address``.

    Raises
    ------
    ValueError
        If ``dask.distributed`` is not installed.
    OSError
        If the scheduler cannot be reached within ``timeout`` seconds.

    Examples
    --------
    >>> from dask.distributed import LocalCluster
    >>> with LocalCluster(n_workers=1, processes=False, protocol="tcp", host="127.0.0.1",
    ...                   dashboard_address=":0") as cluster:
    ...     with dask_executor(cluster.scheduler_address) as executor:
    ...         executor.submit(abs, -3).result()
    3
    """
    try:
        from dask.distributed import Client
    except ImportError:
        raise ValueError("--scheduler needs dask.distributed, which is not installed; "
                         "pip install 'satid[dask]' or run without --scheduler") from None
    client = Client(address, timeout=timeout)
    try:
        executor = client.get_executor(pure=False)
        yield executor
        executor.shutdown(wait=True)
    finally:
        client.close()
