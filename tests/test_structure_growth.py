"""The structure the loop chooses: it grows for two wing modes, stays small for one, and a
merged-mode model never stops the campaign."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from identification import CampaignSettings, Excitation, Experiment, SettingError, run_campaign
from identification.search import search_structure
from runs.campaign import run_study
from runs.study import StudyConfig
from tomlconfig.errors import ConfigError

STUDIES = Path(__file__).resolve().parents[1] / "studies"
DT = 0.05


def _in_band_errors(summary: dict) -> list[float]:
    """Relative error [%] of the identified mode nearest each in-band truth mode."""
    low, high = 0.05, 5.0
    errors = []
    for truth in summary["truth_modes"]:
        if low <= truth["frequency_hz"] <= high:
            same = [m["frequency_hz"] for m in summary["modes"] if m["kind"] == truth["kind"]]
            nearest = min(same, key=lambda f: abs(f - truth["frequency_hz"]))
            errors.append(100.0 * abs(nearest / truth["frequency_hz"] - 1.0))
    return errors


def test_a_two_wing_spacecraft_grows_its_structure_and_ends_accept(tmp_path):
    study = StudyConfig.from_toml(STUDIES / "two_wings.toml")
    result, summary = run_study(study, tmp_path / "auto", report=False)
    assert result.reached_threshold and result.stop_reason == "threshold"
    orders = [record.structure.model.order for record in result.iterations]
    assert orders[0] == 8 and orders[-1] > 8  # started from the paper's order and grew
    assert any("grew" in record.structure.reason for record in result.iterations)
    assert result.iterations[-1].validation.valid
    errors = _in_band_errors(summary)
    assert len(errors) == 4 and max(errors) < 0.1  # both wing modes, poles and zeros
    stored = json.loads((tmp_path / "auto" / "iterations" / "02.json").read_text())
    assert stored["structure"]["order"] == orders[1]
    assert {row["order"] for row in stored["structure"]["candidates"]} >= {orders[0], orders[1]}
    assert [c["name"] for c in stored["validation"]["checks"]] == [
        "whiteness", "independence", "etfe", "fresh"]


def test_a_merged_mode_model_is_never_reached(tmp_path):
    """ARMAX(8) on close wing modes: the threshold is met at iteration 2 on a model that
    merged the two modes, and the residuals say so: the gate does not let it stop."""
    study = (StudyConfig.from_toml(STUDIES / "close_wings.toml")
             .with_value("identification.order_selection", "fixed")
             .with_value("identification.max_iterations", 3))
    result, summary = run_study(study, tmp_path / "fixed", report=False)
    assert not result.reached_threshold and result.stop_reason == "iteration limit"
    second = result.iterations[1]
    assert second.max_weighted_db <= study.identification.threshold_db  # the old stop
    assert "whiteness" in second.validation.failed
    assert not any(record.validation.valid for record in result.iterations)
    assert max(_in_band_errors(summary)) > 1.0  # the model really is wrong


class _OneMode:
    """A single resonance (0.5 Hz, damping 0.05) with white output noise."""

    def __init__(self, seed: int):
        self.seed = seed

    def run(self, excitation: Excitation) -> Experiment:
        pole = np.exp((-0.05 + 1j * np.sqrt(1 - 0.05**2)) * 2 * np.pi * 0.5 * DT)
        a = np.real(np.poly([pole, np.conj(pole)]))
        rng = np.random.default_rng([self.seed, excitation.metadata["iteration"]])
        y = signal.lfilter([0.0, 1.0, 0.5], a, excitation.u) * 10.0
        return Experiment(excitation.u, y + 1e-4 * rng.standard_normal(len(y)), DT)


def _one_mode_settings(**changes) -> CampaignSettings:
    return CampaignSettings(band_hz=(0.1, 2.0), grid_points=100, white_noise_duration=60.0,
                            chirp_duration=60.0, experiment_duration=60.0, max_iterations=4,
                            dt=DT, **changes)


def _in_band_poles(model) -> list[float]:
    return [m.frequency_hz for m in model.modes() if m.kind == "pole" and m.frequency_hz <= 2.0]


def test_a_single_mode_plant_keeps_a_small_structure():
    """From the paper's order 8 the ARMAX search shrinks in the first iteration to 4 (white
    output noise needs C close to A, which ARMAX(2)'s search does not reach) and keeps it."""
    result = run_campaign(_OneMode(seed=1), _one_mode_settings())
    assert result.reached_threshold
    first = result.iterations[0].structure
    assert first.start == ("armax", 8) and "shrank" in first.reason
    assert all(record.structure.model.order <= 4 for record in result.iterations)
    poles = _in_band_poles(result.model)
    assert len(poles) == 1 and abs(poles[0] / 0.5 - 1.0) < 0.01


