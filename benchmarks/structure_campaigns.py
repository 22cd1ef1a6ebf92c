"""Structures on whole campaigns: the default spacecraft and the testbed.

``python benchmarks/structure_campaigns.py STUDY|default [field=json ...]`` runs the study's
campaign with ``[identification]`` overrides (e.g. ``structure='"bj"' noise_integrator=true``)
and prints the final model's in-band coverage of the truth by its 95 % band
(``|G - G_truth| <= 2.45 sigma_G``, the circular 95 % region of a complex normal), the
residual tests, the simulation fit on all data, the warnings, mode errors and wall time.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

from runs.campaign import run_study
from runs.study import StudyConfig


def main(path: str, *overrides: str) -> None:
    document = tomllib.loads(Path(path).read_text()) if path != "default" else {}
    table = document.setdefault("identification", {})
    for override in overrides:
        key, value = override.split("=", 1)
        table[key] = json.loads(value)
    study = StudyConfig.from_dict(document)
    started = time.perf_counter()
    out = Path(tempfile.mkdtemp())
    result, summary = run_study(study, out, report=False)
    truth = json.loads((out / "truth.json").read_text())
    f = np.asarray(truth["f_hz"])
    G_truth = np.asarray(truth["re"]) + 1j * np.asarray(truth["im"])
    low, high = study.identification.band_hz
    inside = (f >= low) & (f <= high)
    G, sigma = result.model.frequency_response_uncertainty(f[inside])
    coverage = np.mean(np.abs(G - G_truth[inside]) <= 2.4477 * sigma)
    tests = result.iterations[-1].residuals
    errors = [(m["kind"], round(m["error_percent"], 2)) for m in summary["mode_errors"]
              if m["error_percent"] is not None]
    print(f"{path} {' '.join(overrides)}: {result.model.label}; {len(result.iterations)} "
          f"iterations, reached {result.reached_threshold}; in-band coverage {coverage:.3f}; "
          f"Ljung-Box p {tests.ljung_box_p_value:.3g}, residual tests "
          f"{'pass' if tests.passed else 'FAIL'}; fit {result.model.fit_percent:.1f} %; "
          f"warnings {summary['warnings']}; mode errors % {errors}; "
          f"{time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main(*sys.argv[1:])
