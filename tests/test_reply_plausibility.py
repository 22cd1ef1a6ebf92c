"""A hardware reply must respond to its profile as the study's model predicts (issue 17).

Before: a reply of pure sensor noise (a dead or disconnected gyro), or a true reply in the wrong
units, passed every check (finite, not constant, in range, above the LSB) and was stored.

Bounds stated and tested here:
* Null: a reply that holds no response (white or strongly coloured noise, 150 replies each)
  gives p-values of the coherence statistic that are uniform (Kolmogorov-Smirnov, rejected by
  chance with probability 1e-3 per case), so the stated false-alarm probability is the real
  one, and none reaches 1e-6.
* True replies of the simulated spacecraft (3 seeds x white, chirp and dwell profiles) and
  testbed (2 seeds) are accepted, with a coherence statistic >= 2x its 1e-6 threshold.
* The simulated gyro at rest (a dead gyro's reply) is refused.  The true replies turned into
  pure noise of the same RMS, scaled 1e-3 or 1e3, or sign-flipped and shifted by 0 or 1 sample
  or by half the record are all refused.  (A flip with a shift near a quarter to a half period
  of the dominant frequency can look like a delayed true reply and is not claimed.)
* Plants off the nominal one (bus mass x2 / x0.5, panel mode +-30 %, 2 % scale-factor error)
  stay within a factor 5 of the model (0.30 at the lowest, the panel mode 30 % down, where the
  model's resonance no longer meets the plant's): the 10x allowance covers them.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy import stats
from scipy.signal import lfilter

from gyro import Gyro
from identification import design_excitation
from runs.campaign import nominal_response, simulated_experimenter
from runs.experimenters.hardware import FileExperimenter, read_profile, write_measurement
from runs.experimenters.plausibility import GAIN_FACTOR, reply_plausibility
from runs.study import StudyConfig

SPACECRAFT = StudyConfig.from_dict({"identification": {
    "white_noise_duration": 60.0, "chirp_duration": 60.0, "experiment_duration": 60.0}})
TESTBED = StudyConfig.from_dict({"run": {"plant": "testbed"}, "gyro": {"output_rate": 20},
                                 "identification": {"white_noise_duration": 30.0,
                                                    "band_hz": [0.1, 8.0]}})


def _memo(response):
    """The model evaluated once per frequency grid (the grid is the same for equal lengths)."""
    cache: dict[bytes, np.ndarray] = {}

    def cached(f_hz: np.ndarray) -> np.ndarray:
        key = np.asarray(f_hz).tobytes()
        if key not in cache:
            cache[key] = response(f_hz)
        return cache[key]
    return cached


SPACECRAFT_MODEL = _memo(nominal_response(SPACECRAFT))


def _profiles(study: StudyConfig, kinds: int):
    settings = study.campaign_settings()
    low = settings.band_hz[0]
    bands = [(3.0 * low, 6.0 * low), (1.2, 1.8)]
    return [design_excitation(index, settings, bands) for index in range(1, kinds + 1)]


def _replies(study: StudyConfig, seeds, kinds: int):
    for seed in seeds:
        plant = simulated_experimenter(study.with_value("run.seed", seed))
        for excitation in _profiles(study, kinds):
            yield excitation, plant.run(excitation).y


@pytest.fixture(scope="module")
def spacecraft_replies():
    return list(_replies(SPACECRAFT, (0, 1, 2), 3))


def _delta(study: StudyConfig, y: np.ndarray) -> np.ndarray:
    return np.diff(y, prepend=0.0) if study.run.plant == "testbed" else y


def _delta_model(study: StudyConfig):
    """The testbed's angle response times 1 - z^-1: its response in delta angles."""
    dt, angle = study.testbed.control_period, nominal_response(study)
    return _memo(lambda f: angle(f) * (1.0 - np.exp(-2j * np.pi * f * dt)))


TESTBED_MODEL = _delta_model(TESTBED)


def _model(study: StudyConfig):
    return TESTBED_MODEL if study.run.plant == "testbed" else SPACECRAFT_MODEL


def _check(study, excitation, delta):
    return reply_plausibility(excitation.u, delta, excitation.dt, excitation.band_hz,
                              _model(study))


