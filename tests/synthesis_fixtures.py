"""The plants and models the synthesis tests share: an exact one-mode spacecraft model and
ARMAX fits to it (one with a real covariance, one over-fitted with a spurious pole).

The plant is a rigid body with one collocated flexible mode, discretised exactly (ZOH) by
python-control: independent of the Exudyn model and of the identification code.
"""

from __future__ import annotations

import functools

import control
import numpy as np
from scipy.signal import lfilter

from identification import Experiment, fit_armax

__all__ = ["DT", "exact_plant", "identified_model", "over_fitted_model"]

DT = 0.05
"""Control period of every model here [s]."""


def exact_plant(inertia=0.57, f_zero=0.8, f_pole=1.44, zeta=0.015):
    """Exact ZOH delta-angle model (b, a in powers of z^-1, nk = 1) of a rigid body with one
    collocated flexible mode: torque -> angle sampled, differenced, one period of delay."""
    wz, wp = 2 * np.pi * f_zero, 2 * np.pi * f_pole
    num = np.array([1.0, 2 * zeta * wz, wz**2]) * (wp / wz) ** 2 / inertia
    den = np.polymul([1.0, 0.0, 0.0], [1.0, 2 * zeta * wp, wp**2])  # torque -> angle
    angle = control.sample_system(control.tf(num, den), DT, method="zoh")
    b, _rb = np.polydiv(np.ravel(angle.num[0][0]), [1.0])
    a, ra = np.polydiv(np.ravel(angle.den[0][0]), [1.0, -1.0])  # G = P (1 - z^-1)
    assert np.allclose(ra, 0, atol=1e-12)
    b = np.concatenate([np.zeros(a.size - b.size), b]) / a[0]
    return np.concatenate([[0.0], b]), a / a[0]


@functools.lru_cache(maxsize=4)
def identified_model(noise=2e-6, seconds=600.0, seed=7):
    """ARMAX (na = 3, nb = 4, nc = 1) fitted to white torque (1.5 mN m RMS) through the exact
    plant, with white delta-angle noise of ``noise`` rad: a real parameter covariance."""
    b, a = exact_plant()
    rng = np.random.default_rng(seed)
    u = 0.0015 * rng.standard_normal(round(seconds / DT))
    y = lfilter(b, a, u) + noise * rng.standard_normal(u.size)
    return fit_armax(Experiment(u, y, DT), 3, 4, 1, nk=1)


def over_fitted_model():
    """ARMAX(8, 8, 8) on 300 s of the one-mode plant (seed 2): its least damped pole below
    0.9 Nyquist is an 8.2 Hz pair (damping 0.0013) the band 0.05-5 Hz never validated."""
    b, a = exact_plant()
    rng = np.random.default_rng(2)
    u = 0.0015 * rng.standard_normal(round(300.0 / DT))
    y = lfilter(b, a, u) + 2e-6 * rng.standard_normal(u.size)
    return fit_armax(Experiment(u, y, DT), 8, 8, 8)
