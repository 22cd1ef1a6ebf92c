"""Box-Jenkins from two starts: the better of the Steiglitz-McBride start and an OE fit's plant.

The plant is the roll response of a hub with two wings 10 % apart (population A, draw 11 of
the generalization benchmark): poles at 0.528 and 1.031 Hz, zeros at 0.496 and 0.548 Hz and
the rigid-body integrator, sampled at 20 Hz with a zero-order hold, white input, MA(1)
output noise.  BJ(nb = 4, nc = nd = 2, nf = 5) from the first start alone loses the 1.03 Hz
resonance on 2 of the seeds 0-9 (0 and 5: a third more cost, no mode below 1.3 Hz); with the
second start every seed keeps it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from identification import Experiment, fit_bj, fit_oe

DT = 0.05


def _quadratic(f_hz: float, zeta: float) -> list[float]:
    w = 2 * math.pi * f_hz
    return [1.0, 2 * zeta * w, w * w]


def _record(seed: int, n: int = 8000, noise: float = 0.02) -> Experiment:
    numerator = np.polymul(_quadratic(0.4957, 0.037), _quadratic(0.5482, 0.0212))
    denominator = np.polymul(np.polymul(_quadratic(0.5279, 0.0315), _quadratic(1.0309, 0.0552)),
                             [1.0, 0.0])
    gain = np.polyval(denominator[:-1], 0.0) / np.polyval(numerator, 0.0)
    b, a, _ = signal.cont2discrete((gain * numerator, denominator), DT, method="zoh")
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    e = rng.standard_normal(n + 1)
    y = signal.lfilter(np.ravel(b), a, u) * DT + noise * (e[1:] + 0.6 * e[:-1])
    return Experiment(u, y, DT)


@pytest.mark.parametrize("seed", range(10))
def test_bj_keeps_the_resonance_the_first_start_loses(seed):
    data = _record(seed)
    model = fit_bj(data, 4, 2, 2, 5)
    poles = [m for m in model.modes() if m.kind == "pole"]
    assert any(abs(m.frequency_hz / 1.0309 - 1.0) < 0.01 for m in poles)
    assert model.converged


def test_a_fit_from_a_given_plant_starts_there():
    """initial= starts the search at that plant: from the OE fit's plant the search ends
    near it (the cluster kept), and a zero-iteration fit returns the start's plant itself."""
    data = _record(0)
    oe = fit_oe(data, 4, 5)
    held = fit_bj(data, 4, 2, 2, 5, initial=oe, max_iterations=0)
    assert np.allclose(held.f, oe.f) and np.allclose(held.b, oe.b)
    moved = fit_bj(data, 4, 2, 2, 5, initial=oe)
    assert moved.loss <= held.loss


def test_initial_must_match_the_plant_orders():
    data = _record(0, n=2000)
    with pytest.raises(ValueError, match="initial has orders"):
        fit_bj(data, 4, 2, 2, 5, initial=fit_oe(data, 3, 5))
    with pytest.raises(ValueError, match="initial must be an OeModel or BjModel"):
        fit_bj(data, 4, 2, 2, 5, initial="oe")
