"""Mode classes (identification.modes): each rule at its stated bound, every structure, the
over-fitted second-order system of ``satid identify``, and a seeded population of fits."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math

import numpy as np
import pytest
from scipy import signal

from identification import (
    ArmaxModel,
    Experiment,
    OeModel,
    classify_modes,
    fit_armax,
    fit_arx,
    fit_bj,
    fit_oe,
    mode_warnings,
    physical_modes,
    write_csv,
)
from identification.modes import CANCEL_CHI2, MODE_CLASSES
from runs.commands import identify as identify_command
from runs.console import mode_table

DT = 0.1
F_MODE, ZETA = 1.2, 0.03


def _root(f_hz: float, zeta: float, dt: float = DT) -> complex:
    return complex(np.exp(2 * np.pi * f_hz * (-zeta + 1j * math.sqrt(1 - zeta**2)) * dt))


def _quadratic(root: complex) -> np.ndarray:
    return np.real(np.poly([root, root.conjugate()]))


def _with_covariance(model, covariance):
    return dataclasses.replace(model, parameter_covariance=covariance)


def _numeric_d2(model, pole: complex, zero: complex) -> float:
    """Mahalanobis d^2 of pole - zero with a finite-difference root Jacobian (a second method,
    independent of the module's analytic root sensitivities)."""
    theta = model.parameters
    cut = model.polynomials.slices()

    def roots(vector):
        a = np.concatenate([[1.0], vector[cut["a"]]])
        b = vector[cut["b"]]
        p = np.roots(a)
        q = np.roots(b)
        return p[np.argmin(abs(p - pole))], q[np.argmin(abs(q - zero))]

    jac = np.zeros((2, theta.size))
    for i in range(theta.size):
        step = np.zeros(theta.size)
        step[i] = 1e-7
        up, down = roots(theta + step), roots(theta - step)
        diff = ((up[0] - up[1]) - (down[0] - down[1])) / 2e-7
        jac[:, i] = diff.real, diff.imag
    cov = jac @ model.parameter_covariance @ jac.T
    delta = np.array([(pole - zero).real, (pole - zero).imag])
    return float(delta @ np.linalg.solve(cov, delta))


def _dipole_model(scale: float) -> tuple[ArmaxModel, complex, complex]:
    """A sharp 1.2 Hz mode, and a 3 Hz pole with a zero 0.5 % away, covariance scale * I."""
    sharp, pole, zero = _root(1.2, 0.03), _root(3.0, 0.1), _root(3.015, 0.1)
    a = np.convolve(_quadratic(sharp), _quadratic(pole))
    b = np.concatenate([[0.0], 0.01 * _quadratic(zero)])
    model = ArmaxModel.from_polynomials(a, b, [1.0], dt=DT)
    return _with_covariance(model, scale * np.eye(model.parameters.size)), pole, zero


def test_classes_are_the_contract_names():
    assert MODE_CLASSES == ("physical", "out_of_band", "cancelling", "non_minimum_phase",
                            "spurious")
    # the 2-D region of the same probability as |x| <= 3 sigma: chi-square(2) at 99.73 %
    assert pytest.approx(11.829, abs=1e-3) == CANCEL_CHI2
    assert math.exp(-CANCEL_CHI2 / 2) == pytest.approx(1 - math.erf(3 / math.sqrt(2)))


def test_a_pair_cancels_exactly_at_the_stated_k_sigma_bound():
    model, pole, zero = _dipole_model(1.0)
    d2_unit = _numeric_d2(model, pole, zero)  # d^2 scales as 1 / scale
    for factor, expected in ((1.02, "cancelling"), (0.98, "physical")):
        scaled, _, _ = _dipole_model(factor * d2_unit / CANCEL_CHI2)
        assert _numeric_d2(scaled, pole, zero) == pytest.approx(CANCEL_CHI2 / factor, rel=1e-4)
        classes = {(c.mode.kind, round(c.mode.frequency_hz, 2)): c.mode_class
                   for c in classify_modes(scaled, (0.1, 4.0), sigmas=3.0)}
        assert classes[("pole", 3.0)] == expected
        assert classes[("zero", 3.02)] == expected
        assert classes[("pole", 1.2)] == "physical"  # far from every zero
    warnings = mode_warnings(classify_modes(_dipole_model(1.02 * d2_unit / CANCEL_CHI2)[0],
                                            (0.1, 4.0)))
    assert len(warnings) == 1  # one per pair, not one per root
    assert warnings[0] == "cancelling pole/zero pair at 3 Hz (3 sigma apart, within 3)"


def test_a_vague_zero_cannot_cancel_a_sharp_pole():
    """A zero the data cannot place (huge covariance of B) is statistically compatible with
    the sharp pole, but lies outside its half-power width: the pole stays physical."""
    sharp, vague = _root(1.2, 0.03), _root(1.9, 0.5)
    a = _quadratic(sharp)
    b = np.concatenate([[0.0], _quadratic(vague)])
    model = ArmaxModel.from_polynomials(a, b, [1.0], dt=DT)
    model = _with_covariance(model, np.diag([1e-12, 1e-12, 1.0, 1.0, 1.0]))
    assert _numeric_d2(model, sharp, vague) < CANCEL_CHI2  # the distance alone would cancel
    classes = [(c.mode.kind, c.mode_class) for c in classify_modes(model, (0.1, 4.0))]
    assert classes == [("pole", "physical"), ("zero", "spurious")]


def test_an_unresolved_mode_is_spurious_at_the_stated_bound():
    """Spurious when 3 sd_f >= |zeta| f (the resonance placed no better than its width)."""
    root = _root(2.0, 0.01)
    base = OeModel.from_polynomials(b=[0.0, 1.0], f=_quadratic(root), dt=DT)
    unit = _with_covariance(base, np.diag([0.0, 1.0, 1.0]))
    sd_unit = unit.modes()[0].frequency_sd_hz  # sd scales as sqrt(scale)
    width = 0.01 * 2.0
    for factor, expected in ((1.02, "spurious"), (0.98, "physical")):
        scale = (factor * width / (3 * sd_unit)) ** 2
        model = _with_covariance(base, np.diag([0.0, scale, scale]))
        mode = model.modes()[0]
        assert 3 * mode.frequency_sd_hz / (mode.damping * mode.frequency_hz) == pytest.approx(
            factor, rel=1e-3)
        damping_ratio = 3 * mode.damping_sd / mode.damping
        assert damping_ratio < 1.0 or expected == "spurious"  # the frequency rule decides
        assert classify_modes(model, (0.1, 4.0))[0].mode_class == expected


def test_non_minimum_phase_zero_and_out_of_band_mode():
    outside = complex(1.05 * np.exp(2j * np.pi * 3.0 * DT))
    pole = _root(4.5, 0.05)
    model = ArmaxModel.from_polynomials(_quadratic(pole),
                                        np.concatenate([[0.0], _quadratic(outside)]),
                                        [1.0], dt=DT)
    classified = classify_modes(model, (0.1, 4.0))
    assert [(c.mode.kind, c.mode_class) for c in classified] == [
        ("pole", "out_of_band"), ("zero", "non_minimum_phase")]
    assert mode_warnings(classified) == [
        "non-minimum-phase zero at 3 Hz (damping -0.0259 < 0: outside the unit circle)"]
    # without a band every resolved pole is in band
    assert [m.kind for m in physical_modes(model)] == ["pole"]


@pytest.mark.parametrize(("band", "sigmas", "message"), [
    ((2.0, 1.0), 3.0, "band_hz must be"), ((0.1,), 3.0, "band_hz must be"),
    ((0.1, 4.0), 0.0, "sigmas must be"), ((0.1, 4.0), math.nan, "sigmas must be")])
def test_bad_arguments_are_refused_naming_them(band, sigmas, message):
    model = ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], [1.0], dt=DT)
    with pytest.raises(ValueError, match=message):
        classify_modes(model, band, sigmas)