def test_the_search_chooses_the_structure_whose_noise_model_is_right():
    """White output noise is the OE structure's own: among ARMAX, BJ and OE the search
    ends at OE(2), the plant's true order."""
    settings = _one_mode_settings(structure="auto", na=2, nb=2, nc=2)
    result = run_campaign(_OneMode(seed=3), settings)
    assert result.reached_threshold
    chosen = result.iterations[-1].structure.model
    assert (chosen.structure, chosen.order) == ("oe", 2)
    assert {c.structure for c in result.iterations[-1].structure.candidates} == {
        "armax", "bj", "oe"}
    poles = _in_band_poles(result.model)
    assert len(poles) == 1 and abs(poles[0] / 0.5 - 1.0) < 0.01


class _Refuses:
    def run(self, excitation: Excitation) -> Experiment:
        raise AssertionError("a replay must not run an experiment")


def test_a_replay_rebuilds_the_structure_search_bit_for_bit():
    first = run_campaign(_OneMode(seed=1), _one_mode_settings())
    again = run_campaign(_Refuses(), _one_mode_settings(), recorded=first.experiments)
    for one, two in zip(first.iterations, again.iterations, strict=True):
        assert one.structure.to_dict() == two.structure.to_dict()
        assert one.validation.to_dict() == two.validation.to_dict()
        assert np.array_equal(one.model.parameters, two.model.parameters)


@pytest.mark.parametrize(("changes", "field"), [
    ({"max_order": 80}, "max_order"),
    ({"max_order": 40, "white_noise_duration": 60.0}, "max_order"),
    ({"structure": "auto", "structures": ("armax", "ssest")}, "structures"),
    ({"structure": "auto", "structures": ()}, "structures"),
    ({"structure": "auto", "structures": ("oe",), "noise_integrator": True}, "structures"),
])
def test_orders_or_structures_the_data_cannot_support_are_refused(changes, field):
    with pytest.raises(SettingError) as caught:
        CampaignSettings(**changes)
    assert caught.value.field == field


def test_the_study_names_the_identification_field():
    with pytest.raises(ConfigError, match=r"^identification\.max_order must be at most 77 "):
        StudyConfig.from_toml_text("[identification]\nmax_order = 78\n")


