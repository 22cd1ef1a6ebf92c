"""``satid export``: the final model as JSON, MATLAB .mat and CSV, checked by reading them back."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.io
from scipy import signal

from identification import BjModel, Experiment, fit_bj, load_model
from runs.cli import main
from runs.store import RunFolder


def _folder(tmp_path):
    rng = np.random.default_rng(0)
    u, e = rng.standard_normal(2000), 0.05 * rng.standard_normal(2000)
    y = signal.lfilter([0.0, 0.5], [1.0, -0.9], u) + signal.lfilter([1.0], [1.0, -0.7], e)
    model = fit_bj(Experiment(u, y, 0.1), 1, 0, 1, 1, integrator=False)
    folder = tmp_path / "run"
    folder.mkdir()
    RunFolder(folder).save_model(model)
    (folder / "iterations").mkdir()
    f_hz = np.geomspace(0.01, 4.9, 50)
    (folder / "iterations" / "01.json").write_text(json.dumps(
        {"index": 1, "model": json.loads(model.to_json()), "f_hz": f_hz.tolist()}))
    return folder, model, f_hz


def test_json_mat_and_csv_hold_the_model_and_its_response(tmp_path, capsys):
    folder, model, f_hz = _folder(tmp_path)
    for fmt in ("json", "mat", "csv"):
        assert main(["export", str(folder), "--format", fmt]) == 0
    assert isinstance(load_model(folder / "model_export.json"), BjModel)
    mat = scipy.io.loadmat(folder / "model_export.mat")
    np.testing.assert_array_equal(mat["F"][0], model.f)
    np.testing.assert_array_equal(mat["B"][0], model.b)
    np.testing.assert_array_equal(mat["Covariance"], model.parameter_covariance)
    assert float(mat["Ts"][0, 0]) == 0.1 and str(mat["Structure"][0]) == "bj"
    G, sigma = model.frequency_response_uncertainty(f_hz)
    np.testing.assert_array_equal(mat["G"][:, 0], G)
    np.testing.assert_array_equal(mat["sigma_G"][:, 0], sigma)
    table = np.loadtxt(folder / "model_export.csv", delimiter=",", skiprows=2)
    np.testing.assert_array_equal(table[:, 0], f_hz)
    np.testing.assert_array_equal(table[:, 1], np.abs(G))
    np.testing.assert_array_equal(table[:, 3], sigma)
    np.testing.assert_array_equal(table[:, 4], model.disturbance_spectrum(f_hz))
    assert "model exported to" in capsys.readouterr().out


@pytest.mark.parametrize(("argv", "message"), [
    (["export", "{missing}"], "no model.json and no iterations/NN.json"),
    (["export", "{run}", "--out", "{missing}/x.csv", "--format", "csv"], "--out: folder"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    folder, _, _ = _folder(tmp_path)
    argv = [a.format(missing=tmp_path / "nothing", run=folder) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
