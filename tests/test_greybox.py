"""fit_greybox against independent references: a simulated second-order system with known
parameters (recovery, Monte Carlo coverage of the 95 % intervals), the ARMAX fit of the same
data (same frequency response within uncertainty), and the gyro-sampled truth response of the
runs package (exact sampling through a filtering, accumulating sensor)."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest
from scipy import signal, stats

from gyro import GyroConfig
from gyro.config import INTERNAL_RATE
from gyro.response import delta_angle_weights
from identification import (
    Experiment,
    GreyboxModel,
    SampledSensor,
    fit_armax,
    fit_greybox,
    load_model,
)
from identification.greybox import _Layout, _Problem, sampled_polynomials
from runs.experimenters.truth import sampled_output, sampled_response
from spacecraft import SpacecraftConfig, linear_model

DT = 0.1
TRUTH = {"m": 1.0, "c": 0.3, "k": 4.0}
NOISE_C, NOISE_D = [1.0, 0.5], [1.0, -0.8]


def oscillator(p: dict[str, float]) -> control.StateSpace:
    """Mass-spring-damper: force to position."""
    m, c, k = p["m"], p["c"], p["k"]
    return control.ss([[0.0, 1.0], [-k / m, -c / m]], [[0.0], [1.0 / m]], [[1.0, 0.0]], 0.0)


def record(seed: int, n: int = 1500, sigma: float = 0.02) -> Experiment:
    rng = np.random.default_rng(seed)
    b, f = sampled_polynomials(oscillator(TRUTH), DT)
    u = rng.standard_normal(n)
    y = signal.lfilter(b, f, u) + signal.lfilter(NOISE_C, NOISE_D, sigma * rng.standard_normal(n))
    return Experiment(u, y, DT)


START = {"m": 1.5, "c": 0.6, "k": 3.0}


def test_sampling_matches_the_gyro_truth_response():
    """Exact sampling through the G364 filter and accumulation equals runs' truth response."""
    gyro = GyroConfig()
    config = SpacecraftConfig()
    period = config.control_period
    sensor = SampledSensor(delta_angle_weights(gyro), round(period * INTERNAL_RATE))
    b, f = sampled_polynomials(linear_model(config), period, sensor)
    z = np.exp(2j * np.pi * np.array([0.05, 0.8, 1.44, 5.0]) * period)
    mine = np.polyval(b[::-1], 1 / z) / np.polyval(f[::-1], 1 / z)
    reference = sampled_response(linear_model(config), gyro, period, [0.05, 0.8, 1.44, 5.0])
    assert np.max(np.abs(mine / reference - 1.0)) < 1e-7
    u = np.random.default_rng(3).standard_normal(400) * 1e-3
    simulated = signal.lfilter(b, f, u)
    assert np.max(np.abs(simulated - sampled_output(linear_model(config), gyro, period, u))) \
        < 1e-9 * np.max(np.abs(simulated))


def test_recovers_known_parameters_within_their_sd():
    fit = fit_greybox([record(1), record(2)], oscillator, START, noise=(1, 1))
    assert fit.converged and fit.warnings == ()
    for name, value in TRUTH.items():
        assert abs(fit.parameters[name] - value) < 4.0 * fit.sd[name], name
        assert 0 < fit.sd[name] < 0.05 * value
    np.testing.assert_allclose(fit.discrete.c, NOISE_C, atol=0.1)
    np.testing.assert_allclose(fit.discrete.d, NOISE_D, atol=0.1)


def test_monte_carlo_coverage_of_the_95_percent_intervals():
    """N = 100 records of 400 samples: each parameter's 95 % interval covers the truth in a
    count within the 99.9 % two-sided acceptance region of Binomial(100, 0.95), [87, 100], and
    the mean squared z-score is 1 within 3.3 of its sd sqrt(2 / N) (0.47)."""
    n = 100
    z = {name: [] for name in TRUTH}
    for seed in range(n):
        fit = fit_greybox(record(100 + seed, n=400), oscillator, START, noise=(1, 1))
        for name, value in TRUTH.items():
            z[name].append((fit.parameters[name] - value) / fit.sd[name])
    low, high = stats.binom.ppf(0.0005, n, 0.95), stats.binom.isf(0.0005, n, 0.95)
    assert (low, high) == (87, 100)
    for name, scores in z.items():
        scores = np.array(scores)
        covered = int(np.sum(np.abs(scores) <= 1.959964))
        assert low <= covered <= high, (name, covered, low, high)
        assert abs(np.mean(scores**2) - 1.0) < 3.3 * np.sqrt(2.0 / n), name


