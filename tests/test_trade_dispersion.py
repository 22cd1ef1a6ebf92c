"""Monte Carlo dispersions in trade specs: draws, bad input, failed draws, table and report."""

import math
import tomllib
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from runs.study import StudyConfig
from runs.trade.execution import run_point
from runs.trade.paths import apply_values
from runs.trade.report import write_trade_report
from runs.trade.run import run_trade
from runs.trade.spec import parse_spec
from runs.trade.table import TIMING
from tomlconfig import ConfigError

MASS = "spacecraft.bus.mass"
DAMPING = "spacecraft.panels[0].hinge_damping"


def _spec(samples=4, seeds=1, **extra):
    return parse_spec({"samples": samples, "seeds": seeds, "dispersion": [
        {"path": MASS, "distribution": "normal", "mean": 20.0, "sd": 1.0},
        {"path": DAMPING, "distribution": "lognormal", "median": 0.06, "sigma": 0.3},
        {"path": "gyro.arw", "distribution": "uniform", "low": 0.05, "high": 0.15}], **extra})


def test_draws_follow_their_distributions():
    draws = _spec(samples=4000).draws()
    n = len(draws)
    # means within 4 standard errors; sd of a normal within 4 x 1/sqrt(2 n) relative
    assert abs(draws[:, 0].mean() - 20.0) < 4 / math.sqrt(n)
    assert draws[:, 0].std() == pytest.approx(1.0, rel=4 / math.sqrt(2 * n))
    logs = np.log(draws[:, 1])
    assert abs(logs.mean() - math.log(0.06)) < 4 * 0.3 / math.sqrt(n)
    assert logs.std() == pytest.approx(0.3, rel=4 / math.sqrt(2 * n))
    assert draws[:, 2].min() >= 0.05 and draws[:, 2].max() < 0.15
    assert abs(draws[:, 2].mean() - 0.1) < 4 * 0.1 / math.sqrt(12 * n)


def test_points_carry_the_draws_reproducibly_and_grid_points_share_them():
    spec = _spec(samples=3, seeds=2, axis=[{"path": "identification.na", "values": [6, 8]}])
    points = spec.points()
    assert len(points) == 2 * 3 * 2
    assert points[0].id == "p0-d0-s0" and points[-1].id == "p1-d2-s1"
    again = _spec(samples=3, seeds=2, axis=[{"path": "identification.na", "values": [6, 8]}])
    assert [p.values for p in points] == [p.values for p in again.points()]
    first = {p.sample: dict(p.values)[MASS] for p in points if p.index == 0}
    second = {p.sample: dict(p.values)[MASS] for p in points if p.index == 1}
    assert first == second and len(set(first.values())) == 3
    # one more dispersion leaves the draws of the others as they were
    fewer = parse_spec({"samples": 3, "dispersion": [
        {"path": MASS, "distribution": "normal", "mean": 20.0, "sd": 1.0}]})
    np.testing.assert_array_equal(fewer.draws()[:, 0], spec.draws()[:, 0])
    assert parse_spec(tomllib.loads(spec.to_toml())) == spec


@pytest.mark.parametrize(("table", "message"), [
    ({"path": "run.plant", "distribution": "normal", "mean": 1.0, "sd": 1.0},
     r"dispersion\[0\]\.path must name a real-valued \(float\) field, run.plant holds"),
    ({"path": "identification.na", "distribution": "normal", "mean": 8.0, "sd": 1.0},
     r"dispersion\[0\]\.path must name a real-valued \(float\) field"),
    ({"path": MASS, "distribution": "gamma", "mean": 1.0},
     r"dispersion\[0\]\.distribution must be one of normal, uniform, lognormal"),
    ({"path": MASS, "distribution": "normal", "mean": 20.0},
     r"dispersion\[0\]\.sd is missing"),
    ({"path": MASS, "distribution": "normal", "mean": 20.0, "sd": 0.0},
     r"dispersion\[0\]\.sd must be > 0"),
    ({"path": MASS, "distribution": "uniform", "low": 2.0, "high": 1.0},
     r"dispersion\[0\]\.high must be > low"),
    ({"path": MASS, "distribution": "lognormal", "median": -1.0, "sigma": 0.1},
     r"dispersion\[0\]\.median must be > 0"),
    ({"path": "spacecraft.bus.mas", "distribution": "normal", "mean": 1.0, "sd": 1.0},
     r"dispersion\[0\]\.path names no setting"),
    ({"path": MASS, "distribution": "normal", "mean": 1.0, "sd": 1.0, "median": 2.0},
     r"dispersion\[0\]\.median is not a trade spec key"),
])
def test_bad_dispersions_are_refused_naming_the_key(table, message):
    with pytest.raises(ConfigError, match=message):
        parse_spec({"samples": 2, "dispersion": [table]})


