"""The information an experiment adds to an ARMAX model, and the uncertainty it predicts.

First-order (asymptotic) theory of the prediction-error method (Ljung, *System
Identification*, ch. 9): for the ARMAX model ``y = G u + H e`` with ``G = B/A``, ``H = C/A``
and innovations of variance ``lambda``, the inverse parameter covariance after ``N`` samples
is the information ``I = (1/lambda) sum_t psi(t) psi(t)^T`` with the predictor gradient

    psi(t) = H^-1 (dG/dtheta) u(t) + H^-1 (dH/dtheta) e(t).

Its input part is a filter of the input (:func:`input_information`: ``-B/(A C) u`` shifted for
each ``a_i``, ``u/C`` shifted for each ``b_j``), so it is *affine in the input spectrum*: a
sinusoid that carries the energy ``E`` [unit^2 s] at frequency ``w`` adds
``E / (lambda dt) Re[F_u(w) F_u(w)^H]`` with ``F_u = H^-1 dG/dtheta``
(:func:`spectral_information`).  The noise part grows with the record length only; it is
estimated per sample from the experiments already run (:func:`noise_information_rate`), which
also holds for models whose A has a root at or near 1 (the rigid-body integrator), where the
stationary formula breaks down.

After a new experiment the parameter covariance is predicted as
``P_new = (P_now^-1 + I_new)^-1`` and the frequency response variance as
``sigma_G^2(w) = g(w)^H P_new g(w)`` with ``g = dG/dtheta``, the quantity
:meth:`~identification.model.ArmaxModel.frequency_response_uncertainty` reports
(:func:`predicted_uncertainty`).

:mod:`identification.input_design` designs the least-costly experiment from these.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from identification.data import Experiment
from identification.model import ArmaxModel
from identification.predictor import gradient_rows

__all__ = [
    "input_information",
    "noise_information_rate",
    "predicted_uncertainty",
    "response_jacobian",
    "spectral_information",
]


def input_information(model: ArmaxModel, u: np.ndarray) -> np.ndarray:
    """Information ``(1/lambda) sum_t psi_u psi_u^T`` a held input sequence adds, (d, d).

    ``psi_u`` is the input part of the predictor gradient at the model's parameters:
    ``-B/(A C) u(t - i)`` for ``a_i``, ``u(t - nk - j) / C`` for ``b_j``, zero for ``c_i``,
    i.e. the gradient :func:`~identification.armax.fit_armax` uses, evaluated on the
    noise-free output ``B/A u`` (each record conditioned on its first samples likewise).

    Examples
    --------
    For ``y = b u + e`` the information on ``b`` is ``sum u^2 / lambda``:

    >>> m = ArmaxModel.from_polynomials([1.0], [0.0, 2.0], [1.0], dt=1.0, noise_variance=0.5)
    >>> float(input_information(m, np.ones(11))[0, 0])
    20.0
    """
    u = np.asarray(u, dtype=float)
    if model.integrator:  # the predictor of an ARIMAX model works on differenced data
        u = np.diff(u, prepend=0.0)
    orders = (model.na, model.nb, model.nc, model.nk)
    rows = gradient_rows(model.simulate(u), u, np.zeros(u.size), model.c, orders)
    return rows @ rows.T / model.noise_variance


def noise_information_rate(model: ArmaxModel, experiments: Sequence[Experiment]) -> np.ndarray:
    """Information per sample the innovations carry, estimated from the data so far, (d, d).

    ``P^-1`` minus the input information of every experiment, divided by the number of
    prediction errors, projected onto the positive semidefinite matrices.

    Examples
    --------
    A pure ARMA record (zero input) carries only noise information:

    >>> from identification.armax import fit_armax
    >>> rng = np.random.default_rng(0)
    >>> from scipy import signal
    >>> y = signal.lfilter([1.0], [1.0, -0.5], rng.standard_normal(4000))
    >>> u = np.zeros(4000); u[::50] = 1.0
    >>> m = fit_armax(Experiment(u, y + signal.lfilter([0, 1e-3], [1, -0.5], u), 1.0), 1, 1, 0)
    >>> rate = noise_information_rate(m, [Experiment(u, y, 1.0)])
    >>> round(float(rate[0, 0]), 1)  # E[y^2] / lambda = 1 / (1 - 0.25)
    1.3
    """
    info = np.linalg.inv(model.parameter_covariance)
    for experiment in experiments:
        info = info - input_information(model, experiment.u)
    values, vectors = np.linalg.eigh(0.5 * (info + info.T))
    return (vectors * np.clip(values, 0.0, None)) @ vectors.T / model.n_samples


def spectral_information(model: ArmaxModel, f_hz: np.ndarray) -> np.ndarray:
    """Complex ``F_u = H^-1 dG/dtheta / sqrt(lambda dt)`` on ``f_hz``, shape (F, d).

    A sinusoid carrying the energy ``E`` [unit^2 s] at ``f`` adds the information
    ``E Re[F_u F_u^H]``.

    Examples
    --------
    For ``y = b u + e`` a sinusoid of amplitude 1 over 100 s at dt = 1 (E = 50) adds
    ``sum u^2 / lambda = 50 / lambda``:

    >>> m = ArmaxModel.from_polynomials([1.0], [0.0, 2.0], [1.0], dt=1.0, noise_variance=0.5)
    >>> F = spectral_information(m, np.array([0.1]))
    >>> round(float(50.0 * (F[0] @ F[0].conj()).real), 9)
    100.0
    """
    f = np.asarray(f_hz, dtype=float)
    _, jac = response_jacobian(model, f)
    zinv = _delays(model, f)
    ratio = (zinv[:, : model.a.size] @ model.a) / (zinv[:, : model.c.size] @ model.c)
    if model.integrator:
        ratio = ratio * (1.0 - zinv[:, 1])
    return ratio[:, None] * jac / math.sqrt(model.noise_variance * model.dt)


def predicted_uncertainty(model: ArmaxModel, added: np.ndarray, f_hz: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Return ``|G|`` and the predicted ``sigma_G`` after adding the information ``added``.

    ``sigma_G^2 = g^H (P^-1 + added)^-1 g`` with ``g = dG/dtheta``; with ``added = 0`` this is
    the model's own :meth:`~ArmaxModel.frequency_response_uncertainty`.

    Examples
    --------
    >>> m = ArmaxModel(np.array([1.0]), np.array([0.0, 2.0]), np.array([1.0]), 1, 1.0, 1.0,
    ...                np.array([[0.04]]), 1.0, 100)
    >>> gain, sigma = predicted_uncertainty(m, np.array([[75.0]]), np.array([0.1]))
    >>> round(float(gain[0]), 9), round(float(sigma[0]), 9)  # 1 / (25 + 75) = 0.01
    (2.0, 0.1)
    """
    f = np.asarray(f_hz, dtype=float)
    G, jac = response_jacobian(model, f)
    info = np.linalg.inv(model.parameter_covariance) + added
    solved = np.linalg.solve(info, jac.T)
    variance = np.einsum("fd,df->f", jac.conj(), solved).real
    return np.abs(G), np.sqrt(np.clip(variance, 0.0, None))


