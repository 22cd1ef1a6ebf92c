"""Experiment files: hand-written CSV, the DaISy robot-arm record, exact CSV and NPZ round trips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from identification.armax import fit_armax
from identification.data import Experiment
from identification.dataio import read_csv, read_npz, write_csv, write_npz

DAISY = Path(__file__).resolve().parent / "data" / "daisy-robot-arm.csv"


def written(tmp_path, text, name="data.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_hand_written_file_with_header_and_time_column(tmp_path):
    path = written(
        tmp_path,
        "# dt = 0.05 s\n"
        "# units: t [s], u [N m], y [rad]\n"
        "# name = bench run\n"
        '# metadata = {"seed": 4, "kind": "chirp"}\n'
        "# free comment, ignored\n"
        "t, u, y, w\n"
        "0.0, 1.5, -2, 7\n"
        "\n"
        "0.05, 2.5e-3, 3, 8\n"
        "0.10, -1, 4.25, 9\n",
    )
    e = read_csv(path)
    assert e.dt == 0.05 and e.name == "bench run"
    np.testing.assert_array_equal(e.u, [1.5, 2.5e-3, -1.0])
    np.testing.assert_array_equal(e.y, [-2.0, 3.0, 4.25])
    assert e.metadata == {"seed": 4, "kind": "chirp", "units": {"t": "s", "u": "N m", "y": "rad"}}


def test_time_column_alone_gives_the_sample_period_and_custom_names(tmp_path):
    path = written(tmp_path, "time,torque,rate\n1.0,0,1\n1.2,1,2\n1.4,0,3\n1.6,0,4\n")
    e = read_csv(path, u_column="torque", y_column="rate", time_column="time")
    assert np.isclose(e.dt, 0.2, rtol=1e-12) and e.name == "data"
    np.testing.assert_array_equal(e.y, [1.0, 2.0, 3.0, 4.0])


@pytest.mark.parametrize(
    ("text", "kwargs", "message"),
    [
        ("t,u,y\n0,1,2\n0.1,1,x\n", {}, r"line 3, column 'y': cannot read 'x' as a number"),
        ("t,u,y\n0,1,2\n0.1,1\n", {}, r"line 3: 2 fields, the header names 3"),
        ("t,u,y\n0,1,nan\n", {}, r"line 2, column 'y': nan not finite"),
        ("t,u,z\n0,1,2\n", {}, r"header has columns \['t', 'u', 'z'\], missing \['y'\]"),
        ("u,u,y\n0,1,2\n", {}, r"header names columns \['u'\] more than once"),
        ("t,u,y\n0,1,2\n0.1,1,2\n0.3,1,2\n", {}, r"column 't' is not uniformly increasing"),
        ("# dt = 0.1 s\nt,u,y\n0,1,2\n0.2,1,2\n", {}, r"the '# dt' line gives dt = 0.1 s but"),
        ("# dt = 0.1 s\nu,y\n0,1\n1,2\n", {"dt": 0.2}, r"the dt argument gives dt = 0.2 s"),
        ("# dt = fast\nu,y\n0,1\n", {}, r"'# dt = fast' is not a number of seconds"),
        ("u,y\n0,1\n", {"dt": -1.0}, r"dt must be a finite number > 0"),
        ("# only comments\n", {}, r"no header line of column names followed by data rows"),
        ("# metadata = [1]\nu,y\n0,1\n", {"dt": 1.0}, r"must hold a JSON object"),
        ('# metadata = {"open_loop": "yes"}\nu,y\n0,1\n', {"dt": 1.0},
         r"'# metadata' open_loop must be true or false, got \"yes\""),
    ],
)
def test_malformed_files_name_the_line_and_column(tmp_path, text, kwargs, message):
    with pytest.raises(ValueError, match=message):
        read_csv(written(tmp_path, text), **kwargs)


def test_an_open_loop_record_says_so_in_its_metadata(tmp_path):
    path = written(tmp_path, '# metadata = {"open_loop": true}\nu,y\n0,1\n1,2\n')
    assert read_csv(path, dt=1.0).metadata == {"open_loop": True}


def test_missing_file_raises_oserror(tmp_path):
    with pytest.raises(OSError):
        read_csv(tmp_path / "absent.csv", dt=1.0)


def test_daisy_robot_arm_needs_dt_and_then_reads_and_identifies():
    with pytest.raises(ValueError, match=r"no 't' column: give the sample period in s "
                                         r"\(--dt on the command line, dt= in Python\)"):
        read_csv(DAISY)
    e = read_csv(DAISY, dt=1.0)
    assert len(e) == 1024 and e.name == "daisy-robot-arm"
    lines = DAISY.read_text().splitlines()
    assert lines[0] == "u,y"
    np.testing.assert_array_equal([e.u[0], e.y[0]], [float(v) for v in lines[1].split(",")])
    np.testing.assert_array_equal([e.u[-1], e.y[-1]], [float(v) for v in lines[-1].split(",")])
    model = fit_armax(e.detrend(), 6, 6, 6)
    # the arm is a lightly damped flexible structure: the model simulates it well
    assert model.converged and model.fit_percent > 90
    assert any(m.kind == "pole" and m.damping < 0.1 for m in model.modes())


@pytest.mark.parametrize("time_column", [True, False])
def test_csv_round_trip_is_exact(tmp_path, time_column):
    rng = np.random.default_rng(0)
    original = Experiment(
        rng.standard_normal(200) * 1e-3,
        rng.standard_normal(200) * 1e7,
        dt=0.05,
        name="white noise, 1",
        metadata={"seed": 0, "units": {"u": "N m", "y": "rad"}},
    )
    path = tmp_path / "round.csv"
    write_csv(original, path, time_column=time_column)
    again = read_csv(path)
    assert np.array_equal(again.u, original.u) and np.array_equal(again.y, original.y)
    assert again.dt == original.dt and again.name == original.name
    assert again.metadata["seed"] == 0
    expected_units = {"u": "N m", "y": "rad"} | ({"t": "s"} if time_column else {})
    assert again.metadata["units"] == expected_units
    assert "# units: " + ("t [s], " if time_column else "") + "u [N m], y [rad]" in (
        path.read_text()
    )


def test_npz_round_trip_is_exact_and_checks_arrays(tmp_path):
    rng = np.random.default_rng(1)
    original = Experiment(
        rng.standard_normal(50),
        rng.standard_normal(50),
        dt=0.125,
        name="n",
        metadata={"band_hz": [0.1, 5.0]},
    )
    write_npz(original, tmp_path / "e.npz")
    again = read_npz(tmp_path / "e.npz")
    assert np.array_equal(again.u, original.u) and np.array_equal(again.y, original.y)
    assert (again.dt, again.name, again.metadata) == (0.125, "n", {"band_hz": [0.1, 5.0]})
    np.savez(tmp_path / "partial.npz", u=np.ones(3), y=np.ones(3))
    with pytest.raises(ValueError, match=r"missing arrays \['dt'\]"):
        read_npz(tmp_path / "partial.npz")


def test_byte_order_mark_is_accepted_and_multi_line_names_are_refused(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes("\ufeffu,y\n1,2\n3,4\n".encode())
    assert read_csv(path, dt=1.0).u.tolist() == [1.0, 3.0]
    with pytest.raises(ValueError, match="name must be one line"):
        write_csv(Experiment([1.0], [2.0], dt=1.0, name="a\nb"), tmp_path / "x.csv")
