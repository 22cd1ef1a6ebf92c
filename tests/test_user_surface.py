"""What a user and a reviewer see: verdict and provenance in summary.json, plausibility
warnings, wall times across a resume, folder refusals that name the field, ``--fresh``,
CSV headers written by numpy, and messages that name the flag the user typed."""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from identification import read_csv
from runs.cli import main
from runs.console import verdict_lines
from runs.provenance import PACKAGES, git_commit
from runs.store import claim

_TINY = "[identification]\nwhite_noise_duration = 60.0\nmax_iterations = 1\n"


def _run(args: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    return code, out.getvalue(), err.getvalue()


def test_a_run_records_its_verdict_provenance_warnings_and_keeps_its_time_on_resume(tmp_path):
    study = tmp_path / "typo.toml"
    study.write_text(_TINY + "[[spacecraft.wheels]]\ntorque_limit = 7.0\n"
                     + "[[spacecraft.wheels]]\n" * 2 + "[star_tracker]\nlatency_s = 100.0\n")
    out = tmp_path / "run"
    code, printed, err = _run(["run", str(study), "--out", str(out), "--no-report"])
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    typos = [w for w in summary["warnings"] if "far outside a 12U's range" in w]
    assert [w.split(" = ")[0] for w in typos] == ["spacecraft.wheels[0].torque_limit",
                                                  "star_tracker.latency_s"]
    assert all(f"warning: {w}" in err for w in typos)  # printed as the run starts too
    assert all(f"warning                   {w}" in printed for w in typos)
    # the verdict is the one the console printed, computed by the same function
    line = next(x for x in printed.splitlines() if x.startswith("verdict "))
    assert line == next(x for x in verdict_lines(summary) if x.startswith("verdict "))
    assert line.split()[1].rstrip(":") == summary["verdict"]["status"]
    provenance = summary["provenance"]
    assert provenance["command"] == ["satid", "run", str(study), "--out", str(out), "--no-report"]
    assert sorted(provenance["packages"]) == sorted(PACKAGES)
    assert provenance["git_commit"] == git_commit()
    assert summary["resume_wall_seconds"] is None
    assert summary["process_seconds"] > summary["wall_seconds"] > 0
    # a rerun replays: the campaign's own time is kept, the replay's is added
    code, printed, _ = _run(["run", str(study), "--out", str(out), "--no-report"])
    again = json.loads((out / "summary.json").read_text())
    assert code == 0 and again["wall_seconds"] == summary["wall_seconds"]
    assert again["resume_wall_seconds"] > 0
    assert "(first run); this resume" in printed


def test_a_folder_of_another_study_is_refused_naming_the_field(tmp_path):
    target = tmp_path / "study.toml"
    claim(target, "[identification]\nna = 8\n[run]\nseed = 1\n", "study")
    with pytest.raises(ValueError, match=r"\(study.toml: run.seed is 1 there, 2 here\)"):
        claim(target, "[identification]\nna = 8\n[run]\nseed = 2\n", "study")
    with pytest.raises(ValueError, match=r"identification.nb is not set there, 3 here"):
        claim(target, "[identification]\nna = 8\nnb = 3\n[run]\nseed = 1\n", "study")


def _csv(path: Path, seed: int = 0) -> Path:
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(400)
    y = np.convolve(u, [0.0, 0.5, 0.25])[:400] + 0.01 * rng.standard_normal(400)
    np.savetxt(path, np.column_stack([u, y]), delimiter=",", header="u,y")  # '# u,y'
    return path


def test_numpy_savetxt_files_are_read_with_their_comment_header(tmp_path):
    path = _csv(tmp_path / "d.csv")
    assert path.read_text().startswith("# u,y\n")
    experiment = read_csv(path, dt=0.1)
    assert len(experiment) == 400 and experiment.u[0] == float(path.read_text().split()[2]
                                                               .split(",")[0])


def test_identify_refuses_other_orders_naming_them_and_fresh_replaces_the_folder(tmp_path):
    data, out = _csv(tmp_path / "d.csv"), tmp_path / "run"
    first = ["identify", str(data), "--dt", "0.1", "--no-report", "--out", str(out)]
    assert _run([*first, "--orders", "0", "3", "0", "0"])[0] == 0
    code, _, err = _run([*first, "--orders", "0", "2", "0", "0"])
    assert code == 2
    assert "identification.nb is 3 there, 2 here" in err and "pass --fresh" in err
    before = (out / "model.json").read_bytes()
    bad = tmp_path / "bad.csv"
    bad.write_text("u,y\n1,2\n")
    code, _, _ = _run(["identify", str(bad), "--dt", "0.1", "--no-report", "--out", str(out),
                       "--fresh"])
    assert code == 2 and (out / "model.json").read_bytes() == before  # validated first
    code, _, _ = _run([*first, "--orders", "0", "2", "0", "0", "--fresh"])
    assert code == 0
    assert json.loads((out / "summary.json").read_text())["orders"]["nb"] == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv", "d.csv", "run"]


def test_messages_name_the_flags_the_user_typed(tmp_path):
    data = tmp_path / "t.csv"
    data.write_text("t,u,y\n" + "".join(f"{0.1 * k},{k % 3},{k % 5}\n" for k in range(50)))
    code, _, err = _run(["identify", str(data), "--dt", "0.05", "--no-report",
                         "--out", str(tmp_path / "run")])
    assert code == 2 and "--dt gives dt = 0.05 s but the 't' column gives 0.1 s" in err
    code, _, err = _run(["allan", "--rate", "7", "--out", str(tmp_path / "a.png")])
    assert code == 2 and err.startswith("satid: error: --rate must be one of")
    for args, start in ((["run", "--seed", "-1"], "--seed must be"),
                        (["run", "--timeout", "-1", "--hardware", "o", "i"], "--timeout must"),
                        (["run", "--poll", "0", "--hardware", "o", "i"], "--poll must"),
                        (["allan", "--seed", "-1"], "--seed must be"),
                        (["linearize", "--csv", str(tmp_path / "no" / "x.csv")], "--csv ")):
        code, _, err = _run([*args, "--out", str(tmp_path / "o")] if args[0] != "linearize"
                            else args)
        assert code == 2 and err.startswith(f"satid: error: {start}"), (args, err)
        assert not (tmp_path / "o").exists()


def test_a_trade_spec_names_where_it_looked_for_its_study(tmp_path):
    spec = tmp_path / "specs" / "trade.toml"
    spec.parent.mkdir()
    spec.write_text('study = "mine.toml"\n[[axis]]\npath = "identification.na"\n'
                    "values = [4, 6]\n")
    code, _, err = _run(["trade", str(spec), "--out", str(tmp_path / "out")])
    assert code == 2
    assert f"no study file {spec.parent / 'mine.toml'}" in err
    assert "relative to the trade spec's folder" in err


def test_the_commit_is_read_from_git_files_as_git_reads_it(tmp_path):
    root = Path(__file__).resolve().parents[1]
    if shutil.which("git") and (root / ".git").exists():
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], text=True,
                              capture_output=True, check=True).stdout.strip()
        assert git_commit(root) == head  # a second method: git itself
    sha = "0123456789abcdef0123456789abcdef01234567"
    repo = tmp_path / "repo"
    (repo / ".git").mkdir(parents=True)
    (repo / ".git" / "HEAD").write_text("ref: refs/heads/main\n")
    (repo / ".git" / "packed-refs").write_text(f"# pack-refs\n{sha} refs/heads/main\n")
    assert git_commit(repo) == sha
    tree = tmp_path / "tree"  # a worktree: .git is a file pointing at its git directory
    gitdir = repo / ".git" / "worktrees" / "tree"
    gitdir.mkdir(parents=True)
    (gitdir / "HEAD").write_text("ref: refs/heads/other\n")
    (gitdir / "commondir").write_text(os.path.relpath(repo / ".git", gitdir) + "\n")
    (repo / ".git" / "refs" / "heads").mkdir(parents=True)
    (repo / ".git" / "refs" / "heads" / "other").write_text(sha[::-1] + "\n")
    tree.mkdir()
    (tree / ".git").write_text(f"gitdir: {gitdir}\n")
    assert git_commit(tree) == sha[::-1]
    (tree / ".git").write_text("garbage")
    assert git_commit(tree) is None and git_commit(tmp_path) is None  # never fails
