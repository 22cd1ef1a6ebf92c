"""Wheel sizing: ``[[requirement]]`` tables, ``sizing.json`` and the report's sizing section.

The tables are synthetic (rows written by hand), so which grid points are feasible is known
exactly; the Clopper-Pearson bound is checked against the binomial distribution it inverts.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import stats

from runs.cli import main
from runs.study import StudyConfig
from runs.trade.execution import control_row
from runs.trade.report import write_trade_report
from runs.trade.run import claim_folder, parse_spec, trade_table
from runs.trade.sizing import SIZING_FILE, Support, size, sizing_lines
from runs.trade.spec import Requirement
from tomlconfig import ConfigError

CAPACITY = "spacecraft.wheels[0].momentum_capacity"
TORQUE = "spacecraft.wheels[0].torque_limit"
AXES = [{"path": CAPACITY, "values": [0.005, 0.01, 0.02], "scale": "log"},
        {"path": TORQUE, "values": [0.002, 0.004, 0.007], "scale": "log"}]
REQUIREMENTS = [{"metric": "torque_fraction", "at_most": 0.9},
                {"metric": "reached_threshold", "at_least": 1, "share": 0.5}]


def _spec(seeds: int = 2, requirements=REQUIREMENTS):
    return parse_spec({"seeds": seeds, "axis": AXES, "requirement": requirements})


def _rows(spec, torque_fraction, reached):
    """One ok row per point and seed with the given metric functions of (capacity, torque,
    seed)."""
    rows = []
    for point in spec.points():
        values = dict(point.values)
        key = (values[CAPACITY], values[TORQUE], point.seed)
        rows.append({"id": point.id, "point": str(point.index), "seed": str(point.seed),
                     CAPACITY: repr(key[0]), TORQUE: repr(key[1]), "status": "ok", "reason": "",
                     "torque_fraction": repr(torque_fraction(*key)),
                     "reached_threshold": "yes" if reached(*key) else "no"})
    return rows


def test_a_requirement_naming_no_column_is_one_line_listing_the_allowed_ones():
    with pytest.raises(ConfigError) as caught:
        parse_spec({"axis": AXES, "requirement": [{"metric": "torque_fraktion", "at_most": 1}]})
    message = str(caught.value)
    assert message.startswith("requirement[0].metric must be a trade.csv column of this trade")
    assert "did you mean torque_fraction" in message and "\n" not in message
    assert "iterations" in message and "wall_seconds" not in message  # outcomes only
    assert "[control] synthesize = true" in message  # why certified is not on the list
    for bad, field in (({"metric": "iterations"}, "requirement[0]"),
                       ({"metric": "iterations", "at_most": 1, "at_least": 0},
                        "requirement[0]"),
                       ({"metric": "iterations", "at_most": 1, "share": 0}, "requirement[0].share"),
                       ({"metric": "iterations", "at_most": 1, "share": 1.5},
                        "requirement[0].share"),
                       ({"metric": "iterations", "at_most": "3"}, "requirement[0].at_most"),
                       ({"metric": TORQUE, "at_most": 1}, "requirement[0].metric"),
                       ({"metric": "iterations", "at_mots": 1}, "requirement[0].at_mots")):
        with pytest.raises(ConfigError) as caught:
            parse_spec({"axis": AXES, "requirement": [bad]})
        assert caught.value.field == field


def test_controller_columns_are_metrics_of_a_synthesising_trade_only():
    synthesising = parse_spec({"overrides": {"control.synthesize": True}, "axis": AXES,
                               "requirement": [{"metric": "certified", "at_least": 1}]})
    assert "certified" in synthesising.columns() and "slew_torque_fraction" in \
        synthesising.columns()
    assert "certified" not in _spec().columns()


def test_feasible_points_smallest_and_support_follow_the_definitions():
    spec = _spec(seeds=2)
    # torque fraction: 0.004 / torque + 0.1 (fails at 0.002 N m); reached: capacity >= 0.01,
    # or one seed of two at 0.005 (share 0.5 suffices)
    rows = _rows(spec, lambda h, t, s: 0.004 / t * 0.45 + 0.1,
                 lambda h, t, s: h >= 0.01 or s == 1)
    sizing = size(spec, rows)
    feasible = {(p[CAPACITY], p[TORQUE]) for p in sizing.to_dict()["feasible"]}
    expected = {(h, t) for h in (0.005, 0.01, 0.02) for t in (0.004, 0.007)
                if 0.004 / t * 0.45 + 0.1 <= 0.9}
    assert feasible == expected and (0.005, 0.004) in feasible
    document = sizing.to_dict()
    assert document["smallest_point"] == {CAPACITY: 0.005, TORQUE: 0.004}
    assert document["smallest"] == {CAPACITY: 0.005, TORQUE: 0.004}
    assert [(s["meeting"], s["rows"], s["needed"]) for s in document["support"]] == [
        (2, 2, 2), (1, 2, 1)]
    # a point missing a row (not run yet) counts the missing row against it
    fewer = [r for r in rows if r["id"] != spec.points()[2].id]  # (0.005, 0.004), seed 0
    assert size(spec, fewer).points[1].support[0].rows == 2
    assert size(spec, fewer).to_dict()["smallest_point"] == {CAPACITY: 0.005, TORQUE: 0.007}
    failed = [dict(r, status="failed") if r["point"] == "1" else r for r in rows]
    assert size(spec, failed).to_dict()["smallest_point"] == {CAPACITY: 0.005, TORQUE: 0.007}


def test_smallest_orders_by_the_first_axis_and_pareto_keeps_the_trade_offs():
    spec = _spec(seeds=1, requirements=[{"metric": "torque_fraction", "at_most": 1.0}])
    # feasible: a big rotor with a small motor, or a small rotor with a big motor
    rows = _rows(spec, lambda h, t, s: 0.0 if (h >= 0.02 or t >= 0.007) else 2.0,
                 lambda h, t, s: True)
    document = size(spec, rows).to_dict()
    assert document["smallest_point"] == {CAPACITY: 0.005, TORQUE: 0.007}
    assert document["smallest"] == {CAPACITY: 0.005, TORQUE: 0.002}  # per axis (the contract)
    assert document["pareto"] == [{CAPACITY: 0.005, TORQUE: 0.007},
                                  {CAPACITY: 0.02, TORQUE: 0.002}]
    printed = sizing_lines(size(spec, rows))  # what `satid trade` prints names the file's keys
    assert f"smallest_point: {CAPACITY} = 0.005, {TORQUE} = 0.007" in printed
    assert any(line.startswith("smallest (each axis on its own")
               and line.endswith(f"{CAPACITY} = 0.005, {TORQUE} = 0.002") for line in printed)


@pytest.mark.parametrize(("meeting", "rows"), [(3, 3), (9, 10), (1, 20), (17, 40)])
def test_share_lower_bound_is_the_clopper_pearson_bound(meeting, rows):
    bound = Support(Requirement("iterations", 3.0, at_most=True), meeting, rows).share_lower_95
    # at the bound, seeing at least this many meet it has probability 5 % (binomial)
    assert stats.binom.sf(meeting - 1, rows, bound) == pytest.approx(0.05, abs=1e-9)
    if meeting == rows:
        assert bound == pytest.approx(0.05 ** (1 / rows))  # closed form


def test_share_lower_bound_covers_the_true_share_95_percent_of_the_time():
    """N = 4000 draws of 10 campaigns meeting with p = 0.8: the one-sided bound lies below p
    at least 95 % of the time (binomial 3-sigma band below: 0.95 - 3 sqrt(0.95 0.05 / N))."""
    rng = np.random.default_rng(5)
    hits = rng.binomial(10, 0.8, 4000)
    cover = np.mean([Support(Requirement("x", 0.0, at_most=True), int(k), 10).share_lower_95
                     <= 0.8 for k in hits])
    assert cover >= 0.95 - 3 * math.sqrt(0.95 * 0.05 / 4000)


def test_report_writes_sizing_json_section_and_figures(tmp_path):
    spec = _spec(seeds=2)
    claim_folder(spec, tmp_path)
    rows = _rows(spec, lambda h, t, s: 0.004 / t * 0.45 + 0.1,
                 lambda h, t, s: h >= 0.01 or s == 1)
    trade_table(spec, tmp_path).start(rows)
    page = write_trade_report(tmp_path).read_text(encoding="utf-8")
    document = json.loads((tmp_path / SIZING_FILE).read_text())
    assert document["smallest_point"] == {CAPACITY: 0.005, TORQUE: 0.004}
    section = page.split("<h2>Sizing</h2>", 1)[1]
    assert "6 of 9 grid points meet every requirement" in section
    assert f"{CAPACITY} = 0.005, {TORQUE} = 0.004" in section
    assert "(smallest)" in section and "figures/trade_sizing.png" in section
    assert (tmp_path / "figures" / "trade_sizing.png").stat().st_size > 10_000
    assert not list(tmp_path.glob("*.tmp*"))  # atomic writes leave nothing behind


def test_new_requirements_resize_the_same_folder_without_refusing_it(tmp_path):
    claim_folder(_spec(), tmp_path)
    other = _spec(requirements=[{"metric": "iterations", "at_most": 2}])
    claim_folder(other, tmp_path)
    assert "at_most = 2.0" in (tmp_path / "trade_spec.toml").read_text()
    with pytest.raises(ValueError, match="holds a different trade spec"):
        claim_folder(parse_spec({"seeds": 3, "axis": AXES}), tmp_path)


def test_cli_refuses_a_bad_requirement_in_one_line_before_writing(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text('[[axis]]\npath = "identification.na"\nvalues = [4]\n'
                    '[[requirement]]\nmetric = "certified"\nat_least = 1\n')
    out = tmp_path / "out"
    assert main(["trade", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "requirement[0].metric" in err
    assert not out.exists()


def test_control_row_reads_the_controller_document(tmp_path):
    study = StudyConfig.from_dict({"control": {"synthesize": True}})
    wheel = study.spacecraft.wheels[0]
    (tmp_path / "controller.json").write_text(json.dumps({
        "certified": True,
        "margins": {"crossover_hz": 0.09, "gain_margin_db": None, "phase_margin_deg": 51.0},
        "validation": {"slew": {"overshoot_percent": 23.0, "settling_s": None,
                                "peak_torque": 0.5 * wheel.torque_limit,
                                "peak_momentum": 0.25 * wheel.momentum_capacity}}}))
    row = control_row(study, tmp_path)
    assert row["gain_margin_db"] == math.inf and row["settling_s"] == math.inf  # null: inf
    assert row["slew_torque_fraction"] == pytest.approx(0.5)
    assert row["slew_momentum_fraction"] == pytest.approx(0.25)
    assert set(row) == set(trade_table(parse_spec({"overrides": {"control.synthesize": True},
                                                   "axis": AXES}), tmp_path).columns) & set(row)
    assert Requirement("settling_s", 30.0, at_most=True).meets(
        {"status": "ok", "settling_s": repr(row["settling_s"])}) is False
