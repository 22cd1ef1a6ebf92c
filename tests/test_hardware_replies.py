"""Hardware replies: sealed files, usability before storing, rejected replies moved aside.

Reproduces issue 17: a well-formed but unusable reply (what a dead gyro sends) used to be
stored and then block every rerun; a torn last row passed every check.
"""

from __future__ import annotations

import threading
import time
import tomllib

import numpy as np
import pytest

from gyro import GyroConfig
from identification import Excitation
from identification.model import BjModel
from identification.validity import whiteness_binds
from runs.cli import main
from runs.experimenters.hardware import (
    FileExperimenter,
    SensorLimits,
    read_profile,
    write_measurement,
)
from runs.store import RunFolder

DT = 0.05
SENSOR = SensorLimits.of(GyroConfig())


def _excitation(iteration: int = 2) -> Excitation:
    u = np.random.default_rng(iteration).standard_normal(200)
    return Excitation(u, DT, "white", (0.5, 5.0), {"iteration": iteration})


def _rig(tmp_path, timeout=0.0, lines=None) -> FileExperimenter:
    log = lines.append if lines is not None else None
    return FileExperimenter(tmp_path / "out", tmp_path / "in", timeout=timeout, poll=0.01,
                            sensor=SENSOR, log=log)


def _good_angle(n: int = 200) -> np.ndarray:
    return np.cumsum(1e-4 * np.random.default_rng(9).standard_normal(n))


def _reply(rig: FileExperimenter, excitation: Excitation, angle) -> None:
    profile = read_profile(rig.write_profile(excitation))
    rig.inbox.mkdir(parents=True, exist_ok=True)
    write_measurement(rig.measurement_path(profile.iteration), profile, angle,
                      np.zeros(len(angle)))


def test_a_sealed_reply_is_used(tmp_path):
    rig, excitation = _rig(tmp_path), _excitation()
    _reply(rig, excitation, _good_angle())
    np.testing.assert_array_equal(rig.run(excitation).y, _good_angle())


@pytest.mark.parametrize("stated", [True, False, None])
def test_a_reply_says_whether_its_loop_was_open_and_the_record_keeps_it(tmp_path, stated):
    """``# open_loop = true`` makes the record open loop, which lets an OE or BJ fit's
    whiteness be advisory; ``false`` or no line leaves it closed loop, where whiteness binds."""
    rig, excitation = _rig(tmp_path), _excitation()
    profile = read_profile(rig.write_profile(excitation))
    rig.inbox.mkdir(parents=True)
    write_measurement(rig.measurement_path(2), profile, _good_angle(), np.zeros(200),
                      open_loop=stated)
    record = rig.run(excitation)
    assert record.metadata.get("open_loop", "absent") == ("absent" if stated is None
                                                          else stated)
    bj = BjModel.from_polynomials(b=[0.0, 0.5], f=[1.0, -0.5], dt=DT)
    assert whiteness_binds(bj, [record]) is (stated is not True)


@pytest.mark.parametrize(("lines", "message"), [
    ("# open_loop = yes\n", "open_loop must be true or false, got 'yes'"),
    ("# open_loop = True\n", "open_loop must be true or false, got 'True'"),
    ("# open_loop = true\n# open_loop = false\n", "2 '# open_loop' lines; give one"),
])
def test_an_open_loop_statement_other_than_one_true_or_false_is_rejected(tmp_path, lines,
                                                                          message):
    rig, excitation = _rig(tmp_path), _excitation()
    _reply(rig, excitation, _good_angle())
    path = rig.measurement_path(2)
    path.write_text(path.read_text().replace("# dt =", lines + "# dt =", 1))
    with pytest.raises(ValueError, match=message) as caught:
        rig.run(excitation)
    assert "measurement_02.rejected-1.csv" in str(caught.value) and not path.exists()


