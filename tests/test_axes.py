"""[run] axes: validation, the x-only default unchanged, and a three-axis campaign's inertia."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from runs import axes
from runs.axes import axis_plans
from runs.campaign import run_study
from runs.study import StudyConfig
from spacecraft import SpacecraftConfig, linear_model, modes
from spacecraft.disturbances import rigid_inertia
from spacecraft.linear import inertia_tensor
from spacecraft.tree import tree_layout
from tomlconfig import ConfigError

SHORT = {"identification": {"white_noise_duration": 60.0, "max_iterations": 1}}
THREE = {"identification": {"white_noise_duration": 60.0, "max_iterations": 4},
         "run": {"axes": ["x", "y", "z"]}}
"""Room for the rigid axes' validated stop (seed 0: y and z stop at iteration 3)."""


@pytest.mark.parametrize("axes", [["x", "w"], ["x", "y", "x"], [], ["X"]])
def test_bad_axes_are_refused_naming_the_field(axes):
    with pytest.raises(ConfigError, match=r"^run\.axes must list distinct body axes"):
        StudyConfig.from_dict({"run": {"axes": axes}})


def test_bad_axes_exit_2_with_one_line(tmp_path):
    study = tmp_path / "study.toml"
    study.write_text('[run]\naxes = ["x", "q"]\n')
    done = subprocess.run([sys.executable, "-m", "runs.cli", "run", str(study), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "run.axes" in done.stderr
    assert not (tmp_path / "out").exists()


def test_an_identified_axis_needs_its_wheel_along_it():
    wheels = [{}, {"axis": [0.0, 0.0, 1.0]}, {}]
    with pytest.raises(ConfigError, match=r"spacecraft\.wheels\[1\]\.axis must be along body y"):
        StudyConfig.from_dict({"run": {"axes": ["x", "y"]}, "spacecraft": {"wheels": wheels}})


def test_the_y_and_z_axes_are_rigid_and_their_inertia_is_the_analytic_one():
    """Second method: parallel-axis sum of the tree's bodies less each rotor's spin inertia."""
    config = SpacecraftConfig()
    assert [m.kind for m in modes(linear_model(config, axis="x"))] == ["pole", "zero"]
    assert modes(linear_model(config, axis="y")) == [] == modes(linear_model(config, axis="z"))
    analytic = rigid_inertia(tree_layout(config)) - np.diag(
        [w.spin_inertia for w in config.wheels])
    np.testing.assert_allclose(inertia_tensor(config), analytic, rtol=1e-9, atol=1e-12)
    study = StudyConfig.from_dict({"run": {"axes": ["x", "y", "z"]}})
    assert [(p.rigid, p.settings.white_noise_duration) for p in axis_plans(study, "r")] == [
        (False, 120.0), (True, 60.0), (True, 60.0)]


def test_a_rigid_axis_searches_from_the_gyro_span_within_what_its_record_supports():
    """Fixed orders are the flexible axis's; the rigid axis searches from the G364's span (4
    periods), and a max_order its 60 s record cannot support (ARMAX: 38 at 1200 samples) is
    lowered to the automatic limit (AUTO_MAX_ORDER, 20), not refused."""
    study = StudyConfig.from_dict({"run": {"axes": ["x", "y"]}, "identification": {
        "order_selection": "fixed", "max_order": 60}})
    flexible, rigid = (plan.settings for plan in axis_plans(study, "r"))
    assert (flexible.order_selection, flexible.orders()) == ("fixed", (8, 8, 8, 1))
    assert (rigid.order_selection, rigid.criterion) == ("auto", "bic")
    assert (rigid.start_order(), rigid.largest_order()) == (4, 20)


def test_a_rigid_axis_keeps_every_experiment_at_the_shortest_record():
    """The flexible axis sizes its dwells from the uncertainty left (adaptive_duration, the
    default since fe20e6a); a rigid axis does not: every experiment lasts the 60 s its band
    allows (with the sizing, 41 of 1113 rigid experiments of the physical benchmark's draws
    ran 63-600 s)."""
    study = StudyConfig.from_dict({"run": {"axes": ["x", "y", "z"]}})
    flexible, *rigid = (plan.settings for plan in axis_plans(study, "r"))
    assert flexible.adaptive_duration
    for settings in rigid:
        assert not settings.adaptive_duration
        assert settings.experiment_duration == settings.white_noise_duration == 60.0


def test_a_rigid_axis_that_lowers_max_order_says_so_in_the_runs_warnings(monkeypatch):
    """One line naming max_order and the value used, in the rigid axis's plan and in the
    warnings inertia_rows hands to summary.json (before the fit's own); none when the
    study's max_order fits the record, or is automatic."""
    study = StudyConfig.from_dict({"run": {"axes": ["x", "y"]},
                                   "identification": {"max_order": 60}})
    plans = axis_plans(study, "r")
    assert plans[0].warnings == ()
    assert plans[1].warnings == ("identification.max_order = 60 is more than axis y's "
                                 "rigid-axis records of 60 s support: max_order = 20 is used "
                                 "on that axis",)
    monkeypatch.setattr(axes, "rigid_inertia_rows", lambda *args: ([], ["fit note"]))
    results = [SimpleNamespace(model=None)] * 2
    assert axes.inertia_rows(study, plans, results, truth=True)[1] == [
        plans[1].warnings[0], "fit note"]
    for max_order in (0, 12):
        quiet = study.with_value("identification.max_order", max_order)
        assert [p.warnings for p in axis_plans(quiet, "r")] == [(), ()]


def test_the_lowered_max_order_reaches_the_log_and_the_summary(tmp_path):
    """The whole route: a short x + y run (one 60 s experiment each) with max_order = 30
    (x's record supports 38, the rigid y axis's automatic limit is 20) logs the warning when
    axis y starts and lists it in summary.json warnings."""
    study = StudyConfig.from_dict({**SHORT, "run": {"axes": ["x", "y"]},
                                   "identification": {**SHORT["identification"],
                                                      "max_order": 30}})
    lines = []
    _, summary = run_study(study, tmp_path / "run", log=lines.append, report=False)
    warning = axis_plans(study, "r")[1].warnings[0]
    assert f"WARNING: {warning}" in lines
    assert lines.index(f"WARNING: {warning}") == lines.index("axis y (wheel 1, rigid: short "
                                                             "experiments)") + 1
    assert summary["warnings"].count(warning) == 1


def test_x_only_default_keeps_its_folder_and_summary_keys(tmp_path):
    study = StudyConfig.from_dict(SHORT)
    _, summary = run_study(study, tmp_path / "run", report=False)
    assert "axes" not in summary  # one axis: no per-axis table, no rigid-axis inertia rows
    assert not [row for row in summary.get("physical", [])
                if row["name"] in ("inertia_yy", "inertia_zz", "inertia_xy", "inertia_xz",
                                   "inertia_yz")]
    assert not (tmp_path / "run" / "axes").exists() and not (tmp_path / "run" / "rates").exists()
    assert summary["signals"]["input_name"] == "x-wheel torque command"


@pytest.fixture(scope="module")
def three_axes(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("axes") / "run"
    study = StudyConfig.from_dict(THREE)
    _, summary = run_study(study, out, report=False)
    return out, summary


def test_three_axis_campaign_identifies_inertia_yy_and_zz_within_4_sd(three_axes):
    """One draw: |error| < 4 sd fails with probability 6e-5 per entry if the sd is right (the
    calibration itself: tests/test_inertia.py and benchmarks/inertia.py)."""
    _, summary = three_axes
    found = {row["name"]: row for row in summary["physical"]}
    assert len(found) == len(summary["physical"])  # each name once
    assert {"inertia_yy", "inertia_zz", "inertia_xy", "inertia_xz", "inertia_yz"} <= set(found)
    for name in ("inertia_yy", "inertia_zz", "inertia_xy", "inertia_xz", "inertia_yz"):
        row = found[name]
        assert row["unit"] == "kg m^2" and row["sd"] > 0
        assert abs(row["value"] - row["truth"]) < 4 * row["sd"], row
    assert found["inertia_yy"]["sd"] < 0.01 * found["inertia_yy"]["truth"]
    assert found["inertia_zz"]["sd"] < 0.01 * found["inertia_zz"]["truth"]


def test_the_rigid_axes_stop_on_a_valid_model_after_short_experiments(three_axes):
    """The validated stop on y and z: below the threshold, every check of the last
    iteration passed (fresh data included), each experiment the shortest the band allows.
    The fixed ARMAX(1, 4, 1) of before held neither the x wheel's gyroscopic pair nor the
    gyro's coloured noise: whiteness failed at every iteration and both axes ran to the
    limit."""
    out, _ = three_axes
    for axis in ("y", "z"):
        folder = out / "axes" / axis
        stored = json.loads((folder / "summary.json").read_text())
        assert stored["stop_reason"] == "threshold", (axis, stored["stop_reason"])
        assert stored["verdict"]["status"] == "ACCEPT"
        assert stored["experiment_seconds"] == 60.0 * stored["iterations"]
        last = json.loads((folder / "iterations" / f"{stored['iterations']:02d}.json")
                          .read_text())
        assert [check["passed"] for check in last["validation"]["checks"]] == [True] * 4


def test_three_axis_folder_layout_and_per_axis_summaries(three_axes):
    out, summary = three_axes
    assert sorted(summary["axes"]) == ["x", "y", "z"]
    assert summary["axes"]["x"]["mode_errors"] == summary["mode_errors"]
    for axis in ("y", "z"):
        folder = out / "axes" / axis
        stored = json.loads((folder / "summary.json").read_text())
        assert stored["signals"]["output_name"] == f"gyro {axis} delta angle"
        assert stored["truth_modes"] == []
        assert len(list((folder / "rates").glob("*.npz"))) == stored["iterations"]
    assert (out / "rates" / "01.npz").exists()


def test_three_axis_resume_gives_the_same_bits(three_axes, tmp_path):
    out, summary = three_axes
    copy = tmp_path / "copy"
    subprocess.run(["cp", "-r", str(out), str(copy)], check=True)
    for path in (copy / "axes" / "z").glob("*/01.*"):
        path.unlink()  # z's experiment lost: measured again from its seed
    for path in (copy / "axes" / "z" / "iterations").glob("*.json"):
        path.unlink()
    _, again = run_study(StudyConfig.from_dict(THREE), copy, report=False)
    assert again["physical"] == summary["physical"]
    assert again["axes"]["z"]["modes"] == summary["axes"]["z"]["modes"]


def test_the_inertia_does_not_follow_a_tilted_wheel():
    """J is the body's: tilting the y wheel from e to a turns its rotor, adding
    (I_s - I_t)(a a^T - e e^T) to the whole body, and moves the spin inertia the torque-driven
    rotor leaves out from I_s e e^T to I_s a a^T: together I_t (e e^T - a a^T)."""
    aligned = SpacecraftConfig()
    axis = np.array([0.3, 0.95, 0.0]) / np.hypot(0.3, 0.95)
    wheels = [dataclasses.replace(w, axis=tuple(axis) if i == 1 else w.axis)
              for i, w in enumerate(aligned.wheels)]
    tilted = dataclasses.replace(aligned, wheels=tuple(wheels))
    transverse = aligned.wheels[1].transverse_inertia
    expected = inertia_tensor(aligned) + transverse * (np.outer([0, 1, 0], [0, 1, 0])
                                                       - np.outer(axis, axis))
    np.testing.assert_allclose(inertia_tensor(tilted), expected, rtol=1e-8, atol=1e-10)


def test_rigidity_is_decided_by_geometry_not_by_the_hinges():
    """A hinge stiffness that puts the wing mode out of the band (or anywhere) changes
    nothing: the decision reads only the geometry, never the stiffness a trade draws."""
    base = StudyConfig.from_dict({"run": {"axes": ["x", "y", "z"]}})
    stiff = base.with_value("spacecraft.panels[0].hinge_stiffness", 30.0).with_value(
        "spacecraft.panels[1].hinge_stiffness", 0.3)  # wing modes at 2.5 Hz and 0.25 Hz
    assert [p.rigid for p in axis_plans(stiff, "r")] == [p.rigid for p in axis_plans(base, "r")]
    assert [p.rigid for p in axis_plans(base, "r")] == [False, True, True]


def test_the_inertia_fit_holds_p_xx_at_the_grey_box_inertia_xx(three_axes):
    """One estimator of J_xx per run: the rigid axes' fit is given the x axis's grey-box
    inertia_xx, so the run reports that one value (and no second inertia_xx row)."""
    _, summary = three_axes
    rows = [row for row in summary["physical"] if row["name"] == "inertia_xx"]
    assert len(rows) == 1
    grey = json.loads((three_axes[0] / "physical_model.json").read_text())
    assert rows[0]["value"] == grey["values"][grey["names"].index("inertia_xx")]
