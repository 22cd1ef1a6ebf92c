"""The study file: defaults, round trips, dotted-path edits and cross-table checks."""

from __future__ import annotations

import pytest

from runs.study import StudyConfig
from tomlconfig import ConfigError


def test_partial_study_keeps_every_other_default(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[identification]\nna = 6\n[gyro]\npreset = "G364PDCA"\n')
    study = StudyConfig.from_toml(path)
    assert study.identification.na == 6
    assert study.identification.nb == StudyConfig().identification.nb
    assert study.gyro.preset == "G364PDCA"
    assert study.spacecraft == StudyConfig().spacecraft


def test_study_round_trips_through_toml(tmp_path):
    study = StudyConfig().with_value("spacecraft.wheels[0].torque_limit", 0.004)
    path = tmp_path / "s.toml"
    path.write_text(study.to_toml())
    assert StudyConfig.from_toml(path) == study


def test_campaign_settings_take_the_x_wheel_limits_and_the_seed():
    study = (StudyConfig()
             .with_value("spacecraft.wheels[0].torque_limit", 0.004)
             .with_value("spacecraft.wheels[0].spin_inertia", 1.0e-4)
             .with_value("run.seed", 7))
    settings = study.campaign_settings()
    wheel = study.spacecraft.wheels[0]
    assert settings.torque_limit == 0.004
    assert settings.momentum_capacity == pytest.approx(1.0e-4 * wheel.speed_limit)
    assert settings.seed == 7


def test_unknown_dotted_path_names_the_closest_field():
    with pytest.raises(ConfigError, match=r"spacecraft\.wheels\[0\]\.torque_limt .*torque_limit"):
        StudyConfig().with_value("spacecraft.wheels[0].torque_limt", 0.01)


def test_band_must_end_below_nyquist():
    with pytest.raises(ConfigError, match=r"identification\.band_hz must end below the Nyquist"):
        StudyConfig.from_dict({"identification": {"band_hz": [0.05, 12.0]}})


def test_wheel_zero_must_drive_the_identified_axis():
    wheels = [{"axis": [0.0, 1.0, 0.0]}, {"axis": [1.0, 0.0, 0.0]}, {}]
    with pytest.raises(ConfigError, match=r"spacecraft\.wheels\[0\]\.axis must be along body x"):
        StudyConfig.from_dict({"spacecraft": {"wheels": wheels}})


def test_band_limit_follows_the_plant_control_period():
    """A 100 Hz loop may identify up to 50 Hz; the band is checked against the plant's period."""
    study = StudyConfig.from_dict({"spacecraft": {"control_period": 0.01},
                                   "gyro": {"output_rate": 100.0},
                                   "identification": {"band_hz": [0.05, 20.0]}})
    assert study.campaign_settings().band_hz == (0.05, 20.0)
    assert study.campaign_settings().dt == 0.01


def test_a_control_period_without_its_gyro_rate_names_the_field_set_and_the_rule():
    with pytest.raises(ConfigError) as caught:
        StudyConfig.from_dict({"spacecraft": {"control_period": 2.0}})
    assert str(caught.value) == (
        "spacecraft.control_period must equal 1 / gyro.output_rate = 0.05 s (one gyro sample "
        "per control period), got 2; to change the period, set gyro.output_rate to 1 / period "
        "as well")
    assert StudyConfig.from_dict({"spacecraft": {"control_period": 0.04},
                                  "gyro": {"output_rate": 25.0}}).control_period == 0.04
