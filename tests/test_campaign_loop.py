"""The automated campaign's state machine on a plant with a known answer.

The plant is a rigid body with one flexible appendage, torque -> rate, discretised exactly
(zero-order hold) with scipy and read through additive coloured noise: the same structure as
the spacecraft (integrator, anti-resonance, resonance), but independent of the Exudyn model.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from campaign_fixtures import (
    F_POLE,
    F_ZERO,
    LinearPlant,
    campaign_settings,
)
from scipy import signal

from identification import Experiment
from identification import loop as loop_module
from identification.campaign_design import confirmation_bands, confirms, design_excitation
from identification.campaign_fit import refuted_dwell
from identification.excitation import Excitation
from identification.loop import (
    CONFIRMATION,
    State,
    _spurious,
    confirmation_warning,
    run_campaign,
)
from identification.modes import physical_modes
from identification.settings import SettingError
from identification.structures import model_notes
from identification.validity import Check, Validation


def _pole_frequencies(model) -> list[float]:
    return [m.frequency_hz for m in model.modes() if m.kind == "pole"]


def test_campaign_identifies_the_resonance_and_records_every_iteration():
    log: list[str] = []
    saved: list[int] = []
    result = run_campaign(LinearPlant(seed=1), campaign_settings(), log=log.append,
                          on_iteration=lambda record: saved.append(record.index))
    kinds = [record.excitation.kind for record in result.iterations]
    assert kinds[:2] == ["white", "log_chirp"]
    assert all(kind == "dwell_chirp" for kind in kinds[2:])
    assert saved == [record.index for record in result.iterations]
    poles = _pole_frequencies(result.model)
    assert min(abs(f - F_POLE) for f in poles) / F_POLE < 0.02
    # Uncertainty falls as data accumulates.
    assert result.iterations[-1].max_weighted_db < result.iterations[0].max_weighted_db
    assert result.transitions[0][:2] == (State.EXPERIMENT.value, State.PROCESSING.value)
    assert result.transitions[-1][1] == State.DONE.value
    assert len([line for line in log if "->" in line]) == len(result.transitions)
    if result.reached_threshold:
        assert result.iterations[-1].max_weighted_db <= -20.0
        assert result.stop_reason == "threshold"
    else:
        assert len(result.iterations) == 4
        assert result.stop_reason == "iteration limit"


def test_excitation_that_takes_the_wheel_across_zero_is_flagged_before_it_runs():
    """crosses_zero is checked at design time: a wheel at rest (bias 0) crosses zero with any
    excitation, a wheel biased at half its capacity never does (the design keeps it away)."""
    for bias, expected in ((0.0, True), (0.025, False)):
        log: list[str] = []
        calls_at_warning: list[int] = []
        plant = LinearPlant(seed=1)

        def logged(line, plant=plant, log=log, calls=calls_at_warning):
            log.append(line)
            calls.append(plant.calls)

        result = run_campaign(plant, campaign_settings(max_iterations=2, bias_momentum=bias),
                              log=logged)
        flags = [record.design_crosses_zero for record in result.iterations]
        assert flags == [expected, expected]
        warnings = [i for i, line in enumerate(log) if "->" not in line]
        assert len(warnings) == (2 if expected else 0)
        for number, i in enumerate(warnings):  # logged before that iteration's experiment
            assert log[i].startswith(f"EXPERIMENT: iteration {number + 1}: WARNING: the "
                                     "designed")
            assert calls_at_warning[i] == number


def test_threshold_stops_the_campaign_early():
    """A loose threshold is met after the first experiment, but a model that has not met
    fresh data is not valid yet: the campaign stops after the second, the first with fresh
    data.

    Its model holds a root of C on the unit circle (white noise on the integrating plant:
    C = A, with A's root at z = 1): the note is among the warnings but does not block.
    """
    plant = LinearPlant(seed=2)
    result = run_campaign(plant, campaign_settings(threshold_db=-3.0, confirm_modes=False))
    assert result.reached_threshold
    assert plant.calls == len(result.iterations) == 2
    first, last = result.iterations
    assert first.max_weighted_db <= -3.0 and first.validation.check("fresh").passed is None
    assert last.validation.valid
    notes = model_notes(last.model)
    assert notes and set(notes) <= set(last.warnings)


def test_a_met_stop_target_is_first_confirmed_by_a_dwell_over_the_physical_modes():
    """With confirm_modes (the default) the valid model of iteration 2, below the threshold,
    does not stop the campaign: the next experiment dwells over its physical in-band modes
    (each +- 10 %), and the campaign stops on the valid model after it."""
    plant = LinearPlant(seed=2)
    result = run_campaign(plant, campaign_settings(threshold_db=-3.0))
    assert result.reached_threshold and result.stop_reason == "threshold"
    assert plant.calls == len(result.iterations) == 3
    second, third = result.iterations[1:]
    assert second.validation.valid and second.max_weighted_db <= -3.0
    assert third.excitation.metadata["purpose"] == CONFIRMATION
    modes = sorted(m.frequency_hz for m in physical_modes(second.model, (0.2, 3.0)))
    assert len(modes) == len(second.next_bands) == 2  # the 0.8 Hz zero and the 1.2 Hz pole
    for f, (low, high) in zip(modes, second.next_bands, strict=True):
        assert math.isclose(low, f / 1.1) and math.isclose(high, f * 1.1)
    assert "its confirmation" in result.transitions[5][2]
    assert third.validation.valid and third.validation.check("fresh").passed


def test_a_stop_on_a_confirmation_its_model_disagrees_with_is_reported():
    """A model that stopped on a full confirmation it disagrees with is reported by the
    summary.  The campaign of the test above agrees with its confirmation (no warning); the
    same record with its 0.8 Hz zero pair 2 % off disagrees, and the warning names where,
    inside the dwell's bands."""
    result = run_campaign(LinearPlant(seed=2), campaign_settings(threshold_db=-3.0))
    last = result.iterations[-1]
    assert last.excitation.metadata["purpose"] == CONFIRMATION
    assert confirmation_warning(result) is None
    model = last.model
    zeros = np.roots(model.b[model.nk:])
    near = np.abs(np.abs(np.angle(zeros)) / (2 * np.pi * model.dt) - 0.8) < 0.1
    moved = np.where(near, zeros * np.exp(0.02j * np.angle(zeros)), zeros)
    b = np.concatenate([np.zeros(model.nk), model.b[model.nk] * np.real(np.poly(moved))])
    off = replace(model, b=b)
    spoiled = replace(result, iterations=(*result.iterations[:-1], replace(last, model=off)))
    warning = confirmation_warning(spoiled)
    assert warning is not None and warning.startswith(
        "the model disagrees with the confirmation dwell it stopped on")
    frequency = float(warning.split(" Hz, inside")[0].rsplit(" at ", 1)[1])
    bands = last.excitation.metadata["confirm_bands"]
    assert any(0.995 * low <= frequency <= 1.005 * high for low, high in bands)  # 3 digits


@pytest.mark.parametrize("order_selection", ["auto", "fixed"])
def test_a_full_confirmation_that_refutes_its_model_holds_the_stop_once(monkeypatch,
                                                                        order_selection):
    """The stop's dwell check on a full confirmation: made to disagree the first time, it
    refuses the stop, the next experiment is another full confirmation, and every later
    structure search judges its candidates in the refuted bands (the real check: this plant's
    models agree), so the campaign stops one iteration later.  Fixed orders have no search
    to answer with: the first full confirmation's stop stands, as before."""
    calls = []

    def refute_once(model, experiments, bands, alpha=0.01):
        calls.append(tuple(map(tuple, bands)))
        return Check("dwell", len(calls) > 1, 5.0, 3.0, 0.8)

    monkeypatch.setattr(loop_module, "dwell_check", refute_once)
    settings = campaign_settings(threshold_db=-3.0, order_selection=order_selection)
    result = run_campaign(LinearPlant(seed=2), settings)
    purposes = [it.excitation.metadata.get("purpose") for it in result.iterations]
    assert result.reached_threshold
    if order_selection == "fixed":
        assert purposes == [None, None, CONFIRMATION] and calls == []
        return
    assert purposes == [None, None, CONFIRMATION, CONFIRMATION] and len(calls) == 1
    refuted, again = result.iterations[2:]
    assert refuted.validation.failed == ("dwell",)
    bands = tuple(tuple(b) for b in refuted.excitation.metadata["confirm_bands"])
    assert calls == [bands] and again.structure.dwell_bands == bands
    assert {c.validation.check("dwell").passed for c in again.structure.candidates} == {True}
    assert "judged by the refuted dwell too" in again.structure.reason
    assert refuted_dwell(again) == bands  # carried on to any later search


def test_a_stop_on_a_model_no_candidate_could_make_agree_with_a_refuted_dwell_is_reported():
    result = run_campaign(LinearPlant(seed=2), campaign_settings(threshold_db=-3.0))
    last = result.iterations[-1]
    advisory = Check("dwell", False, 5.0, 3.0, 0.8, advisory=True)
    judged = replace(last, validation=Validation((*last.validation.checks, advisory)))
    warning = confirmation_warning(replace(result, iterations=(*result.iterations[:-1],
                                                               judged)))
    assert confirmation_warning(result) is None
    assert warning is not None and warning.startswith(
        "the model disagrees with the confirmation dwell that refuted an earlier model "
        "(max |G_etfe - G| / sigma 5.00 > 3.00 at 0.8 Hz)")


class SpoiledConfirmation(LinearPlant):
    """The first confirmation's record carries a 0.5 Hz sinusoid no model of the plant holds."""

    def __init__(self, seed: int):
        super().__init__(seed)
        self.spoiled = False

    def run(self, excitation: Excitation) -> Experiment:
        measured = super().run(excitation)
        if excitation.metadata.get("purpose") != CONFIRMATION or self.spoiled:
            return measured
        self.spoiled = True
        t = np.arange(len(measured.y)) * measured.dt
        return Experiment(measured.u, measured.y + 1e-3 * np.sin(2 * np.pi * 0.5 * t),
                          measured.dt, name=measured.name)


def test_a_model_met_after_a_failed_confirmation_is_confirmed_anew():
    """A confirmation confirms the modes it dwelt over, not the campaign.  Iteration 2's model
    grew a 0.8 Hz zero that iteration 1's model (and so iteration 2's dwell) did not have: it
    is met but not confirmed, and gets a confirmation dwell (iteration 3), which is spoiled;
    the search changes structure, and the campaign stops only on a later model met on an
    experiment that dwelt over each of its physical modes, with no spurious in-band mode."""
    settings = campaign_settings(threshold_db=-3.0, max_iterations=6)
    result = run_campaign(SpoiledConfirmation(seed=2), settings)
    purposes = [it.excitation.metadata.get("purpose") for it in result.iterations]
    assert purposes[:3] == [None, None, CONFIRMATION]
    first, second, third = result.iterations[:3]
    assert second.validation.valid and second.max_weighted_db <= -3.0
    assert second.excitation.metadata["confirm_bands"] and not confirms(second, settings)
    assert len(physical_modes(second.model, (0.2, 3.0))) > len(physical_modes(first.model,
                                                                              (0.2, 3.0)))
    assert third.max_weighted_db > -3.0 and third.model.orders != second.model.orders
    assert len(result.iterations) > 3
    # the spoil's 0.5 Hz sinusoid is taken by a later model for a poorly determined pole: a
    # spurious in-band mode, which holds the stop even where the dwell confirms the rest
    assert any("spurious in-band pole at 0.5 Hz" in why for _, _, why in result.transitions)
    for record in result.iterations[3:]:
        stops = (record.max_weighted_db <= -3.0 and record.validation.valid
                 and confirms(record, settings) and not _spurious(record, settings))
        assert stops == (record is result.iterations[-1] and result.reached_threshold)


def test_a_designed_experiment_confirms_the_model_met_on_it():
    """Every experiment designed from a model also dwells over its physical modes (the log
    chirp of iteration 2 its last quarter, a later dwell half of it), so a model met on such
    an experiment whose modes lie in those bands stops at once, at the iteration limit too;
    with confirm_modes = false no experiment carries such a dwell."""
    settings = campaign_settings(threshold_db=-10.0)
    result = run_campaign(LinearPlant(seed=0), settings)
    first, second = result.iterations
    assert result.stop_reason == "threshold"
    bands = confirmation_bands(first, settings)
    assert bands and second.excitation.metadata["confirm_bands"] == [list(b) for b in bands]
    assert second.excitation.kind == "log_chirp" and second.excitation.duration == 90.0
    assert confirms(second, settings) and "purpose" not in second.excitation.metadata
    limited = campaign_settings(threshold_db=-18.0, max_iterations=3)
    result = run_campaign(LinearPlant(seed=3), limited)
    last = result.iterations[-1]
    assert result.stop_reason == "threshold" and len(result.iterations) == 3
    assert result.iterations[1].max_weighted_db > -18.0 >= last.max_weighted_db
    assert "purpose" not in last.excitation.metadata and confirms(last, limited)
    plain = run_campaign(LinearPlant(seed=3), replace(limited, confirm_modes=False))
    assert not any("confirm_bands" in it.excitation.metadata for it in plain.iterations)


def test_dwell_experiments_target_the_worst_band():
    result = run_campaign(LinearPlant(seed=1), campaign_settings(max_iterations=3))
    second = result.iterations[1]
    dwell = result.iterations[2].excitation
    low, high = dwell.metadata["parts"][0]["band_hz"]
    assert second.next_bands and low <= second.worst_frequency_hz <= high
    assert second.max_weighted_db > -20.0
    # Only the anti-resonance is still uncertain, so the dwell chirp stays near it (the
    # second half of the experiment dwells over the model's modes, as every designed one).
    assert 0.6 < low < F_ZERO < high < 1.0
    assert dwell.metadata["confirm_bands"] == [list(b) for b in confirmation_bands(
        second, campaign_settings())]


def test_replaying_recorded_experiments_gives_the_same_campaign_bit_for_bit():
    settings = campaign_settings(max_iterations=3, threshold_db=-60.0)
    full = run_campaign(LinearPlant(seed=5), settings)
    plant = LinearPlant(seed=5)
    resumed = run_campaign(plant, settings, recorded=full.experiments[:2])
    assert plant.calls == 1
    for a, b in zip(full.iterations, resumed.iterations, strict=True):
        assert np.array_equal(a.model.parameters, b.model.parameters)
        assert np.array_equal(a.relative_db, b.relative_db)
        assert np.array_equal(a.excitation.u, b.excitation.u)


def test_recorded_experiment_from_another_study_is_refused():
    other = run_campaign(LinearPlant(seed=6), campaign_settings(max_iterations=1, seed=9))
    with pytest.raises(ValueError, match="different study"):
        run_campaign(LinearPlant(seed=6), campaign_settings(max_iterations=2),
                     recorded=other.experiments)


def test_reduce_state_runs_when_asked():
    result = run_campaign(LinearPlant(seed=7), campaign_settings(max_iterations=2, reduce=True))
    assert (State.REDUCE.value, State.DONE.value) == result.transitions[-1][:2]
    assert result.reduced is not None
    assert result.reduced.order <= result.model.na


def test_excitation_sequence_follows_the_paper():
    settings = campaign_settings()
    assert design_excitation(1, settings).kind == "white"
    assert design_excitation(2, settings).kind == "log_chirp"
    two = design_excitation(3, settings, [(0.7, 0.9), (2.0, 2.4)])
    assert two.kind == "dwell_chirp"
    assert two.duration == pytest.approx(settings.experiment_duration)
    assert np.max(np.abs(two.u)) <= settings.torque_limit
    assert np.max(np.abs(two.momentum())) <= settings.momentum_margin * settings.momentum_capacity
    with pytest.raises(ValueError, match="needs bands"):
        design_excitation(3, settings)
    both = design_excitation(3, settings, [(0.7, 0.9)], confirm=[(1.1, 1.3)])
    assert both.duration == pytest.approx(settings.experiment_duration)
    assert [part["band_hz"] for part in both.metadata["parts"]] == [[0.7, 0.9], [1.1, 1.3]]
    assert both.metadata["confirm_bands"] == [[1.1, 1.3]]
    assert np.max(np.abs(both.u)) <= settings.torque_limit


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("threshold_db", 3.0, "threshold_db must be a finite number < 0"),
        ("band_hz", (2.0, 1.0), "band_hz must be"),
        ("max_iterations", 0, "max_iterations must be a whole number >= 1"),
        ("momentum_margin", 1.5, "momentum_margin must be in"),
        ("order_selection", "magic", "order_selection must be 'fixed' or 'auto'"),
        ("max_experiment_duration", 30.0, "max_experiment_duration must be >= experiment"),
        ("band_hz", (0.2, 10.0), "band_hz must end below the Nyquist frequency 10 Hz"),
        ("rescue", "yes", "rescue must be true or false, got 'yes'"),
    ],
)
def test_bad_settings_name_the_field(field, value, message):
    with pytest.raises(SettingError, match=message):
        campaign_settings(**{field: value})


