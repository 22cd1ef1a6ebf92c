"""Trade report from synthetic tables: seed statistics, averaging over axes, figures and page."""

import itertools

import numpy as np
import pytest

from runs.trade.report import Metric, aggregate, write_trade_report
from runs.trade.run import TABLE_FILE, claim_folder, parse_spec, trade_table

AXES = [{"path": "spacecraft.wheels[0].momentum_capacity", "values": [0.02, 0.05],
         "scale": "log"},
        {"path": "spacecraft.wheels[0].torque_limit", "values": [-0.001, 0.004, 0.007]},
        {"path": "gyro.preset", "values": ["G364PDC0", "ideal"]}]


def _synthetic(spec, rng):
    """Rows with a known metric per point and seed; points with a negative torque fail."""
    rows, truth = [], {}
    for point in spec.points():
        values = dict(point.values)
        failed = values.get("spacecraft.wheels[0].torque_limit", 1.0) < 0
        db = float(rng.normal(-20.0, 3.0))
        row = {"id": point.id, "point": str(point.index), "seed": str(point.seed),
               "status": "failed" if failed else "ok",
               "reason": "torque_limit must be > 0 <here>" if failed else "",
               "max_weighted_uncertainty_db": "" if failed else repr(db),
               "reached_threshold": "" if failed else ("yes" if db <= -20.0 else "no"),
               "pole1_truth_hz": "1.4376", "pole1_error_percent": "" if failed else "-0.5"}
        rows.append(row)
        if not failed:
            truth[point.id] = (values, db)
    return rows, truth


@pytest.mark.parametrize("count", [1, 2, 3])
def test_aggregate_is_the_seed_and_other_axis_mean_and_sample_sd(count):
    spec = parse_spec({"seeds": 3, "axis": AXES[:count]})
    rows, truth = _synthetic(spec, np.random.default_rng(1))
    metric = Metric("max_weighted_uncertainty_db", "dB")
    for axis in range(count):
        stats = aggregate(rows, spec, metric, (axis,))
        path = spec.axes[axis].path
        for value in spec.axes[axis].values:
            picked = [db for values, db in truth.values() if values[path] == value]
            if not picked:
                assert (value,) not in stats
                continue
            mean, spread, n = stats[(value,)]
            assert n == len(picked)
            assert mean == pytest.approx(np.mean(picked), rel=1e-13)
            assert spread == pytest.approx(np.std(picked, ddof=1), rel=1e-12)
    reached = aggregate(rows, spec, Metric("reached_threshold", "fraction"), (0,))
    for (value,), (fraction, _, _) in reached.items():
        picked = [db <= -20.0 for values, db in truth.values() if values[spec.axes[0].path] ==
                  value]
        assert fraction == pytest.approx(np.mean(picked))


@pytest.mark.parametrize("count", [1, 2, 3])
def test_report_draws_every_metric_and_lists_every_row(tmp_path, count):
    spec = parse_spec({"seeds": 2, "axis": AXES[:count]})
    rows, _ = _synthetic(spec, np.random.default_rng(2))
    claim_folder(spec, tmp_path)
    table = trade_table(spec, tmp_path)
    table.start(rows)
    assert (tmp_path / TABLE_FILE).exists()
    page = write_trade_report(tmp_path).read_text()
    names = sorted(p.name for p in (tmp_path / "figures").glob("*.png"))
    assert names == ["trade_max_weighted_uncertainty_db.png", "trade_pole1_error_percent.png",
                     "trade_reached_threshold.png"]
    for name in names:
        assert (tmp_path / "figures" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f'src="figures/{name}"' in page
    assert "|pole 1 (1.44 Hz) frequency error| [%]" in page
    assert page.count("<tr>") == (len(spec.grid()) + 1) + (len(rows) + 1)  # summary, table
    last = [float(r["max_weighted_uncertainty_db"]) for r in rows
            if r["point"] == str(len(spec.grid()) - 1)]
    assert f"<td>{np.mean(last):.3g} ± {np.std(last, ddof=1):.2g}</td>" in page
    failed = sum(r["status"] == "failed" for r in rows)
    assert ("torque_limit must be &gt; 0 &lt;here&gt;" in page) == (failed > 0)
    assert f"{len(rows)} campaigns, {len(rows) - failed} ok, {failed} failed" in page


def test_grid_points_and_ids_index_the_product_of_axes():
    spec = parse_spec({"seeds": 2, "axis": AXES})
    expected = list(itertools.product(*(a["values"] for a in AXES)))
    assert spec.grid() == expected
    assert [p.index for p in spec.points()] == [i for i in range(len(expected)) for _ in (0, 1)]


def test_satid_report_rebuilds_the_report_of_a_trade_folder(tmp_path, capsys):
    from runs.cli import main
    from runs.trade.run import claim_folder, parse_spec, trade_table

    spec = parse_spec({"axis": [{"path": "identification.na", "values": [4, 6]}]})
    claim_folder(spec, tmp_path)
    trade_table(spec, tmp_path).start([
        {"id": "p0-s0", "point": 0, "seed": 0, "identification.na": 4, "status": "ok",
         "iterations": 2},
        {"id": "p1-s0", "point": 1, "seed": 0, "identification.na": 6, "status": "failed",
         "reason": "diverged"}])
    assert main(["report", str(tmp_path)]) == 0
    assert (tmp_path / "trade_report.html").is_file()
    assert capsys.readouterr().out.strip() == f"report written to {tmp_path / 'trade_report.html'}"


def test_a_trade_with_an_axis_value_no_point_can_take_is_refused_before_anything_runs(
        tmp_path, capsys):
    from runs.cli import main

    spec = tmp_path / "spec.toml"
    spec.write_text('seeds = 1\n[[axis]]\npath = "identification.white_noise_duration"\n'
                    "values = [-60.0]\n")
    assert main(["trade", str(spec), "--out", str(tmp_path / "trade"), "--workers", "1"]) == 2
    assert not (tmp_path / "trade").exists()
    assert capsys.readouterr().err.strip() == (
        "satid: error: axis identification.white_noise_duration = -60.0 is refused by every grid "
        "point holding it: identification.white_noise_duration must be a finite number > 0, "
        "got -60.0")
