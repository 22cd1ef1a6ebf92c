"""Start-up of the ``satid`` program: ``--help`` and ``--version``, against a bare interpreter.

Each command is started as a fresh process (as a user's shell does) several times; the median
wall time is printed next to the median of ``python -c pass`` measured in the same run, and
the ratio of the two.  The target: at most 0.5 s for ``satid --help``, ``satid --version`` and
every command's ``--help`` shown (``satid --help`` was 3.4 s: every command's imports).

Run: ``.venv/bin/python benchmarks/startup.py [REPEATS]``
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

TARGET_SECONDS = 0.5
_PROGRAM = Path(sys.executable).with_name("satid")


def _median_seconds(command: list[str], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def main(repeats: int) -> int:
    """Print the table; return 1 when a command misses its target."""
    bare = _median_seconds([sys.executable, "-c", "pass"], repeats)
    print(f"python -c pass          {bare:7.3f} s  (reference, median of {repeats})")
    missed = False
    for words in (["--help"], ["--version"], ["run", "--help"], ["identify", "--help"]):
        seconds = _median_seconds([str(_PROGRAM), *words], repeats)
        verdict = "  ok" if seconds <= TARGET_SECONDS else f"  OVER {TARGET_SECONDS} s"
        missed |= seconds > TARGET_SECONDS
        print(f"satid {' '.join(words):17} {seconds:7.3f} s  {seconds / bare:6.1f} x bare"
              f"{verdict}")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 5))