def test_adaptive_dwell_duration_sizes_experiments_from_the_uncertainty_left():
    fixed = run_campaign(LinearPlant(seed=1),
                         campaign_settings(max_iterations=4, threshold_db=-30.0,
                                           adaptive_duration=False))
    settings = campaign_settings(max_iterations=4, threshold_db=-30.0, adaptive_duration=True,
                                 max_experiment_duration=400.0)
    adaptive = run_campaign(LinearPlant(seed=1), settings)
    dwells = [r.excitation.duration for r in adaptive.iterations[2:]]
    assert dwells and all(60.0 <= d <= 400.0 for d in dwells)
    assert max(dwells) > 60.0
    for record in adaptive.iterations[1:-1]:
        assert record.next_duration == adaptive.iterations[record.index].excitation.duration
    assert [r.excitation.duration for r in fixed.iterations[2:]] == [60.0] * len(dwells)
    # More energy where the uncertainty is: a lower final uncertainty than the fixed design.
    assert adaptive.iterations[-1].max_weighted_db < fixed.iterations[-1].max_weighted_db
    resumed = run_campaign(LinearPlant(seed=1), settings, recorded=adaptive.experiments[:3])
    assert [r.excitation.duration for r in resumed.iterations] == [
        r.excitation.duration for r in adaptive.iterations]