def _two_denominators(seed: int) -> list[Experiment]:
    """A resonance seen through AR(2) noise of other poles (4000 samples at 10 Hz)."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(4000)
    y = signal.lfilter([0.0, 0.1, 0.05], [1.0, -1.8 * np.cos(0.3), 0.81], u)
    y += signal.lfilter([0.02], [1.0, -1.5, 0.7], rng.standard_normal(4000))
    return [Experiment(u, y, 0.1)]


@pytest.mark.parametrize("seed", [0, 1])
def test_when_no_armax_order_validates_the_search_tries_box_jenkins(seed):
    """A resonance seen through AR(2) noise of other poles: ARMAX at equal orders n <= 2
    cannot hold both denominators (it needs 4), so with max_order 2 no ARMAX candidate is
    white; the rescue's BJ(2) has the plant and the noise each their own and passes every
    check, with the smaller BIC.  Without the rescue the failed ARMAX(2) is kept."""
    from identification.search import search_structure

    data = _two_denominators(seed)
    rescued = search_structure(data, ("armax",), 2, 2, (0.1, 1.0))
    assert rescued.model.label == "bj(2)" and rescued.model.validated
    assert "no armax candidate up to order 2 passed the checks, so bj was tried" in \
        rescued.reason
    assert rescued.model.bic < min(c.bic for c in rescued.candidates if c.structure == "armax")
    kept = search_structure(data, ("armax",), 2, 2, (0.1, 1.0), rescue=None)
    assert kept.model.label == "armax(2)" and not kept.model.validated


def test_a_failed_rescue_keeps_the_study_structure():
    """Seed 2 of the same record: BJ(2) fails the gate too, so the choice is ARMAX's, as
    without the rescue, and the reason says the rescue was tried (a failed BJ chosen would
    steer the next search to BJ)."""
    from identification.search import search_structure

    choice = search_structure(_two_denominators(2), ("armax",), 2, 2, (0.1, 1.0))
    assert any(c.structure == "bj" and not c.validated for c in choice.candidates)
    assert choice.model.label == "armax(2)"
    assert "no candidate up to order 2 passed the checks, nor bj at orders 2-2" in choice.reason


def test_the_climb_ends_at_an_odd_max_order():
    """Nothing validates up to max_order 3 from order 2: the climb must fit order 3 and end
    (it asked for order 4, which is skipped, for ever)."""
    import threading

    from identification.search import search_structure

    found = []
    worker = threading.Thread(target=lambda: found.append(search_structure(
        _two_denominators(0), ("armax",), 2, 3, (0.1, 1.0), rescue=None)), daemon=True)
    worker.start()
    worker.join(timeout=120.0)
    assert not worker.is_alive(), "the structure search did not end"
    assert 3 in {c.order for c in found[0].candidates}


def _second_order_record() -> Experiment:
    rng = np.random.default_rng(0)
    u = rng.standard_normal(4000)
    a = [1.0, -1.8 * np.cos(0.3), 0.81]
    return Experiment(u, signal.lfilter([0.0, 0.1, 0.05], a, u)
                      + 0.01 * rng.standard_normal(4000), 0.1)


@pytest.mark.parametrize("agreeing", [{4}, set()])
def test_a_refuted_dwell_judges_every_candidate_and_is_advisory_where_none_agrees(
        monkeypatch, agreeing):
    """With ``dwell_bands`` each candidate is also judged by the dwell check there (made to
    agree only at the orders ``agreeing``): the choice is the smallest BIC of those that
    agree; where none does, over every even order up to ``max_order``, the check is advisory
    and the choice is the smallest BIC of those that pass the other checks."""
    from identification import search as search_module
    from identification.validity import Check

    def by_order(model, experiments, bands, alpha=0.01):
        return Check("dwell", max(model.orders.values()) in agreeing, 1.0, 3.0, 0.5)

    record = [_second_order_record()]
    monkeypatch.setattr(search_module, "dwell_check", by_order)
    judged = search_module.search_structure(record, ("armax", "oe"), 8, 10, (0.1, 1.0),
                                            dwell_bands=[(0.4, 0.6)])
    assert judged.dwell_bands == ((0.4, 0.6),)
    assert judged.to_dict()["dwell_bands"] == [[0.4, 0.6]]
    assert all(c.validation.check("dwell") for c in judged.candidates)
    if agreeing:  # found below the local search's 6-10 (by the rescue's or the grid's fits)
        best = min((c for c in judged.candidates if c.order == 4 and c.validated),
                   key=lambda c: c.bic)
        assert judged.model is best and "judged by the refuted dwell too" in judged.reason
    else:
        # from order 8 the local search tries 6-10 only: orders 2 and 4 come from the grid,
        # and BJ (the rescue) at every even order
        assert {(c.structure, c.order) for c in judged.candidates} >= {
            (s, n) for s in ("armax", "oe", "bj") for n in (2, 4, 6, 8, 10)}
        assert all(c.validation.check("dwell").advisory for c in judged.candidates)
        valid = [c for c in judged.candidates if c.validated]
        assert judged.model is min(valid, key=lambda c: (c.bic, c.order))
        assert judged.model.label == "oe(2)"
        assert "none agrees with the refuted dwell at orders 2-10" in judged.reason


def test_a_refuted_dwell_search_with_no_valid_candidate_keeps_the_smallest_bic():
    """Nothing validates at all (order 1 of a second-order plant), with or without the dwell:
    the search keeps the smallest BIC of the fits, as it does without ``dwell_bands``."""
    record = [_second_order_record()]
    free = search_structure(record, ("armax",), 1, 1, (0.1, 1.0), rescue=None)
    judged = search_structure(record, ("armax",), 1, 1, (0.1, 1.0), rescue=None,
                              dwell_bands=[(0.4, 0.6)])
    assert not free.model.validated and judged.model.label == free.model.label == "armax(1)"
    assert "no candidate up to order 1 passed the checks" in judged.reason
    assert judged.model.validation.check("dwell").advisory
