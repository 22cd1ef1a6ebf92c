"""Hardware through files: profiles out, measurements in, a rig played by a background thread."""

from __future__ import annotations

import functools
import json
import shutil
import tempfile
import threading
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import spacecraft.testbed as tb
from gyro import GyroConfig
from identification import CampaignSettings, Excitation, design_excitation, run_campaign
from runs.campaign import without_run_specific
from runs.experimenters import testbed as tx
from runs.experimenters.hardware import (
    FileExperimenter,
    profile_checksum,
    read_profile,
    seal_line,
    write_measurement,
)
from runs.store import RunFolder
from spacecraft.linear import modes

TESTBED = tb.TestbedConfig()
WHEEL = TESTBED.wheel
DT = TESTBED.control_period
# J_w |dw/dt| the excitation may ask: the PI loop's overshoot (x 1.24) and transients
# stay below the wheel's limit.
DESIGN_TORQUE = tx.design_torque_limit(TESTBED)
SETTINGS = CampaignSettings(
    na=8, nb=8, nc=8, band_hz=(0.5, 8.0), white_noise_duration=40.0, chirp_duration=60.0,
    experiment_duration=30.0, max_iterations=3, torque_limit=DESIGN_TORQUE,
    momentum_capacity=WHEEL.momentum_capacity, seed=1, grid_points=200, input="speed",
    wheel_inertia=WHEEL.spin_inertia, dt=DT)


class Rig(threading.Thread):
    """Plays the hardware: answers every profile in the outbox with the simulated testbed."""

    def __init__(self, outbox: Path, inbox: Path, column: str = "angle"):
        super().__init__(daemon=True)
        self.outbox, self.inbox, self.column = outbox, inbox, column
        self.bed = tx.SimulatedTestbed(TESTBED, GyroConfig(), seed=7)
        self.stop = threading.Event()
        self.logs: list[dict] = []
        self.error: BaseException | None = None

    def run(self) -> None:
        answered: set[str] = set()
        try:
            while not self.stop.is_set():
                for path in sorted(self.outbox.glob("profile_*.csv")):
                    if path.name not in answered:
                        profile = read_profile(path)
                        logged = self.bed.measure(profile.command, profile.iteration)
                        write_measurement(self.inbox / f"measurement_{profile.iteration:02d}.csv",
                                          profile, logged.angle, logged.wheel_speed)
                        answered.add(path.name)
                        self.logs.append(logged.metadata)
                self.stop.wait(0.01)
        except BaseException as err:  # reported by the test
            self.error = err


def _campaign(folder: RunFolder, experimenter: FileExperimenter):
    return run_campaign(experimenter, SETTINGS, recorded=folder.experiments(),
                        on_experiment=folder.save_experiment, on_iteration=folder.save_iteration)


def _snapshot(path: Path) -> dict[str, object]:
    """Every file's bytes; JSON documents without their wall time (replays rewrite it)."""
    files: dict[str, object] = {}
    for p in sorted(path.rglob("*")):
        if p.suffix == ".json":
            files[str(p.relative_to(path))] = without_run_specific(json.loads(p.read_text()))
        elif p.is_file():
            files[str(p.relative_to(path))] = p.read_bytes()
    return files


def test_rig_campaign_identifies_both_modes_and_resumes_from_the_folder(tmp_path):
    outbox, inbox = tmp_path / "outbox", tmp_path / "inbox"
    inbox.mkdir()
    rig = Rig(outbox, inbox)
    rig.start()
    folder = RunFolder(tmp_path / "run")
    try:
        model = functools.partial(tx.testbed_truth_response, TESTBED, GyroConfig())
        result = _campaign(folder, FileExperimenter(outbox, inbox, timeout=120.0, poll=0.01,
                                                    model=model))  # every reply is plausible
    finally:
        rig.stop.set()
        rig.join()
    assert rig.error is None
    assert len(result.iterations) == 3 and len(rig.logs) == 3
    assert not any(log["torque_limited"] for log in rig.logs)
    truth = [m.frequency_hz for m in modes(tb.testbed_linear_model(TESTBED)) if m.kind == "pole"]
    found = [m.frequency_hz for m in result.model.modes() if m.kind == "pole"]
    for f in truth:
        nearest = min(found, key=lambda g, f=f: abs(np.log(g / f)))
        assert nearest == pytest.approx(f, rel=0.05)
    # Rerun: everything replays from the folder; the experimenter is never asked.
    again = _campaign(folder, FileExperimenter(tmp_path / "o2", tmp_path / "i2", timeout=0.0))
    assert np.array_equal(again.model.a, result.model.a)
    assert not (tmp_path / "o2").exists()


