"""The model class hierarchy: every structure against independent references.

References: numerical differentiation of the frequency response and spectrum (for the
delta-method Jacobians), scipy.signal filtering (for prediction and simulation),
python-control (for to_control), numpy.roots (for poles and zeros).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import signal

from identification import (
    ArmaxModel,
    ArxModel,
    BjModel,
    Experiment,
    OeModel,
    PolynomialModel,
    load_model,
)

DT = 0.1
R = 0.95 * np.exp(0.4j)
F_POLY = np.real(np.poly([R, np.conj(R)]))


def _models(covariance_scale: float = 0.0) -> list[PolynomialModel]:
    models = [
        ArmaxModel.from_polynomials([1.0, -0.7], [0.0, 0.4, 0.2], [1.0, 0.3], dt=DT),
        ArxModel.from_polynomials([1.0, -0.7], [0.0, 0.4, 0.2], dt=DT, integrator=True),
        OeModel.from_polynomials(b=[0.0, 0.4, 0.2], f=F_POLY, dt=DT),
        BjModel.from_polynomials(b=[0.0, 0.4, 0.2], c=[1.0, 0.3], d=[1.0, -0.8], f=F_POLY,
                                 dt=DT, integrator=True),
    ]
    out = []
    rng = np.random.default_rng(3)
    for m in models:
        d = m.parameters.size
        root = rng.standard_normal((d, d)) * covariance_scale
        out.append(type(m)(m.a, m.b, m.c, m.nk, DT, 0.5, root @ root.T, 0.5, 1000,
                           d=m.d, f=m.f, integrator=m.integrator))
    return out


@pytest.mark.parametrize("model", _models(0.01), ids=lambda m: m.STRUCTURE)
def test_frequency_response_jacobian_matches_numerical_derivative(model):
    """sigma_G from P equals J P J^T with J by central differences (1e-6 relative)."""
    f = np.array([0.05, 0.7, 2.0, 4.9])
    theta = model.parameters
    p = model.polynomials
    numeric = np.zeros((f.size, theta.size), dtype=complex)
    for i in range(theta.size):
        step = np.zeros(theta.size)
        step[i] = 1e-6
        hi = p.with_vector(theta + step)
        lo = p.with_vector(theta - step)
        numeric[:, i] = (_response(hi, f) - _response(lo, f)) / 2e-6
    parts = np.stack((numeric.real, numeric.imag), axis=1)
    cov = parts @ model.parameter_covariance @ parts.transpose(0, 2, 1)
    expected = np.sqrt(cov[:, 0, 0] + cov[:, 1, 1])
    G, sigma = model.frequency_response_uncertainty(f)
    np.testing.assert_allclose(G, _response(p, f), rtol=1e-12)
    np.testing.assert_allclose(sigma, expected, rtol=1e-5)


def _response(p, f):
    z = np.exp(2j * np.pi * f * DT)
    den = np.convolve(p.a, p.f)
    return np.polyval(p.b[::-1], 1 / z) / np.polyval(den[::-1], 1 / z)


@pytest.mark.parametrize("model", _models(0.01), ids=lambda m: m.STRUCTURE)
def test_disturbance_spectrum_and_its_sd_match_numerical_derivative(model):
    f = np.array([0.05, 0.7, 2.0, 4.9])
    p = model.polynomials
    theta = model.parameters

    def spectrum(q):
        z = np.exp(2j * np.pi * f * DT)
        den = np.convolve(q.a, q.noise_denominator)
        return 0.5 * np.abs(np.polyval(q.c[::-1], 1 / z) / np.polyval(den[::-1], 1 / z)) ** 2

    jac = np.zeros((f.size, theta.size))
    for i in range(theta.size):
        step = np.zeros(theta.size)
        step[i] = 1e-6
        jac[:, i] = (spectrum(p.with_vector(theta + step))
                     - spectrum(p.with_vector(theta - step))) / 2e-6
    phi, sd = model.disturbance_spectrum_uncertainty(f)
    expected = np.einsum("fi,ij,fj->f", jac, model.parameter_covariance, jac)
    expected += 2.0 * spectrum(p) ** 2 / model.n_samples
    np.testing.assert_allclose(phi, spectrum(p), rtol=1e-12)
    np.testing.assert_allclose(sd, np.sqrt(expected), rtol=1e-5)


def test_integrator_spectrum_is_infinite_at_zero_frequency():
    bj = _models()[3]
    assert math.isinf(bj.disturbance_spectrum([0.0])[0])
    assert np.isfinite(bj.disturbance_spectrum([0.1])[0])


@pytest.mark.parametrize("model", _models(), ids=lambda m: m.STRUCTURE)
def test_simulate_and_to_control_agree_with_scipy(model):
    u = np.random.default_rng(0).standard_normal(200)
    den = np.convolve(model.a, model.f)
    np.testing.assert_allclose(model.simulate(u), signal.lfilter(model.b, den, u), rtol=1e-12)
    plant, noise = model.to_control()
    f = np.array([0.3, 1.1])
    np.testing.assert_allclose(plant(np.exp(2j * np.pi * f * DT)),
                               model.frequency_response(f), rtol=1e-10)
    phi = model.noise_variance * np.abs(noise(np.exp(2j * np.pi * f * DT))) ** 2
    np.testing.assert_allclose(phi, model.disturbance_spectrum(f), rtol=1e-10)


@pytest.mark.parametrize("model", _models(), ids=lambda m: m.STRUCTURE)
def test_one_step_residuals_of_the_true_model_are_the_innovations(model):
    """Data simulated from the model (from rest) give back its innovations after start-up."""
    rng = np.random.default_rng(1)
    n = 3000
    u, e = rng.standard_normal(n), 0.1 * rng.standard_normal(n)
    noise_den = np.convolve(model.a, model.polynomials.noise_denominator)
    y = model.simulate(u) + signal.lfilter(model.c, noise_den, e)
    residuals = model.residuals(Experiment(u, y, DT))
    k0 = model.polynomials.start
    assert np.all(residuals[:k0] == 0.0)
    # The noise filter restarts at rest at k0, and the initial state of B/F is estimated
    # (it takes up a little of the noise): both transients decay with the roots of C and F.
    np.testing.assert_allclose(residuals[800:], e[800:], atol=1e-9)
    assert np.std(residuals[k0:]) < 1.01 * np.std(e)
    if not model.integrator:  # an integrated disturbance is predicted by its last level
        simulated = model.predict(Experiment(u, y, DT), None)
        big = model.predict(Experiment(u, y, DT), 10**6)
        np.testing.assert_allclose(big[800:], simulated[800:], atol=1e-6 * np.std(y))


def test_output_error_prediction_estimates_each_experiments_initial_state():
    """An OE record that starts mid-response (non-zero state) is predicted exactly."""
    model = _models()[2]
    u = np.random.default_rng(2).standard_normal(400)
    y = model.simulate(u)
    later = Experiment(u[150:], y[150:], DT)  # the filter's state at sample 150 is unknown
    np.testing.assert_allclose(model.predict(later, None), later.y, atol=1e-9)
    np.testing.assert_allclose(model.residuals(later), 0.0, atol=1e-9)


def test_poles_zeros_and_stability():
    m = BjModel.from_polynomials(b=[0.0, 1.0, -0.5], c=[1.0], d=[1.0, -1.2], f=F_POLY, dt=DT)
    np.testing.assert_allclose(np.sort_complex(m.poles()), np.sort_complex([R, np.conj(R)]))
    np.testing.assert_allclose(m.zeros(), [0.5])
    assert m.is_stable  # D's root outside the circle is the noise model, not the plant
    unstable = ArmaxModel.from_polynomials(np.poly([1.11, 0.5]), [0.0, 1.0], [1.0], dt=DT)
    assert not unstable.is_stable
    kinds = [(p.kind, round(p.z, 6)) for p in unstable.real_poles()]
    assert kinds == [("unstable", 1.11), ("real", 0.5)]
    assert unstable.real_poles()[0].time_constant_s < 0


def test_unstable_only_when_significantly_outside_the_circle():
    """A pole at 1.001 with sd 0.01 is an integrator (marginal), not an unstable model."""
    a = np.poly([1.001])
    cov = np.diag([1e-4, 0.0])
    m = ArmaxModel(a, np.array([0.0, 1.0]), np.ones(1), 1, DT, 1.0, cov, 1.0, 100)
    assert m.is_stable and m.real_poles()[0].kind == "integrator"
    sharp = ArmaxModel(a, np.array([0.0, 1.0]), np.ones(1), 1, DT, 1.0, cov * 1e-6, 1.0, 100)
    assert not sharp.is_stable and sharp.real_poles()[0].kind == "unstable"


@pytest.mark.parametrize("model", _models(0.01), ids=lambda m: m.STRUCTURE)
def test_json_round_trip_and_load_model(model, tmp_path):
    path = tmp_path / "model.json"
    model.save(path)
    back = load_model(path)
    assert type(back) is type(model)
    for name in ("a", "b", "c", "d", "f", "parameter_covariance"):
        assert np.array_equal(getattr(back, name), getattr(model, name))
    assert back.integrator == model.integrator
    assert type(model).load(path).nk == model.nk
    if not isinstance(model, ArmaxModel):
        with pytest.raises(ValueError, match="does not hold an ArmaxModel"):
            ArmaxModel.load(path)


def test_iteration_files_and_old_model_files_load(tmp_path):
    model = _models(0.01)[0]
    record = json.loads(model.to_json())
    for name in ("d", "f", "integrator", "structure"):  # a file written before BJ/OE existed
        record.pop(name)
    (tmp_path / "02.json").write_text(json.dumps({"index": 2, "model": record}))
    back = ArmaxModel.load(tmp_path / "02.json")
    assert np.array_equal(back.c, model.c) and back.d.tolist() == [1.0]
    assert isinstance(load_model(tmp_path / "02.json"), ArmaxModel)
    (tmp_path / "bad.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match=r"bad\.json"):
        load_model(tmp_path / "bad.json")


def test_structures_refuse_polynomials_they_do_not_have():
    with pytest.raises(ValueError, match="f must be \\[1\\] in a ARMAX model"):
        ArmaxModel.from_polynomials([1.0], [0.0, 1.0], [1.0], dt=DT, f=[1.0, 0.5])
    with pytest.raises(ValueError, match="integrator: a OE model has no noise model"):
        OeModel.from_polynomials(b=[0.0, 1.0], f=[1.0, 0.5], dt=DT, integrator=True)
    with pytest.raises(ValueError, match="a must be \\[1\\] in a BJ model"):
        BjModel.from_polynomials(a=[1.0, 0.5], b=[0.0, 1.0], dt=DT)


def test_present_names_the_structure_and_its_polynomials():
    text = _models()[3].present()
    assert text.startswith("Discrete-time BJ model: y(t) = B(z)/F(z) u(t) + "
                           "C(z)/(D(z) (1 - z^-1)) e(t)")
    assert "  F(z) = " in text and "  A(z)" not in text
    assert "orders nb=2 nc=1 nd=1 nf=2 nk=1" in text


def test_a_diverging_plant_gives_non_finite_errors_not_an_exception():
    """A search trial with F's root far outside the circle must be rejectable, not raise."""
    from identification.predictor import condition

    p = OeModel.from_polynomials(b=[0.0, 1.0], f=[1.0, -3.0], dt=DT).polynomials
    u = np.random.default_rng(0).standard_normal(2000)
    with np.errstate(over="ignore", invalid="ignore"):
        errors = condition(p, u, u).e
    assert not np.all(np.isfinite(errors))


