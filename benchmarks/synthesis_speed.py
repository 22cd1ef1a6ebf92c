"""Controller synthesis speed on the default identified model, against one ARMAX fit.

Runs the default study's campaign on the simulated spacecraft (the built-in 12U default, two
iterations), then times, best of REPEATS in the same process: ``acs.synthesize`` on the final
model (certified or not), ``acs.synthesize`` on the under-identified model of the first
iteration's 15 s white noise (the slow path: nothing certifiable, the fallback search), and
one ``fit_armax`` of the same campaign's data (the reference).  Prints the times and their
ratios.  Run: ``.venv/bin/python benchmarks/synthesis_speed.py``.
"""

from __future__ import annotations

import time

from acs import synthesize
from identification import fit_armax, run_campaign
from runs.campaign import simulated_experimenter
from runs.study import StudyConfig

REPEATS = 3


def best_time(function, *args) -> tuple[float, object]:
    best, result = float("inf"), None
    for _ in range(REPEATS):
        start = time.perf_counter()
        result = function(*args)
        best = min(best, time.perf_counter() - start)
    return best, result


def main() -> None:
    study = StudyConfig()
    campaign = run_campaign(simulated_experimenter(study), study.campaign_settings())
    settings = study.campaign_settings()
    fit_s, _ = best_time(fit_armax, campaign.experiments, *settings.orders())
    synth_s, result = best_time(synthesize, campaign.model, study.requirements())
    short = StudyConfig.from_dict({"identification": {
        "white_noise_duration": 15.0, "max_iterations": 1, "band_hz": [0.2, 5.0]}})
    weak = run_campaign(simulated_experimenter(short), short.campaign_settings()).model
    weak_s, weak_result = best_time(synthesize, weak, short.requirements())
    print(f"default model ({len(campaign.iterations)} iterations, "
          f"{campaign.experiment_seconds:g} s of data)")
    print(f"  one ARMAX(8, 8, 8) fit          {fit_s:8.3f} s")
    print(f"  synthesize (certified={result.certified}, {result.structure.name}, "
          f"crossover {result.margins.crossover_hz:.3g} Hz)")
    print(f"                                  {synth_s:8.3f} s  = {synth_s / fit_s:.2f} x fit")
    print(f"  synthesize, 15 s white noise (certified={weak_result.certified})")
    print(f"                                  {weak_s:8.3f} s  = {weak_s / fit_s:.2f} x fit")


if __name__ == "__main__":
    main()
