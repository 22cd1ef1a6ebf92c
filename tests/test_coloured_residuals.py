"""Residuals that stay coloured: BJ's sandwich covariance is calibrated (Monte Carlo), and
for an open-loop BJ fit whiteness is advisory while it binds ARMAX and closed-loop records."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import signal, special, stats

from identification import Experiment, write_csv
from identification.bj_criterion import BjCriterion
from identification.output_error import fit_bj, fit_oe
from identification.pem import covariance
from identification.residuals import residual_tests
from identification.search import search_structure
from identification.validity import validate
from runs import measured
from runs.report.timedomain import residuals_figure
from runs.store import jsonable

RUNS = 200
# The sample sd of N(0, 1) z-scores over 200 draws has sd 1 / sqrt(2 * 200) = 0.05; the band
# [0.85, 1.20] is 3 of them below and 4 above 1 (the sandwich's own estimate spreads it up).
Z_SD = (0.85, 1.20)
# 95 % intervals over 200 draws: the count is Binomial(200, 0.95), sd 3.1; 99.9 % two-sided.
COVERED = stats.binom.ppf([0.0005, 0.9995], RUNS, 0.95) / RUNS
NOISE_POLES = [0.97 * np.exp(0.15j), 0.97 * np.exp(-0.15j)]  # a bump near 0.24 Hz at 10 Hz


def _coloured(seed: int, n: int = 3000) -> Experiment:
    """``0.5 q^-1 / (1 - 0.8 q^-1)`` driven by a low-pass input, with a second-order noise
    bump."""
    rng = np.random.default_rng([7, seed])
    u = signal.lfilter([1.0], [1.0, -0.9], rng.standard_normal(n))
    noise = 0.05 * signal.lfilter([1.0], np.real(np.poly(NOISE_POLES)), rng.standard_normal(n))
    return Experiment(u, signal.lfilter([0.0, 0.5], [1.0, -0.8], u) + noise, 0.1)


def _z(model, truth: list[float], which: list[int]) -> np.ndarray:
    """The z-scores of parameters ``which`` against ``truth``."""
    sd = np.sqrt(np.diag(model.parameter_covariance))[which]
    return (model.parameters[which] - truth) / sd


def _misspecified(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A BJ(1, 0, 1, 1) fit of :func:`_coloured`, whose one noise pole cannot whiten the
    bump: the estimate, the sandwich covariance and the Fisher form ``lambda H^-1`` of the
    same fit."""
    record = _coloured(seed)
    model = fit_bj(record, nb=1, nc=0, nd=1, nf=1)
    template = model.polynomials
    criterion = BjCriterion([record], template)
    theta = template.vector()
    hessian, _ = criterion.normal_equations(theta, criterion.errors(theta))
    return model.parameters, model.parameter_covariance, covariance(hessian,
                                                                    model.noise_variance)


def test_the_oe_sandwich_covariance_holds_on_the_same_coloured_noise():
    """OE's z-scores have sd 1.11 and 1.09 here, a little narrow, inside the band."""
    z = np.array([_z(fit_oe(_coloured(seed), nb=1, nf=1), [0.5, -0.8], [0, 1])
                  for seed in range(RUNS)])
    spread = z.std(axis=0)
    covered = np.mean(np.abs(z) < stats.norm.ppf(0.975), axis=0)
    assert np.all((Z_SD[0] < spread) & (spread < Z_SD[1])), spread
    assert np.all((COVERED[0] <= covered) & (covered <= COVERED[1])), covered


def test_the_bj_sandwich_covariance_is_calibrated_where_the_noise_model_is_too_small():
    truth = np.array([0.5, -0.8])  # b1 and f1 (parameters 0 and 2; d1 has no true value)
    z_sandwich, z_fisher = [], []
    for seed in range(RUNS):
        theta, sandwich, fisher = _misspecified(seed)
        error = theta[[0, 2]] - truth
        z_sandwich.append(error / np.sqrt(np.diag(sandwich)[[0, 2]]))
        z_fisher.append(error / np.sqrt(np.diag(fisher)[[0, 2]]))
    z_sandwich, z_fisher = np.array(z_sandwich), np.array(z_fisher)
    spread = z_sandwich.std(axis=0)
    covered = np.mean(np.abs(z_sandwich) < stats.norm.ppf(0.975), axis=0)
    assert np.all((Z_SD[0] < spread) & (spread < Z_SD[1])), spread
    assert np.all((COVERED[0] <= covered) & (covered <= COVERED[1])), covered
    # The Fisher form the fit had before is twice too narrow here: the test can fail.
    assert np.all(z_fisher.std(axis=0) > 1.5)


