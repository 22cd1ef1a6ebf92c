"""The prediction-error search's root handling: same bits as numpy, one eigen-solve per C."""

from __future__ import annotations

import numpy as np
import pytest

from identification import pem


def _polynomial(seed: int, radius: float = 0.95) -> np.ndarray:
    rng = np.random.default_rng(seed)
    roots = radius * np.exp(1j * rng.uniform(0.1, 3.0, 5))
    return np.real(np.poly(np.concatenate((roots, np.conj(roots), [0.5]))))


def test_stabilising_and_pinning_one_polynomial_solve_its_roots_once(monkeypatch):
    # A trial's stabilisation, its clipped alternative and the next iteration's pinned rows
    # all ask for the roots of the same C: one eigen-solve serves them.
    c = _polynomial(1)
    theta = np.concatenate(([0.3], c[1:]))
    assert pem.stabilised_slice(theta, slice(1, c.size)) is theta
    calls = []
    original = np.roots

    def counted(p):
        calls.append(np.array(p))
        return original(p)

    monkeypatch.setattr(np, "roots", counted)
    assert pem.stabilised_slice(theta, slice(1, c.size), reflect=False) is theta
    assert pem.pinned_rows(theta, slice(1, c.size)).shape == (0, theta.size)
    assert calls == []


@pytest.mark.parametrize("seed", range(6))
def test_remembered_roots_equal_numpy_bit_for_bit(seed):
    inside = _polynomial(seed)
    outside = _polynomial(seed, radius=1.004)  # just beyond the circle: clipped or reflected
    for c in (inside, outside):
        for reflect in (True, False):
            pem._roots_of.cache_clear()
            solved = pem.inside_unit_circle(c, reflect)  # the first call solves
            remembered = pem.inside_unit_circle(c, reflect)  # the second remembers
            assert pem._roots_of.cache_info().hits >= 1
            assert np.array_equal(solved, remembered)
        assert np.array_equal(pem._roots_of(c.tobytes()), np.roots(c))
    pinned = np.real(np.poly(np.r_[pem.MAX_ROOT_RADIUS * np.exp(0.7j),
                                   pem.MAX_ROOT_RADIUS * np.exp(-0.7j), 0.2]))
    roots = np.roots(pinned)
    expected = roots[(np.abs(roots) >= 1.0 - 2e-6) & (roots.imag >= 0.0)]
    assert np.array_equal(pem.roots_at_limit(pinned), expected) and expected.size == 1
