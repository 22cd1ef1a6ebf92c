"""Exclusive run and trade folders: two real processes released at once, one wins.

Before the lock, the claim was check-then-write: two runs of different seeds into one ``--out``
both exited 0 in 6 of 12 pairs and left folders mixing one seed's ``study.toml`` with the
other's experiments.  Here two helper processes (imports done, then blocked on stdin) are
released together for every round; exactly one must exit 0, the other 2 with one line naming
the folder, and the folder must hold the winner's study *and* the winner's experiment.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest

from runs.cli import main
from runs.store import LOCK_FILE, FolderBusyError, exclusive

ROOT = Path(__file__).resolve().parents[1]
ROUNDS = 3  # the code before the folder lock already failed in round 1

TINY = """[identification]
na = 2
nb = 2
nc = 0
band_hz = [0.5, 5.0]
white_noise_duration = 10.0
max_iterations = 1
"""

# Reads "study out seed" lines from stdin, runs `satid run` on each, answers "rc <code>".
HELPER = textwrap.dedent("""
    import contextlib, io, sys
    from runs.cli import main
    import runs.campaign, spacecraft.exudyn_model
    spacecraft.exudyn_model.exudyn_module()
    print("ready", flush=True)
    for line in sys.stdin:
        study, out, seed = line.split()
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(["run", study, "--out", out, "--seed", seed, "--no-report"])
        lines = [x for x in err.getvalue().splitlines() if x.startswith("satid: error")]
        print("rc", code, lines[0] if lines else "", flush=True)
""")


def _helper() -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    process = subprocess.Popen([sys.executable, "-c", HELPER], stdin=subprocess.PIPE,
                               stdout=subprocess.PIPE, text=True, env=env)
    assert process.stdout.readline().strip() == "ready"
    return process


def _ask(processes: list[subprocess.Popen], lines: list[str]) -> list[tuple[int, str]]:
    for process, line in zip(processes, lines, strict=True):
        process.stdin.write(line + "\n")
    for process in processes:  # release both at once: the lines are flushed back to back
        process.stdin.flush()
    answers = []
    for process in processes:
        _, code, *message = process.stdout.readline().split(" ", 2)
        answers.append((int(code), message[0].strip() if message else ""))
    return answers


def _first_u(folder: Path) -> np.ndarray:
    with np.load(folder / "experiments" / "01.npz") as archive:
        return np.array(archive["u"])


def test_two_concurrent_runs_one_wins_and_the_folder_is_consistent(tmp_path):
    study = tmp_path / "tiny.toml"
    study.write_text(TINY)
    processes = [_helper(), _helper()]
    try:
        # reference experiments of each seed, run apart
        assert _ask(processes, [f"{study} {tmp_path / 'ref1'} 1",
                                f"{study} {tmp_path / 'ref2'} 2"]) == [(0, ""), (0, "")]
        reference = {1: _first_u(tmp_path / "ref1"), 2: _first_u(tmp_path / "ref2")}
        assert not np.array_equal(reference[1], reference[2])
        for round_ in range(ROUNDS):
            out = tmp_path / f"race{round_}"
            answers = _ask(processes, [f"{study} {out} 1", f"{study} {out} 2"])
            codes = sorted(code for code, _ in answers)
            assert codes == [0, 2], answers
            winner = 1 + [code for code, _ in answers].index(0)
            loser_line = next(line for code, line in answers if code == 2)
            assert str(out) in loser_line and "\n" not in loser_line
            seed = tomllib.loads((out / "study.toml").read_text())["run"]["seed"]
            assert seed == winner
            np.testing.assert_array_equal(_first_u(out), reference[winner])
            assert (out / "summary.json").exists()
    finally:
        for process in processes:
            process.stdin.close()
            process.wait(timeout=60)


# Another process holding a folder the way runs.store.exclusive does (flock on the lock file,
# its pid inside), without the imports, so the test starts it in a blink.
HOLDER = textwrap.dedent("""
    import fcntl, os, sys, time
    os.makedirs(sys.argv[1], exist_ok=True)
    handle = os.open(os.path.join(sys.argv[1], sys.argv[2]), os.O_RDWR | os.O_CREAT)
    fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    os.pwrite(handle, f"{os.getpid()}\\n".encode(), 0)
    print("held", flush=True)
    time.sleep(600)
""")


def _holder(folder: Path) -> subprocess.Popen:
    process = subprocess.Popen([sys.executable, "-c", HOLDER, str(folder), LOCK_FILE],
                               stdout=subprocess.PIPE, text=True)
    assert process.stdout.readline().strip() == "held"
    return process


def test_a_held_trade_folder_is_refused_and_a_killed_holder_leaves_no_stale_lock(
        tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text('[[axis]]\npath = "identification.na"\nvalues = [4]\n')
    out = tmp_path / "trade"
    holder = _holder(out)
    try:
        assert main(["trade", str(spec), "--out", str(out), "--workers", "1"]) == 2
        line = capsys.readouterr().err.strip()
        assert line == (f"satid: error: trade folder {out} is in use by another satid process "
                        f"(pid {holder.pid}); wait for it to end or choose another --out")
        assert not (out / "trade_spec.toml").exists()  # nothing written by the refused run
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=30)
    with exclusive(out, "trade folder"):  # the killed holder's lock went with it
        pass


def test_lock_is_reentrant_in_one_process_but_not_across_processes(tmp_path):
    holder = _holder(tmp_path / "run")
    try:
        with pytest.raises(FolderBusyError, match="in use by another satid process"), \
                exclusive(tmp_path / "run"):
            pass
    finally:
        holder.kill()
        holder.wait(timeout=30)


def test_report_refuses_a_symlinked_figures_folder(tmp_path, capsys):
    outside = tmp_path / "outside"
    outside.mkdir()
    run = tmp_path / "run"
    run.mkdir()
    (run / "study.toml").write_text("")
    (run / "figures").symlink_to(outside)
    assert main(["report", str(run)]) == 2
    line = capsys.readouterr().err.strip()
    assert line.startswith(f"satid: error: {run / 'figures'} is a symbolic link")
    assert list(outside.iterdir()) == []
