"""The truth an identified model is scored against: the plant's linear model seen through the gyro.

The campaign's data pair the commanded torque ``u[k]``, held over ``[k T, (k+1) T)``, with the
gyro sample ``y[k]`` that the flight software reads at ``t = k T``, just before it commands
``u[k]``: the delta angle accumulated over ``[(k-1) T, k T]``.  So the input delay is one sample
(``nk = 1``), and the exact discrete-time response from ``u`` to ``y`` is

    G(z) = z^-1 sum_j w[j] R_(-j mod D)(z) z^(1 + floor(-j / D)),

where ``w`` are the gyro's weights from 2 kHz sensed rate to one delta angle
(:func:`gyro.delta_angle_weights`), ``D`` internal samples make one control period, and
``R_i(z) = C (Phi_i (zI - Phi)^-1 Gamma + Gamma_i)`` is the rate ``i`` internal samples into a
control period for the input ``u[k] = z^k`` (``Phi_i, Gamma_i`` the zero-order-hold transition
over ``i`` internal samples, ``Phi, Gamma`` over a whole period).  No aliasing approximation is
made: the plant is solved exactly between the gyro's internal samples.
"""

from __future__ import annotations

import control
import numpy as np
from scipy import linalg

from gyro.config import INTERNAL_RATE, GyroConfig
from gyro.response import delta_angle_weights

__all__ = ["sampled_output", "sampled_response"]


def sampled_response(plant: control.StateSpace, gyro: GyroConfig, period: float,
                     f_hz: np.ndarray) -> np.ndarray:
    """Exact response from held torque ``u[k]`` to the gyro sample ``y[k]`` read at ``k T``.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous-time single-input model from torque [N m] to body rate [rad/s].
    gyro : GyroConfig
        The gyro (its filter and output rate; noise and error terms do not enter).
    period : float
        Control period ``T`` [s]; a whole number of 2 kHz internal samples.
    f_hz : array_like
        Frequencies [Hz], 0 < f < 1 / (2 T).

    Returns
    -------
    ndarray of complex
        ``G`` [rad per N m] at ``f_hz``.

    Examples
    --------
    A rigid body of inertia 2 kg m^2 read by an unfiltered gyro: the held torque integrated
    twice over a period is the trapezoidal (Tustin) integrator, delayed by one period (the
    gyro sums 2 kHz rate samples rather than integrating, which shifts the phase by h/2 more).

    >>> body = control.ss([[0.0]], [[0.5]], [[1.0]], [[0.0]])
    >>> g = sampled_response(body, GyroConfig(output_rate=20.0, filter="moving_average",
    ...                      filter_taps=0), 0.05, [0.01])
    >>> x = np.pi * 0.01 * 0.05
    >>> expected = 0.05 * 0.5 / (2j * np.pi * 0.01) * np.exp(-2j * x) * x / np.tan(x)
    >>> bool(abs(g[0] / expected - 1) < 2e-5)
    True
    """
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    steps = round(period * INTERNAL_RATE)
    if steps < 1 or abs(steps - period * INTERNAL_RATE) > 1e-9 * steps:
        raise ValueError(f"period must be a whole number of 1/{INTERNAL_RATE:g} s, got {period}")
    if np.any(f <= 0) or np.any(f >= 0.5 / period):
        raise ValueError(f"f_hz must lie in (0, {0.5 / period:g}) Hz")
    A, B, C = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C))
    order = A.shape[0]
    phis, gammas = _hold_transitions(A, B, steps)
    phi, gamma = phis[steps], gammas[steps]
    weights = delta_angle_weights(gyro)
    lags = np.arange(len(weights))
    within = (-lags) % steps
    shift = 1 + np.floor_divide(-lags, steps)
    z = np.exp(2j * np.pi * f * period)
    response = np.empty(f.size, dtype=complex)
    for index, zk in enumerate(z):
        state = np.linalg.solve(zk * np.eye(order) - phi, gamma)[:, 0]
        rates = C[0] @ (phis @ state + gammas[:, :, 0]).T
        response[index] = np.sum(weights * rates[within] * zk ** shift.astype(float)) / zk
    return response


