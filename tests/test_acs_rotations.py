"""The stacked quaternion extraction against the scalar one, on every branch of Shepperd's
method (trace, x, y, z largest), tiny angles and half turns."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from acs.rotations import quaternion_from_matrix, quaternions_from_matrices, rotation_vectors


def test_stacked_quaternions_equal_the_scalar_ones_on_every_branch():
    rng = np.random.default_rng(3)
    rotations = np.concatenate([
        Rotation.random(400, random_state=4).as_matrix(),                     # all branches
        Rotation.from_rotvec(rng.normal(scale=1e-6, size=(100, 3))).as_matrix(),
        Rotation.from_rotvec(np.pi * np.eye(3)).as_matrix(),                  # half turns
        Rotation.from_rotvec(rng.normal(size=(200, 3)) * 3.0 / 1.7).as_matrix()])
    stacked = quaternions_from_matrices(rotations)
    scalar = np.array([quaternion_from_matrix(r) for r in rotations])
    traces = np.trace(rotations, axis1=1, axis2=2)
    largest = np.argmax(np.column_stack([traces, np.diagonal(rotations, axis1=1, axis2=2)]), 1)
    assert set(largest.tolist()) == {0, 1, 2, 3}  # every branch is exercised
    np.testing.assert_allclose(stacked, scalar, rtol=0, atol=4e-16)
    assert np.all(stacked[:, 3] >= 0)
    away = np.linalg.norm(Rotation.from_matrix(rotations).as_rotvec(), axis=1) < np.pi - 1e-6
    np.testing.assert_allclose(rotation_vectors(rotations[away]),  # unique below half a turn
                               Rotation.from_matrix(rotations[away]).as_rotvec(), rtol=0,
                               atol=1e-12)