def _one_mode_data(seed: int, n: int = 2000, noise: float = 0.02) -> Experiment:
    """The lightly damped mode of ``satid identify``'s tests, ZOH, white input and noise."""
    w = 2 * math.pi * F_MODE
    num, den, _ = signal.cont2discrete(([w * w], [1.0, 2 * ZETA * w, w * w]), DT,
                                       method="zoh")
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    y = signal.lfilter(np.ravel(num), den, u) + noise * rng.standard_normal(n)
    return Experiment(u, y, DT)


@pytest.mark.parametrize("fit", [
    lambda e: fit_armax(e, 8, 8, 8), lambda e: fit_armax(e, 12, 12, 12),
    lambda e: fit_oe(e, 6, 6), lambda e: fit_bj(e, 6, 2, 2, 6), lambda e: fit_arx(e, 10, 10)],
    ids=["armax8", "armax12", "oe6", "bj6", "arx10"])
def test_every_structure_over_fitted_keeps_only_the_true_mode_physical(fit):
    model = fit(_one_mode_data(seed=0))
    classified = classify_modes(model, (0.2, 4.0))
    assert len(classified) > 1  # over-fitted: there is something to classify away
    physical = [c.mode for c in classified if c.mode_class == "physical"]
    assert [m.kind for m in physical] == ["pole"]
    assert physical[0].frequency_hz == pytest.approx(F_MODE, rel=0.01)
    flagged = [c for c in classified if c.mode_class in ("cancelling", "spurious",
                                                         "non_minimum_phase")
               or (c.unresolved and c.mode.kind == "pole")]
    assert len(mode_warnings(classified)) == len(
        [c for c in flagged if not (c.mode_class == "cancelling" and c.mode.kind == "zero")])


