"""Least-costly input design: the information matrix, its predictions, and the designs.

The plant is a second-order resonance with a zero (ARMAX 2/2/1, simulated with scipy), so the
first-order predictions can be checked against a second method (the frequency-domain
information of a long sinusoid), against the covariance the fit reports on the same data, and
against the spread of estimates over noise realisations (Monte Carlo).
"""

from __future__ import annotations

import numpy as np
import pytest
from campaign_fixtures import LinearPlant, band_certifier, campaign_settings
from scipy import signal

from identification import Experiment, fit_armax, run_campaign
from identification.campaign_design import frequency_grid
from identification.excitation import ActuatorLimits, SpeedLimits
from identification.information import (
    input_information,
    noise_information_rate,
    predicted_uncertainty,
    spectral_information,
)
from identification.input_design import design_experiment
from identification.settings import CampaignSettings, SettingError
from identification.stepped import SQUARE_POWER, stepped_dwell, tone_limit
from identification.time_bound import certified_time_bound, experiment_time_bound
from runs.store import RunFolder

DT = 0.05
R = 0.97 * np.exp(2j * np.pi * 1.0 * DT)          # resonance near 1 Hz
A = np.real(np.poly([R, np.conj(R)]))
B = np.array([0.0, 0.01, 0.006])
C = np.array([1.0, -0.3])
NOISE = 2e-4
SETTINGS = CampaignSettings(na=2, nb=2, nc=1, band_hz=(0.3, 3.0), grid_points=60,
                            white_noise_duration=60.0, chirp_duration=60.0,
                            experiment_duration=60.0, max_experiment_duration=300.0,
                            torque_limit=0.007, momentum_capacity=0.05, dt=DT)


def _measure(u: np.ndarray, rng: np.random.Generator) -> Experiment:
    y = signal.lfilter(B, A, u) + signal.lfilter(C, A, NOISE * rng.standard_normal(u.size))
    return Experiment(u, y, DT)


def _first_input() -> np.ndarray:
    return 0.007 * np.sign(np.random.default_rng(99).standard_normal(1200))


def _in_band(f: np.ndarray, band: tuple[float, float] = SETTINGS.band_hz) -> np.ndarray:
    return (f >= band[0]) & (f <= band[1])


def _target(model, f: np.ndarray, below_db: float) -> np.ndarray:
    G, sigma = model.frequency_response_uncertainty(f)
    return np.where(_in_band(f), 20 * np.log10(sigma / np.abs(G)) - below_db, np.nan)


def test_input_information_agrees_with_the_frequency_domain_formula():
    # A sinusoid of amplitude a over T seconds carries E = a^2 T / 2; its time-domain
    # information (the fit's own gradient on noise-free data) must equal E Re[F F^H].
    model = fit_armax([_measure(_first_input(), np.random.default_rng(0))], 2, 2, 1)
    t = np.arange(40000) * DT
    u = 0.005 * np.cos(2 * np.pi * 0.9 * t)
    F = spectral_information(model, np.array([0.9]))[0]
    expected = 0.005**2 * t[-1] / 2 * np.outer(F, F.conj()).real
    got = input_information(model, u)
    scale = np.max(np.abs(expected))
    assert np.max(np.abs(got - expected)) < 2e-3 * scale   # transients: < 0.2 %


def test_prediction_without_new_data_is_the_models_own_uncertainty():
    model = fit_armax([_measure(_first_input(), np.random.default_rng(1))], 2, 2, 1)
    f = frequency_grid(SETTINGS)
    gain, sigma = predicted_uncertainty(model, np.zeros((5, 5)), f)
    G, own = model.frequency_response_uncertainty(f)
    np.testing.assert_allclose(gain, np.abs(G), rtol=1e-12)
    np.testing.assert_allclose(sigma, own, rtol=1e-9)


def _designed_second_input() -> tuple[np.ndarray, object]:
    data = [_measure(_first_input(), np.random.default_rng(0))]
    model = fit_armax(data, 2, 2, 1)
    f = frequency_grid(SETTINGS)
    return design_experiment(model, data, SETTINGS, f, _target(model, f, 5.0)), f