def test_same_frequency_response_as_armax_within_uncertainty():
    data = [record(7, n=3000)]
    grey = fit_greybox(data, oscillator, START, noise=(1, 1))
    armax = fit_armax(data, 2, 2, 2, 1)
    f = np.linspace(0.02, 2.0, 40)
    g_grey, s_grey = grey.frequency_response_uncertainty(f)
    g_armax, s_armax = armax.frequency_response_uncertainty(f)
    assert np.all(np.abs(g_grey - g_armax) < 4.0 * np.hypot(s_grey, s_armax))
    # The structured model is the more certain one: 3 parameters against 4 plant coefficients.
    assert np.median(s_grey / s_armax) < 1.0


def test_fixed_parameter_is_held_and_has_zero_sd():
    fit = fit_greybox(record(4), oscillator, {**START, "m": 1.0}, fixed=("m",), noise=(1, 1))
    assert fit.parameters["m"] == 1.0 and fit.sd["m"] == 0.0 and fit.fixed == ("m",)
    assert abs(fit.parameters["k"] - 4.0) < 4 * fit.sd["k"]


def test_a_point_whose_neighbour_cannot_be_sampled_is_refused_by_name():
    """The covariance's central differences step beside the fit's point; where that step's
    model overflows (here any k above the point's), the sampled model is refused with the
    message that names the point, not numpy's unnamed LinAlgError ("Array must not contain
    infs or NaNs", a ValueError too) from the characteristic polynomial of the non-finite
    matrix."""
    def brittle(p: dict[str, float]) -> control.StateSpace:
        if p["k"] <= TRUTH["k"] * (1 + 1e-9):
            return oscillator(p)
        return control.ss([[0.0, 1.0], [-1e300, -1.0]], [[0.0], [1.0]], [[1.0, 0.0]], 0.0)

    values = np.array([TRUTH["m"], TRUTH["c"], TRUTH["k"]])
    layout = _Layout(("m", "c", "k"), (0, 1, 2), np.ones(3, dtype=bool), values, 0, 0, False)
    problem = _Problem([record(1, n=200)], brittle, layout, None)
    phi = np.log(values)
    assert np.all(np.isfinite(problem.errors(phi)))
    with pytest.raises(ValueError, match=r"the sampled model is not finite at \{'m': 1.0"):
        problem.coefficient_jacobian(phi)


def test_bound_hit_is_flagged():
    fit = fit_greybox(record(5), oscillator, {**START, "k": 2.0}, bounds={"k": (1.0, 3.0)},
                      noise=(1, 1))
    assert any("k" in w and "bound" in w for w in fit.warnings)
    assert fit.parameters["k"] == pytest.approx(3.0, rel=1e-4)


def test_a_positive_parameter_driven_to_zero_is_flagged():
    """A lag ``1 / (tau s + 1)`` the data do not have (tau = 0): the search drives log tau
    towards -inf, where the errors stop depending on it and its sd collapses with it; the
    fit must say so rather than report tau = 0 +- 0."""
    def lagged(p: dict[str, float]) -> control.StateSpace:
        return control.series(control.tf([1.0], [p["tau"], 1.0]), oscillator(p))

    fit = fit_greybox(record(6), lagged, {**START, "tau": 0.05}, noise=(1, 1))
    assert fit.parameters["tau"] < 1e-6
    assert len(fit.warnings) == 1
    assert fit.warnings[0].startswith("grey-box parameter tau ")
    assert "not bounded away from 0" in fit.warnings[0]
    assert not fit_greybox(record(6), oscillator, START, noise=(1, 1)).warnings


def test_a_parameter_searched_in_its_own_units_reaches_the_same_minimum():
    """``linear`` changes the search's coordinates, not the criterion: the same minimum (to
    1e-3 sd) and the same sd (to 1e-3) as the log search, on a damping and a stiffness."""
    data = record(2)
    plain = fit_greybox(data, oscillator, START, noise=(1, 1))
    linear = fit_greybox(data, oscillator, START, noise=(1, 1), linear=("c", "k"))
    assert plain.converged and linear.converged and not linear.warnings
    for name in TRUTH:
        assert abs(linear.parameters[name] - plain.parameters[name]) < 1e-3 * plain.sd[name]
        assert linear.sd[name] == pytest.approx(plain.sd[name], rel=1e-3)


