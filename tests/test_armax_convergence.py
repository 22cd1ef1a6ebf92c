"""The Levenberg-Marquardt search reaches the optimum on lightly damped, high-order plants."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as sg
from scipy.optimize import least_squares

from identification import ArmaxModel, Experiment, fit_armax
from identification.armax import _errors, differenced
from identification.pem import MAX_ROOT_RADIUS
from identification.structures import model_notes, model_warnings


def _lightly_damped_data() -> list[Experiment]:
    poles = [0.99 * np.exp(1j * w) for w in (0.05, 0.25, 0.26, 1.2)]
    a = np.real(np.poly(poles + [np.conj(p) for p in poles]))
    zeros = [0.995 * np.exp(1j * w) for w in (0.2, 0.9, 1.6)]
    b = np.concatenate(([0.0], np.real(np.poly(zeros + [np.conj(z) for z in zeros] + [-0.5]))))
    c = np.real(np.poly([0.9, 0.5 * np.exp(1j), 0.5 * np.exp(-1j)]))
    rng = np.random.default_rng(0)
    u = rng.standard_normal(6000)
    y = sg.lfilter(b * 1e-3, a, u) + sg.lfilter(c, a, 1e-3 * rng.standard_normal(6000))
    return [Experiment(u[:3000], y[:3000], 0.05), Experiment(u[3000:], y[3000:], 0.05)]


def test_fit_converges_to_the_least_squares_optimum_of_a_second_solver():
    """Reference: scipy's MINPACK Levenberg-Marquardt on the same prediction errors."""
    data = _lightly_damped_data()
    model = fit_armax(data, 8, 8, 3, max_iterations=100)
    assert model.converged and model.termination != "max_iterations"
    assert model.iterations < 60
    start = fit_armax(data, 8, 8, 3, max_iterations=0).parameters
    reference = least_squares(lambda t: np.concatenate(_errors(data, (8, 8, 3, 1), t)), start,
                              method="lm", x_scale="jac")
    ours = sum(float(e @ e) for e in _errors(data, (8, 8, 3, 1), model.parameters))
    assert ours == pytest.approx(2.0 * reference.cost, rel=1e-6)


def _over_differenced(seed: int) -> Experiment:
    """A plant with white output noise fitted with an integrator: C's true root is at z = 1."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(4000)
    y = sg.lfilter([0.0, 0.5, 0.2], [1.0, -1.5, 0.7], u) + 0.1 * rng.standard_normal(4000)
    return Experiment(u, y, 0.1)


def test_a_noise_zero_near_the_unit_circle_no_longer_stalls():
    """Seed 0 crept 72 iterations along the limit (reflection bouncing) to a cost 6 % above
    the optimum; now it converges, at least as low as MINPACK from the same start."""
    data = differenced(_over_differenced(0))
    model = fit_armax(data, 2, 2, 1)
    assert model.converged and model.iterations <= 30, (model.termination, model.iterations)
    start = fit_armax(data, 2, 2, 1, max_iterations=0).parameters
    reference = least_squares(lambda t: np.concatenate(_errors([data], (2, 2, 1, 1), t)), start,
                              method="lm", x_scale="jac")
    ours = sum(float(e @ e) for e in _errors([data], (2, 2, 1, 1), model.parameters))
    assert ours <= 2.0 * reference.cost * (1 + 1e-6)  # as the MINPACK test above


def test_a_noise_zero_on_the_unit_circle_converges_to_the_constrained_optimum():
    """C's root held at the search's limit: converged, said, and at the boundary optimum.

    Seed 8 stopped at max_iterations before the fix. Reference: C fixed at its limit, A and
    B then solve a linear least-squares problem (the prediction errors are affine in them).
    """
    data = _over_differenced(8)
    model = fit_armax(data, 2, 2, 1, integrator=True)
    assert model.converged and model.iterations <= 30, (model.termination, model.iterations)
    assert np.abs(np.roots(model.c)).max() > MAX_ROOT_RADIUS - 1e-9
    assert any("C has a zero on the unit circle (z = 1" in w for w in model_notes(model))
    assert model_warnings(model) == []
    record = differenced(data)

    def errors(ab: np.ndarray) -> np.ndarray:
        m = ArmaxModel.from_polynomials(np.r_[1.0, ab[:2]], np.r_[0.0, ab[2:]], model.c, 0.1)
        return m.residuals(record)

    origin = errors(np.zeros(4))
    jacobian = np.column_stack([errors(column) - origin for column in np.eye(4)])
    best = np.linalg.lstsq(jacobian, -origin, rcond=None)[0]
    reference = errors(best)
    ours = errors(model.parameters[:4])
    assert ours @ ours == pytest.approx(reference @ reference, rel=1e-9)
    np.testing.assert_allclose(model.parameters[:4], best, atol=1e-5)
