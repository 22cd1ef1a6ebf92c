"""The ``satid`` program as a process: ``--version``, and a prompt exit once the work is done.

After ``satid run`` printed its last line the interpreter's teardown used to take up to a
second, and a Ctrl-C in it ended the process by the signal (status -2, no line): the program
now ends itself once its files are complete, with status 0 (or 130 when interrupted).
"""

from __future__ import annotations

import contextlib
import json
import signal
import subprocess
import sys
from pathlib import Path

_PROGRAM = Path(sys.executable).with_name("satid")


def test_version_prints_the_version_and_exits_0():
    from runs.provenance import package_version

    done = subprocess.run([str(_PROGRAM), "--version"], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout == f"satid {package_version('satid')}\n"


def test_a_ctrl_c_after_the_last_line_ends_with_status_0_or_130(tmp_path):
    study = tmp_path / "study.toml"
    study.write_text("[identification]\nwhite_noise_duration = 60.0\nmax_iterations = 1\n")
    out = tmp_path / "run"
    process = subprocess.Popen([str(_PROGRAM), "run", str(study), "--out", str(out),
                                "--no-report"], stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, text=True)
    assert process.stdout is not None
    lines = []
    for line in process.stdout:  # read up to the last line, then Ctrl-C at once
        lines.append(line)
        if line.startswith("run folder:"):
            with contextlib.suppress(ProcessLookupError):  # already gone: as prompt as can be
                process.send_signal(signal.SIGINT)
            break
    status = process.wait(timeout=60)
    assert lines and lines[-1].startswith("run folder:"), lines
    assert status in (0, 130), status  # never -2 (killed by the signal in teardown)
    summary = json.loads((out / "summary.json").read_text())  # the files are complete
    assert summary["verdict"]["status"] in ("ACCEPT", "CHECK")
    assert summary["process_seconds"] > summary["wall_seconds"] > 0
