"""`plant = "testbed"` through the study file and the CLI: linearize, run, hardware."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from runs.cli import main
from runs.study import StudyConfig

STUDY = """[run]
plant = "testbed"
seed = 2

[identification]
band_hz = [0.5, 8.0]
white_noise_duration = 40.0
chirp_duration = 60.0
experiment_duration = 30.0
max_iterations = 3
"""


def test_linearize_prints_the_pendulum_and_rocking_modes(capsys):
    assert main(["linearize", "--plant", "testbed"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()
            if line.startswith("pole")]
    assert [round(float(row[1]), 1) for row in rows] == [2.0, 6.0]


def test_short_testbed_campaign_identifies_both_modes(tmp_path: Path, capsys):
    study = tmp_path / "testbed.toml"
    study.write_text(STUDY)
    assert main(["run", str(study), "--out", str(tmp_path / "out"), "--no-report"]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    poles = [row for row in summary["mode_errors"] if row["kind"] == "pole"]
    assert [round(row["truth_hz"]) for row in poles] == [2, 6]
    assert all(abs(row["error_percent"]) < 5.0 for row in poles)
    assert summary["signals"]["input_unit"] == "rad/s"
    assert "error %" in capsys.readouterr().out


def test_testbed_settings_shape_speed_commands():
    settings = StudyConfig.from_dict({"run": {"plant": "testbed"},
                                      "identification": {"band_hz": [0.5, 8.0]}}
                                     ).campaign_settings()
    assert settings.input == "speed"
    assert settings.wheel_inertia == StudyConfig().testbed.wheel.spin_inertia


def test_hardware_run_without_a_rig_times_out_in_one_line(tmp_path: Path, capsys):
    study = tmp_path / "testbed.toml"
    study.write_text(STUDY)
    outbox, inbox = tmp_path / "outbox", tmp_path / "inbox"
    code = main(["run", str(study), "--out", str(tmp_path / "out"), "--hardware", str(outbox),
                 str(inbox), "--timeout", "0.2", "--poll", "0.05"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 + sum(1 for line in err if line.startswith("["))
    assert "no measurement" in err[-1] and "measurement_01.csv" in err[-1]
    assert (outbox / "profile_01.csv").exists()
    # The campaign state on disk is the claimed study and nothing else yet.
    assert not (tmp_path / "out" / "experiments").exists()


def test_hardware_output_follows_the_plant(tmp_path: Path):
    """The spacecraft identifies delta angles, the testbed angles: either file column works."""
    from identification import CampaignSettings, design_excitation
    from runs.experimenters.hardware import FileExperimenter, read_profile, write_measurement

    excitation = design_excitation(1, CampaignSettings(white_noise_duration=60.0))
    delta = np.random.default_rng(0).standard_normal(len(excitation)) * 1e-6
    for output, expected in (("delta_angle", delta), ("angle", np.cumsum(delta))):
        rig = FileExperimenter(tmp_path / output / "o", tmp_path / output / "i", timeout=1.0,
                               poll=0.01, units="N m", output=output)
        profile = read_profile(rig.write_profile(excitation))
        write_measurement(rig.measurement_path(1), profile, np.cumsum(delta),
                          np.zeros(len(delta)))
        assert np.allclose(rig.run(excitation).y, expected, rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="output must be"):
        FileExperimenter(tmp_path, tmp_path, output="rate")


def test_integrator_fit_is_the_fit_of_the_increments():
    """With a noise integrator the fit is 100 (1 - |dy - dy_sim| / |dy - mean dy|), computed
    here from the model's polynomials by lfilter from rest (a second simulation; the model's
    own starts from its first samples, which moves the fit by ~1e-5); the same data's output
    fit is negative because the integrated noise drifts, whatever the plant model."""
    from numpy.random import default_rng
    from scipy.signal import lfilter

    from identification import Experiment
    from identification.output_error import fit_bj

    rng = default_rng(4)
    u = rng.standard_normal(4000)
    y = lfilter([0.0, 0.1, 0.05], [1.0, -1.6, 0.8], u) + np.cumsum(
        0.02 * rng.standard_normal(4000))
    model = fit_bj(Experiment(u, y, 0.05), 2, 0, 0, 2, 1, integrator=True)
    p = model.polynomials
    simulated = lfilter(p.b, np.convolve(p.a, p.f), u)
    dy, ds = np.diff(y), np.diff(simulated)
    expected = 100.0 * (1.0 - np.linalg.norm(dy - ds) / np.linalg.norm(dy - dy.mean()))
    assert model.fit_percent == pytest.approx(expected, rel=1e-4)
    assert model.fit_percent > 80.0
    output_fit = 1.0 - np.linalg.norm(y - simulated) / np.linalg.norm(y - y.mean())
    assert output_fit < 0.0


def test_shipped_testbed_study_ends_accept_with_both_modes(tmp_path: Path, capsys):
    """studies/testbed.toml ends ACCEPT with the ~2 Hz pendulum and ~6 Hz rocking within 5 %:
    its integrated angle is judged on its increments (the angle itself fit -45 %)."""
    from runs.trade.execution import verdict_status

    study = Path(__file__).resolve().parents[1] / "studies" / "testbed.toml"
    assert main(["run", str(study), "--out", str(tmp_path / "out"), "--no-report"]) == 0
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert verdict_status(summary) == "ACCEPT", out
    assert "simulation fit" in out and "(increments, all data)" in out
    poles = [row for row in summary["mode_errors"] if row["kind"] == "pole"]
    assert [round(row["truth_hz"]) for row in poles] == [2, 6]
    assert all(abs(row["error_percent"]) < 5.0 for row in poles)