def test_each_model_is_validated_on_the_next_experiment_before_it_is_fitted(tmp_path):
    """Fresh-data validation (the paper's Figure 8), checked against a hand-computed predictor.

    Iteration k records the error of model k-1 on experiment k.  Reference: the one-step
    predictor ``e = (A y - B u) / C`` run by scipy from rest on the experiment, skipping the
    same conditioning samples.  Bound: with 1e-5 white output noise a good model predicts to
    within 1.5x the noise.
    """
    from identification.campaign_fit import fresh_validation
    from runs.store import RunFolder

    result = run_campaign(LinearPlant(seed=1),
                          campaign_settings(max_iterations=2, threshold_db=-80.0))
    first, second = result.iterations
    assert first.fresh_rms_error is None and first.fresh_fit_percent is None
    model, experiment = first.model, second.experiment
    predicted = signal.lfilter(model.a, model.c, experiment.y) - signal.lfilter(
        model.b, model.c, experiment.u)
    start = model.polynomials.start
    expected = float(np.sqrt(np.mean(predicted[start:] ** 2)))
    assert second.fresh_rms_error == pytest.approx(expected, rel=1e-6)
    assert (second.fresh_rms_error, second.fresh_fit_percent) == fresh_validation(
        model, experiment)
    assert 1e-5 / 1.5 < second.fresh_rms_error < 1.5e-5
    assert second.fresh_fit_percent > 80.0
    folder = RunFolder(tmp_path)
    folder.save_iteration(second)
    assert folder.iterations()[0]["fresh_rms_error"] == second.fresh_rms_error