def test_a_reply_cut_in_its_last_row_is_never_used(tmp_path):
    rig, excitation = _rig(tmp_path), _excitation()
    _reply(rig, excitation, _good_angle())
    path = rig.measurement_path(2)
    text = path.read_text()
    torn = text[:text.rindex("\n# end")]           # the file as a rig cut off would leave it
    path.write_text(torn[:-4])                        # ... and cut inside the last number
    float(torn[:-4].rsplit(",", 1)[1])               # the torn cell still parses as a number
    with pytest.raises(TimeoutError, match="has no end line"):
        rig.run(excitation)
    assert path.exists()  # possibly still being written: left in place


def test_a_reply_changed_after_sealing_is_rejected_and_moved_aside(tmp_path):
    rig, excitation = _rig(tmp_path), _excitation()
    _reply(rig, excitation, _good_angle())
    path = rig.measurement_path(2)
    lines = path.read_text().splitlines()
    cells = lines[-2].split(",")
    lines[-2] = ",".join([cells[0], cells[1][:6], cells[2]])
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match="do not match its end line") as caught:
        rig.run(excitation)
    assert "measurement_02.rejected-1.csv" in str(caught.value) and not path.exists()
    reason = (tmp_path / "in" / "measurement_02.rejected-1.txt").read_text()
    assert "the file was cut or changed" in reason


UNUSABLE = {
    "all zeros": (np.zeros(200), "constant"),
    "a constant": (np.full(200, 0.25), "constant"),
    "1e308": (np.where(np.arange(200) % 2, 1e308, -1e308), "overflows"),
    "too fast": (np.cumsum(np.full(200, 1.0)), "beyond the gyro's range"),
    "scaled 1e-300": (_good_angle() * 1e-300, "below the gyro resolution"),
}


@pytest.mark.parametrize("kind", list(UNUSABLE))
def test_an_unusable_reply_is_moved_aside_and_the_run_waits_for_a_new_one(tmp_path, kind):
    angle, reason = UNUSABLE[kind]
    lines: list[str] = []
    rig, excitation = _rig(tmp_path, timeout=30.0, lines=lines), _excitation()
    _reply(rig, excitation, angle)
    aside = tmp_path / "in" / "measurement_02.rejected-1.csv"

    def replace_when_rejected() -> None:
        deadline = time.monotonic() + 30.0
        while not aside.exists() and time.monotonic() < deadline:
            time.sleep(0.01)
        _reply(rig, excitation, _good_angle())

    thread = threading.Thread(target=replace_when_rejected)
    thread.start()
    experiment = rig.run(excitation)
    thread.join()
    np.testing.assert_array_equal(experiment.y, _good_angle())
    assert reason in aside.with_suffix(".txt").read_text()
    assert len(lines) == 1 and lines[0].startswith("rejected ") and reason in lines[0]


def test_discard_from_measures_again_and_moves_old_replies_aside(tmp_path, capsys):
    study = tmp_path / "tiny.toml"
    study.write_text("[identification]\nna = 2\nnb = 2\nnc = 0\nband_hz = [0.5, 5.0]\n"
                     "white_noise_duration = 10.0\nchirp_duration = 10.0\nmax_iterations = 2\n")
    out = tmp_path / "run"
    args = ["run", str(study), "--out", str(out), "--no-report"]
    assert main(args) == 0
    first = (out / "experiments" / "02.npz").read_bytes()
    (out / "iterations" / "02.json").write_text("{}")  # damage that a re-measure replaces
    assert main([*args, "--discard-from", "2"]) == 0
    assert (out / "experiments" / "02.npz").read_bytes() == first  # same seed, same bits
    assert RunFolder(out).iterations()[1]["index"] == 2
    assert tomllib.loads((out / "study.toml").read_text())["run"]["seed"] == 0
    assert main([*args, "--discard-from", "0"]) == 2
    assert "--discard-from must be a whole number >= 1, got 0" in capsys.readouterr().err
    rig = _rig(tmp_path)
    _reply(rig, _excitation(3), _good_angle())
    assert [p.name for p in rig.discard_replies(3)] == ["measurement_03.rejected-1.csv"]
    assert not rig.measurement_path(3).exists()
