"""A linear flexible plant and campaign settings shared by the campaign-loop tests.

A hub with one flexible mode (zero at 0.8 Hz, pole at 1.2 Hz, 2 % damping) read as a delta
angle, its ZOH-exact discrete model, and the short campaign settings the tests start from.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from identification import Certification, Experiment, robust_index_curve
from identification.excitation import Excitation
from identification.settings import CampaignSettings

__all__ = ["DT", "F_POLE", "F_ZERO", "INERTIA", "ZETA", "LinearPlant", "band_certifier",
           "campaign_settings", "continuous_plant", "discrete_plant"]

DT = 0.05
F_ZERO, F_POLE = 0.8, 1.2
ZETA = 0.02
INERTIA = 1.5


def continuous_plant() -> signal.TransferFunction:
    wz, wp = 2 * np.pi * F_ZERO, 2 * np.pi * F_POLE
    numerator = np.array([1.0, 2 * ZETA * wz, wz**2]) * (wp / wz) ** 2 / INERTIA
    denominator = np.polymul([1.0, 0.0], [1.0, 2 * ZETA * wp, wp**2])
    return signal.TransferFunction(numerator, denominator)


def discrete_plant() -> tuple[np.ndarray, np.ndarray]:
    num, den, _ = signal.cont2discrete((continuous_plant().num, continuous_plant().den), DT,
                                       method="zoh")
    return np.ravel(num), np.ravel(den)


class LinearPlant:
    """Experimenter: ZOH-exact plant from torque to rate x DT (a delta angle), plus white noise."""

    def __init__(self, seed: int, noise: float = 1e-5):
        self.seed = seed
        self.noise = noise
        self.calls = 0

    def run(self, excitation: Excitation) -> Experiment:
        self.calls += 1
        b, a = discrete_plant()
        rng = np.random.default_rng([self.seed, excitation.metadata["iteration"]])
        rate = signal.lfilter(b, a, excitation.u)
        noise = rng.standard_normal(len(excitation))
        return Experiment(excitation.u, rate * DT + self.noise * noise, DT,
                          name=excitation.kind)


def campaign_settings(**changes) -> CampaignSettings:
    """Short campaign settings for the plant (three experiments of 60-90 s), with ``changes``."""
    values = dict(na=4, nb=4, nc=4, band_hz=(0.2, 3.0), white_noise_duration=60.0,
                  chirp_duration=90.0, experiment_duration=60.0, max_iterations=4,
                  torque_limit=0.007, momentum_capacity=0.05, seed=3, dt=DT)
    values.update(changes)
    return CampaignSettings(**values)


def band_certifier(band_hz=(0.2, 3.0), level=3.0):
    """A certifier independent of ``acs``: certified when the robust index stays below 1 for
    a flat target ``level`` in ``band_hz``; its ``calls`` list the models it was given."""
    calls = []

    def certify(model):
        calls.append(model)
        f = np.geomspace(band_hz[0] / 2, band_hz[1], 120)
        t = np.where((f >= band_hz[0]) & (f <= band_hz[1]), level, 0.0)
        index = robust_index_curve(model, f, t)
        ok = bool(index.max() < 1.0)
        return Certification(ok, f, t, index, () if ok else (f"index {index.max():.3g} >= 1",))

    certify.calls = calls
    return certify