def test_predicted_covariance_matches_monte_carlo_and_the_fit():
    """Prediction (P^-1 + I_new)^-1 after a designed experiment against what fitting gives.

    Over 60 noise realisations of both experiments: the in-band mean of the ratio of the
    empirical variance of G(theta_hat) to the mean predicted sigma_G^2 is within 0.7-1.4
    (the sampling spread of a 60-sample variance is about 18 %; the band mean spreads less),
    and the prediction made from the first experiment's model alone agrees with the joint fit's
    own frequency_response_uncertainty within 20 % on average (first-order theory).
    """
    design, f = _designed_second_input()
    u2 = design.excitation.u
    inside = _in_band(f)
    responses, predicted, reported = [], [], []
    for seed in range(60):
        rng = np.random.default_rng([7, seed])
        first = _measure(_first_input(), rng)
        second = _measure(u2, rng)
        model = fit_armax([first], 2, 2, 1)
        added = input_information(model, u2)
        added = added + len(u2) * noise_information_rate(model, [first])
        predicted.append(predicted_uncertainty(model, added, f[inside])[1] ** 2)
        joint = fit_armax([first, second], 2, 2, 1)
        G, sigma = joint.frequency_response_uncertainty(f[inside])
        responses.append(G)
        reported.append(sigma**2)
    responses = np.array(responses)
    empirical = np.var(responses.real, axis=0) + np.var(responses.imag, axis=0)
    ratio = empirical / np.mean(predicted, axis=0)
    assert 0.7 <= float(np.mean(ratio)) <= 1.4, ratio
    agreement = np.mean(np.array(predicted) / np.array(reported))
    assert 0.8 <= agreement <= 1.25


def test_design_meets_its_target_within_the_limits_on_the_realised_signal():
    design, f = _designed_second_input()
    e = design.excitation
    limits = SETTINGS.limits()
    assert design.feasible and e.kind == "stepped_dwell"
    assert e.u[0] == 0.0 and e.u[-1] == 0.0
    assert np.max(np.abs(e.u)) <= limits.torque_limit
    assert np.max(np.abs(np.concatenate(([0.0], e.momentum())))) <= limits.momentum_limit
    # One limit binds (the final rescale), so no energy is given away.
    assert max(np.max(np.abs(e.u)) / limits.torque_limit,
               np.max(np.abs(e.momentum())) / limits.momentum_limit) > 0.999
    inside = _in_band(f)
    assert np.all(design.predicted_relative_db[inside] <= design.target_db[inside] + 1e-9)
    assert design.duration == e.duration <= SETTINGS.max_experiment_duration


def _five_db_below():
    """The first record, its fit, the grid, a target 5 dB below the fit, the noise rate."""
    data = [_measure(_first_input(), np.random.default_rng(0))]
    model = fit_armax(data, 2, 2, 1)
    f = frequency_grid(SETTINGS)
    return data, model, f, _target(model, f, 5.0), noise_information_rate(model, data)


def test_time_bound_is_below_the_design_and_what_one_square_wave_needs():
    # The bound relaxes every peak-limited input: it must be below the designed experiment
    # (which aims 1 dB lower still) and below the time a single square wave of the design's
    # best tone needs (found by bisection on its realised information), yet not far below it.
    data, model, f, target, rate = _five_db_below()
    bound = experiment_time_bound(model, np.linalg.inv(model.parameter_covariance), rate,
                                  SETTINGS, f, target)
    design = design_experiment(model, data, SETTINGS, f, target)
    assert 0.0 < bound < design.duration

    def worst(seconds: float, tone: float) -> float:
        e = stepped_dwell([tone], [seconds], DT, SETTINGS.limits())
        added = input_information(model, e.u) + len(e) * rate
        gain, sigma = predicted_uncertainty(model, added, f)
        return float(np.max((20 * np.log10(sigma / gain) - target)[_in_band(f)]))

    tones = design.excitation.metadata["tones"]
    tone = max(tones, key=lambda t: t["seconds"])["f_hz"]
    low, high = 10.0, SETTINGS.max_experiment_duration
    assert worst(high, tone) <= 0.0
    for _ in range(12):
        middle = 0.5 * (low + high)
        low, high = (low, middle) if worst(middle, tone) <= 0.0 else (middle, high)
    assert bound <= high <= 3.0 * bound   # here 101 s, 203 s


