"""The spacecraft's physical parametrisation against independent references: the Exudyn
linearisation (the hub-with-wings model), the study's values (identification from data read
exactly through the gyro), and where the parameters show (summary, report, export)."""

from __future__ import annotations

import dataclasses
import io
import json

import numpy as np
import pytest
import scipy.io

from gyro import Gyro, GyroConfig
from identification import Experiment, fit_armax
from identification.excitation import ActuatorLimits, log_chirp, white_noise
from runs.campaign import run_study
from runs.commands.export import export_model, read_model, read_physical
from runs.experimenters.truth import sampled_output
from runs.physical import (
    identify_physical,
    physical_rows,
    physical_truth,
    roll_model,
    wing_geometry,
)
from runs.report import page
from runs.report import physical as report_physical
from runs.study import StudyConfig
from spacecraft import SpacecraftConfig, frequency_response, linear_model

PERIOD = 0.05


def _two_wings(k0: float, k1: float, mass0: float = 1.0) -> SpacecraftConfig:
    config = SpacecraftConfig()
    first, second = config.panels
    return dataclasses.replace(config, panels=(
        dataclasses.replace(first, hinge_stiffness=k0, mass=mass0),
        dataclasses.replace(second, hinge_stiffness=k1)))


def _hinge(truth: dict[str, float], index: str) -> tuple[float, float, float]:
    return tuple(truth[f"spacecraft.panels[{index}].hinge_{part}"]
                 for part in ("inertia", "stiffness", "damping"))


@pytest.mark.parametrize("config", [SpacecraftConfig(), _two_wings(2.0, 4.5, mass0=1.3)])
def test_hub_with_wings_model_equals_the_exudyn_linearisation(config):
    truth = physical_truth(config)
    wings, mass = wing_geometry(config)
    tied = len({(p.mass, p.hinge_stiffness, p.hinge_damping) for p in config.panels}) == 1
    hinge = [_hinge(truth, "*")] if tied else [_hinge(truth, "0"), _hinge(truth, "1")]
    model = roll_model(truth["inertia_xx"], hinge, wings, mass, tied=tied)
    f = np.geomspace(0.01, 8.0, 60)
    ratio = frequency_response(model, f) / frequency_response(linear_model(config), f)
    assert np.max(np.abs(ratio - 1.0)) < 1e-7


def _campaign_like(config: SpacecraftConfig, seed: int) -> list[Experiment]:
    """A white-noise and a chirp record through the exact truth model, with gyro noise."""
    gyro = GyroConfig()
    plant = linear_model(config)
    limits = ActuatorLimits(0.007, 0.05)
    rng = np.random.default_rng(seed)
    out = []
    for index, excitation in enumerate((white_noise((0.05, 5.0), 120.0, PERIOD, limits, rng),
                                        log_chirp((0.05, 5.0), 120.0, PERIOD, limits))):
        still = np.zeros(((len(excitation) + 1) * 2, 3))
        noise = Gyro(gyro, np.random.default_rng([seed, index])).measure(
            still, PERIOD / 2).delta_angle[: len(excitation), 0]
        y = sampled_output(plant, gyro, PERIOD, excitation.u) + noise
        out.append(Experiment(excitation.u, y, PERIOD))
    return out


@pytest.mark.parametrize(("config", "tied"), [(SpacecraftConfig(), True),
                                              (_two_wings(2.0, 4.0), False)])
def test_identified_parameters_cover_the_study_values(config, tied):
    data = _campaign_like(config, 3)
    black_box = fit_armax(data, 8, 8, 8, 1)
    result = identify_physical(data, black_box, config, GyroConfig(), (0.05, 5.0))
    assert result.tied is tied
    assert result.model.converged and not result.model.warnings
    truth = physical_truth(config, result.order)
    for name, value in result.model.parameters.items():
        assert abs(value - truth[name]) < 4.0 * result.model.sd[name], name
        assert result.model.sd[name] < 0.01 * truth[name], name
    if not tied:  # each wing is told apart: the stiffer one is panels[1]
        assert result.split_statistic > result.split_bound


def test_rows_carry_units_truth_and_the_fit_flags():
    config = SpacecraftConfig()
    data = _campaign_like(config, 4)
    result = identify_physical(data, fit_armax(data, 8, 8, 8, 1), config, GyroConfig(),
                               (0.05, 5.0))
    rows, warnings = physical_rows(result, physical_truth(config))
    assert [r["unit"] for r in rows] == ["kg m^2", "kg m^2", "N m/rad", "N m s/rad"]
    assert all(r["flag"] == "ok" and r["truth"] is not None for r in rows) and warnings == []
    flagged = dataclasses.replace(result, model=dataclasses.replace(
        result.model, warnings=("grey-box parameter x is at its bound",)))
    rows, warnings = physical_rows(flagged, None)
    assert all(r["flag"] == "check" and r["truth"] is None for r in rows)
    assert warnings == ["physical parameters: grey-box parameter x is at its bound"]


def test_run_summary_report_and_export_hold_the_physical_parameters(tmp_path):
    study = StudyConfig.from_dict({"identification": {"white_noise_duration": 60.0,
                                                      "max_iterations": 1}})
    _, summary = run_study(study, tmp_path, report=False)
    names = [row["name"] for row in summary["physical"]]
    assert names[0] == "inertia_xx" and "spacecraft.panels[*].hinge_stiffness" in names
    assert "Physical parameters</h2>" in "".join(page._physical_section(summary))
    [(stem, build, _)] = report_physical.figure_plan(summary)
    assert stem == "physical" and len(build().axes[0].lines) >= len(names)
    model, f_hz = read_model(tmp_path)
    physical = read_physical(tmp_path)
    document = json.loads(export_model(model, f_hz, "json", physical))
    assert [r["name"] for r in document["physical"]] == names
    assert np.array(document["physical_state_space"]["A"]).shape == (3, 3)
    mat = scipy.io.loadmat(io.BytesIO(export_model(model, f_hz, "mat", physical)))
    np.testing.assert_array_equal(mat["PhysicalValues"][0],
                                  [r["value"] for r in summary["physical"]])
    csv = export_model(model, f_hz, "csv", physical).decode()
    assert "# inertia_xx," in csv and "# physical state space A = " in csv
