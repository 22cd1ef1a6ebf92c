"""The pointing table against hand-computed figures of known error signals."""

from __future__ import annotations

import numpy as np
import pytest

from runs.report.attitude import ARCSEC, QUANTILE, pointing_rows


def _record(t: np.ndarray, pointing: np.ndarray) -> dict[str, np.ndarray]:
    zeros = np.zeros((len(t), 3))
    torque = zeros.copy()
    torque[5, 1] = -2e-3
    momentum = zeros.copy()
    momentum[7, 2] = 4e-3
    return {"t": t, "pointing_error": pointing, "knowledge_error": 0.5 * pointing,
            "applied_torque": torque, "wheel_momentum": momentum}


def test_ape_rpe_knowledge_and_peaks():
    """x: a 100 arcsec offset (APE 100, RPE 0); y: a 0.01 Hz sine of 50 arcsec, nearly
    constant over a 10 s window (RPE small against APE); z: a 1 Hz sine of 20 arcsec (RPE =
    APE, the window mean is zero); the first 10 s of each experiment are left out."""
    t = np.arange(0.0, 200.0, 0.05)
    pointing = np.column_stack([np.full(len(t), 100.0), 50.0 * np.sin(2 * np.pi * 0.01 * t),
                                20.0 * np.sin(2 * np.pi * 1.0 * t)]) * ARCSEC
    pointing[:100] = 1.0  # a huge start transient, inside the settling time
    rows = {row[0]: row[1:] for row in pointing_rows({1: _record(t, pointing),
                                                      2: _record(t, pointing)})}
    ape = [float(v) for v in rows[f"APE ({100 * QUANTILE:g} %)"][:3]]
    rpe = [float(v) for v in rows[f"RPE over 10 s ({100 * QUANTILE:g} %)"][:3]]
    knowledge = [float(v) for v in rows[f"knowledge error ({100 * QUANTILE:g} %)"][:3]]
    assert ape[0] == pytest.approx(100.0, abs=0.01)
    assert ape[1] == pytest.approx(50.0, rel=0.01) and ape[2] == pytest.approx(20.0, rel=0.01)
    assert rpe[0] == pytest.approx(0.0, abs=0.01)
    # a 10 s window of a 100 s-period sine deviates from its mean by at most ~pi/10 of 50
    assert 5.0 < rpe[1] < 16.0
    assert rpe[2] == pytest.approx(20.0, rel=0.01)
    assert knowledge == pytest.approx([v / 2 for v in ape], rel=1e-3)
    assert rows["peak wheel torque"] == ["0.000", "2.000", "0.000", "mN m"]
    assert rows["peak wheel momentum"] == ["0.000", "0.000", "4.000", "mN m s"]
    assert pointing_rows({}) == []