def test_certified_bound_matches_the_band_programme_and_no_spectrum_beats_it():
    # Lagrangian certificate over every spectrum in (0, Nyquist): over the band alone it must
    # coincide with the cutting-plane bound on band candidates (a smooth problem there); over
    # the whole axis it may only be lower; and by weak duality no input, of any spectrum
    # within the peak limits, can meet the target in less time (checked on 40 random
    # spectra, half of them with a tone near the resonance or above the band; the best of
    # them needs 1.08 x the bound).
    _, model, f, target, rate = _five_db_below()
    prior = np.linalg.inv(model.parameter_covariance)
    band = experiment_time_bound(model, prior, rate, SETTINGS, f, target)
    in_band = certified_time_bound(model, prior, rate, SETTINGS, f, target,
                                   span_hz=SETTINGS.band_hz, points=20_000)
    anywhere = certified_time_bound(model, prior, rate, SETTINGS, f, target, points=20_000)
    assert abs(in_band.seconds / band - 1.0) < 0.02        # here 0.4 % apart
    assert anywhere.seconds <= 1.001 * in_band.seconds
    assert in_band.residual < 1e-6 and anywhere.residual < 1e-6
    assert anywhere.seconds <= anywhere.tangent_seconds <= 1.05 * anywhere.seconds

    nyquist = 0.5 / DT
    rng = np.random.default_rng(5)
    limits = SETTINGS.limits()
    omega_h = 2 * np.pi * limits.momentum_limit
    for trial in range(40):
        tones = rng.uniform(0.02, nyquist, 6)
        if trial % 2:
            tones[:2] = [1.0 + 0.01 * rng.standard_normal(), rng.uniform(3.0, nyquist)]
        shape = rng.random(6)
        # energy per second within the torque (mean square) and momentum limits
        per_second = shape / max(shape.sum() / limits.torque_limit**2,
                                 np.sum(shape / (omega_h * tones) ** 2))
        F = spectral_information(model, tones)
        added = anywhere.seconds * (((F.T.conj() * per_second) @ F).real + rate / DT)
        gain, sigma = predicted_uncertainty(model, added, f)
        assert np.nanmax(20 * np.log10(sigma / gain) - target) > 0.0, tones


def test_a_target_out_of_reach_gives_the_longest_experiment_and_says_so():
    data = [_measure(_first_input(), np.random.default_rng(0))]
    model = fit_armax(data, 2, 2, 1)
    f = frequency_grid(SETTINGS)
    design = design_experiment(model, data, SETTINGS, f, _target(model, f, 60.0))
    assert not design.feasible
    # the longest: whole cycles of its tones fill all but less than a cycle of the highest
    longest = SETTINGS.max_experiment_duration
    assert longest - 1.0 < design.duration <= longest
    assert "infeasible within max_experiment_duration 300 s" in design.reason
    inside = _in_band(f)
    assert np.max(design.predicted_relative_db[inside] - design.target_db[inside]) > 0


def _tone_energy(u: np.ndarray, f: float) -> float:
    """Energy [unit^2 s] of a record at one frequency (a whole number of its cycles)."""
    t = np.arange(u.size) * DT
    return 2.0 * abs(np.sum(u * np.exp(-2j * np.pi * f * t))) ** 2 / u.size * DT


def test_stepped_dwell_gives_every_tone_the_whole_limit():
    # A multisine shares the peak between its tones (power a^2 / c^2, c >= sqrt 2); one tone
    # after another, each square wave carries 8/pi^2 of its limit squared at its frequency.
    limits = ActuatorLimits(torque_limit=0.007, momentum_capacity=0.05)
    e = stepped_dwell([1.7, 0.02, 0.8], [40.0, 150.0, 100.0], DT, limits)
    assert e.kind == "stepped_dwell" and e.u[0] == 0.0 and e.u[-1] == 0.0
    assert np.max(np.abs(e.u)) <= limits.torque_limit
    assert np.max(np.abs(e.momentum())) <= limits.momentum_limit
    start = 0
    for tone in e.metadata["tones"]:
        n = round(tone["seconds"] / DT)
        a = tone["amplitude"]
        # the 0.02 Hz tone is momentum-limited (a / (4 f) = momentum_limit); the final
        # rescale (drift removal at that peak) takes a few per cent off every tone
        assert a == pytest.approx(float(tone_limit([tone["f_hz"]], limits)[0]), rel=0.08)
        # the hold averages over dt: the fundamental shrinks by sinc(f dt)
        expected = SQUARE_POWER * a**2 * tone["seconds"] * np.sinc(tone["f_hz"] * DT) ** 2
        got = _tone_energy(e.u[start:start + n], tone["f_hz"])
        assert got == pytest.approx(expected, rel=0.06)   # 2 s tapers at the record's ends
        start += n
    assert [round(t["f_hz"], 3) for t in e.metadata["tones"]] == [0.02, 0.8, 1.7]
    speed = SpeedLimits(torque_limit=0.007, speed_limit=628.0, wheel_inertia=7.96e-5)
    s = stepped_dwell([0.8], [100.0], DT, speed)
    assert s.metadata["waveform"] == "sine"
    assert _tone_energy(s.u, 0.8) == pytest.approx(np.sum(s.u**2) * DT, rel=0.02)
    with pytest.raises(ValueError, match="seconds"):
        stepped_dwell([0.8], [0.5], DT, limits)


