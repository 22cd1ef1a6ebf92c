"""No silent hang: a long experiment reports that it is still running (issue 17).

Deterministic: the solve is held at its middle integration step (inside Exudyn's
``SolveDynamic``, in its pre-step function) until the heartbeat has spoken twice, so the lines
do not depend on how fast the machine integrates; each line records the step the solver had
reached, which proves it was written while Exudyn was integrating, neither before nor after.
"""

from __future__ import annotations

import threading

import numpy as np

import spacecraft.simulation as simulation
from gyro import GyroConfig
from identification import Excitation
from runs.experimenters.simulated import SimulatedSpacecraft
from runs.progress import Watched
from spacecraft import SpacecraftConfig

_WAIT = 60.0  # seconds the held solve waits for the heartbeat before the test fails


def test_a_slow_simulation_reports_while_exudyn_integrates(monkeypatch):
    # substeps = 1000: 6 periods are 6000 RK4 steps of one SolveDynamic call
    plant = SimulatedSpacecraft(SpacecraftConfig(substeps=1000), GyroConfig(), seed=0)
    u = np.random.default_rng(0).standard_normal(6) * 1e-3
    excitation = Excitation(u, 0.05, "white", (0.5, 5.0), {"iteration": 4})
    heard = threading.Event()
    lines: list[tuple[str, int, int]] = []  # (line, solver step reached, steps of the solve)
    solving: dict[str, object] = {}
    solve_periods = simulation.solve_periods

    def held_solve(mbs, controller, steps, step):
        base = type(controller)

        class Held(base):  # the same controller, held once at the middle step
            def __call__(self, mbs, t):
                if self.step == steps // 2 and not heard.is_set():
                    assert heard.wait(_WAIT), "no heartbeat while the solver was held"
                return base.__call__(self, mbs, t)

        controller.__class__ = Held
        solving.update(controller=controller, steps=steps)
        try:
            solve_periods(mbs, controller, steps, step)
        finally:
            controller.__class__ = base
            solving.clear()

    def log(line: str) -> None:
        controller = solving.get("controller")
        lines.append((line, getattr(controller, "step", -1), int(solving.get("steps", 0))))
        if sum(0 < reached < steps for _, reached, steps in lines) >= 2:
            heard.set()  # two lines while the solver was integrating: let it go on

    monkeypatch.setattr(simulation, "solve_periods", held_solve)
    experiment = Watched(plant, log, interval=0.01).run(excitation)
    assert len(experiment.y) == 6
    assert all(text.startswith("MEASURING: iteration 4: white experiment of 0.3 s still "
                               "running after ") for text, _, _ in lines)
    # the heartbeat thread ran while the solver worked: two lines came mid-integration
    assert sum(0 < reached < steps for _, reached, steps in lines) >= 2, lines
    assert plant.plant.config.substeps == Watched(plant, print).plant.config.substeps