def _flicker_record(n: int = 20000, seed: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """A resonant plant and fractionally integrated noise ``(1 - q^-1)^-0.45 e`` (a flicker
    no finite-order rational noise model whitens, like a gyro's bias instability)."""
    rng = np.random.default_rng(seed)
    taps = np.arange(4000)
    memory = np.exp(special.gammaln(taps + 0.45) - special.gammaln(0.45)
                    - special.gammaln(taps + 1.0))
    u = rng.standard_normal(n)
    noise = 0.01 * signal.fftconvolve(rng.standard_normal(n + taps.size), memory)[taps.size:
                                                                                 n + taps.size]
    y = signal.lfilter([0.0, 0.1, 0.05], [1.0, -1.8 * np.cos(0.3), 0.81], u) + noise
    return u, y


def test_whiteness_is_advisory_for_an_open_loop_bj_fit_and_binds_a_closed_loop_one():
    u, y = _flicker_record()
    free = Experiment(u, y, 0.1, metadata={"open_loop": True})
    held = Experiment(u, y, 0.1)  # says nothing: counts as closed loop
    model = fit_bj(free, nb=2, nc=2, nd=2, nf=2)
    tests = residual_tests(model, [free])
    assert not tests.whiteness_passed and tests.independence_passed
    open_loop = validate(model, [free], tests, (0.1, 1.0))
    closed_loop = validate(model, [held], tests, (0.1, 1.0))
    assert open_loop.passed and open_loop.check("whiteness").status == "FAIL (advisory)"
    assert not closed_loop.passed and closed_loop.failed == ("whiteness",)


def test_an_open_loop_oe_fit_of_flicker_noise_is_valid_with_its_plant_right():
    """OE has no noise model at all, so its residuals are the flicker itself: whiteness fails
    by far, is advisory in open loop, and every parameter is within 2.2 of its sandwich sd."""
    u, y = _flicker_record()
    free = Experiment(u, y, 0.1, metadata={"open_loop": True})
    model = fit_oe(free, nb=2, nf=2)
    tests = residual_tests(model, [free])
    assert tests.ljung_box_p_value < 1e-10 and tests.independence_passed
    assert validate(model, [free], tests, (0.1, 1.0)).failed == ()
    z = _z(model, [0.1, 0.05, -1.8 * np.cos(0.3), 0.81], [0, 1, 2, 3])
    assert np.all(np.abs(z) < 2.2), z  # 2.10, 0.93, 1.48, 1.86


@pytest.mark.parametrize("open_loop", [True, False])
def test_the_search_keeps_the_true_order_only_where_whiteness_is_advisory(open_loop):
    """On open-loop records the search keeps BJ(2), the plant's order; where whiteness binds
    the BJ(2) fails it, and the search climbs to a BJ(4) with a pole pair the
    plant does not have, which whitens the flicker a little more (ARMAX(2) fails whiteness
    in both)."""
    u, y = _flicker_record()
    record = Experiment(u, y, 0.1, metadata={"open_loop": open_loop})
    choice = search_structure([record], ("armax", "bj"), 2, 6, (0.1, 1.0), rescue=None)
    table = {c.label: c for c in choice.candidates}
    assert not table["armax(2)"].validated  # ARMAX keeps the strict rule
    assert table["armax(2)"].validation.failed == ("whiteness",)
    assert choice.model.label == ("bj(2)" if open_loop else "bj(4)") and choice.model.validated
    if open_loop:
        b = choice.model.model.parameters[:2]
        assert np.allclose(b, [0.1, 0.05], atol=2e-3)


def test_the_report_titles_an_advisory_whiteness_failure_so():
    u, y = _flicker_record(4000)
    record = Experiment(u, y, 0.1, metadata={"open_loop": True})
    model = fit_bj(record, nb=2, nc=0, nd=0, nf=2)  # no noise model at all
    tests = residual_tests(model, [record])
    assert not tests.whiteness_passed
    document = json.loads(json.dumps(jsonable(tests)))  # as iterations/NN.json holds it
    figures = {advisory: residuals_figure(document, 0.1, advisory) for advisory in (True, False)}
    titles = {advisory: (f.axes[0].get_title(), f.get_suptitle()) for advisory, f in
              figures.items()}
    assert titles[True][0].startswith("Residual autocorrelation (advisory): Ljung-Box FAIL")
    assert titles[True][1].endswith("PASS but for whiteness, which is advisory for this fit")
    assert "advisory" not in titles[False][0] and titles[False][1].endswith(": FAIL")


@pytest.mark.parametrize("open_loop", [True, False])
def test_identify_on_an_open_loop_file_accepts_a_bj_fit_with_coloured_residuals(tmp_path,
                                                                              open_loop):
    """``satid identify`` end to end: the file's metadata reaches the gate, summary.json
    records whether whiteness bound, and the verdict reads it."""
    u, y = _flicker_record()
    write_csv(Experiment(u, y, 0.1, metadata={"open_loop": open_loop}), tmp_path / "d.csv")
    _, summary = measured.identify_file(
        tmp_path / "d.csv", tmp_path / "run", structure="bj", band_hz=(0.1, 1.0), report=False,
        orders={"nb": 2, "nc": 2, "nd": 2, "nf": 2, "nk": 1})
    tests = summary["residual_tests"]
    assert not tests["whiteness_passed"] and tests["independence_passed"]
    assert tests["whiteness_binds"] is not open_loop
    assert summary["verdict"]["status"] == ("ACCEPT" if open_loop else "CHECK")
    stored = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert stored["residual_tests"] == tests and stored["verdict"] == summary["verdict"]