@pytest.fixture(scope="module")
def half_run(tmp_path_factory):
    """A run folder after iteration 1, and the rig's valid answer to iteration 2's profile
    (which the campaign designs from iteration 1's model: it writes it, then waits)."""
    root = tmp_path_factory.mktemp("half")
    bed = tx.SimulatedTestbed(TESTBED, GyroConfig(), seed=7)
    files = FileExperimenter(root / "outbox", root / "inbox", timeout=0.0)
    folder = RunFolder(root / "run")
    for index in (1, 2):
        written = (files.write_profile(design_excitation(1, SETTINGS)) if index == 1
                   else root / "outbox" / "profile_02.csv")
        profile = read_profile(written)
        logged = bed.measure(profile.command, profile.iteration)
        write_measurement(files.measurement_path(profile.iteration), profile, logged.angle,
                          logged.wheel_speed)
        if index == 1:
            with pytest.raises(TimeoutError, match=r"measurement_02\.csv"):
                _campaign(folder, files)
    valid = files.measurement_path(2).read_text()
    files.measurement_path(2).unlink()
    return root, valid


def _drop_column(text: str, name: str) -> str:
    rows = [line.split(",") if not line.startswith("#") else [line] for line in
            text.splitlines()]
    index = rows[3].index(name)
    return "\n".join(",".join(r if len(r) == 1 else r[:index] + r[index + 1:]) for r in rows)


CORRUPTIONS = {
    "missing column": (lambda t: _drop_column(t, "wheel_speed"), "missing column 'wheel_speed'"),
    "wrong length": (lambda t: _drop_last_row(t), "rows, the profile has 1200"),
    "NaN": (lambda t: _nan_at_row(t, 10), "non-finite value .* data row 10"),
    "wrong checksum": (lambda t: t.replace("# profile_sha256 = ", "# profile_sha256 = 0", 1),
                       "answers another profile"),
    "wrong dt": (lambda t: t.replace("# dt = 0.05 s", "# dt = 0.1 s", 1), "dt = 0.1 s"),
    "time not increasing": (lambda t: t.replace("\n0.1,", "\n0.0,", 1), "not increasing"),
    "not a number": (lambda t: t.replace("\n0.1,", "\n0.1x,", 1), "'0.1x' is not a number"),
}


def _drop_last_row(text: str) -> str:
    lines = text.splitlines()
    return "\n".join(lines[:-2] + lines[-1:]) + "\n"


def _nan_at_row(text: str, row: int) -> str:
    lines = text.splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("t,")) + 1
    cells = lines[first + row - 1].split(",")
    lines[first + row - 1] = ",".join([cells[0], "nan", cells[2]])
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("kind", list(CORRUPTIONS))
def test_malformed_measurement_is_rejected_and_the_run_folder_is_unchanged(
        kind, half_run, tmp_path):
    template, valid = half_run
    root = tmp_path / "copy"
    shutil.copytree(template, root)
    corrupt, message = CORRUPTIONS[kind]
    bad = root / "inbox" / "measurement_02.csv"
    bad.write_text(corrupt(valid))
    before = _snapshot(root / "run")
    profile = (root / "outbox" / "profile_02.csv").read_bytes()
    folder = RunFolder(root / "run")
    with pytest.raises(ValueError, match=message) as caught:
        _campaign(folder, FileExperimenter(root / "outbox", root / "inbox", timeout=0.0))
    assert "measurement_02.csv" in str(caught.value)
    assert _snapshot(root / "run") == before
    assert (root / "outbox" / "profile_02.csv").read_bytes() == profile


