"""A seeded sub-population of the generalization benchmark: false accepts stay rare.

The benchmark (benchmarks/generalization.py) runs 2 x 60 spacecraft; this test runs the first
N = 8 draws of its population A (benchmarks/populations/stiffness_sigma_0.1.toml: each wing's
hinge stiffness lognormal with sigma 0.1 on its own, damping, mass, span, gyro noise and
torque limit dispersed; population B's campaigns cost about three times as much compute),
one campaign each with the campaign's defaults, and scores each against its linear truth
model (runs.trade.scoring).

What it asserts.  Zero false accepts and zero false stops, the target: with the gate's finer
ETFE check and the confirmation dwell (identification.validity, confirm_modes) none of the 8
draws stops on a model with an identifiable mode more than 1 % off.  Zero observed in N = 8
bounds the rate below 31 % at 95 % (1 - 0.05^(1/8)); the loop before them false-accepted 8 of
60 of population A (13 %) and 5 of 60 of B, with them and the stop's dwell check
(identification.validity.dwell_check) 0 of 60 in each; a loop false-accepting at the old fixed
ARMAX(8)'s 38 % gives one or more in 8 with probability 0.98.  It also asserts that most draws
end ACCEPT with good modes (at least 5 of 8: a loop that never stops cannot pass); the target,
95 %, is not met: a model that merges a wing doublet is now refused, and the loop does not yet
resolve the doublet.  The campaigns run to 6 iterations, not the default 12, for the suite's
time (the first 6 iterations are the default's: the limit only ends the loop).  In the full
population run of 9ffaac1 draw 02 reaches at iteration 11 and draw 00 not in 12, and draw 00's
BJ iterations from the 7th on cost 60-230 s each (some 490 s of this test with 8); the other
6 end good within 6.
"""

from __future__ import annotations

import json
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

from runs.trade.run import load_spec, run_trade
from runs.trade.scoring import identifiable, score

N = 8
POPULATIONS = Path(__file__).resolve().parents[1] / "benchmarks" / "populations"
SPEC = POPULATIONS / "stiffness_sigma_0.1.toml"


def test_seeded_sub_population_has_no_false_accept_and_accepts_most(tmp_path: Path):
    spec = replace(load_spec(SPEC), samples=N)
    spec = replace(spec, study=spec.study.with_value("identification.max_iterations", 6))
    with ThreadPoolExecutor(1) as pool:
        rows = run_trade(spec, tmp_path, executor=pool).rows
    assert [row["status"] for row in rows] == ["ok"] * N, [row["reason"] for row in rows]
    scores = {row["id"]: score(json.loads(
        (tmp_path / "points" / row["id"] / "summary.json").read_text())) for row in rows}
    # the spacecraft have identifiable modes: there is something to get wrong (11 in these 8)
    assert sum(s.identifiable for s in scores.values()) >= N
    false = {point: ("ACCEPT" if s.accept else "reached",
                     [(m.kind, round(m.truth_hz, 4), m.error_percent) for m in s.off],
                     s.spurious) for point, s in scores.items() if s.false_accept}
    assert not false, false
    assert not any(s.false_stop for s in scores.values())
    assert sum(s.good for s in scores.values()) >= 5, scores


def _mode(kind: str, f: float, zeta: float, mode_class: str | None = None) -> dict:
    mode = {"kind": kind, "frequency_hz": f, "damping": zeta}
    return mode if mode_class is None else {**mode, "class": mode_class}


def _summary(truth: list[dict], modes: list[dict], status: str = "ACCEPT",
             reached: bool = True) -> dict:
    return {"truth_modes": truth, "modes": modes, "band_hz": [0.05, 5.0],
            "reached_threshold": reached, "stop_reason": "threshold" if reached else
            "iteration limit", "verdict": {"status": status, "reasons": []}}


def test_identifiable_is_the_half_power_bandwidth_rule():
    """A 1 Hz pole and a zero d apart, both 1 % damped: the half-power bandwidth is 2 zeta f =
    0.02 Hz (the larger of the two), so d = 0.021 Hz is identifiable and d = 0.019 Hz is not;
    out of band never."""
    def flags(d: float, f: float = 1.0) -> list[bool]:
        return identifiable([_mode("pole", f, 0.01), _mode("zero", f + d, 0.01)],
                            (0.05, 5.0))
    assert flags(0.021) == [True, True]  # width 2 max(0.01 * 1, 0.01 * 1.021) = 0.0204 Hz
    assert flags(0.019) == [False, False]
    assert flags(0.5, f=6.0) == [False, False]


