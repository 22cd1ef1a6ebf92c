"""Cost of the hardware reply check against the cost of simulating the same experiment.

For the default study's first three profiles (120 s white noise, 240 s log chirp, 120 s dwell)
and the default testbed's (the same kinds, at its default durations), prints the CPU time of
:func:`runs.experimenters.plausibility.reply_plausibility` on the simulated reply (the model
evaluated afresh each time, as ``satid run --hardware`` does), the CPU time of simulating the
experiment, their ratio, and the ratio to the experiment's own duration on real hardware.
Best of ``REPEATS``, interleaved. Run: ``.venv/bin/python benchmarks/reply_plausibility.py``.
"""

from __future__ import annotations

import os
import time

import numpy as np

from identification import design_excitation
from runs.campaign import nominal_response, simulated_experimenter
from runs.experimenters.plausibility import reply_plausibility
from runs.study import StudyConfig

REPEATS = 3


def _delta_model(study: StudyConfig):
    response = nominal_response(study)
    if study.run.plant != "testbed":
        return response
    dt = study.control_period
    return lambda f: response(f) * (1.0 - np.exp(-2j * np.pi * f * dt))


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.1f}")
    studies = [StudyConfig(), StudyConfig.from_dict({"run": {"plant": "testbed"},
                                                     "gyro": {"output_rate": 20}})]
    for study in studies:
        settings = study.campaign_settings()
        low = settings.band_hz[0]
        plant = simulated_experimenter(study)
        for index in (1, 2, 3):
            excitation = design_excitation(index, settings, [(3 * low, 6 * low), (1.2, 1.8)])
            simulate, check = [], []
            for _ in range(REPEATS):
                started = time.process_time()
                y = plant.run(excitation).y
                simulate.append(time.process_time() - started)
                delta = np.diff(y, prepend=0.0) if study.run.plant == "testbed" else y
                started = time.process_time()
                result = reply_plausibility(excitation.u, delta, excitation.dt,
                                            excitation.band_hz, _delta_model(study))
                check.append(time.process_time() - started)
            assert result.problem() is None
            print(f"{study.run.plant:10} {excitation.kind:11} {excitation.duration:5.0f} s: "
                  f"check {min(check):.3f} s CPU, simulation {min(simulate):.3f} s, "
                  f"check / simulation {min(check) / min(simulate):.2f}, "
                  f"check / experiment duration {min(check) / excitation.duration:.1e}")


if __name__ == "__main__":
    main()