def _altered(delta: np.ndarray, seed: int) -> dict[str, np.ndarray]:
    noise = np.random.default_rng(seed).standard_normal(delta.size) * np.std(delta)
    altered = {"noise of the same RMS": noise, "x1e-3": 1e-3 * delta, "x1e3": 1e3 * delta}
    for shift in (0, 1, delta.size // 2):
        altered[f"flipped, shifted {shift} samples"] = -np.roll(delta, shift)
    return altered


def test_true_replies_are_accepted_and_altered_ones_refused(spacecraft_replies):
    testbed = list(_replies(TESTBED, (0, 1), 1))
    cases = [(SPACECRAFT, e, y) for e, y in spacecraft_replies] + [(TESTBED, e, y)
                                                                    for e, y in testbed]
    for number, (study, excitation, y) in enumerate(cases):
        delta = _delta(study, y)
        check = _check(study, excitation, delta)
        where = f"{study.run.plant} {excitation.kind} #{number}"
        assert check.problem() is None, where
        assert check.statistic >= 2.0 * check.threshold, where
        assert 0.8 < check.gain_ratio < 1.25 and check.correlation > 0.95, where
        for name, altered in _altered(delta, number).items():
            problem = _check(study, excitation, altered).problem()
            assert problem is not None, f"{where}: {name}"
        units = _check(study, excitation, 1e3 * delta).problem()
        assert "times the response the study predicts" in units and "wrong units" in units
    dead = Gyro(SPACECRAFT.gyro, np.random.default_rng(5))  # a gyro that senses no motion
    excitation = spacecraft_replies[0][0]
    at_rest = dead.measure(np.zeros((100 * len(excitation) + 100, 3)), 0.0005).delta_angle
    assert "does not cohere" in _check(SPACECRAFT, excitation, at_rest[:len(excitation), 0]
                                       ).problem()


@pytest.mark.parametrize("noise", ["white", "coloured"])
def test_the_coherence_statistic_of_pure_noise_has_its_stated_null_distribution(noise):
    excitations = _profiles(SPACECRAFT, 2)
    rng = np.random.default_rng(17)
    p_values = []
    for trial in range(150):
        excitation = excitations[trial % 2]
        n = len(excitation)
        delta = rng.standard_normal(n)
        if noise == "coloured":  # AR(1) with pole 0.95: most power at low frequency
            delta = lfilter([1.0], [1.0, -0.95], delta)
        p_values.append(_check(SPACECRAFT, excitation, delta).p_value)
    assert stats.kstest(p_values, "uniform").pvalue > 1e-3
    assert min(p_values) > 1e-6  # what FALSE_ALARM refuses is never reached by noise here


def test_plants_off_the_nominal_model_stay_well_inside_the_allowance():
    excitation = _profiles(SPACECRAFT, 1)[0]
    stiffness = SPACECRAFT.spacecraft.panels[0].hinge_stiffness
    changes = {"spacecraft.bus.mass": (40.0, 10.0),
               "gyro.scale_factor_error": ([20000.0, 0.0, 0.0],)}
    studies = [SPACECRAFT.with_value(path, value)
               for path, values in changes.items() for value in values]
    for factor in (1.69, 0.49):  # the panel mode 30 % up and down
        changed = SPACECRAFT
        for panel in (0, 1):
            changed = changed.with_value(f"spacecraft.panels[{panel}].hinge_stiffness",
                                         factor * stiffness)
        studies.append(changed)
    ratios = []
    for study in studies:
        y = simulated_experimenter(study).run(excitation).y
        check = _check(SPACECRAFT, excitation, y)
        assert check.problem() is None
        ratios.append(check.gain_ratio)
    assert min(ratios) > 1.0 / 5.0 and max(ratios) < 5.0 < GAIN_FACTOR, ratios


def test_a_noise_reply_is_moved_aside_with_its_reason(tmp_path, spacecraft_replies):
    excitation, y = spacecraft_replies[0]
    rig = FileExperimenter(tmp_path / "out", tmp_path / "in", timeout=0.0, poll=0.01,
                           output="delta_angle", model=SPACECRAFT_MODEL)
    profile = read_profile(rig.write_profile(excitation))
    rig.inbox.mkdir()
    noise = np.random.default_rng(3).standard_normal(len(y)) * np.std(y)
    write_measurement(rig.measurement_path(profile.iteration), profile, np.cumsum(noise),
                      np.zeros(len(y)))
    with pytest.raises(ValueError, match="does not cohere with the profile"):
        rig.run(excitation)
    reason = (rig.inbox / "measurement_01.rejected-1.txt").read_text()
    assert "unusable reply: the reply does not cohere" in reason and reason.count("\n") == 1
    write_measurement(rig.measurement_path(profile.iteration), profile, np.cumsum(y),
                      np.zeros(len(y)))
    np.testing.assert_allclose(rig.run(excitation).y, y, rtol=1e-9, atol=1e-15)


def test_the_predicted_response_agrees_with_the_exact_time_domain_response():
    """predicted_response (FFT of the model, zero-padded) against sampled_output (state space).

    Seen: in-band error 0.3 % (white, dwell) and 3 % (log chirp, whose sweep ends at the band's
    edges where the prediction is cut), gain ratio within 7e-4 of 1.
    """
    from runs.experimenters.plausibility import predicted_response
    from runs.experimenters.truth import sampled_output
    from spacecraft import linear_model
    plant = linear_model(SPACECRAFT.spacecraft)
    for excitation in _profiles(SPACECRAFT, 3):
        exact = sampled_output(plant, SPACECRAFT.gyro, excitation.dt, excitation.u)
        check = _check(SPACECRAFT, excitation, exact)
        assert abs(check.gain_ratio - 1.0) < 0.005 and check.correlation > 0.999
        assert check.p_value < 1e-12
        predicted = predicted_response(excitation.u, excitation.dt, excitation.band_hz,
                                       SPACECRAFT_MODEL)
        spectrum = np.fft.rfft(exact - predicted)
        f = np.fft.rfftfreq(exact.size, excitation.dt)
        low, high = excitation.band_hz
        inside = (f >= low) & (f <= high)
        assert np.sqrt(np.mean(np.abs(spectrum[inside]) ** 2)) < 0.05 * np.sqrt(
            np.mean(np.abs(np.fft.rfft(exact)[inside]) ** 2))


def test_extreme_replies_and_profiles_give_a_verdict_not_an_exception():
    rng = np.random.default_rng(8)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for n in (32, 33, 1000):
            u = rng.standard_normal(n)
            replies = [np.zeros(n), np.full(n, 1e300), 1e300 * rng.standard_normal(n),
                       1e-300 * rng.standard_normal(n), np.arange(n) * 1.0, u]
            for profile in (u, np.zeros(n), np.full(n, 1e300)):
                for reply in replies:
                    check = reply_plausibility(profile, reply, 0.05, (0.5, 5.0),
                                               lambda f: 1.0 / (1j * f))
                    problem = check.problem()
                    assert problem is None or "\n" not in problem
        huge = reply_plausibility(u, 1e300 * rng.standard_normal(n), 0.05, (0.5, 5.0),
                                  lambda f: 1.0 / (1j * f)).problem()
        assert huge is not None