def test_false_accepts_and_false_stops_follow_their_definitions():
    truth = [_mode("pole", 1.0, 0.01), _mode("pole", 1.1, 0.01), _mode("zero", 0.7, 0.01)]
    right = [_mode("pole", 1.001, 0.01), _mode("pole", 1.099, 0.01), _mode("zero", 0.7, 0.01)]
    merged = [_mode("pole", 1.05, 0.01), _mode("zero", 0.7, 0.01)]
    assert not score(_summary(truth, right)).false_accept
    assert score(_summary(truth, right)).good
    # one identified pole for two truth poles: one of them unpaired, the other 4.5 % off
    s = score(_summary(truth, merged, "CHECK", reached=True))
    assert len(s.off) == 2 and s.false_accept and s.false_stop
    s = score(_summary(truth, merged, "CHECK", reached=False))
    assert not (s.false_accept or s.false_stop)
    s = score(_summary(truth, [*right, _mode("pole", 3.0, 0.02)]))  # unclassed extra mode
    assert s.spurious == (("pole", 3.0, 0.02),) and s.false_accept and not s.false_stop
    # the same extra pole with a zero on it cancels: not spurious
    s = score(_summary(truth, [*right, _mode("pole", 3.0, 0.02), _mode("zero", 3.01, 0.02)]))
    assert s.spurious == () and s.good


def test_with_mode_classes_only_physical_modes_are_paired():
    truth = [_mode("pole", 1.0, 0.01), _mode("zero", 0.7, 0.01)]
    found = [_mode("pole", 1.0005, 0.01, "cancelling"), _mode("zero", 0.7, 0.01, "physical")]
    s = score(_summary(truth, found))
    assert [m.kind for m in s.off] == ["pole"] and s.false_accept
    extra = [_mode("pole", 1.0005, 0.01, "physical"), _mode("zero", 0.7, 0.01, "physical"),
             _mode("pole", 2.0, 0.05, "physical"), _mode("zero", 4.9, 0.25, "physical"),
             _mode("pole", 3.0, 0.02, "cancelling"), _mode("zero", 3.0, 0.02, "cancelling"),
             _mode("pole", 4.0, 0.3, "spurious"), _mode("pole", 9.3, 0.01, "spurious")]
    assert score(_summary(truth, extra)).spurious == (("pole", 2.0, 0.05), ("pole", 4.0, 0.3))


def test_population_specs_draw_what_they_state():
    """Each wing's stiffness on its own: the sample correlation of the two wings' log
    stiffness over N = 60 has a standard error 1 / sqrt(59) = 0.13, so |r| < 0.4 (3 se); the
    log stiffness's sample sd against sigma lies in the chi-square(59) 99.9 % interval; every
    wing's clamped damping ratio is in [0.003, 0.05]; B draws A's spacecraft with 3x the log
    scatter of the stiffness (a paired comparison)."""
    from scipy import stats

    from runs.trade.paths import apply_values
    from spacecraft.config import clamped_panel_inertia

    low, high = (np.sqrt(stats.chi2.ppf(q, 59) / 59) for q in (0.0005, 0.9995))
    draws = {}
    for name, sigma in (("0.1", 0.1), ("0.3", 0.3)):
        spec = load_spec(POPULATIONS / f"stiffness_sigma_{name}.toml")
        assert spec.samples == 60 and spec.study == load_spec(SPEC).study
        k = np.log([[dict(p.values)[f"spacecraft.panels[{i}].hinge_stiffness"] for i in (0, 1)]
                    for p in spec.points()])
        assert abs(np.corrcoef(k.T)[0, 1]) < 0.4
        ratio = k.std(axis=0, ddof=1) / sigma
        assert np.all((low < ratio) & (ratio < high)), ratio
        for point in spec.points()[:3]:
            for panel in apply_values(spec.study, point.values).spacecraft.panels:
                zeta = panel.hinge_damping / (2.0 * np.sqrt(
                    panel.hinge_stiffness * clamped_panel_inertia(panel.mass, panel.size)))
                assert 0.003 <= zeta <= 0.05
        draws[name] = k - np.log(3.032)
    np.testing.assert_allclose(draws["0.3"], 3.0 * draws["0.1"], rtol=1e-12, atol=1e-12)


