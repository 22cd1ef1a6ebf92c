"""Trade spec: grid, ranges, derived wheel capacity and panel damping ratio, rejection of unknown
keys and paths."""

import sys
import tomllib

import numpy as np
import pytest
from threadpoolctl import threadpool_info

from runs import cli
from runs.study import StudyConfig
from runs.trade import execution as trade_exec
from runs.trade.paths import apply_values
from runs.trade.spec import load_spec, parse_spec
from tomlconfig import ConfigError

TORQUE = "spacecraft.wheels[0].torque_limit"
CAPACITY = "spacecraft.wheels[0].momentum_capacity"


def test_grid_is_the_product_of_the_axes_times_the_seeds():
    spec = parse_spec({"seeds": 2, "seed_start": 5, "axis": [
        {"path": CAPACITY, "values": [0.02, 0.05, 0.1]},
        {"path": TORQUE, "values": [0.004, 0.007]}]})
    points = spec.points()
    assert len(points) == 3 * 2 * 2
    assert [p.seed for p in points[:4]] == [5, 6, 5, 6]
    assert points[2].values == ((CAPACITY, 0.02), (TORQUE, 0.007))
    assert points[-1].id == "p5-s6" and points[-1].index == 5
    assert len({p.id for p in points}) == len(points)


def test_ranges_match_numpy_linear_and_log_spacing():
    spec = parse_spec({"axis": [
        {"path": TORQUE, "range": {"start": 0.001, "stop": 0.01, "num": 4, "scale": "log"}},
        {"path": "spacecraft.wheels[0].mass", "range": {"start": 0.1, "stop": 0.4, "num": 4}},
        {"path": "identification.na", "range": {"start": 4, "stop": 8, "num": 3}}]})
    log, linear, whole = spec.axes
    np.testing.assert_allclose(log.values, [0.001, 0.001 * 10 ** (1 / 3), 0.001 * 10 ** (2 / 3),
                                            0.01], rtol=1e-14)
    assert log.scale == "log"
    np.testing.assert_allclose(linear.values, [0.1, 0.2, 0.3, 0.4], rtol=1e-14)
    assert whole.values == (4, 6, 8) and all(type(v) is int for v in whole.values)


def test_momentum_capacity_sets_spin_inertia_over_the_speed_limit():
    study = apply_values(StudyConfig(), [(CAPACITY, 0.1)])
    wheel = study.spacecraft.wheels[0]
    assert wheel.spin_inertia == 0.1 / wheel.speed_limit
    assert wheel.momentum_capacity == pytest.approx(0.1, rel=1e-15)
    assert study.campaign_settings().momentum_capacity == pytest.approx(0.1, rel=1e-15)
    # The speed limit of the same point is applied first, whatever the order given.
    both = apply_values(StudyConfig(), [(CAPACITY, 0.1),
                                        ("spacecraft.wheels[0].speed_limit", 400.0)])
    assert both.spacecraft.wheels[0].spin_inertia == 0.1 / 400.0


def test_bad_capacity_names_the_capacity_path_and_the_rule():
    with pytest.raises(ConfigError, match=r"momentum_capacity = -0.01 N m s gives spin_inertia "
                                          r"= H / speed_limit = .* which must be > 0"):
        apply_values(StudyConfig(), [(CAPACITY, -0.01)])


def test_damping_ratio_sets_the_clamped_panels_hinge_damping_from_the_points_own_values():
    """zeta = c / (2 sqrt(k I_h)): the clamped wing's free decay, a textbook second-order
    mode, has that damping ratio; applied after the stiffness, mass and span of the point."""
    from spacecraft.config import clamped_panel_inertia

    values = [("spacecraft.panels[*].damping_ratio", 0.02), ("spacecraft.panels[1].mass", 2.0),
              ("spacecraft.panels[1].hinge_stiffness", 5.0), ("spacecraft.panels[1].size[1]", 0.7)]
    panels = apply_values(StudyConfig(), values).spacecraft.panels
    for panel in panels:
        inertia = clamped_panel_inertia(panel.mass, panel.size)
        omega = np.sqrt(panel.hinge_stiffness / inertia)
        assert panel.hinge_damping / (2.0 * inertia * omega) == pytest.approx(0.02, rel=1e-14)
    assert panels[1].hinge_damping > panels[0].hinge_damping
    # the default damping is 1 % of critical: the derived field gives it back
    default = apply_values(StudyConfig(), [("spacecraft.panels[0].damping_ratio", 0.01)])
    assert default.spacecraft.panels[0].hinge_damping == pytest.approx(
        StudyConfig().spacecraft.panels[0].hinge_damping, rel=1e-12)
    with pytest.raises(ConfigError, match=r"panels\[0\].damping_ratio = -0.1 gives hinge_damping"
                                          r" = 2 zeta sqrt\(k I_h\) = .* which must be >= 0"):
        apply_values(StudyConfig(), [("spacecraft.panels[0].damping_ratio", -0.1)])
    with pytest.raises(ConfigError, match="sets the same field as dispersion"):
        parse_spec({"dispersion": [
            {"path": "spacecraft.panels[0].hinge_damping", "distribution": "uniform",
             "low": 0.01, "high": 0.02},
            {"path": "spacecraft.panels[*].damping_ratio", "distribution": "uniform",
             "low": 0.003, "high": 0.05}]})


