"""Closed-loop experiments: the attitude hold in the plant's loop, and a campaign run under it."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from acs.attitude_hold import AttitudeHold
from identification import CampaignSettings, Experiment, design_excitation
from identification.replay import check_replay, excitation_digest, stamped
from runs.campaign import run_study, without_run_specific
from runs.store import RunFolder
from runs.study import StudyConfig
from spacecraft import Spacecraft, SpacecraftConfig
from spacecraft.linear import inertia_tensor
from tomlconfig import ConfigError

SHORT = {"white_noise_duration": 60.0, "chirp_duration": 90.0, "experiment_duration": 60.0,
         "max_iterations": 3}


def _roll(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def test_inertia_tensor_matches_the_mass_properties():
    """Bus box plus two plates (parallel axis) plus the y and z wheels' transverse inertia."""
    config = SpacecraftConfig()
    bus = config.bus.mass * (config.bus.size[1] ** 2 + config.bus.size[2] ** 2) / 12.0
    plates = 0.0
    for panel in config.panels:
        width, thickness = panel.size[1], panel.size[2]
        centre = abs(panel.hinge_position[1]) + width / 2.0
        plates += panel.mass * ((width**2 + thickness**2) / 12.0 + centre**2)
    wheels = config.wheels[0].spin_inertia + sum(w.transverse_inertia for w in config.wheels[1:])
    assert inertia_tensor(config)[0, 0] == pytest.approx(bus + plates + wheels, rel=2e-3)


def test_attitude_hold_settles_a_roll_error_like_a_second_order_loop():
    """From a 0.02 rad roll error, the held bus follows theta(t) of the designed loop."""
    config = SpacecraftConfig()
    hold = AttitudeHold(inertia_tensor(config)[0, 0], bandwidth_hz=0.05, damping=0.7)
    plant = Spacecraft(config)
    state = plant.rest_state()
    tilted = type(state)(state.coordinates, state.velocities, _roll(0.02), state.period)
    result = plant.simulate(np.zeros((1200, 3)), 0.05, initial_state=tilted, feedback=hold)
    angle = np.arctan2(result.attitude[:, 2, 1], result.attitude[:, 1, 1])
    wn, zeta = 2 * math.pi * 0.05, 0.7
    wd = wn * math.sqrt(1 - zeta**2)
    t = result.t
    expected = 0.02 * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    # Flexible panels and the held (sampled) torque make small differences only.
    assert np.max(np.abs(angle - expected)) < 0.05 * 0.02
    assert abs(angle[-1]) < 1e-3 * 0.02  # settled after 60 s (e^(-zeta wn t) ~ 2e-6)
    assert np.allclose(result.commanded_torque[:, 1:], 0.0)
    assert result.commanded_torque[0, 0] == pytest.approx(
        hold.inertia * wn**2 * 0.02, rel=1e-3)