def test_the_confirmation_dwell_refuses_a_merged_doublet_that_passes_the_gate(tmp_path: Path):
    """Draw 16 of population A: the wings' zeros at 0.373 and 0.422 Hz with the second wing
    mode, a pole at 0.412 Hz, between them.  After the white noise and the log chirp the
    ARMAX(8) that merges the three into one zero passes every check, and without the
    confirmation the campaign stops on it with the identifiable 0.373 Hz zero 2.35 % off (a
    false stop).  With the confirmation the log chirp ends with a dwell over the first model's
    modes, which shows the merge: the campaign does not stop."""
    from runs.campaign import run_study
    from runs.trade.paths import apply_values

    spec = load_spec(SPEC)
    point = spec.points()[16]
    study = (apply_values(spec.study, point.values).with_value("run.seed", point.seed)
             .with_value("identification.max_iterations", 3))
    outcomes = {}
    for confirm in (False, True):
        folder = tmp_path / f"confirm-{confirm}"
        result, _ = run_study(study.with_value("identification.confirm_modes", confirm), folder,
                              report=False)
        outcomes[confirm] = (result, score(json.loads((folder / "summary.json").read_text())))
    plain, plain_score = outcomes[False]
    assert plain.stop_reason == "threshold" and len(plain.iterations) == 2
    assert plain_score.false_stop and [round(m.truth_hz, 3) for m in plain_score.off] == [0.373]
    confirmed, confirmed_score = outcomes[True]
    assert confirmed.iterations[1].excitation.metadata["confirm_bands"]
    assert len(confirmed.iterations) == 3
    assert not confirmed.reached_threshold and not confirmed_score.false_accept


def test_the_etfe_check_at_two_resolutions_refuses_a_zero_one_resolution_passes(
        tmp_path: Path, monkeypatch):
    """Draw 30 of population A: after four experiments the ARMAX(10)'s 0.823 Hz zero is
    1.44 % off (a false stop), and the ETFE check with its first resolution alone (segments a
    quarter of the shortest record) passes it.  With the second resolution (segments twice
    as long, the Sidak level over the bins of both) the check refuses that ARMAX(10) in
    iteration 4's search.  The stop's dwell check, which sees the zero even at one
    resolution, and the fresh check (which passes that ARMAX(10), 0.0143 <= 0.0158, but
    judges every model of the run) are left out so that the test isolates the etfe check's
    resolutions.  Without them the search's next candidate, ARMAX(16) with the zero 1.23 %
    off, passes both resolutions, and the fresh check too (0.012); with the whole gate (the
    dwell check back) the campaign does not stop on a model with that zero off."""
    from identification import loop, validity
    from runs.campaign import run_study
    from runs.trade.paths import apply_values

    spec = load_spec(SPEC)
    point = spec.points()[30]
    study = (apply_values(spec.study, point.values).with_value("run.seed", point.seed)
             .with_value("identification.max_iterations", 4))
    scores, quantile = validity._etfe_scores, validity._excess_quantile
    agrees = loop._Run._dwell_agrees

    def coarse_only(model, measured, errors, nperseg, *args):
        """The first resolution only: the segments twice as long judge nothing."""
        if nperseg > min(len(e) for e in measured) // validity.ETFE_SEGMENT_FRACTION:
            return None
        return scores(model, measured, errors, nperseg, *args)

    def run(name: str, resolutions: int, whole_gate: bool = False):
        monkeypatch.setattr(validity, "_etfe_scores", coarse_only if resolutions == 1
                            else scores)
        monkeypatch.setattr(validity, "_excess_quantile", quantile if whole_gate
                            else lambda *args: math.inf)
        monkeypatch.setattr(loop._Run, "_dwell_agrees", agrees if whole_gate
                            else lambda self: True)
        result, _ = run_study(study, tmp_path / name, report=False)
        return result, score(json.loads((tmp_path / name / "summary.json").read_text()))

    coarse, coarse_score = run("coarse", 1)
    assert coarse.stop_reason == "threshold" and len(coarse.iterations) == 4
    assert coarse.model.orders["na"] == 10
    assert coarse_score.false_stop and [round(m.truth_hz, 3) for m in coarse_score.off] == [0.823]
    fine, _ = run("fine", 2)
    refused = [c for c in fine.iterations[3].structure.candidates
               if c.structure == "armax" and c.order == 10]
    assert refused and refused[0].validation.check("etfe").passed is False
    assert fine.model.orders["na"] != 10
    _, gated_score = run("gated", 2, whole_gate=True)
    assert not gated_score.false_accept