def test_a_dispersed_axis_field_and_samples_without_dispersions_are_refused():
    with pytest.raises(ConfigError, match=r"dispersion\[0\]\.path .* same field as axis\[0\]"):
        parse_spec({"axis": [{"path": MASS, "values": [20.0]}], "dispersion": [
            {"path": MASS, "distribution": "normal", "mean": 20.0, "sd": 1.0}]})
    with pytest.raises(ConfigError, match="samples needs"):
        parse_spec({"samples": 3, "axis": [{"path": MASS, "values": [20.0]}]})


def test_a_draw_beyond_a_field_limit_is_a_failed_row_never_clipped():
    spec = parse_spec({"samples": 200, "dispersion": [
        {"path": MASS, "distribution": "normal", "mean": 1.0, "sd": 1.0}]})
    negative = [p for p in spec.points() if dict(p.values)[MASS] <= 0]
    assert negative  # about 16 % of the draws
    point = negative[0]
    row = run_point({"id": point.id, "point": point.index, "sample": point.sample,
                     "seed": point.seed, "study": StudyConfig().to_dict(),
                     "values": [list(v) for v in point.values], "folder": "unused",
                     "report": False})
    assert row["status"] == "failed"
    assert row["reason"] == f"spacecraft.bus.mass must be > 0, got {dict(point.values)[MASS]!r}"
    assert row[MASS] == dict(point.values)[MASS] and row["sample"] == point.sample


def test_a_dispersion_trade_runs_resumes_and_reports(tmp_path):
    spec = parse_spec({"samples": 3, "overrides": {
        "identification.white_noise_duration": 60.0, "identification.max_iterations": 1},
        "dispersion": [{"path": MASS, "distribution": "uniform", "low": 18.0, "high": 22.0}]})
    with ThreadPoolExecutor(2) as pool:
        result = run_trade(spec, tmp_path, executor=pool)
    assert [r["id"] for r in result.rows] == ["p0-d0-s0", "p0-d1-s0", "p0-d2-s0"]
    assert [float(r[MASS]) for r in result.rows] == spec.draws()[:, 0].tolist()
    assert [r["sample"] for r in result.rows] == ["0", "1", "2"]
    assert all(r["status"] == "ok" for r in result.rows)
    assert run_trade(spec, tmp_path, executor=None).ran == []
    # on Dask (a small local cluster) exactly as on the local pool
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp", host="127.0.0.1",
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:
        on_dask = run_trade(spec, tmp_path / "dask", executor=client.get_executor(pure=False))

    def untimed(rows):
        return [{k: v for k, v in row.items() if k not in TIMING} for row in rows]

    assert untimed(on_dask.rows) == untimed(result.rows)
    page = write_trade_report(tmp_path).read_text()
    assert "Spearman" in page and "dispersion_outcomes.png" in page
    assert (tmp_path / "figures" / "dispersion_sensitivity.png").stat().st_size > 1000


def test_one_draw_on_a_star_path_sets_every_panel():
    stiffness = "spacecraft.panels[*].hinge_stiffness"
    spec = parse_spec({"samples": 2, "dispersion": [
        {"path": stiffness, "distribution": "lognormal", "median": 3.032, "sigma": 0.1}]})
    for point in spec.points():
        value = dict(point.values)[stiffness]
        study = apply_values(spec.study, point.values)
        assert [p.hinge_stiffness for p in study.spacecraft.panels] == [value, value]
    assert dict(spec.points()[0].values)[stiffness] != dict(spec.points()[1].values)[stiffness]
    with pytest.raises(ConfigError, match=r"dispersion\[0\]\.path .* same field as axis\[0\]"):
        parse_spec({"axis": [{"path": "spacecraft.panels[1].hinge_stiffness", "values": [3.0]}],
                    "dispersion": [{"path": stiffness, "distribution": "normal", "mean": 3.0,
                                    "sd": 0.1}]})
    with pytest.raises(ConfigError, match=r"dispersion\[0\]\.path names no setting: "
                                          r"spacecraft\.bus\[\*\]\.mass \[\*\] must follow"):
        parse_spec({"samples": 2, "dispersion": [
            {"path": "spacecraft.bus[*].mass", "distribution": "normal", "mean": 20.0,
             "sd": 1.0}]})