@pytest.mark.parametrize("radius", [0.9, 0.999])
def test_initial_state_cut_to_its_decay_equals_the_full_length_least_squares(radius):
    """The initial state, estimated on the first samples only, is the full-record one."""
    from identification.predictor import condition

    pole = radius * np.exp(0.3j)
    f = np.real(np.poly([pole, np.conj(pole), 0.5]))
    p = BjModel.from_polynomials(b=[0.0, 0.4, 0.2, -0.1], c=[1.0, -0.97], d=[1.0, -0.6],
                                 f=f, dt=DT).polynomials
    rng = np.random.default_rng(5)
    n = 6000
    u = rng.standard_normal(n + 300)
    y = signal.lfilter(p.b, f, u) + signal.lfilter(p.c, p.d, 0.1 * rng.standard_normal(n + 300))
    u, y = u[300:], y[300:]  # the plant's state at the record's start is unknown
    k0, states = p.start, p.transient_states
    # Independent reference: every shifted free response of 1/F over the whole record,
    # through D (from the record's start) and 1/C (from rest at k0), and one least-squares
    # fit on all errors.

    def through_noise_filter(w: np.ndarray) -> np.ndarray:
        v = signal.lfilter(p.d, [1.0], w)
        v[:k0] = 0.0
        return signal.lfilter([1.0], p.c, v)

    e_zero_state = through_noise_filter(y - signal.lfilter(p.b, f, u))
    free = signal.lfilter([1.0], f, np.r_[1.0, np.zeros(n - 1)])
    basis = np.array([through_noise_filter(np.r_[np.zeros(j), free[: n - j]])
                      for j in range(states)])
    state = np.linalg.lstsq(basis[:, k0:].T, e_zero_state[k0:], rcond=None)[0]
    expected = e_zero_state - state @ basis
    seen = condition(p, y, u)
    if radius < 0.99:  # the fast decay is cut short
        assert seen.basis.shape[0] < (n - k0) / 2
    np.testing.assert_allclose(seen.e, expected, atol=1e-10 * np.abs(expected).max())