def sampled_output(plant: control.StateSpace, gyro: GyroConfig, period: float,
                   u: np.ndarray) -> np.ndarray:
    """Noise-free gyro samples ``y[k]`` for the held torque ``u`` from rest: the time-domain twin
    of :func:`sampled_response`.

    With ``x_k`` the state at ``k T``, ``x_(k+1) = Phi x_k + Gamma u[k]`` and the rate ``i``
    internal samples into period ``k`` is ``C (Phi_i x_k + Gamma_i u[k])``; the gyro weight
    ``w[j]`` takes the internal sample ``j`` before ``k T``, which lies ``s = floor(-j / D)``
    periods back, so ``y[k] = sum_s (L_s x_(k+s) + m_s u[k+s])`` with the weights gathered per
    ``s``.  The gyro's noise and error terms do not enter.

    Parameters
    ----------
    plant, gyro, period
        As for :func:`sampled_response`.
    u : array_like, shape (N,)
        Torque [N m] held over ``[k T, (k+1) T)``.

    Returns
    -------
    ndarray, shape (N,)
        Delta angles [rad].

    Examples
    --------
    A steady sinusoid comes out scaled by :func:`sampled_response`:

    >>> body = control.ss([[0.0, 1.0], [-4.0, -0.4]], [[0.0], [1.0]], [[0.0, 1.0]], [[0.0]])
    >>> gyro = GyroConfig(output_rate=20.0, filter="moving_average", filter_taps=16)
    >>> k = np.arange(4000)
    >>> y = sampled_output(body, gyro, 0.05, np.cos(2 * np.pi * 0.5 * 0.05 * k))
    >>> g = sampled_response(body, gyro, 0.05, [0.5])[0]
    >>> tail = k[2000:]
    >>> expected = np.real(g * np.exp(2j * np.pi * 0.5 * 0.05 * tail))
    >>> bool(np.max(np.abs(y[2000:] - expected)) < 1e-8 * abs(g))  # the transient: e^-20
    True
    """
    u = np.asarray(u, dtype=float)
    steps = round(period * INTERNAL_RATE)
    A, B, C = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C))
    phis, gammas = _hold_transitions(A, B, steps)
    phi, gamma = phis[steps], gammas[steps][:, 0]
    states = np.zeros((u.size, A.shape[0]))
    for k in range(u.size - 1):
        states[k + 1] = phi @ states[k] + gamma * u[k]
    weights = delta_angle_weights(gyro)
    lags = np.arange(len(weights))
    within = (-lags) % steps
    back = np.floor_divide(-lags, steps)
    y = np.zeros(u.size)
    for shift in np.unique(back):
        chosen = back == shift
        gain = weights[chosen] @ np.einsum("m,jmn->jn", C[0], phis[within[chosen]])
        feed = weights[chosen] @ (gammas[within[chosen], :, 0] @ C[0])
        delay = -int(shift)
        y[delay:] += states[: u.size - delay] @ gain + feed * u[: u.size - delay]
    return y


def _hold_transitions(A: np.ndarray, B: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """``Phi_i = e^(A i h)`` and ``Gamma_i = int_0^(i h) e^(A s) ds B`` for i = 0..steps."""
    order = A.shape[0]
    augmented = np.zeros((order + 1, order + 1))
    augmented[:order, :order] = A
    augmented[:order, order:] = B
    one_step = linalg.expm(augmented / INTERNAL_RATE)
    powers = np.empty((steps + 1, order + 1, order + 1))
    powers[0] = np.eye(order + 1)
    for i in range(1, steps + 1):
        powers[i] = powers[i - 1] @ one_step
    return powers[:, :order, :order], powers[:, :order, order:]