@pytest.mark.parametrize("path, closest", [
    ("spacecraft.wheels[0].torque_limt", "(did you mean torque_limit, torque_lsb, torque_noise?)"),
    ("spacecraft.wheelz[0].mass", "spacecraft.wheelz is not a known setting (did you mean "
                                  "wheels?)"),
    ("identification.threshold", "(did you mean threshold_db"),
    ("spacecraft.wheels[7].mass", "spacecraft.wheels[7] is out of range (the list has 3 "
                                  "entries)"),
    ("spacecraft.wheels[0].momentum_capacty", "known: axis, spin_inertia, transverse_inertia, "
     "mass, torque_limit, speed_limit, viscous_friction, coulomb_friction, stribeck_friction, "
     "stribeck_speed, friction_compensation, torque_noise, torque_lsb, static_imbalance, "
     "dynamic_imbalance, "
     "initial_speed); "
     "spacecraft.wheels[0].momentum_capacity is accepted too (it sets spin_inertia)"),
])
def test_unknown_axis_paths_are_rejected_naming_path_and_closest(path, closest):
    with pytest.raises(ConfigError) as caught:
        parse_spec({"axis": [{"path": TORQUE, "values": [0.005]}, {"path": path, "values": [1]}]})
    message = str(caught.value)
    assert message.startswith("axis[1].path names no setting: ")
    assert closest in message


def test_unknown_override_path_and_bad_override_value_are_spec_errors():
    with pytest.raises(ConfigError, match=r"overrides names no setting: identification\."
                                          r"max_iteration is not a known setting \(did you "
                                          r"mean max_iterations, "):
        parse_spec({"overrides": {"identification": {"max_iteration": 2}},
                    "axis": [{"path": TORQUE, "values": [0.005]}]})
    with pytest.raises(ConfigError, match=r"overrides give a bad value: identification\."
                                          r"max_iterations must be"):
        parse_spec({"overrides": {"identification.max_iterations": 0},
                    "axis": [{"path": TORQUE, "values": [0.005]}]})


def test_nested_and_quoted_overrides_are_applied_to_the_base_study():
    spec = parse_spec({"overrides": {"identification": {"max_iterations": 3},
                                     "spacecraft.wheels[0].mass": 0.3, CAPACITY: 0.02},
                       "axis": [{"path": TORQUE, "values": [0.005]}]})
    assert spec.study.identification.max_iterations == 3
    assert spec.study.spacecraft.wheels[0].mass == 0.3
    assert spec.study.spacecraft.wheels[0].momentum_capacity == pytest.approx(0.02, rel=1e-15)


@pytest.mark.parametrize("mapping, message", [
    ({"axes": []}, "axes is not a trade spec key (did you mean axis, samples?)"),
    ({"seed": 2, "axis": [{"path": TORQUE, "values": [1]}]}, "seed is not a trade spec key"),
    ({"axis": [{"path": TORQUE, "value": [1]}]}, "axis[0].value is not a trade spec key (did you "
                                                  "mean values, scale?)"),
    ({"axis": [{"path": TORQUE, "range": {"start": 1, "stop": 2, "n": 2}}]},
     "axis[0].range.n is not a trade spec key"),
    ({"axis": [{"path": TORQUE, "values": [1], "range": {"start": 1, "stop": 2, "num": 2}}]},
     "axis[0] must give exactly one of values"),
    ({"axis": [{"path": TORQUE, "range": {"start": -1, "stop": 2, "num": 2, "scale": "log"}}]},
     "axis[0].range needs start and stop > 0 on a log scale"),
    ({"axis": [{"path": TORQUE, "range": {"start": 1, "stop": 2, "num": 0}}]},
     "axis[0].range.num must be a whole number >= 1, got 0"),
    ({"axis": [{"path": TORQUE, "values": [1, 1]}]}, "must not repeat a value"),
    ({"axis": [{"path": TORQUE, "values": [1]}, {"path": TORQUE, "values": [2]}]},
     "axis[1].path spacecraft.wheels[0].torque_limit sets the same field as axis[0]"),
    ({"axis": [{"path": "spacecraft.wheels[0].spin_inertia", "values": [1e-4]},
               {"path": CAPACITY, "values": [0.1]}]}, "sets the same field as axis[0]"),
    ({"axis": [{"path": "run.seed", "values": [1]}]}, "give seeds and seed_start"),
    ({"seeds": 0, "axis": [{"path": TORQUE, "values": [1]}]}, "seeds must be a whole number >= 1"),
    ({"axis": []}, "axis must be one or more [[axis]] tables"),
    ({"study": 3, "axis": [{"path": TORQUE, "values": [1]}]}, 'study must be "default" or a'),
])
def test_bad_specs_are_rejected_with_the_key_and_what_is_allowed(mapping, message):
    with pytest.raises(ConfigError) as caught:
        parse_spec(mapping)
    assert message in str(caught.value)


