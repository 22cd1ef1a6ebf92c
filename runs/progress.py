"""Progress display on stderr: a bar over iterations, one line per campaign transition.

Inside a long experiment (a 120 s campaign at ``substeps = 1000`` simulates for minutes; a rig
may answer after an hour) :class:`Watched` adds a line every ``interval`` seconds saying which
experiment is still running and for how long, so a slow run is never a silent one.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from typing import Any, TextIO

__all__ = ["HEARTBEAT_SECONDS", "CampaignProgress", "Watched"]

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


class CampaignProgress:
    """Turn the campaign's transition log into a progress bar and readable lines.

    Parameters
    ----------
    total : int
        Iteration limit (the bar's length).
    stream : file, optional
        Where to write (default ``sys.stderr``).

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> progress = CampaignProgress(4, out)
    >>> progress("PROCESSING -> DECIDE: iteration 1: max weighted uncertainty -12.0 dB at 0.8 Hz")
    >>> print(out.getvalue().strip())
    [#####...............] 1/4 iteration 1: max weighted uncertainty -12.0 dB at 0.8 Hz
    """

    def __init__(self, total: int, stream: TextIO | None = None, width: int = 20):
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.done = 0

    def __call__(self, line: str) -> None:
        """Show one transition line of :func:`identification.run_campaign`'s log."""
        transition, _, why = line.partition(": ")
        if transition.startswith("PROCESSING"):
            self.done += 1
        filled = round(self.width * min(self.done, self.total) / self.total)
        bar = "#" * filled + "." * (self.width - filled)
        print(f"[{bar}] {self.done}/{self.total} {why}", file=self.stream, flush=True)