def test_a_seeded_population_of_over_fitted_fits_has_no_false_physical_mode():
    """N = 40 OE(4, 4) fits (one extra pole pair and zero pair) of the one-mode plant, each
    on its own noise: every fit keeps the true pole physical and no other mode. Were the rate
    of a fit with a false (or missing) physical mode 7.2 % or more, 0 of 40 would happen with
    probability at most 0.928^40 = 0.05."""
    wrong = 0
    for seed in range(40):
        model = fit_oe(_one_mode_data(seed, n=1000), 4, 4)
        physical = physical_modes(model, (0.2, 4.0))
        right = (len(physical) == 1 and physical[0].kind == "pole"
                 and abs(physical[0].frequency_hz / F_MODE - 1) < 0.01)
        wrong += not right
    assert wrong == 0


def test_identify_on_a_second_order_system_flags_its_extra_pairs(tmp_path, capsys):
    """``satid identify`` (default orders, ARMAX(8)) on a true second-order system: the pole
    pairs beyond the one mode are classified away and warned about, not listed as modes."""
    data = _one_mode_data(seed=0)
    write_csv(data, tmp_path / "d.csv")
    code = identify_command.execute(_identify_args(tmp_path))
    assert code == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    classes = [(m["kind"], m["class"]) for m in summary["modes"]]
    assert len(classes) == 5 and classes.count(("pole", "physical")) == 1
    assert all(c in ("cancelling", "spurious") for _, c in classes if c != "physical")
    pole = next(m for m in summary["modes"] if m["class"] == "physical")
    assert pole["frequency_hz"] == pytest.approx(F_MODE, rel=0.01)
    assert sum(w.startswith(("cancelling pole/zero pair", "spurious"))
               for w in summary["warnings"]) >= 2
    printed = capsys.readouterr().out
    table = mode_table(summary["modes"])
    assert "\n".join(table) in printed
    physical_rows = table[1:table.index(
        "not physical (left out of synthesis, trades and truth scores):")]
    assert len(physical_rows) == 1 and physical_rows[0].startswith("pole       1.2000")


def _identify_args(tmp_path):
    parser = argparse.ArgumentParser()
    identify_command.add_arguments(parser)
    return parser.parse_args([str(tmp_path / "d.csv"), "--out", str(tmp_path / "run"),
                              "--no-report"])


def test_an_unresolved_mode_outside_the_band_is_out_of_band_not_spurious():
    """The default run's over-fitted 9.32 Hz pole, above the 5 Hz band and unresolved (3 sd_f
    above its half-power half-width): the band is not excited or validated there, so the
    mode is "out of band", but its reason and a warning say that it is unresolved (a spillover
    risk); the same pole with the band reaching it stays spurious, and a non-minimum-phase
    zero above the band keeps its own class."""
    dt = 0.05  # the campaign's 20 Hz: Nyquist 10 Hz
    root = _root(9.32, 0.02, dt)
    outside = complex(1.05 * np.exp(2j * np.pi * 7.5 * dt))
    base = ArmaxModel.from_polynomials(_quadratic(root),
                                       np.concatenate([[0.0], _quadratic(outside)]), [1.0],
                                       dt=dt)
    model = _with_covariance(base, np.diag([1e-3, 1e-3, 0.0, 0.0, 0.0]))
    pole = model.modes()[0]
    assert pole.kind == "pole" and 3 * pole.frequency_sd_hz >= pole.damping * 9.32
    classified = classify_modes(model, (0.05, 5.0))
    assert [(c.mode.kind, c.mode_class) for c in classified] == [
        ("pole", "out_of_band"), ("zero", "non_minimum_phase")]
    assert classified[0].reason.startswith("outside the band 0.05-5 Hz; unresolved: 3 sd_f ")
    assert classified[0].unresolved
    assert mode_warnings(classified) == [classified[0].warning(), classified[1].warning()]
    assert classified[0].warning().startswith("spillover risk: pole at 9.32 Hz (outside")
    resolved = classify_modes(_with_covariance(base, np.diag([1e-9, 1e-9, 0.0, 0.0, 0.0])),
                              (0.05, 5.0))[0]
    assert (resolved.mode_class, resolved.reason, resolved.warning()) == (
        "out_of_band", "outside the band 0.05-5 Hz", None)
    assert classify_modes(model, (0.05, 9.5))[0].mode_class == "spurious"