def test_optimal_campaign_replays_bit_for_bit_and_records_predictions(tmp_path):
    settings = CampaignSettings(na=4, nb=4, nc=4, band_hz=(0.2, 3.0), white_noise_duration=60.0,
                                chirp_duration=90.0, experiment_duration=60.0, max_iterations=3,
                                threshold_db=-30.0, grid_points=80, design="optimal",
                                torque_limit=0.007, momentum_capacity=0.05, seed=3, dt=0.05)
    folder = RunFolder(tmp_path / "run")
    first = run_campaign(LinearPlant(seed=1, noise=1e-4), settings,
                         on_iteration=folder.save_iteration)
    assert [r.excitation.kind for r in first.iterations] == ["white", "log_chirp", "stepped_dwell"]
    designed = first.iterations[1]
    assert designed.predicted_weighted_db is not None and designed.design_reason
    assert designed.next_duration == first.iterations[2].excitation.duration
    plant = LinearPlant(seed=1, noise=1e-4)
    again = run_campaign(plant, settings, recorded=first.experiments)
    assert plant.calls == 0
    for one, two in zip(first.iterations, again.iterations, strict=True):
        assert np.array_equal(one.excitation.u, two.excitation.u)
        assert np.array_equal(one.model.parameters, two.model.parameters)
    assert np.array_equal(designed.predicted_weighted_db,
                          again.iterations[1].predicted_weighted_db)
    stored = folder.iterations()
    assert stored[0]["predicted_weighted_db"] is None and stored[0]["design_reason"] == ""
    assert stored[1]["predicted_weighted_db"] == designed.predicted_weighted_db.tolist()
    assert stored[1]["design_reason"] == designed.design_reason


def test_design_setting_is_validated():
    with pytest.raises(SettingError, match="design must be 'heuristic' or 'optimal'"):
        CampaignSettings(design="best")


def test_certified_stop_designs_for_the_robust_index():
    from identification.certification import ROBUST_K
    from identification.weighting import band_weighting

    settings = campaign_settings(stop="certified", design="optimal", max_iterations=5,
                                 threshold_db=-60.0, grid_points=80, confirm_modes=False)
    result = run_campaign(LinearPlant(seed=2, noise=1e-5), settings, certifier=band_certifier())
    assert result.stop_reason == "certified"
    designed = [r for r in result.iterations if r.predicted_weighted_db is not None]
    assert any("infeasible" not in r.design_reason for r in designed)
    assert all(r.excitation.kind == "stepped_dwell" for r in result.iterations[2:])
    for record in designed:
        cert = record.certification
        relative = record.predicted_weighted_db - band_weighting(
            record.f_hz, settings.band_hz, settings.rolloff_decades)
        predicted = np.interp(np.log(cert.f_hz), np.log(record.f_hz), relative)
        index = ROBUST_K * cert.complementary_sensitivity * 10 ** (predicted / 20)
        # the design aims below index 1 (1 dB margin; interpolation between grids)
        if "infeasible" not in record.design_reason:
            assert np.max(index) < 1.0


def test_report_overlays_predicted_and_achieved_uncertainty(tmp_path):
    # Only the design figure is drawn (the page's other figures have their own tests): it is
    # in the report's plan with its caption, shows the predicted and the achieved maximum of
    # every designed experiment, and the rendered page embeds it.
    from report_fixtures import build_run_folder

    from runs.report.html import embedded_png, save_png
    from runs.report.page import figure_plan, read_run, render_html

    folder = build_run_folder(tmp_path / "run", max_iterations=3, design="optimal",
                              threshold_db=-30.0, max_experiment_duration=200.0)
    run = read_run(folder.path)
    plan = {name: (build, caption) for name, build, caption in figure_plan(run)}
    build, caption = plan["design"]
    figure = build()
    markers = {line.get_label(): line.get_ydata() for line in figure.axes[1].get_lines()}
    stored = folder.iterations()
    achieved = [max(np.array(doc["weighted_db"])[_in_band(np.array(doc["f_hz"]), (0.2, 3.0))])
                for doc in stored[2:]]
    np.testing.assert_allclose(markers["achieved"], achieved)
    assert len(markers["predicted"]) == len(achieved) == 1
    png = save_png(figure, folder.figures / "design.png")
    assert len(png) > 10_000
    page = render_html(run, [("design", caption, png)])
    assert embedded_png(png) in page and "Designed experiments" in page
