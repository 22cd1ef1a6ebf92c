"""`satid run` end to end: the campaign on the Exudyn spacecraft, its run folder, resume, errors."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from runs.campaign import run_study, without_run_specific
from runs.cli import main
from runs.experimenters.simulated import SimulatedSpacecraft
from runs.store import RunFolder
from runs.study import StudyConfig

SHORT = {
    "identification": {
        "white_noise_duration": 60.0,
        "chirp_duration": 90.0,
        "experiment_duration": 60.0,
        "max_iterations": 3,
    },
    "run": {"seed": 4},
}
def _write_study(path: Path, tables: dict) -> Path:
    text = []
    for table, values in tables.items():
        text.append(f"[{table}]")
        text.extend(f"{key} = {json.dumps(value)}" for key, value in values.items())
    path.write_text("\n".join(text) + "\n")
    return path


@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("run")
    study = _write_study(folder / "study_in.toml", SHORT)
    assert main(["run", str(study), "--out", str(folder / "out"), "--no-report"]) == 0
    return folder / "out"


def test_short_default_campaign_finds_the_flexible_modes(short_run):
    summary = json.loads((short_run / "summary.json").read_text())
    errors = {row["kind"]: row for row in summary["mode_errors"]}
    assert abs(errors["pole"]["error_percent"]) < 2.0
    assert abs(errors["zero"]["error_percent"]) < 2.0
    assert summary["iterations"] >= 1
    assert summary["experiment_seconds"] == pytest.approx(
        sum(row["duration"] for row in summary["per_iteration"]))
    for key in ("iterations", "experiment_seconds", "reached_threshold",
                "max_weighted_uncertainty_db", "modes", "truth_modes", "wall_seconds"):
        assert key in summary
    keys = {"kind", "frequency_hz", "damping", "frequency_sd_hz", "damping_sd"}
    assert all(set(mode) == keys | {"class"} for mode in summary["modes"])
    assert all(set(mode) == keys for mode in summary["truth_modes"])
    # the truth is scored on the physical modes only
    physical = {(m["kind"], m["frequency_hz"]) for m in summary["modes"]
                if m["class"] == "physical"}
    assert {(row["kind"], row["identified_hz"]) for row in errors.values()} <= physical


def test_run_folder_holds_everything_needed(short_run):
    folder = RunFolder(short_run)
    summary = folder.read_json("summary.json")
    experiments = folder.experiments()
    iterations = folder.iterations()
    assert len(experiments) == len(iterations) == summary["iterations"]
    assert StudyConfig.from_toml(short_run / "study.toml").identification.max_iterations == 3
    assert iterations[-1]["max_weighted_db"] == summary["max_weighted_uncertainty_db"]
    truth = folder.read_json("truth.json")
    assert len(truth["f_hz"]) == len(truth["re"]) == len(truth["im"])
    # The wheel stayed in its linear range in every experiment the campaign designed.
    wheel = StudyConfig().spacecraft.wheels[0]
    for experiment in experiments:
        assert not experiment.metadata["torque_limited"]
        assert experiment.metadata["max_applied_torque"] <= wheel.torque_limit
        # around the bias speed, never through zero nor within 5 % of the limits
        assert experiment.metadata["max_wheel_speed"] < 0.951 * wheel.speed_limit
        assert experiment.metadata["min_wheel_speed"] > 0.049 * wheel.speed_limit
        assert experiment.metadata["wheel_zero_crossings"] == 0
    # no warning but the flags of modes that are not physical (one per pair, zero, pole)
    flagged = [m for m in summary["modes"]
               if m["class"] in ("cancelling", "non_minimum_phase", "spurious")
               and not (m["class"] == "cancelling" and m["kind"] == "zero")]
    assert len(summary["warnings"]) == len(flagged)
    assert all(w.startswith(("cancelling pole/zero pair at", "non-minimum-phase zero at",
                             "spurious pole at", "spurious zero at"))
               for w in summary["warnings"])


class _Interrupting(SimulatedSpacecraft):
    """Stops the process (as a kill would) when asked for experiment ``stop_at``."""

    def __init__(self, study: StudyConfig, stop_at: int):
        super().__init__(study.spacecraft, study.gyro, study.run.seed)
        self.stop_at = stop_at

    def run(self, excitation):
        if excitation.metadata["iteration"] == self.stop_at:
            raise KeyboardInterrupt
        return super().run(excitation)


def test_resume_after_a_stop_gives_the_same_summary(tmp_path):
    study = StudyConfig.from_dict(
        {**SHORT, "identification": {**SHORT["identification"], "threshold_db": -60.0}})
    _, uninterrupted = run_study(study, tmp_path / "a", report=False)
    with pytest.raises(KeyboardInterrupt):
        run_study(study, tmp_path / "b", experimenter=_Interrupting(study, 3), report=False)
    assert not (tmp_path / "b" / "summary.json").exists()
    assert len(RunFolder(tmp_path / "b").experiments()) == 2
    _, resumed = run_study(study, tmp_path / "b", report=False)
    assert without_run_specific(resumed) == without_run_specific(uninterrupted)


def test_killed_process_resumes_with_the_same_result(tmp_path):
    study = _write_study(tmp_path / "s.toml", {
        **SHORT, "identification": {**SHORT["identification"], "threshold_db": -60.0}})
    out = tmp_path / "out"
    command = [sys.executable, "-m", "runs.cli", "run", str(study), "--out", str(out),
               "--no-report"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               env={**os.environ, "PYTHONHASHSEED": "0"})
    deadline = time.monotonic() + 120
    while not (out / "experiments" / "02.npz").exists():
        assert process.poll() is None, "the campaign ended before it could be killed"
        assert time.monotonic() < deadline
        time.sleep(0.005)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert not (out / "summary.json").exists()
    assert main(["run", str(study), "--out", str(out), "--no-report"]) == 0
    assert main(["run", str(study), "--out", str(tmp_path / "fresh"), "--no-report"]) == 0
    resumed = json.loads((out / "summary.json").read_text())
    fresh = json.loads((tmp_path / "fresh" / "summary.json").read_text())
    assert without_run_specific(resumed) == without_run_specific(fresh)
    for a, b in zip(RunFolder(out).experiments(), RunFolder(tmp_path / "fresh").experiments(),
                    strict=True):
        assert np.array_equal(a.y, b.y)


def test_folder_of_another_study_is_refused(short_run, capsys):
    study = StudyConfig.from_dict({**SHORT, "run": {"seed": 99}})
    with pytest.raises(ValueError, match="different study"):
        run_study(study, short_run, report=False)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[identification]\nthreshold_db = 5\n",
         "identification.threshold_db must be a finite number < 0, got 5.0"),
        ("[spacecraft.bus]\nmas = 5\n", "spacecraft.bus.mas is not a known setting"),
        ("[[spacecraft.panels]]\nhinge_stiffness = -3\n",
         "spacecraft.panels[0].hinge_stiffness must be > 0"),
        ("[gyro]\noutput_rate = 50.0\n", "gyro.output_rate must equal 1 / spacecraft"),
        ("[run]\nseed = -1\n", "run.seed must be >= 0"),
        ("[identification\n", "is not valid TOML"),
    ],
)
def test_bad_study_is_one_line_and_exit_2(tmp_path, capsys, text, message):
    study = tmp_path / "bad.toml"
    study.write_text(text)
    assert main(["run", str(study), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_missing_study_file_is_one_line(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.toml")]) == 2
    assert "cannot read config file" in capsys.readouterr().err


def test_config_prints_the_default_study_which_reads_back_equal(tmp_path, capsys):
    assert main(["config"]) == 0
    text = capsys.readouterr().out
    path = tmp_path / "default.toml"
    path.write_text(text)
    assert StudyConfig.from_toml(path) == StudyConfig()
    for table in ("[spacecraft]", "[[spacecraft.wheels]]", "[[spacecraft.panels]]", "[gyro]",
                  "[identification]", "[run]"):
        assert table in text


def test_run_pins_blas_to_one_thread_as_a_trade_point_does(tmp_path, monkeypatch):
    """`satid run` and a library call of run_study compute with one BLAS thread, like a
    trade's worker, so a study gives the same bits either way; the process's thread setting
    is restored afterwards."""
    from threadpoolctl import threadpool_info

    import runs.campaign

    seen = []

    def probe(*args, **kwargs):
        seen.append([pool["num_threads"] for pool in threadpool_info()])
        raise RuntimeError("probe stops here")

    monkeypatch.setattr(runs.campaign, "_run_study", probe)
    outside = [pool["num_threads"] for pool in threadpool_info()]
    with pytest.raises(RuntimeError, match="probe stops here"):
        main(["run", "--out", str(tmp_path / "out"), "--no-report"])
    with pytest.raises(RuntimeError, match="probe stops here"):
        runs.campaign.run_study(StudyConfig(), tmp_path / "library")
    assert len(seen) == 2 and all(row and all(n == 1 for n in row) for row in seen)
    assert [pool["num_threads"] for pool in threadpool_info()] == outside
