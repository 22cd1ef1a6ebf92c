"""Progress display on stderr: a bar over iterations (or trade points) with the time left.

Inside a long experiment (a 120 s campaign at ``substeps = 1000`` simulates for minutes; a rig
may answer after an hour) :class:`Watched` adds a line every ``interval`` seconds saying which
experiment is still running and for how long, so a slow run is never a silent one.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any, TextIO

__all__ = ["HEARTBEAT_SECONDS", "CampaignProgress", "TradeProgress", "Watched"]

HEARTBEAT_SECONDS = 10.0


class Watched:
    """An experimenter whose every experiment reports "still running" every ``interval`` s.

    Parameters
    ----------
    experimenter : object with ``run(excitation)``
        Everything else is passed through to it.
    log : callable
        Called with ``"MEASURING: iteration N: <kind> experiment of D s still running after
        T s"`` from a background thread while ``run`` has not returned.
    interval : float
        Seconds between lines.

    Examples
    --------
    >>> import time
    >>> class Slow:
    ...     def run(self, excitation):
    ...         time.sleep(0.25)
    ...         return "measured"
    >>> from identification import Excitation
    >>> lines = []
    >>> e = Excitation([0.0] * 40, 0.05, "white", (1.0, 2.0), {"iteration": 2})
    >>> Watched(Slow(), lines.append, interval=0.1).run(e), lines[0]  # doctest: +ELLIPSIS
    ('measured', 'MEASURING: iteration 2: white experiment of 2 s still running after 0.1... s')
    """

    def __init__(self, experimenter: Any, log: Callable[[str], None],
                 interval: float = HEARTBEAT_SECONDS):
        self._experimenter = experimenter
        self._log = log
        self._interval = interval

    def __getattr__(self, name: str) -> Any:
        return getattr(self._experimenter, name)

    def run(self, excitation: Any) -> Any:
        """Run the experiment, logging a line every ``interval`` s until it returns."""
        done = threading.Event()
        started = time.monotonic()
        what = (f"iteration {excitation.metadata.get('iteration', '?')}: {excitation.kind} "
                f"experiment of {excitation.duration:g} s")

        def beat() -> None:
            while not done.wait(self._interval):
                self._log(f"MEASURING: {what} still running after "
                          f"{time.monotonic() - started:.3g} s")

        thread = threading.Thread(target=beat, daemon=True)
        thread.start()
        try:
            return self._experimenter.run(excitation)
        finally:
            done.set()
            thread.join()


def _bar(done: int, total: int, width: int) -> str:
    filled = round(width * min(done, total) / total) if total else width
    return "[" + "#" * filled + "." * (width - filled) + "]"


def _left(seconds: list[float], remaining: int) -> str:
    """``", ~T s left"`` from the mean of the measured durations, or nothing before any."""
    if not seconds or remaining <= 0:
        return ""
    return f", ~{sum(seconds) / len(seconds) * remaining:.0f} s left"


class CampaignProgress:
    """Turn the campaign's transition log into a progress bar and readable lines.

    The bar counts iterations up to the iteration limit, which a campaign that reaches its
    threshold never uses up: the line says "of at most N" and its time left is an upper bound
    (the mean time of the iterations measured so far, replayed ones not counted, times the
    iterations still allowed).  A resumed campaign's replayed iterations say so.

    Parameters
    ----------
    total : int
        Iteration limit (the bar's length).
    stream : file, optional
        Where to write (default ``sys.stderr``).
    clock : callable, optional
        Seconds of a monotonic clock (default :func:`time.monotonic`).

    Examples
    --------
    >>> import io
    >>> ticks = iter([0.0, 4.0, 9.0])
    >>> out = io.StringIO()
    >>> progress = CampaignProgress(4, out, clock=lambda: next(ticks))
    >>> progress("EXPERIMENT -> PROCESSING: iteration 1: ran white 300 s")
    >>> progress("PROCESSING -> DECIDE: iteration 1: max weighted uncertainty -12.0 dB at 0.8 Hz")
    >>> print(out.getvalue().strip())  # doctest: +NORMALIZE_WHITESPACE
    [....................] 0 of at most 4: iteration 1: ran white 300 s
    [#####...............] 1 of at most 4, 4 s, <= ~12 s left: iteration 1: max weighted
    uncertainty -12.0 dB at 0.8 Hz
    """

    def __init__(self, total: int, stream: TextIO | None = None, width: int = 20,
                 clock: Callable[[], float] = time.monotonic):
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.done = 0
        self._clock = clock
        self._started = self._last = clock()
        self._measured: list[float] = []
        self._replaying = False

    def __call__(self, line: str) -> None:
        """Show one transition line of :func:`identification.run_campaign`'s log."""
        transition, _, why = line.partition(": ")
        if transition == "WARNING":  # a warning of the run, not a transition
            print(f"warning: {why}", file=self.stream, flush=True)
            return
        bar = _bar(self.done, self.total, self.width)
        if "replayed recorded" in why:
            self._replaying = True
            why = f"{why} (resuming: stored experiment, not measured again)"
        if not transition.startswith("PROCESSING"):
            print(f"{bar} {self.done} of at most {self.total}: {why}", file=self.stream,
                  flush=True)
            return
        self.done += 1
        now = self._clock()
        if not self._replaying:
            self._measured.append(now - self._last)
        self._last, self._replaying = now, False
        left = _left(self._measured, self.total - self.done).replace(", ~", ", <= ~")
        print(f"{_bar(self.done, self.total, self.width)} {self.done} of at most {self.total}, "
              f"{now - self._started:.0f} s{left}: {why}", file=self.stream, flush=True)


class TradeProgress:
    """A progress bar over the points of a trade, one line per finished point, with an ETA.

    A resumed trade first says how many points its table already holds (they are not run
    again); the time left is the mean wall time of the points this run finished, times the
    points left, divided by the ``workers`` running at once.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> progress = TradeProgress(4, out, already=1, workers=1)
    >>> progress({"id": "p1-s0", "status": "ok", "reason": "", "wall_seconds": "1.25"})
    >>> print(out.getvalue().strip())
    resuming: 1 of 4 points already in the table, running the other 3
    [##########..........] 2/4 p1-s0 ok (1.2 s, ~2 s left)
    """

    def __init__(self, total: int, stream: TextIO | None = None, width: int = 20,
                 already: int = 0, workers: int = 1):
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.done = already
        self.workers = max(1, workers)
        self._seconds: list[float] = []
        if already:
            print(f"resuming: {already} of {total} points already in the table, running the "
                  f"other {total - already}", file=self.stream, flush=True)

    def __call__(self, row: Mapping[str, str]) -> None:
        """Show one finished point (a table row)."""
        self.done += 1
        seconds = float(row["wall_seconds"])
        self._seconds.append(seconds / self.workers)
        status = row["status"] if row["status"] == "ok" else f"FAILED: {row['reason']}"
        print(f"{_bar(self.done, self.total, self.width)} {self.done}/{self.total} {row['id']} "
              f"{status} ({seconds:.1f} s{_left(self._seconds, self.total - self.done)})",
              file=self.stream, flush=True)
