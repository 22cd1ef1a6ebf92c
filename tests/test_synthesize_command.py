"""``satid synthesize`` and ``[control] synthesize = true`` on the simulated spacecraft.

The truth is the exact sampled plant through the gyro and the nonlinear Exudyn plant; the
design never sees either.
"""

from __future__ import annotations

import json
import re
import shutil

import pytest
from synthesis_fixtures import over_fitted_model

from acs.synthesis import rigid_body_model
from identification import ArmaxModel
from runs.campaign import run_study
from runs.cli import main
from runs.study import StudyConfig

SHORT = {"identification": {"white_noise_duration": 60.0, "chirp_duration": 120.0,
                            "max_iterations": 2},
         "control": {"synthesize": True, "hold_s": 20.0}}


@pytest.fixture(scope="module")
def synthesized(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth") / "run"
    result, summary = run_study(StudyConfig.from_dict(SHORT), out, report=False)
    return out, result, summary


def test_campaign_adds_synthesize_and_validate_and_writes_controller_json(synthesized):
    out, result, summary = synthesized
    states = [(a, b) for a, b, _ in result.transitions]
    assert states[-2:] == [("SYNTHESIZE", "VALIDATE"), ("VALIDATE", "DONE")]
    document = json.loads((out / "controller.json").read_text())
    margins = {"gain_margin_db", "phase_margin_deg", "delay_margin_s", "peak_sensitivity_db",
               "crossover_hz", "flex_attenuation_db"}
    assert {"num", "den", "dt", "margins", "robust_stability_index", "certified",
            "validation"} <= set(document)
    assert set(document["margins"]) == margins
    assert set(document["validation"]["truth_margins"]) == margins
    slew = document["validation"]["slew"]
    assert {"settling_s", "overshoot_percent", "peak_torque", "peak_momentum"} <= set(slew)
    assert document["certified"] and summary["certification"]["certified"]
    # predicted margins within 2 dB / 10 deg of the truth's (the agreement bound)
    truth = document["validation"]["truth_margins"]
    assert abs(document["margins"]["gain_margin_db"] - truth["gain_margin_db"]) <= 2.0
    assert abs(document["margins"]["phase_margin_deg"] - truth["phase_margin_deg"]) <= 10.0
    # the nonlinear slew settles within the hold and respects the wheel
    assert slew["settling_s"] < 20.0
    assert slew["peak_torque"] <= 0.007 * (1 + 1e-9)
    assert slew["peak_momentum"] <= 0.05


def test_synthesize_command_rewrites_controller_and_report(synthesized, tmp_path, capsys):
    out, _, _ = synthesized
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    (copy / "controller.json").unlink()
    assert main(["synthesize", str(copy)]) == 0
    assert "certified" in capsys.readouterr().out
    before = json.loads((out / "controller.json").read_text())
    after = json.loads((copy / "controller.json").read_text())
    assert after == before  # same model, same study: bit-identical design and validation
    page = (copy / "report.html").read_text()
    assert "Controller synthesis" in page
    for name in ("bode", "nyquist", "robust", "sensitivity", "slew"):
        assert (copy / "figures" / f"synthesis_{name}.png").stat().st_size > 10_000


def test_resumed_campaign_gives_the_same_controller(synthesized, tmp_path):
    out, result, _ = synthesized
    partial = tmp_path / "partial"
    partial.mkdir()
    shutil.copy(out / "study.toml", partial / "study.toml")
    (partial / "experiments").mkdir()
    shutil.copy(out / "experiments" / "01.npz", partial / "experiments" / "01.npz")
    resumed, _ = run_study(StudyConfig.from_dict(SHORT), partial, report=False)
    assert resumed.transitions[1:] == result.transitions[1:]
    assert (json.loads((partial / "controller.json").read_text())
            == json.loads((out / "controller.json").read_text()))


def test_under_identified_model_is_not_certified_and_says_why(tmp_path):
    """15 s of white noise only: the robust stability index is above 1."""
    study = StudyConfig.from_dict({
        "identification": {"white_noise_duration": 15.0, "max_iterations": 1,
                           "band_hz": [0.2, 5.0]},
        "control": {"synthesize": True, "hold_s": 5.0}})
    _, summary = run_study(study, tmp_path / "short", report=False)
    document = json.loads((tmp_path / "short" / "controller.json").read_text())
    assert not document["certified"] and not summary["certification"]["certified"]
    assert any(reason.startswith("robust stability index") for reason in document["failures"])
    assert any(w.startswith("controller not certified: robust stability index")
               for w in summary["warnings"])


def test_run_folder_without_a_model_is_one_line_exit_2(tmp_path, capsys):
    (tmp_path / "study.toml").write_text(StudyConfig().to_toml())
    assert main(["synthesize", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds no model" in err[0]
    assert not (tmp_path / "controller.json").exists()


def _folder_with_model(path, model):
    path.mkdir()
    (path / "study.toml").write_text(StudyConfig().to_toml())
    model.save(path / "model.json")
    return path


@pytest.mark.parametrize(("model", "message"), [
    (ArmaxModel.from_polynomials([1.0, -1.0], [0.0, 0.0, 0.0], [1.0], dt=0.05),
     r"no controller from .*model\.json: the model's frequency response is 0 at "),
    (ArmaxModel.from_polynomials([1.0, -1.0], [0.0, -1e-3, -1e-3], [1.0], dt=0.1),
     r"model\.json: the model's dt = 0\.1 s is not the study's spacecraft\.control_period "
     r"= 0\.05 s")])
def test_a_model_no_loop_can_be_shaped_on_is_one_line_exit_2(tmp_path, capsys, model, message):
    folder = _folder_with_model(tmp_path / "run", model)
    assert main(["synthesize", str(folder), "--no-report"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(message, err[0]), err
    assert not (folder / "controller.json").exists()


def test_a_folder_the_report_cannot_read_is_refused_before_anything_is_written(tmp_path, capsys):
    folder = _folder_with_model(tmp_path / "run", rigid_body_model(0.57, 0.05, 0.01))
    assert main(["synthesize", str(folder)]) == 2  # no iterations: no report to rebuild
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds no iteration yet" in err[0]
    assert not (folder / "controller.json").exists()


def test_synthesize_on_an_over_fitted_model_designs_on_the_physical_mode(synthesized, tmp_path,
                                                                        capsys):
    """ARMAX(8) over-fitted to the one-mode plant, its least damped pole an 8.2 Hz pair out of
    the band: the controller is designed on the 1.44 Hz mode and validated on the truth."""
    out, _, _ = synthesized
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    model = over_fitted_model()
    assert min((m for m in model.modes() if m.kind == "pole"),
               key=lambda m: m.damping).frequency_hz > 5.0
    model.save(copy / "model.json")
    assert main(["synthesize", str(copy), "--no-report"]) == 0
    printed = capsys.readouterr().out
    assert "flexible mode 1.44 Hz" in printed
    assert json.loads((copy / "controller.json").read_text())["certified"]