def test_an_invalid_value_for_a_point_is_not_a_spec_error():
    spec = parse_spec({"axis": [{"path": TORQUE, "values": [-0.002, 0.007]}]})
    assert [p.values[0][1] for p in spec.points()] == [-0.002, 0.007]


def test_study_path_is_relative_to_the_spec_file_and_resolved_spec_reads_back(tmp_path):
    (tmp_path / "sub").mkdir()
    study = StudyConfig().with_value("identification.max_iterations", 3)
    (tmp_path / "sub" / "study.toml").write_text(study.to_toml())
    (tmp_path / "sub" / "trade.toml").write_text(
        'study = "study.toml"\nseeds = 2\n[[axis]]\npath = "spacecraft.wheels[0].torque_limit"\n'
        'range = {start = 0.001, stop = 0.01, num = 3, scale = "log"}\n')
    spec = load_spec(tmp_path / "sub" / "trade.toml")
    assert spec.study == study
    again = parse_spec(tomllib.loads(spec.to_toml()))
    assert again == spec
    assert again.to_toml() == spec.to_toml()


def test_cli_bad_spec_prints_one_line_and_exits_2_before_any_point(tmp_path, monkeypatch,
                                                                    capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text('seeds = 1\n[[axis]]\npath = "spacecraft.wheels[0].torque_limt"\n'
                    'values = [0.005]\n')
    out = tmp_path / "out"
    code = cli.main(["trade", str(spec), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1
    assert err == ("satid: error: axis[0].path names no setting: spacecraft.wheels[0].torque_limt"
                   " is not a known setting (did you mean torque_limit, torque_lsb, "
                   "torque_noise?)\n")
    assert not out.exists()
    missing = cli.main(["trade", str(tmp_path / "none.toml"), "--out", str(out)])
    assert missing == 2 and "cannot read trade spec" in capsys.readouterr().err


def test_points_run_with_blas_pinned_to_one_thread(monkeypatch):
    seen = []

    def probe(study, folder, report):
        seen.append([pool["num_threads"] for pool in threadpool_info()])
        raise RuntimeError("probe stops here")

    monkeypatch.setattr(trade_exec, "run_study", probe)
    outside = [pool["num_threads"] for pool in threadpool_info()]
    row = trade_exec.run_point({"id": "p0-s0", "point": 0, "seed": 3,
                                "study": StudyConfig().to_dict(), "values": [],
                                "folder": "unused", "report": False})
    assert seen and seen[0] and all(n == 1 for n in seen[0])
    assert [pool["num_threads"] for pool in threadpool_info()] == outside
    assert row["status"] == "failed" and row["reason"] == "RuntimeError: probe stops here"
    assert row["seed"] == 3 and row["wall_seconds"] >= 0.0 and row["cpu_seconds"] >= 0.0


def test_scheduler_without_dask_installed_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import now fails
    with pytest.raises(ValueError, match=r"--scheduler needs dask.distributed, which is not "
                                         r"installed; pip install 'satid\[dask\]'"), \
            trade_exec.dask_executor("tcp://127.0.0.1:1"):
        pass


def test_list_valued_axis_values_are_a_spec_error():
    with pytest.raises(ConfigError, match=r"axis\[0\]\.values must be numbers, strings"):
        parse_spec({"axis": [{"path": "identification.band_hz",
                              "values": [[0.05, 5.0], [0.1, 4.0]]}]})