def test_closed_loop_campaign_identifies_the_plant_and_holds_the_attitude(tmp_path):
    def study(closed: bool) -> StudyConfig:
        # On the true attitude: the hold's D term on the gyro's period-mean rate (MEKF) lags
        # the chirp's in-band rate and may touch the torque limit, which this test excludes.
        run = {"closed_loop": closed, "controller_bandwidth_hz": 0.03, "seed": 3,
               "attitude_determination": "truth"}
        return StudyConfig.from_dict({"identification": SHORT, "run": run})

    _, closed = run_study(study(True), tmp_path / "closed", report=False)
    run_study(study(False), tmp_path / "open", report=False)
    errors = {row["kind"]: row["error_percent"] for row in closed["mode_errors"]}
    assert abs(errors["pole"]) < 2.0 and abs(errors["zero"]) < 2.0
    # The log chirp's slow start turns the free bus most; the hold halves that excursion.
    held = [e.metadata["max_attitude_angle"] for e in RunFolder(tmp_path / "closed").experiments()]
    free = [e.metadata["max_attitude_angle"] for e in RunFolder(tmp_path / "open").experiments()]
    assert max(held) < 0.6 * max(free)
    # Only the free flights say they are open loop (identification.validity.whiteness_binds).
    assert {e.metadata["open_loop"] for e in RunFolder(tmp_path / "open").experiments()} == {True}
    assert {e.metadata["open_loop"] for e in RunFolder(tmp_path / "closed").experiments()} == {
        False}
    # The identification input is the total torque, not the bare excitation; the excitation
    # leaves the controller room, so the wheel never reaches its torque limit.
    stored = RunFolder(tmp_path / "closed").experiments()
    designed = design_excitation(1, study(True).campaign_settings())
    assert not np.array_equal(stored[0].u, designed.u)
    assert stored[0].metadata["excitation_sha256"] == excitation_digest(designed.u)
    assert np.max(np.abs(designed.u)) <= 0.7 * 0.007 + 1e-12
    assert not any(e.metadata["torque_limited"] for e in stored)
    # Resuming a closed-loop run replays its experiments (the stamp, not u, is checked).
    _, again = run_study(study(True), tmp_path / "closed", report=False)
    assert without_run_specific(again) == without_run_specific(closed)
    summary = json.loads((tmp_path / "closed" / "summary.json").read_text())
    assert summary["iterations"] == closed["iterations"]


def test_mekf_closed_loop_campaign_reaches_the_threshold_and_reports_pointing(tmp_path):
    """The closed-loop default study on the MEKF (the default attitude determination): the
    threshold is reached, both modes within 0.5 % of truth, every experiment's flight record is
    kept (the filter consistent) and the report shows the attitude figure and the pointing
    table."""
    study = StudyConfig.from_toml(Path(__file__).parents[1] / "studies" / "closed_loop.toml")
    assert study.run.attitude_determination == "mekf"
    _, summary = run_study(study, tmp_path / "run")
    assert summary["reached_threshold"]
    errors = [abs(row["error_percent"]) for row in summary["mode_errors"]]
    assert len(errors) == 2 and max(errors) < 0.5
    folder = RunFolder(tmp_path / "run")
    flights = folder.flights()
    assert sorted(flights) == list(range(1, summary["iterations"] + 1))
    for flight in flights.values():  # white noise, then the chirp through the modes
        sigma, error = flight["attitude_sigma"][200:], flight["knowledge_error"][200:]
        inside = np.mean(np.abs(error) <= 3 * sigma, axis=0)
        # 99.73 % expected; x is the excited axis, carried over the gyro's 32 ms delay
        # (99.9 % here, 94 % with the period-mean rate and the filter's own covariance)
        assert inside[0] >= 0.995 and np.all(inside >= 0.985), inside
    page = (tmp_path / "run" / "report.html").read_text()
    assert "<h2>Pointing</h2>" in page and "APE (99.73 %)" in page
    assert (tmp_path / "run" / "figures" / "attitude.png").stat().st_size > 10_000


def test_closed_loop_settings_are_checked():
    with pytest.raises(ConfigError, match=r"run\.controller_bandwidth_hz must be below the band"):
        StudyConfig.from_dict({"run": {"closed_loop": True, "controller_bandwidth_hz": 0.1}})
    with pytest.raises(ConfigError, match=r"run\.closed_loop is only available"):
        StudyConfig.from_dict({"run": {"closed_loop": True, "plant": "testbed"},
                               "identification": {"band_hz": [0.5, 8.0]}})
    with pytest.raises(ValueError, match="bandwidth_hz must be a finite number > 0"):
        AttitudeHold(0.5, bandwidth_hz=0.0)


def test_stamp_is_what_replay_checks():
    excitation = design_excitation(1, CampaignSettings(white_noise_duration=60.0))
    measured = stamped(Experiment(excitation.u * 2.0, excitation.u, 0.05), excitation)
    check_replay(1, excitation, measured)
    other = design_excitation(1, CampaignSettings(white_noise_duration=60.0, seed=5))
    with pytest.raises(ValueError, match="different study"):
        check_replay(1, other, measured)
