"""No silent hang: a long experiment reports that it is still running (issue 17)."""

from __future__ import annotations

import numpy as np

from gyro import GyroConfig
from identification import Excitation
from runs.experimenters.simulated import SimulatedSpacecraft
from runs.progress import Watched
from spacecraft import SpacecraftConfig


def test_a_slow_simulation_reports_while_exudyn_integrates():
    # substeps = 1000: 6 periods are 6000 RK4 steps, seconds of solver time in one call
    plant = SimulatedSpacecraft(SpacecraftConfig(substeps=1000), GyroConfig(), seed=0)
    u = np.random.default_rng(0).standard_normal(6) * 1e-3
    excitation = Excitation(u, 0.05, "white", (0.5, 5.0), {"iteration": 4})
    lines: list[str] = []
    experiment = Watched(plant, lines.append, interval=0.1).run(excitation)
    assert len(experiment.y) == 6
    assert len(lines) >= 2, lines  # the heartbeat thread runs while the solver works
    assert all(line.startswith("MEASURING: iteration 4: white experiment of 0.3 s still running "
                               "after ") for line in lines)
    assert plant.plant.config.substeps == Watched(plant, print).plant.config.substeps
