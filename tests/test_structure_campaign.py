"""Structures in the campaign: settings, order selection over structures, warnings, model.json."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from identification import (
    ArmaxModel,
    CampaignSettings,
    Experiment,
    SettingError,
    campaign_fit,
    run_campaign,
)
from identification.order import select_model
from runs.study import StudyConfig
from tomlconfig import ConfigError


def _data(seed: int = 0, n: int = 3000) -> Experiment:
    rng = np.random.default_rng(seed)
    u, e = rng.standard_normal(n), 0.05 * rng.standard_normal(n)
    y = signal.lfilter([0.0, 0.5, 0.3], [1.0, -1.2, 0.5], u) + signal.lfilter([1.0], [1.0, -0.9], e)
    return Experiment(u, y, 0.1)


@pytest.mark.parametrize(("changes", "message"), [
    ({"structure": "ssest"}, "structure must be one of armax, bj, oe, arx, auto"),
    ({"structure": "oe", "noise_integrator": True},
     "noise_integrator is not allowed with structure 'oe', which has no noise model"),
    ({"criterion": "aic"}, "criterion must be 'bic' or 'validation'"),
    ({"structure": "auto", "order_selection": "fixed"},
     "structure 'auto' chooses among structures and needs order_selection = 'auto'"),
    ({"nf": 0}, "nf must be a whole number >= 1"),
])
def test_bad_structure_settings_name_the_field(changes, message):
    with pytest.raises(SettingError, match=message):
        CampaignSettings(**changes)


def test_study_table_fields_are_validated_with_one_line_naming_them():
    with pytest.raises(ConfigError, match=r"identification\.structure"):
        StudyConfig.from_dict({"identification": {"structure": "ssest"}})
    study = StudyConfig.from_dict({"identification": {"structure": "bj", "nf": 4,
                                                      "noise_integrator": True}})
    settings = study.campaign_settings()
    assert (settings.structure, settings.nf, settings.noise_integrator) == ("bj", 4, True)
    assert 'structure = "bj"' in study.to_toml()


def test_selection_over_structures_skips_unstable_candidates(monkeypatch):
    data = _data()
    free = select_model(data, ("armax", "bj"), max_order=3)
    assert free.note == "" and bool(free.stable[free.chosen_index])
    # Declare every BJ fit and every ARMAX fit above order 1 unstable: the choice must fall
    # on ARMAX(1, 1, 1), whatever its BIC.
    monkeypatch.setattr(ArmaxModel, "is_stable", property(lambda m: m.na <= 1))
    from identification.model import BjModel
    monkeypatch.setattr(BjModel, "is_stable", property(lambda m: False))
    table = select_model(data, ("armax", "bj"), max_order=3)
    assert table.structures[table.chosen_index] == "armax"
    assert table.orders[table.chosen_index] == {"na": 1, "nb": 1, "nc": 1, "nk": 1}
    assert int(np.argmin(table.bic)) != table.chosen_index
    monkeypatch.setattr(ArmaxModel, "is_stable", property(lambda m: False))
    none_left = select_model(data, ("armax", "bj"), max_order=3)
    assert none_left.chosen_index == int(np.argmin(none_left.bic))
    assert "every candidate is unstable or did not converge" in none_left.note


class _Plant:
    def __init__(self):
        self.rng = np.random.default_rng(4)

    def run(self, excitation):
        y = signal.lfilter([0.0, 0.05], [1.0, -0.9], excitation.u)
        return Experiment(excitation.u, y + 1e-5 * self.rng.standard_normal(len(y)),
                          excitation.dt)


def test_a_model_with_warnings_never_reaches_the_threshold(monkeypatch):
    settings = CampaignSettings(na=1, nb=1, nc=1, band_hz=(0.2, 2.0), grid_points=50,
                                white_noise_duration=60.0, chirp_duration=60.0,
                                experiment_duration=30.0, max_iterations=3)
    clean = run_campaign(_Plant(), settings)  # stops at the first iteration with fresh data
    assert clean.reached_threshold and len(clean.iterations) == 2
    monkeypatch.setattr(campaign_fit, "model_warnings", lambda model: ["model is unstable"])
    lines = []
    flagged = run_campaign(_Plant(), settings, log=lines.append)
    assert not flagged.reached_threshold and len(flagged.iterations) == 3
    assert flagged.stop_reason == "iteration limit"
    assert flagged.iterations[-1].warnings == ("model is unstable",)
    assert any("WARNING: model is unstable" in line for line in lines)


def test_campaign_with_bj_structure_and_validation_criterion():
    settings = CampaignSettings(structure="bj", order_selection="auto", criterion="validation",
                                band_hz=(0.2, 2.0), grid_points=50, white_noise_duration=60.0,
                                max_iterations=1)
    result = run_campaign(_Plant(), settings)
    model = result.model
    assert model.STRUCTURE == "bj" and model.nf >= 1 and model.is_stable
    G = model.frequency_response([0.5])[0]
    z = np.exp(2j * np.pi * 0.5 * 0.05)
    assert abs(G - 0.05 / (z - 0.9)) < 0.01 * abs(G)