def test_a_failed_etfe_check_of_an_unstable_model_still_gives_a_playable_dwell():
    """An unstable model fails the ETFE check with no frequency (NaN); below the threshold
    the next dwell then goes around the worst in-band point, not over NaN Hz (which stopped
    3 of population A's 60 campaigns with 'cannot convert float NaN to integer')."""
    from dataclasses import replace

    from identification.campaign_design import next_dwell_bands
    from identification.validity import Check, Validation

    settings = campaign_settings(max_iterations=1, threshold_db=-3.0)
    record = run_campaign(LinearPlant(seed=2), settings).iterations[0]
    unstable = Check("etfe", False, math.inf, math.nan,
                     detail="the plant model is unstable: its simulation diverges")
    record = replace(record, validation=Validation((unstable,)))
    bands = next_dwell_bands(record, settings)
    assert record.max_weighted_db <= settings.threshold_db and len(bands) == 1
    low, high = bands[0]
    assert math.isclose(low * 1.1, record.worst_frequency_hz)
    assert math.isclose(high / 1.1, record.worst_frequency_hz)
    assert design_excitation(3, settings, bands).kind == "dwell_chirp"


def test_a_model_with_a_spurious_in_band_mode_does_not_stop_the_campaign(monkeypatch):
    """A mode the data do not support (classed spurious, in band) would be taken for a claim
    by the stop: such a model is not reached, and the log says why.  The helper finds the
    lone lightly damped pole known only to +- 0.011 Hz in band, not out of it; the loop
    with it forced on every model runs to the iteration limit where it stopped at 2."""
    import dataclasses
    from types import SimpleNamespace

    from identification import loop
    from identification.model import OeModel

    r = np.exp(0.05 * 2 * np.pi * 2.0 * (-0.01 + 1j))
    model = OeModel.from_polynomials(b=[0.0, 1.0], f=np.real(np.poly([r, r.conjugate()])),
                                     dt=0.05)
    model = dataclasses.replace(model, parameter_covariance=np.diag([0.0, 1e-5, 1e-5]))
    record = SimpleNamespace(model=model)
    assert loop._spurious(record, campaign_settings(band_hz=(0.2, 3.0))) == ["pole at 2 Hz"]
    assert loop._spurious(record, campaign_settings(band_hz=(0.2, 1.5))) == []
    settings = campaign_settings(threshold_db=-10.0)
    assert run_campaign(LinearPlant(seed=0), settings).stop_reason == "threshold"
    monkeypatch.setattr(loop, "_spurious", lambda record, settings: ["pole at 1 Hz"])
    result = run_campaign(LinearPlant(seed=0), settings)
    assert not result.reached_threshold and result.stop_reason == "iteration limit"
    assert len(result.iterations) == settings.max_iterations
    assert any("spurious in-band pole at 1 Hz" in why for _, _, why in result.transitions)


