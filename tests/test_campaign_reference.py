"""The campaign's decisions against a stored reference: a refactoring changes none of them.

Four short campaigns on a one-mode plant (heuristic dwell with fixed and adaptive length,
two bands, the optimal stepped dwell, and the structure search) are reduced to what the state
machine decided: every iteration's excitation (kind, length, band, SHA-256 of its samples), the
model's structure and parameters, the weighted uncertainty, the gate's summary, the next
bands and length, and every transition's text.  ``tests/campaign_reference.json`` holds
them as made by the code before ``identification/loop.py`` was split.  Discrete fields must be
equal; floats within 1e-9 relative (the same installation gives the same bits, another BLAS
build may differ in the last ones).  A change of behaviour on purpose regenerates the file:
``python tests/test_campaign_reference.py``.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from identification import CampaignSettings, Excitation, Experiment, run_campaign

REFERENCE = Path(__file__).with_name("campaign_reference.json")
DT = 0.05

CASES = {
    "heuristic_fixed": dict(threshold_db=-42.0, max_iterations=4, adaptive_duration=False),
    "heuristic_adaptive": dict(threshold_db=-42.0, max_iterations=4, adaptive_duration=True,
                               max_bands=2, max_experiment_duration=240.0),
    "optimal": dict(threshold_db=-45.0, max_iterations=4, design="optimal"),
    "search": dict(order_selection="auto", na=2, nb=2, nc=2, max_iterations=3,
                   threshold_db=-60.0, adaptive_duration=False),
}


class _OneModePlant:
    """Torque -> delta angle of a hub with one flexible mode (0.8 Hz zero, 1.2 Hz pole), ZOH
    exact, plus seeded white noise: a plant whose campaign passes through every design step."""

    def __init__(self) -> None:
        wz, wp, zeta = 2 * np.pi * 0.8, 2 * np.pi * 1.2, 0.02
        numerator = np.array([1.0, 2 * zeta * wz, wz**2]) * (wp / wz) ** 2 / 1.5
        denominator = np.polymul([1.0, 0.0], [1.0, 2 * zeta * wp, wp**2])
        b, a, _ = signal.cont2discrete((numerator, denominator), DT, method="zoh")
        self.b, self.a = np.ravel(b), np.ravel(a)

    def run(self, excitation: Excitation) -> Experiment:
        rng = np.random.default_rng([11, excitation.metadata["iteration"]])
        rate = signal.lfilter(self.b, self.a, excitation.u)
        noise = 1e-6 * rng.standard_normal(len(excitation))
        return Experiment(excitation.u, rate * DT + noise, DT)


def _settings(changes: dict) -> CampaignSettings:
    values = dict(na=4, nb=4, nc=4, band_hz=(0.2, 3.0), white_noise_duration=60.0,
                  chirp_duration=90.0, experiment_duration=60.0, grid_points=60,
                  torque_limit=0.007, momentum_capacity=0.05, seed=3, dt=DT,
                  order_selection="fixed")
    values.update(changes)
    return CampaignSettings(**values)


def _digest(values: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(values, dtype="<f8").tobytes()).hexdigest()


def decisions(case: str) -> dict:
    """What the campaign of ``case`` decided, as JSON-ready values (floats as floats)."""
    result = run_campaign(_OneModePlant(), _settings(CASES[case]))
    iterations = []
    for record in result.iterations:
        iterations.append({
            "kind": record.excitation.kind,
            "duration": record.excitation.duration,
            "band_hz": list(record.excitation.band_hz),
            "excitation_sha256": _digest(record.excitation.u),
            "structure": record.model.STRUCTURE,
            "orders": dict(record.model.orders),
            "parameters": [float(p) for p in record.model.parameters],
            "max_weighted_db": record.max_weighted_db,
            "worst_frequency_hz": record.worst_frequency_hz,
            "validation": None if record.validation is None else record.validation.summary,
            "next_bands": [list(band) for band in record.next_bands],
            "next_duration": record.next_duration,
        })
    return {"stop_reason": result.stop_reason, "reached": result.reached_threshold,
            "transitions": [list(t) for t in result.transitions], "iterations": iterations}


def _close(expected, actual, where: str) -> None:
    if isinstance(expected, float) and isinstance(actual, float):
        same = (expected == actual or (math.isnan(expected) and math.isnan(actual))
                or math.isclose(expected, actual, rel_tol=1e-9, abs_tol=1e-15))
        assert same, f"{where}: {actual!r} != reference {expected!r}"
    elif isinstance(expected, dict):
        assert sorted(expected) == sorted(actual), where
        for key in expected:
            _close(expected[key], actual[key], f"{where}.{key}")
    elif isinstance(expected, list):
        assert len(expected) == len(actual), f"{where}: length {len(actual)} != {len(expected)}"
        for i, (e, a) in enumerate(zip(expected, actual, strict=True)):
            _close(e, a, f"{where}[{i}]")
    else:
        assert expected == actual, f"{where}: {actual!r} != reference {expected!r}"


@pytest.mark.parametrize("case", sorted(CASES))
def test_campaign_decides_as_the_reference(case):
    reference = json.loads(REFERENCE.read_text(encoding="utf-8"))[case]
    _close(reference, json.loads(json.dumps(decisions(case))), case)


def test_the_reference_covers_every_design_step():
    reference = json.loads(REFERENCE.read_text(encoding="utf-8"))
    kinds = {i["kind"] for case in reference.values() for i in case["iterations"]}
    assert {"white", "log_chirp", "dwell_chirp", "stepped_dwell"} <= kinds
    assert any(len(i["next_bands"]) == 2 for i in reference["search"]["iterations"])
    adaptive = reference["heuristic_adaptive"]["iterations"]
    assert any(i["kind"] == "dwell_chirp" and i["duration"] > 60.0 for i in adaptive)
    assert {case["stop_reason"] for case in reference.values()} == {"threshold",
                                                                  "iteration limit"}


if __name__ == "__main__":
    REFERENCE.write_text(json.dumps({case: decisions(case) for case in sorted(CASES)},
                                    indent=1) + "\n", encoding="utf-8")
    sys.exit(f"wrote {REFERENCE}")
