"""A seeded sub-population of the generalization benchmark: no false accept.

The benchmark (benchmarks/generalization.py) runs 2 x 60 spacecraft; this test runs the first
N = 8 draws of its population B (benchmarks/populations/stiffness_sigma_0.3.toml: each wing's
hinge stiffness lognormal with sigma 0.3 on its own, damping, mass, span, gyro noise and
torque limit dispersed), one campaign each with the campaign's defaults, and scores each
against its linear truth model (runs.trade.scoring).

Statistical bound: with zero false accepts observed in N = 8 independent spacecraft, the
one-sided 95 % upper bound on the population's false-accept rate is 1 - 0.05^(1/8) = 31 %
(the benchmark's N = 60 gives 4.9 %).  So this test catches a loop that false-accepts often
(at a rate of 31 % it fails with probability 95 %), not a rare one.
"""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

from runs.trade.run import load_spec, run_trade
from runs.trade.scoring import score

N = 8
BOUND = 1.0 - 0.05 ** (1.0 / N)
SPEC = Path(__file__).resolve().parents[1] / "benchmarks" / "populations" / \
    "stiffness_sigma_0.3.toml"


def test_seeded_sub_population_has_no_false_accept(tmp_path: Path):
    assert round(BOUND, 2) == 0.31
    spec = replace(load_spec(SPEC), samples=N)
    with ThreadPoolExecutor(1) as pool:
        rows = run_trade(spec, tmp_path, executor=pool).rows
    assert [row["status"] for row in rows] == ["ok"] * N, [row["reason"] for row in rows]
    scores = {row["id"]: score(json.loads(
        (tmp_path / "points" / row["id"] / "summary.json").read_text())) for row in rows}
    # the spacecraft are two-mode spacecraft: there is something to get wrong
    assert sum(s.identifiable for s in scores.values()) >= 2 * N
    false = {point: s for point, s in scores.items() if s.false_accept}
    assert not false, false