def test_a_refuted_riding_dwell_is_confirmed_though_the_new_model_has_no_physical_mode(
        monkeypatch):
    """Before: a model below the threshold with no physical in-band mode (its pair now classed
    cancelling, say) counted as confirmed, so a failed dwell check left nothing to confirm
    over and the campaign stopped on a model its own record marked invalid.  Now the next
    experiment is a full confirmation over the refuted dwell's bands, and nothing is reached.
    The decision is driven with stand-ins for the model's checks (only ``decide`` runs)."""
    from types import SimpleNamespace

    from identification import loop
    from identification.settings import CampaignSettings
    from identification.validity import Check, Validation

    settings = CampaignSettings()
    gate = Validation(tuple(Check(name, True, 0.0, 1.0)
                            for name in ("whiteness", "independence", "etfe", "fresh")))
    bands = ((0.55, 0.72),)
    record = SimpleNamespace(
        index=2, model=None, warnings=(), max_weighted_db=settings.threshold_db - 5.0,
        certification=None, validation=gate, experiment=None,
        excitation=SimpleNamespace(metadata={"confirm_bands": bands, "purpose": "design"}))
    monkeypatch.setattr(loop, "model_notes", lambda model: [])
    monkeypatch.setattr(loop, "_spurious", lambda record, settings: [])
    monkeypatch.setattr(loop, "confirmation_bands", lambda record, settings: ())
    monkeypatch.setattr(loop, "confirms", lambda record, settings: True)  # no mode to confirm
    monkeypatch.setattr(loop, "dwell_check",
                        lambda model, experiments, bands: Check("dwell", False, 3.9, 3.2, 0.62))
    monkeypatch.setattr(loop, "replace", lambda obj, **kw: SimpleNamespace(**{**vars(obj), **kw}))
    run = loop._Run(experimenter=None, settings=settings, recorded=[], on_experiment=None,
                    on_iteration=None, log=None)
    run.records = [record]
    assert run.decide() == State.EXPERIMENT
    assert not run.reached and run.confirming and run.next_confirm == bands
    assert run.records[-1].validation.failed == ("dwell",)
    assert "disagrees with the dwell" in run.transitions[-1][2]
    assert "over the refuted dwell's bands 0.55-0.72 Hz" in run.transitions[-1][2]