def test_resume_after_timeout_rewrites_the_profile_identically_and_takes_the_answer(
        half_run, tmp_path):
    template, valid = half_run
    root = tmp_path / "copy"
    shutil.copytree(template, root)
    pending = root / "outbox" / "profile_02.csv"
    written = pending.read_bytes()
    pending.unlink()
    folder = RunFolder(root / "run")
    files = FileExperimenter(root / "outbox", root / "inbox", timeout=0.02, poll=0.01)
    with pytest.raises(TimeoutError, match=r"no measurement .*measurement_02\.csv after 0\.02 s"):
        _campaign(folder, files)
    assert pending.read_bytes() == written
    assert len(folder.experiments()) == 1
    (root / "inbox" / "measurement_02.csv").write_text(valid)
    with pytest.raises(TimeoutError, match=r"measurement_03\.csv"):
        _campaign(folder, files)
    assert len(folder.experiments()) == 2 and len(folder.iterations()) == 2


def test_profile_round_trip_is_exact_and_delta_angles_are_summed(tmp_path):
    rng = np.random.default_rng(2)
    u = np.concatenate([[0.0], rng.standard_normal(30), [0.0]])
    excitation = Excitation(u, DT, "white", (1.0, 5.0), {"iteration": 4})
    files = FileExperimenter(tmp_path / "o", tmp_path / "i", timeout=0.0)
    path = files.write_profile(excitation)
    text = path.read_text()
    assert "# units: t [s], command [rad/s]" in text and "# dt = 0.05 s" in text
    profile = read_profile(path)
    assert profile.iteration == 4 and np.array_equal(profile.command, u)
    assert profile.checksum == profile_checksum(u) and f"# sha256 = {profile.checksum}" in text
    delta = rng.standard_normal(u.size) * 1e-6
    lines = [f"# profile_sha256 = {profile.checksum}", "# dt = 0.05 s", "t,delta_angle,wheel_speed"]
    rows = [f"{k * DT!r},{d!r},0.0" for k, d in enumerate(delta.tolist())]
    lines += [*rows, seal_line(rows)]
    (tmp_path / "i").mkdir()
    files.measurement_path(4).write_text("\n".join(lines) + "\n")
    experiment = files.run(excitation)
    np.testing.assert_array_equal(experiment.y, np.cumsum(delta))
    np.testing.assert_array_equal(experiment.u, u)


def test_tampered_profile_is_rejected(tmp_path):
    excitation = Excitation([0.0, 1.0, 0.0], DT, "white", (1.0, 5.0), {"iteration": 1})
    path = FileExperimenter(tmp_path, tmp_path, timeout=0.0).write_profile(excitation)
    path.write_text(path.read_text().replace("\n0.05,1.0", "\n0.05,1.5"))
    with pytest.raises(ValueError, match="sha256 header does not match"):
        read_profile(path)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"timeout": -1.0}, "timeout must be"),
    ({"poll": 0.0}, "poll must be"),
])
def test_bad_arguments_name_them(tmp_path, kwargs, message):
    with pytest.raises(ValueError, match=message):
        FileExperimenter(tmp_path, tmp_path, **kwargs)


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, st.integers(1, 50),
              elements=st.floats(allow_nan=False, allow_infinity=False, width=64)))
def test_any_finite_profile_reads_back_bit_for_bit(values):
    with tempfile.TemporaryDirectory() as folder:
        excitation = Excitation(values, DT, "white", (1.0, 5.0), {"iteration": 2})
        profile = read_profile(FileExperimenter(folder, folder, timeout=0.0)
                               .write_profile(excitation))
    assert profile.command.tobytes() == np.asarray(values, dtype=float).tobytes()
    assert profile.checksum == profile_checksum(values)
