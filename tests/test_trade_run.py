"""Trade execution: local pool vs Dask, agreement with a direct campaign, resume, failed points."""

import csv
import json
import shutil
from dataclasses import dataclass

import pytest

from runs import cli
from runs.campaign import run_study
from runs.trade.run import (
    TABLE_FILE,
    TradeSpec,
    claim_folder,
    load_spec,
    parse_spec,
    run_trade,
    trade_table,
)
from runs.trade.table import TIMING

INERTIA = "spacecraft.wheels[0].spin_inertia"
TORQUE = "spacecraft.wheels[0].torque_limit"
SHORT = {"identification": {"white_noise_duration": 60.0, "chirp_duration": 60.0,
                            "experiment_duration": 60.0, "max_iterations": 2}}
GRID = {"overrides": SHORT, "axis": [{"path": INERTIA, "values": [4e-5, 7.96e-5]},
                                     {"path": TORQUE, "values": [0.004, 0.007]}]}


def _without_timing(rows):
    return [{k: v for k, v in row.items() if k not in TIMING} for row in rows]


def _read(path):
    with path.open(newline="") as stream:
        return list(csv.DictReader(stream))


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The 2 x 2 trade run once on the local process pool."""
    out = tmp_path_factory.mktemp("local")
    spec = parse_spec(GRID)
    return spec, out, run_trade(spec, out, workers=2)


def test_local_pool_runs_every_point_and_rows_match_their_run_folders(local):
    spec, out, result = local
    assert result.ran == [p.id for p in spec.points()]
    assert _read(out / TABLE_FILE) == result.rows
    for row, point in zip(result.rows, spec.points(), strict=True):
        assert row["status"] == "ok" and row["id"] == point.id
        assert (float(row[INERTIA]), float(row[TORQUE])) == tuple(v for _, v in point.values)
        summary = json.loads((out / "points" / point.id / "summary.json").read_text())
        assert int(row["iterations"]) == summary["iterations"] == 2
        assert float(row["experiment_seconds"]) == summary["experiment_seconds"] == 120.0
        assert float(row["max_weighted_uncertainty_db"]) == summary["max_weighted_uncertainty_db"]
        assert row["reached_threshold"] == ("yes" if summary["reached_threshold"] else "no")
        accept = (summary["reached_threshold"] and summary["residual_tests"]["passed"]
                  and summary["fit_percent"] > 0.0)
        assert row["verdict"] == ("ACCEPT" if accept else "CHECK")
        errors = {m["kind"]: m for m in summary["mode_errors"]}
        assert float(row["pole1_hz"]) == errors["pole"]["identified_hz"]
        assert float(row["zero1_error_percent"]) == errors["zero"]["error_percent"]
        torque = float(row["max_applied_torque_nm"])
        assert 0.0 < torque <= float(row[TORQUE]) * (1 + 1e-12)
        assert float(row["torque_fraction"]) == torque / float(row[TORQUE])
        assert 0.0 < float(row["wheel_speed_fraction"]) < 1.0


def test_a_trade_row_equals_the_campaign_run_directly(local, tmp_path):
    spec, _, result = local
    point = spec.points()[1]
    study = spec.study.with_value(INERTIA, 4e-5).with_value(TORQUE, 0.007)
    campaign, summary = run_study(study, tmp_path / "direct", report=False)
    row = result.rows[1]
    assert row["id"] == point.id
    assert float(row["max_weighted_uncertainty_db"]) == summary["max_weighted_uncertainty_db"]
    speed = max(e.metadata["max_wheel_speed"] for e in campaign.experiments)
    assert float(row["max_wheel_speed_rad_s"]) == speed
    assert float(row["wheel_speed_fraction"]) == speed / study.spacecraft.wheels[0].speed_limit


def test_dask_local_cluster_gives_the_same_table(local, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    spec, _, reference = local
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp", host="127.0.0.1",
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:
        result = run_trade(spec, tmp_path, executor=client.get_executor(pure=False))
    assert _without_timing(result.rows) == _without_timing(reference.rows)
    assert _without_timing(_read(tmp_path / TABLE_FILE)) == _without_timing(reference.rows)


class _KilledError(Exception):
    pass


def test_rerun_after_a_kill_runs_only_the_unfinished_points(local, tmp_path):
    spec, _, reference = local
    seen = []

    def kill_after_first(row):
        seen.append(row["id"])
        raise _KilledError

    with pytest.raises(_KilledError):
        run_trade(spec, tmp_path, workers=2, on_row=kill_after_first)
    before = {r["id"]: r for r in _read(tmp_path / TABLE_FILE)}
    assert list(before) == seen
    stamps = {i: (tmp_path / "points" / i / "summary.json").stat().st_mtime_ns for i in before}
    result = run_trade(spec, tmp_path, workers=2)
    assert result.ran == [p.id for p in spec.points() if p.id not in before]
    for point_id, row in before.items():
        finished = next(r for r in result.rows if r["id"] == point_id)
        assert finished == row  # same wall time: not recomputed
        assert (tmp_path / "points" / point_id / "summary.json").stat().st_mtime_ns == \
            stamps[point_id]
    assert _without_timing(result.rows) == _without_timing(reference.rows)


def test_point_stopped_mid_campaign_resumes_from_its_run_folder(local, tmp_path):
    spec, out, reference = local
    shutil.copytree(out, tmp_path, dirs_exist_ok=True)
    victim = spec.points()[2].id
    folder = tmp_path / "points" / victim
    for name in ("summary.json", "truth.json", "iterations/02.json", "experiments/02.npz"):
        (folder / name).unlink()
    first = (folder / "experiments" / "01.npz").stat().st_mtime_ns
    rows = [r for r in _read(tmp_path / TABLE_FILE) if r["id"] != victim]
    with (tmp_path / TABLE_FILE).open("w", newline="") as stream:
        writer = csv.DictWriter(stream, list(reference.rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
        stream.write("p2-s0,2,0,7.96e-05,0.004,o")  # a row torn by the kill
    result = run_trade(spec, tmp_path, workers=1)
    assert result.ran == [victim]
    assert (folder / "experiments" / "01.npz").stat().st_mtime_ns == first  # replayed
    assert (folder / "experiments" / "02.npz").exists()
    assert _without_timing(result.rows) == _without_timing(reference.rows)
    assert _without_timing(_read(tmp_path / TABLE_FILE)) == _without_timing(reference.rows)


@dataclass(frozen=True)
class _SomePoints(TradeSpec):
    """The trade, running only its points ``chosen`` (as the generalization benchmark's
    ``--draws`` does)."""

    chosen: tuple[int, ...] = ()

    def points(self):
        return [p for p in super().points() if p.index in self.chosen]


def test_a_spec_running_some_points_keeps_the_other_rows(local, tmp_path):
    """Running points 1 and 3 into a folder that holds rows of points 0 and 3 keeps point
    0's row, runs point 1 only, and leaves the table in point order; the result holds the
    chosen points' rows only.  (The folder is a copy of the 2 x 2 trade with points 1 and 2
    removed, so nothing runs but point 1.)"""
    spec, out, reference = local
    shutil.copytree(out, tmp_path, dirs_exist_ok=True)
    kept = [reference.rows[0], reference.rows[3]]
    trade_table(spec, tmp_path).start(kept)
    for row in reference.rows[1:3]:
        shutil.rmtree(tmp_path / "points" / row["id"])
    some = _SomePoints(**{f: getattr(spec, f) for f in spec.__dataclass_fields__}, chosen=(1, 3))
    result = run_trade(some, tmp_path, workers=1)
    assert result.ran == [reference.rows[1]["id"]]
    assert [r["id"] for r in result.rows] == [reference.rows[i]["id"] for i in (1, 3)]
    table = _read(tmp_path / TABLE_FILE)
    assert [r["id"] for r in table] == [reference.rows[i]["id"] for i in (0, 1, 3)]
    assert table[0] == reference.rows[0] and table[2] == reference.rows[3]
    assert _without_timing(table[1:2]) == _without_timing(reference.rows[1:2])


def test_a_different_spec_into_the_same_folder_is_refused(local):
    spec, out, _ = local
    other = parse_spec({**GRID, "seeds": 2})
    with pytest.raises(ValueError, match=r"holds a different trade spec .*trade_spec.toml"):
        claim_folder(other, out)
    with pytest.raises(ValueError, match="holds a different trade spec"):
        run_trade(other, out, workers=1)
    assert load_spec(out / "trade_spec.toml") == spec


def test_a_value_no_point_can_take_is_refused_before_the_trade_starts(tmp_path, monkeypatch,
                                                                      capsys):
    spec = tmp_path / "trade.toml"
    spec.write_text(
        "[overrides]\nidentification.max_iterations = 1\n"
        '[[axis]]\npath = "spacecraft.wheels[0].torque_limit"\n'
        "range = {start = -0.002, stop = 0.007, num = 2}\n")
    out = tmp_path / "out"
    assert cli.main(["trade", str(spec), "--out", str(out), "--workers", "1"]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert error == ["satid: error: axis spacecraft.wheels[0].torque_limit = -0.002 is refused by "
                     "every grid point holding it: spacecraft.wheels[0].torque_limit must be > 0, "
                     "got -0.002"]
    assert not out.exists()  # nothing written before the spec is validated


def test_invalid_point_fails_alone_through_the_cli(tmp_path, monkeypatch, capsys):
    """Only the combination (200 s dwells, at most 120 s) is invalid: that point fails alone."""
    spec = tmp_path / "trade.toml"
    spec.write_text(
        "[overrides]\nidentification.white_noise_duration = 60.0\n"
        "identification.chirp_duration = 60.0\nidentification.max_iterations = 1\n"
        '[[axis]]\npath = "identification.experiment_duration"\nvalues = [60.0, 200.0]\n'
        '[[axis]]\npath = "identification.max_experiment_duration"\nvalues = [300.0, 120.0]\n')
    out = tmp_path / "out"
    assert cli.main(["trade", str(spec), "--out", str(out), "--workers", "1",
                     "--point-reports"]) == 0
    captured = capsys.readouterr()
    rows = _read(out / TABLE_FILE)
    assert [r["status"] for r in rows] == ["ok", "ok", "ok", "failed"]
    reason = ("identification.max_experiment_duration must be >= experiment_duration 200 s, "
              "got 120.0")
    assert rows[3]["reason"] == reason
    assert rows[0]["iterations"] == "1" and rows[0]["experiment_seconds"] == "60.0"
    assert not (out / "points" / rows[3]["id"]).exists()
    assert all((out / "points" / r["id"] / "report.html").exists() for r in rows[:3])
    assert f"4/4 p3-s0 FAILED: {reason}" in captured.err
    assert f"failed point p3-s0: {reason}" in captured.out
    table = captured.out.splitlines()
    assert table[1].split()[:3] == ["60", "300", "1/1"]
    assert table[4].split()[:3] == ["200", "120", "0/1"]
    page = (out / "trade_report.html").read_text()
    assert reason.replace(">", "&gt;") in page
    pngs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert "trade_max_weighted_uncertainty_db.png" in pngs
    assert all(f'src="figures/{name}"' in page for name in pngs)
    # Rerunning the same command computes nothing and keeps the table.
    assert cli.main(["trade", str(spec), "--out", str(out), "--workers", "1"]) == 0
    assert _read(out / TABLE_FILE) == rows
    assert "[" not in capsys.readouterr().err  # no progress lines: no point ran
