"""Ctrl-C while Exudyn integrates ends as one line on stderr and exit 130, like anywhere else.

A ``KeyboardInterrupt`` raised inside a Python callback that C++ code runs used to surface as
a ``SystemError`` with a ~40-line traceback and exit 1 (2 tries in 6).  Each case here sends
a real SIGINT to a ``satid run`` process while its solver is known to be inside a solve (the
child marks the 200th pre-step call), at a different delay after that mark.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# The child restores Python's own SIGINT handler (a background shell starts it ignored) and
# marks the solve: the 200th pre-step call of an experiment of 3000 s (60 000 calls).
CHILD = """
import signal, sys
from pathlib import Path
signal.signal(signal.SIGINT, signal.default_int_handler)
import spacecraft.exudyn_model as exudyn_model
from runs.cli import main
original = exudyn_model.PeriodStart.__call__
def marked(self, mbs, t):
    if self.step == 200:
        Path(sys.argv[1]).touch()
    return original(self, mbs, t)
exudyn_model.PeriodStart.__call__ = marked
sys.exit(main(["run", sys.argv[2], "--out", sys.argv[3], "--no-report"]))
"""


@pytest.mark.parametrize("delay", [0.0, 0.15])
def test_ctrl_c_inside_the_solve_is_one_line_and_exit_130(tmp_path, delay):
    study = tmp_path / "long.toml"
    study.write_text("[identification]\nwhite_noise_duration = 3000.0\nmax_iterations = 1\n")
    marker = tmp_path / "solving"
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(marker), str(study), str(tmp_path / "run")],
        cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120.0
    while not marker.exists() and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert marker.exists(), "the child never reached the solve"
    time.sleep(delay)
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=120.0)
    assert child.returncode == 130, err
    assert err.splitlines() == ["satid: interrupted; rerun the same command to resume"]
    assert "max weighted uncertainty" not in out
    assert not (tmp_path / "run" / "summary.json").exists()