def _benchmark():
    """benchmarks/generalization.py as a module (the benchmarks are scripts, not a package)."""
    import importlib.util
    import sys

    name = "generalization_benchmark"
    if name not in sys.modules:
        path = POPULATIONS.parent / "generalization.py"
        loaded = importlib.util.spec_from_file_location(name, path)
        sys.modules[name] = importlib.util.module_from_spec(loaded)
        loaded.loader.exec_module(sys.modules[name])
    return sys.modules[name]


def test_chosen_draws_are_the_full_runs_draws(tmp_path: Path):
    """``--draws A57,B36``: each chosen draw is the full run's point (id, seed, values), the
    folder holds the full spec (so the trade is the same trade), and a draw outside the
    population or a bad token is refused naming --draws."""
    import pytest

    bench = _benchmark()
    assert bench.parse_draws("A57,B36", "AB") == {"A": (57,), "B": (36,)}
    assert bench.parse_draws("17,3,3", "AB") == {"A": (3, 17), "B": (3, 17)}
    for bad in ("A60", "C3", "A-1", ""):
        with pytest.raises(ValueError, match=r"^--draws: "):
            bench.parse_draws(bad, "AB")
    for name in "AB":
        full = {p.id: p for p in bench.population_spec(name).points()}
        drawn = bench.population_spec(name, draws=[36, 57, 0])
        assert [p.id for p in drawn.points()] == ["p0-d00-s0", "p0-d36-s0", "p0-d57-s0"]
        assert all(p == full[p.id] for p in drawn.points())
        assert drawn.to_toml() == bench.population_spec(name).to_toml()


def test_a_stop_its_riding_dwell_disagrees_with_waits_for_a_full_confirmation(
        tmp_path: Path, monkeypatch):
    """Draw 57 of population A: truth zeros 0.617 and 0.668 Hz, the second wing's pole at
    0.657 Hz, 0.011 Hz from the upper zero (a pair the scoring does not require).  After the
    white noise and the log chirp, whose last quarter dwelt over iteration 1's modes, the
    ARMAX(8) merges the three into one zero at 0.628 Hz (1.7 % off the identifiable 0.617 Hz
    one) and passes every check of the gate.  Without the dwell check the campaign stops on
    it (a false stop).  With it, the ETFE inside the dwell's bands (any coherence, its own
    Sidak level) disagrees at the anti-resonance, so iteration 3 is a full confirmation dwell
    over the model's modes and the campaign does not stop on the merged model."""
    from identification import loop
    from runs.campaign import run_study
    from runs.trade.paths import apply_values

    spec = load_spec(SPEC)
    point = spec.points()[57]
    study = (apply_values(spec.study, point.values).with_value("run.seed", point.seed)
             .with_value("identification.max_iterations", 3))
    result, _ = run_study(study, tmp_path / "dwell", report=False)
    second = result.iterations[1].validation
    assert second.failed == ("dwell",) and second.check("dwell").frequency_hz < 0.7
    assert result.iterations[2].excitation.metadata["purpose"] == loop.CONFIRMATION
    assert ("but the model disagrees with the dwell its experiment rode on (dwell check"
            in result.transitions[5][2])
    assert not score(json.loads((tmp_path / "dwell" / "summary.json").read_text())).false_accept
    monkeypatch.setattr(loop._Run, "_dwell_agrees", lambda self: True)
    plain, _ = run_study(study, tmp_path / "plain", report=False)
    plain_score = score(json.loads((tmp_path / "plain" / "summary.json").read_text()))
    assert plain.stop_reason == "threshold" and len(plain.iterations) == 2
    assert plain_score.false_stop and [round(m.truth_hz, 3) for m in plain_score.off] == [0.617]