def _delays(model: ArmaxModel, f: np.ndarray) -> np.ndarray:
    """``z^-i`` on the unit circle at ``f`` [Hz] for every power the model's polynomials hold."""
    count = max(model.a.size, model.b.size, model.c.size, 2)
    return np.exp(-2j * np.pi * np.outer(f * model.dt, np.arange(count)))


def response_jacobian(model: ArmaxModel, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``G = B/A`` on ``f`` and ``dG/dtheta`` (F, d) in the order a, b, c (c columns zero).

    Examples
    --------
    ``G = b_0 z^-1 / (1 + a_1 z^-1)`` at 0 Hz is ``b_0 / (1 + a_1)``; its derivatives are
    ``-G / (1 + a_1)`` and ``1 / (1 + a_1)``:

    >>> m = ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], [1.0], dt=0.1)
    >>> G, jac = response_jacobian(m, np.array([0.0]))
    >>> G.real.tolist(), jac.real.round(6).tolist()
    ([2.0], [[-4.0, 2.0]])
    """
    zinv = _delays(model, f)
    A = zinv[:, : model.a.size] @ model.a
    G = (zinv[:, : model.b.size] @ model.b) / A
    na, nb, nk = model.na, model.nb, model.nk
    jac = np.zeros((f.size, na + nb + model.nc), dtype=complex)
    jac[:, :na] = -(G / A)[:, None] * zinv[:, 1 : na + 1]
    jac[:, na : na + nb] = zinv[:, nk : nk + nb] / A[:, None]
    return G, jac
