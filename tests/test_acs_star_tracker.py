"""The star tracker model: per-axis error statistics, its bias process, timing, outages, input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from acs import ARCSEC, StarTracker, StarTrackerConfig
from acs.rotations import rotation_vectors
from acs.star_tracker import sensor_frame
from runs.study import StudyConfig
from tomlconfig import ConfigError

BORESIGHT = (0.0, 0.6, 0.8)


def _errors(config: StarTrackerConfig, seconds: float, seed: int = 0) -> np.ndarray:
    """Fix errors in the sensor frame (cross, cross, about) [arcsec] for a still spacecraft."""
    truth_rotation = Rotation.from_rotvec([0.4, -1.0, 2.0]).as_matrix()
    t = np.arange(0.0, seconds, 0.05)
    fixes = StarTracker(config, np.random.default_rng(seed)).measure(
        t, np.repeat(truth_rotation[None], len(t), axis=0))
    body = rotation_vectors(np.einsum("ji,kjl->kil", truth_rotation, fixes.attitude))
    return body @ sensor_frame(config.boresight) / ARCSEC


def _lag1(x: np.ndarray) -> np.ndarray:
    x = x - x.mean(axis=0)
    return np.sum(x[1:] * x[:-1], axis=0) / np.sum(x * x, axis=0)


def test_fix_errors_per_axis_have_the_configured_sd_zero_mean_and_no_correlation():
    """20000 fixes: mean within 4 sd / sqrt(N), sd within 4 sqrt(1 / (2N)) relative, lag-1
    correlation within 4 / sqrt(N), on each sensor axis of a tilted boresight."""
    config = StarTrackerConfig(boresight=BORESIGHT)
    errors = _errors(config, 4000.0)
    n = len(errors)
    assert n == 20000
    sd = np.array([10.0, 10.0, 70.0])
    assert np.all(np.abs(errors.mean(axis=0)) < 4 * sd / math.sqrt(n))
    assert np.all(np.abs(errors.std(axis=0) / sd - 1) < 4 * math.sqrt(1 / (2 * n)))
    assert np.all(np.abs(_lag1(errors)) < 4 / math.sqrt(n))
    # the reported covariance is the same noise, in body axes
    frame = sensor_frame(BORESIGHT)
    np.testing.assert_allclose(frame.T @ config.noise_covariance @ frame,
                               np.diag(sd**2) * ARCSEC**2, rtol=1e-12, atol=1e-20)


def test_gauss_markov_bias_gives_the_expected_variance_and_lag_one_correlation():
    """Bias 30 arcsec, tau 2 s, fixes every 0.2 s: per axis variance sd_n^2 + 30^2, lag-1
    correlation 30^2 exp(-0.1) / (sd_n^2 + 30^2); 20000 fixes, 4-sigma bounds from the AR(1)
    sampling sd (of the variance ~ sqrt(2 (1 + rho^2) / (1 - rho^2) / N))."""
    config = StarTrackerConfig(bias_arcsec=30.0, bias_time_constant_s=2.0)
    errors = _errors(config, 4000.0, seed=3)
    n = len(errors)
    noise = np.array([10.0, 10.0, 70.0])
    rho_bias = math.exp(-0.2 / 2.0)
    variance = noise**2 + 30.0**2
    rho = 30.0**2 * rho_bias / variance
    relative_sd = math.sqrt(2 * (1 + rho_bias**2) / (1 - rho_bias**2) / n)
    assert np.all(np.abs(errors.var(axis=0) / variance - 1) < 4 * relative_sd)
    # the lag-1 estimate of an AR(1) of pole rho_b has sd ~ sqrt((1 + rho_b^2) / (1 - rho_b^2) / N)
    lag_sd = math.sqrt((1 + rho_bias**2) / (1 - rho_bias**2) / n)
    assert np.all(np.abs(_lag1(errors) - rho) < 4 * lag_sd)
    assert np.all(_lag1(errors)[:2] > 0.7)  # the bias dominates across the boresight


def test_timing_latency_outages_and_split_feeding():
    config = StarTrackerConfig(update_rate_hz=2.0, latency_s=0.3, outages=((1.0, 2.0),))
    t = np.arange(0.0, 4.0, 0.05)
    truth = np.repeat(np.eye(3)[None], len(t), axis=0)
    whole = StarTracker(config, np.random.default_rng(9)).measure(t, truth)
    assert whole.t.round(9).tolist() == [0.0, 0.5, 2.0, 2.5, 3.0, 3.5]
    np.testing.assert_allclose(whole.arrival, whole.t + 0.3)
    tracker = StarTracker(config, np.random.default_rng(9))
    parts = [tracker.measure(t[i:i + 7], truth[i:i + 7]) for i in range(0, len(t), 7)]
    np.testing.assert_array_equal(np.concatenate([p.t for p in parts]), whole.t)
    np.testing.assert_array_equal(np.concatenate([p.attitude for p in parts]), whole.attitude)
    # a slot between truth samples is taken at the next truth time
    coarse = StarTracker(StarTrackerConfig(update_rate_hz=3.0), np.random.default_rng(0))
    assert coarse.measure(t[:21], truth[:21]).t.round(9).tolist() == [0.0, 0.35, 0.7, 1.0]
    with pytest.raises(ValueError, match="t must increase"):
        tracker.measure(t[:3], truth[:3])


@pytest.mark.parametrize(("table", "message"), [
    ({"cross_boresight_arcsec": -1.0}, r"star_tracker\.cross_boresight_arcsec must be > 0"),
    ({"update_rate_hz": 0.0}, r"star_tracker\.update_rate_hz must be > 0"),
    ({"boresight": [0.0, 0.0, 2.0]}, r"star_tracker\.boresight must be a unit vector"),
    ({"latency_s": float("inf")}, r"star_tracker\.latency_s must be a finite number"),
    ({"outages": [[5.0, 4.0]]}, r"star_tracker\.outages\[0\] must end after it starts"),
    ({"outages": [[1.0, 4.0], [3.0, 6.0]]}, r"star_tracker\.outages\[1\] must start at or after"),
    ({"outages": [[1.0]]}, r"star_tracker\.outages\[0\] must be \[start, end\]"),
])
def test_bad_star_tracker_tables_name_the_field(table, message):
    with pytest.raises(ConfigError, match=message):
        StudyConfig.from_dict({"star_tracker": table})


def test_latency_longer_than_the_update_interval_is_allowed_and_round_trips():
    study = StudyConfig.from_dict({"star_tracker": {"latency_s": 0.5, "outages": [[10, 20]]}})
    assert study.star_tracker.latency_s == 0.5
    again = StudyConfig.from_toml_text(study.to_toml())
    assert again.star_tracker == study.star_tracker
