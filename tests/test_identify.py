"""``satid identify``: a model from a data file, written as a one-iteration run folder."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from identification import Experiment, write_csv
from runs import measured
from runs.commands import identify as identify_command
from runs.report.page import read_run
from runs.store import RunFolder

DAISY = str(Path(__file__).resolve().parent / "data" / "daisy-robot-arm.csv")
DT = 0.1
F_MODE, ZETA = 1.2, 0.03


def _resonant_data(path, n=2000, seed=0, time_column=True):
    """A lightly damped mode, ZOH-discretised, driven by white noise, with white output noise."""
    w = 2 * math.pi * F_MODE
    num, den, _ = signal.cont2discrete(([w * w], [1.0, 2 * ZETA * w, w * w]), DT, method="zoh")
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    y = signal.lfilter(np.ravel(num), den, u) + 0.02 * rng.standard_normal(n) + 3.0
    write_csv(Experiment(u + 1.0, y, DT), path, time_column=time_column)


def _parse(argv):
    parser = argparse.ArgumentParser()
    identify_command.add_arguments(parser)
    return parser.parse_args(argv)


def test_identifies_a_known_mode_and_writes_a_run_folder(tmp_path):
    _resonant_data(tmp_path / "d.csv")
    record, summary = measured.identify_file(
        tmp_path / "d.csv", tmp_path / "run", orders=(2, 3, 2, 0), band_hz=(0.2, 4.0),
        report=False)
    poles = [m for m in record.model.modes() if m.kind == "pole"]
    assert len(poles) == 1
    assert poles[0].frequency_hz == pytest.approx(F_MODE, rel=0.01)
    assert poles[0].damping == pytest.approx(ZETA, abs=0.01)
    folder = RunFolder(tmp_path / "run")
    stored = folder.iterations()[0]
    assert stored["index"] == 1 and stored["excitation"]["kind"] == "measured"
    assert stored["model"]["a"] == record.model.a.tolist()
    assert folder.experiments()[0].u.mean() == pytest.approx(0.0, abs=1e-12)  # detrended
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["iterations"] == 1
    assert summary["band_hz"] == [0.2, 4.0] and summary["modes"][0]["kind"] == "pole"
    run = read_run(tmp_path / "run")
    assert np.array_equal(run.model.a, record.model.a)


def test_signal_units_come_from_the_csv_header(tmp_path):
    rng = np.random.default_rng(1)
    u = rng.standard_normal(800)
    write_csv(Experiment(u, signal.lfilter([0.0, 0.5], [1.0, -0.8], u), DT), tmp_path / "v.csv",
              units={"u": "V", "y": "m/s"})
    _, summary = measured.identify_file(tmp_path / "v.csv", tmp_path / "run",
                                                orders=(1, 1, 1, 1), report=False)
    assert summary["signals"] == {"input_name": "u", "input_unit": "V", "output_name": "y",
                                  "output_unit": "m/s"}
    _resonant_data(tmp_path / "plain.csv", n=600)
    _, plain = measured.identify_file(tmp_path / "plain.csv", tmp_path / "run2",
                                              orders=(2, 3, 2, 0), report=False)
    assert plain["signals"]["input_unit"] == plain["signals"]["output_unit"] == ""


def test_report_is_written(tmp_path):
    _resonant_data(tmp_path / "d.csv", n=600)
    measured.identify_file(tmp_path / "d.csv", tmp_path / "run", orders=(2, 3, 2, 0))
    assert (tmp_path / "run" / "report.html").stat().st_size > 0
    assert (tmp_path / "run" / "figures" / "bode.png").exists()
    assert (tmp_path / "run" / "figures" / "residuals.png").exists()


def test_daisy_robot_arm_needs_dt_then_identifies(tmp_path, capsys):
    with pytest.raises(ValueError, match="--dt on the command line"):
        identify_command.execute(_parse([DAISY, "--out", str(tmp_path / "a"), "--no-report"]))
    code = identify_command.execute(_parse([DAISY, "--dt", "1", "--orders", "auto",
                                            "--out", str(tmp_path / "b"), "--no-report"]))
    assert code == 0
    printed = capsys.readouterr().out
    assert "ARMAX na=" in printed and "1024 samples" in printed and "pole" in printed
    assert "structure search: smallest BIC among the candidates that pass the checks" in printed
    assert sum(line.startswith("* ") for line in printed.splitlines()) == 1
    # The arm's lightly damped resonances: the selected model has several in band.
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert sum(m["kind"] == "pole" and m["damping"] < 0.1 for m in summary["modes"]) >= 2


def test_same_file_same_bits(tmp_path):
    _resonant_data(tmp_path / "d.csv", n=500, time_column=False)
    first, _ = measured.identify_file(tmp_path / "d.csv", tmp_path / "a", dt=DT,
                                              report=False)
    second, _ = measured.identify_file(tmp_path / "d.csv", tmp_path / "b", dt=DT,
                                               report=False)
    assert np.array_equal(first.model.a, second.model.a)
    assert np.array_equal(first.model.parameter_covariance, second.model.parameter_covariance)


@pytest.mark.parametrize(("values", "message"), [
    (["8", "8", "8"], "--orders must be 'auto' or 4 whole numbers NA NB NC NK for armax"),
    (["8", "x", "8", "1"], "--orders must be 'auto' or 4 whole numbers NA NB NC NK for armax"),
    (["8", "0", "8", "1"], "NB, NF >= 1"),
])
def test_bad_orders(values, message):
    with pytest.raises(ValueError, match=message):
        measured.parse_orders(values)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"band_hz": (0.1, 6.0)}, "--band must end below the Nyquist frequency 5 Hz"),
    ({"band_hz": (2.0, 1.0)}, "--band must be"),
    ({"threshold_db": 3.0}, "--threshold-db must be a finite number < 0"),
    ({"detrend": "cubic"}, "--detrend must be one of"),
])
def test_bad_options_name_the_flag(tmp_path, kwargs, message):
    _resonant_data(tmp_path / "d.csv", n=300)
    with pytest.raises(ValueError, match=message):
        measured.identify_file(tmp_path / "d.csv", tmp_path / "run", report=False,
                                       **kwargs)


def test_structure_option_fits_that_structure_and_writes_model_json(tmp_path, capsys):
    _resonant_data(tmp_path / "d.csv")
    code = identify_command.execute(_parse([str(tmp_path / "d.csv"), "--structure", "bj",
                                            "--orders", "3", "1", "1", "2", "0",
                                            "--out", str(tmp_path / "run"), "--no-report"]))
    assert code == 0
    assert capsys.readouterr().out.startswith("BJ nb=3 nc=1 nd=1 nf=2 nk=0, dt = 0.1 s")
    from identification import BjModel, load_model
    model = load_model(tmp_path / "run" / "model.json")
    assert isinstance(model, BjModel) and model.nf == 2
    assert [m.kind for m in model.modes()] == ["pole"]
    assert model.modes()[0].frequency_hz == pytest.approx(F_MODE, rel=0.01)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["structure"] == "bj" and summary["warnings"] == []
    assert summary["orders"] == {"nb": 3, "nc": 1, "nd": 1, "nf": 2, "nk": 0}
    assert read_run(tmp_path / "run").model.nf == 2
    assert BjModel.load(tmp_path / "run" / "iterations" / "01.json").nf == 2


@pytest.mark.parametrize(("argv", "message"), [
    (["--structure", "oe", "--noise-integrator"], "--noise-integrator is not allowed with "
                                                  "structure 'oe', which has no noise model"),
    (["--structure", "oe", "--orders", "2", "2"], "--orders must be 'auto' or 3 whole numbers "
                                                  "NB NF NK for oe"),
    (["--structure", "bj", "--orders", "20", "20", "20", "20", "1"],
     "need at least"),
])
def test_bad_structure_options_are_one_line(tmp_path, argv, message):
    _resonant_data(tmp_path / "d.csv", n=300)
    with pytest.raises(ValueError, match=message):
        identify_command.execute(_parse([str(tmp_path / "d.csv"), *argv,
                                         "--out", str(tmp_path / "run"), "--no-report"]))


def test_units_label_the_report_and_the_band_follows_the_input(tmp_path):
    """--units reach summary.json; the default band ends where the input's power ends.

    The input is white noise low-passed at 1 Hz (sixth order, 20 dB down at 1.47 Hz): the
    old default (0.8 x Nyquist = 8 Hz) reached far beyond it.
    """
    from scipy import signal as sig

    rng = np.random.default_rng(5)
    u = sig.lfilter(*sig.butter(6, 1.0, fs=20.0), rng.standard_normal(6000))
    y = sig.lfilter([0.0, 0.1], [1.0, -0.9], u) + 1e-4 * rng.standard_normal(6000)
    write_csv(Experiment(u, y, dt=0.05), tmp_path / "d.csv")
    code = identify_command.execute(_parse([str(tmp_path / "d.csv"), "--orders", "1", "1", "0",
                                            "1", "--units", "N m", "rad", "--out",
                                            str(tmp_path / "run"), "--no-report"]))
    assert code == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert (summary["signals"]["input_unit"], summary["signals"]["output_unit"]) == ("N m", "rad")
    assert 1.2 < summary["band_hz"][1] < 1.7


def test_the_commands_structure_choices_are_the_identification_packages():
    from identification.structures import STRUCTURES

    assert identify_command.STRUCTURES == STRUCTURES


def test_identify_help_imports_no_numerics():
    import subprocess
    import sys

    code = ("import sys; from runs.cli import main\ntry:\n    main(['identify', '--help'])\n"
            "except SystemExit:\n    pass\nprint(sorted(m for m in ('numpy', 'scipy', "
            "'identification') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"


def test_auto_orders_use_the_gated_search_and_keep_a_second_order_plant_small(tmp_path,
                                                                               capsys):
    """--orders auto is the campaign's structure search: on a true second-order plant it
    shrinks from order 8 to a validated order whose only in-band mode is the plant's, with no
    extra pole/zero pair."""
    _resonant_data(tmp_path / "d.csv", n=3000)
    assert identify_command.execute(_parse([str(tmp_path / "d.csv"), "--orders", "auto",
                                            "--out", str(tmp_path / "run"),
                                            "--no-report"])) == 0
    printed = capsys.readouterr().out
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    chosen = [row for row in summary["order_selection"] if row["chosen"]]
    assert len(chosen) == 1 and chosen[0]["validated"] and chosen[0]["orders"]["na"] <= 3
    assert "smallest BIC of" in summary["order_selection_reason"]
    assert "started from armax(8): shrank" in printed
    modes = [m for m in summary["modes"] if m["class"] != "out_of_band"]
    assert [(m["kind"], m["class"]) for m in modes] == [("pole", "physical")]
    assert abs(modes[0]["frequency_hz"] / F_MODE - 1.0) < 0.01
