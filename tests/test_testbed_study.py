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
# the paper's fixed ARMAX(8): the automatic search has no noise-integrator dimension, and
# without one no ARMAX order up to 20 passes the gate on this integrated angle (the shipped
# studies/testbed.toml fixes its BJ with the integrator)
order_selection = "fixed"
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


def test_integrator_fit_is_the_fit_of_the_prediction():
    """With a noise integrator the fit is 100 (1 - |y - y_k| / |y - mean y|), y_k the k-step
    prediction over PREDICTION_SECONDS; the same data's simulation fit is negative because
    the integrated noise drifts, whatever the plant model.  y_k is checked against the k-step
    predictor written out for this model (no C or D: y_k(t) = y(t - k) plus the simulated
    plant's change over the last k samples)."""
    from numpy.random import default_rng
    from scipy.signal import lfilter

    from identification import Experiment
    from identification.armax import PREDICTION_SECONDS
    from identification.output_error import fit_bj

    rng = default_rng(4)
    u = rng.standard_normal(4000)
    y = lfilter([0.0, 0.1, 0.05], [1.0, -1.6, 0.8], u) + np.cumsum(
        0.02 * rng.standard_normal(4000))
    model = fit_bj(Experiment(u, y, 0.05), 2, 0, 0, 2, 1, integrator=True)
    p = model.polynomials
    k = round(PREDICTION_SECONDS / 0.05)
    simulated = lfilter(p.b, np.convolve(p.a, p.f), u)
    predicted = y.copy()  # the first k samples: no prediction (their error counts as zero)
    predicted[k:] = y[:-k] + simulated[k:] - simulated[:-k]
    expected = 100.0 * (1.0 - np.linalg.norm(y - predicted) / np.linalg.norm(y - y.mean()))
    assert model.fit_percent == pytest.approx(expected, abs=0.5)
    assert model.fit_percent > 80.0
    output_fit = 1.0 - np.linalg.norm(y - simulated) / np.linalg.norm(y - y.mean())
    assert output_fit < 0.0


def test_shipped_testbed_study_ends_accept_with_both_modes(tmp_path: Path, capsys):
    """studies/testbed.toml ends ACCEPT with the ~2 Hz pendulum and ~6 Hz rocking within 5 %:
    its integrated angle is judged by its 2 s-ahead prediction (its simulation fit -45 %)."""
    from runs.trade.execution import verdict_status

    study = Path(__file__).resolve().parents[1] / "studies" / "testbed.toml"
    assert main(["run", str(study), "--out", str(tmp_path / "out"), "--no-report"]) == 0
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert verdict_status(summary) == "ACCEPT", out
    assert "simulation fit" in out and "(2 s prediction, all data)" in out
    poles = [row for row in summary["mode_errors"] if row["kind"] == "pole"]
    assert [round(row["truth_hz"]) for row in poles] == [2, 6]
    assert all(abs(row["error_percent"]) < 5.0 for row in poles)