def test_experiments_of_one_length_share_one_initial_state_solve(monkeypatch):
    """The transient basis and its SVD depend on the polynomials and the length only: a
    criterion's experiments of one length solve them once, with the same errors."""
    from identification.predictor import condition

    pole = 0.95 * np.exp(0.4j)
    p = BjModel.from_polynomials(b=[0.0, 0.4, 0.2], c=[1.0, -0.81], d=[1.0, -0.55],
                                 f=np.real(np.poly([pole, np.conj(pole)])), dt=DT).polynomials
    rng = np.random.default_rng(11)
    records = [(rng.standard_normal(1500), rng.standard_normal(1500)) for _ in range(3)]
    alone = [condition(p, y, u) for u, y in records]  # the first solves, the others reuse
    solves = []
    original = np.linalg.svd

    def counted(*args, **kwargs):
        solves.append(args[0].shape)
        return original(*args, **kwargs)

    monkeypatch.setattr(np.linalg, "svd", counted)
    together = [condition(p, y, u) for u, y in records]
    assert solves == []
    for one, other in zip(alone, together, strict=True):
        assert np.array_equal(one.e, other.e) and np.array_equal(one.basis, other.basis)
    with pytest.raises(ValueError, match="read-only"):
        together[0].basis[0, 0] = 0.0