def test_a_parameter_searched_in_its_own_units_near_zero_is_flagged_as_in_logs():
    """An undamped oscillator's damping (truth 0), 8 noise draws: searched in its own units it
    is flagged in the same draws as searched in its logarithm (6 of 8) -- stopped on its
    bound 0 (draw 0) or held above 0 with a relative sd over 1 (draw 7) -- and where neither
    flags it the two give the same value."""
    b, f = sampled_polynomials(oscillator({**TRUTH, "c": 0.0}), DT)
    reasons = []
    for seed in range(8):
        rng = np.random.default_rng(seed)
        u = rng.standard_normal(1000)
        data = Experiment(u, signal.lfilter(b, f, u) + 0.3 * rng.standard_normal(1000), DT)
        fits = [fit_greybox(data, oscillator, START, noise=(0, 0), linear=linear)
                for linear in ((), ("c",))]
        flagged = [[w for w in fit.warnings if w.startswith("grey-box parameter c ")]
                   for fit in fits]
        assert bool(flagged[0]) == bool(flagged[1]), (seed, flagged)
        if not flagged[1]:
            assert fits[1].parameters["c"] == pytest.approx(fits[0].parameters["c"], rel=1e-4)
        reasons.append("bound" if flagged[1] and "at its bound" in flagged[1][0]
                       else "spread" if flagged[1] else "")
    assert sum(map(bool, reasons)) == 6
    assert (reasons[0], reasons[7]) == ("bound", "spread")


def test_iteration_limit_is_flagged_not_converged():
    fit = fit_greybox(record(5), oscillator, START, noise=(1, 1), max_iterations=1)
    assert not fit.converged
    assert any("did not converge" in w for w in fit.warnings)


def test_unidentifiable_combination_is_refused_naming_it():
    def split(p):  # two springs in parallel: only their sum shows
        return control.tf([1.0], [p["m"], p["c"], p["k1"] + p["k2"]])

    start = {"m": 1.0, "c": 0.3, "k1": 2.0, "k2": 2.0}
    with pytest.raises(ValueError, match=r"combination .*k1.*k2") as err:
        fit_greybox(record(6), split, start)
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="does not depend on k3"):
        fit_greybox(record(6), oscillator, {**START, "k3": 1.0})


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"initial": {}}, "initial must be a non-empty dict"),
    ({"fixed": ("q",)}, "'q', which is not in initial"),
    ({"linear": ("q",)}, "'q', which is not in initial"),
    ({"bounds": {"k": (5.0, 1.0)}}, r"bounds\['k'\] must be"),
    ({"initial": {**START, "k": -1.0}}, r"initial\['k'\]"),
    ({"noise": (1,)}, "noise must be"),
    ({"sensor": "gyro"}, "sensor must be"),
    ({"sensor": control.tf([1.0], [1.0, 0.0], 0.5)}, "sensor dt"),
    ({"fixed": ("m", "c", "k")}, "nothing to fit"),
    ({"max_iterations": 0}, "max_iterations"),
])
def test_bad_arguments_are_named(kwargs, message):
    arguments = {"initial": START, **kwargs}
    initial = arguments.pop("initial")
    with pytest.raises(ValueError, match=message):
        fit_greybox(record(8, n=300), oscillator, initial, **arguments)


def test_model_must_be_continuous():
    with pytest.raises(ValueError, match="continuous-time"):
        fit_greybox(record(8, n=300), lambda p: control.tf([p["k"]], [1.0, -0.5], DT),
                    {"k": 1.0})


def test_discrete_sensor_is_applied_after_the_hold():
    """A known two-tap averaging sensor in z: the fit recovers the plant behind it."""
    sensor = control.tf([0.5, 0.5], [1.0, 0.0], DT)
    b, f = sampled_polynomials(oscillator(TRUTH), DT, sensor)
    b0, _ = sampled_polynomials(oscillator(TRUTH), DT)
    np.testing.assert_allclose(b, np.convolve(b0, [0.5, 0.5]), atol=1e-14)
    rng = np.random.default_rng(9)
    u = rng.standard_normal(1500)
    y = signal.lfilter(b, f, u) + 0.01 * rng.standard_normal(1500)
    fit = fit_greybox(Experiment(u, y, DT), oscillator, START, sensor=sensor, noise=(0, 0))
    for name, value in TRUTH.items():
        assert abs(fit.parameters[name] - value) < 4.0 * fit.sd[name]


def test_saved_model_loads_without_the_callable(tmp_path):
    fit = fit_greybox(record(10), oscillator, START, noise=(1, 1))
    path = tmp_path / "model.json"
    fit.save(path)
    loaded = load_model(path)
    assert isinstance(loaded, GreyboxModel)
    assert loaded.parameters == fit.parameters and loaded.sd == fit.sd
    f = np.array([0.1, 0.5, 1.0])
    for one, two in zip(loaded.frequency_response_uncertainty(f),
                        fit.frequency_response_uncertainty(f), strict=True):
        np.testing.assert_array_equal(one, two)
    assert float(loaded.continuous().dcgain()) == pytest.approx(1.0 / fit.parameters["k"])
    assert json.loads(path.read_text())["kind"] == "GreyboxModel"
    path.write_text('{"kind": "GreyboxModel"}')
    with pytest.raises(ValueError, match="missing fields"):
        load_model(path)
