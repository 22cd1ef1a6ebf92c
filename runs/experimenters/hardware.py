"""Driving real hardware through files: command profiles out, measurements in.

For every experiment :class:`FileExperimenter` writes the command profile to
``OUTBOX/profile_NN.csv`` (atomically, with the SHA-256 of its command column) and waits for
the rig's sealed answer ``INBOX/measurement_NN.csv`` (the profile's checksum, the sample
period, optionally ``# open_loop = true|false``, one row per command sample, and a last line
``# end: rows = N, data_sha256 = ...``; a file without it is still being written).  A reply
is used only if it is well-formed and usable (:meth:`FileExperimenter.usability_problem`,
:mod:`runs.experimenters.plausibility`); a rejected one is moved aside with its reason and the
run waits.  A missing answer raises ``TimeoutError`` after ``timeout`` seconds, a rejected one
``ValueError``, both naming the file and neither touching the run folder, so rerunning
resumes.

Notes
-----
The file formats and the checks: docs/formats.md#real-hardware-through-files.
"""

from __future__ import annotations

import csv
import hashlib
import math
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from identification import Excitation, Experiment
from runs.experimenters.plausibility import reply_plausibility
from runs.store import atomic_write

__all__ = ["FileExperimenter", "IncompleteMeasurementError", "Profile", "Reply",
           "SensorLimits", "profile_checksum", "read_profile", "seal_line",
           "write_measurement"]

_TIME_TOLERANCE = 1e-6  # relative to dt
_SEAL = re.compile(r"^# end: rows = (\d+), data_sha256 = ([0-9a-f]{64})$")


class IncompleteMeasurementError(ValueError):
    """A measurement file without its end line: still being written, or cut off."""


class Reply(NamedTuple):
    """What a validated measurement file holds.

    Attributes
    ----------
    output : numpy.ndarray
        The identification output (the experimenter's ``output`` form) per command sample.
    wheel_speed : numpy.ndarray
        The measured wheel speed [rad/s] per command sample.
    open_loop : bool or None
        The reply's ``# open_loop`` line: True if the command reached the wheel with no loop
        of the rig's own feeding the output back, None if the reply does not say.

    Examples
    --------
    >>> Reply(np.zeros(2), np.zeros(2), None).open_loop is None
    True
    """

    output: np.ndarray
    wheel_speed: np.ndarray
    open_loop: bool | None


@dataclass(frozen=True)
class SensorLimits:
    """What the gyro can report: its rate range and its delta-angle resolution.

    Attributes
    ----------
    rate_range : float
        Largest rate it senses [rad/s] (inf for none).
    angle_resolution : float
        Smallest delta-angle step it reports [rad] (its delta-angle LSB).

    Examples
    --------
    >>> from gyro import GyroConfig
    >>> limits = SensorLimits.of(GyroConfig())
    >>> round(limits.rate_range, 4), f"{limits.angle_resolution:.3g}"
    (7.854, '6.54e-08')
    """

    rate_range: float
    angle_resolution: float

    @classmethod
    def of(cls, gyro) -> SensorLimits:
        """The limits of a :class:`gyro.GyroConfig` (its delta-angle LSB is rate_lsb / 2000)."""
        resolved = gyro.resolved()
        return cls(math.radians(resolved.rate_range), math.radians(resolved.rate_lsb) / 2000.0)


def seal_line(rows: Sequence[str]) -> str:
    """The end line of a measurement file with these data rows (without newlines).

    Examples
    --------
    >>> seal_line(["0.0,0.0,0.0"])[:40]
    '# end: rows = 1, data_sha256 = 69cbe628b'
    """
    digest = hashlib.sha256("".join(f"{row}\n" for row in rows).encode("utf-8")).hexdigest()
    return f"# end: rows = {len(rows)}, data_sha256 = {digest}"


def _values_text(values: Sequence[float]) -> str:
    return "".join(f"{float(v)!r}\n" for v in values)


def profile_checksum(command: Sequence[float]) -> str:
    """SHA-256 (hex) of the command column as a profile file writes it.

    Examples
    --------
    >>> profile_checksum([0.0, 1.5])[:12]
    '2d185cafe67f'
    """
    return hashlib.sha256(_values_text(command).encode("utf-8")).hexdigest()


@dataclass(frozen=True, eq=False)
class Profile:
    """A command profile as the rig reads it.

    Attributes
    ----------
    iteration : int
    kind : str
    dt : float
        Sample period [s].
    command : ndarray
        Commanded values, one per period.
    checksum : str
        :func:`profile_checksum` of ``command``.

    Examples
    --------
    >>> p = Profile(2, "white", 0.05, np.array([0.0, 1.5]), profile_checksum([0.0, 1.5]))
    >>> p.iteration, p.command.tolist(), p.checksum[:12]
    (2, [0.0, 1.5], '2d185cafe67f')
    """

    iteration: int
    kind: str
    dt: float
    command: np.ndarray
    checksum: str


def _profile_text(excitation: Excitation, iteration: int, units: str) -> str:
    command = _values_text(excitation.u).splitlines()
    rows = [f"{float(k * excitation.dt)!r},{value}" for k, value in enumerate(command)]
    header = [
        "# satid command profile",
        f"# iteration = {iteration}",
        f"# kind = {excitation.kind}",
        f"# dt = {excitation.dt!r} s",
        f"# samples = {len(excitation)}",
        f"# units: t [s], command [{units}]",
        f"# sha256 = {profile_checksum(excitation.u)}",
        "t,command",
    ]
    return "\n".join(header + rows) + "\n"


def _comment_pairs(lines: list[str]) -> list[tuple[str, str]]:
    """``(key, value)`` of every ``# key = value`` line, in file order."""
    pairs = []
    for line in lines:
        text = line.strip()
        if text.startswith("#") and "=" in text:
            key, _, value = text[1:].partition("=")
            pairs.append((key.strip(), value.strip()))
    return pairs


def _comments(lines: list[str]) -> dict[str, str]:
    return dict(_comment_pairs(lines))


def _open_loop(path: Path, lines: list[str]) -> bool | None:
    """The reply's one ``# open_loop = true|false`` line, or None where it has none (it
    relaxes a check, so a second line or another value is refused, not guessed at)."""
    stated = [value for key, value in _comment_pairs(lines) if key == "open_loop"]
    if not stated:
        return None
    if len(stated) > 1:
        raise ValueError(f"{path}: {len(stated)} '# open_loop' lines; give one")
    if stated[0] not in ("true", "false"):
        raise ValueError(f"{path}: open_loop must be true or false, got {stated[0][:40]!r}")
    return stated[0] == "true"


def _table(path: Path, lines: list[str]) -> tuple[list[str], np.ndarray]:
    """Column names and float rows of the non-comment lines; errors name line and column."""
    body = [(n, line) for n, line in enumerate(lines, start=1)
            if line.strip() and not line.lstrip().startswith("#")]
    if not body:
        raise ValueError(f"{path}: no header line of column names")
    names = [name.strip() for name in next(csv.reader([body[0][1]]))]
    rows = []
    for number, line in body[1:]:
        cells = next(csv.reader([line]))
        if len(cells) != len(names):
            raise ValueError(f"{path}: line {number} has {len(cells)} values for "
                             f"{len(names)} columns {names}")
        row = []
        for name, cell in zip(names, cells, strict=True):
            try:
                row.append(float(cell))
            except ValueError:
                raise ValueError(f"{path}: line {number}, column {name!r}: {cell.strip()!r} "
                                 "is not a number") from None
        rows.append(row)
    return names, np.array(rows, dtype=float).reshape(len(rows), len(names))


def _dt(path: Path, comments: dict[str, str]) -> float:
    text = comments.get("dt", "")
    try:
        value = float(text.removesuffix("s").strip())
    except ValueError:
        raise ValueError(f"{path}: needs a header line '# dt = <seconds> s', got "
                         f"{text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{path}: dt must be a finite period > 0 s, got {text!r}")
    return value


def read_profile(path: str | Path) -> Profile:
    """Read a command profile written by :class:`FileExperimenter` (the rig's side).

    Raises
    ------
    ValueError
        Naming the file and the problem (missing header line, bad number, checksum mismatch).

    Examples
    --------
    >>> import tempfile
    >>> from identification import Excitation
    >>> e = Excitation([0.0, 2.0, 0.0], 0.05, "white", (1.0, 2.0), {"iteration": 1})
    >>> rig = FileExperimenter(tempfile.mkdtemp(), tempfile.mkdtemp(), timeout=0.0)
    >>> profile = read_profile(rig.write_profile(e))
    >>> profile.iteration, profile.command.tolist(), profile.checksum == profile_checksum(e.u)
    (1, [0.0, 2.0, 0.0], True)
    """
    path = Path(path)
    lines = path.read_text(encoding="utf-8").splitlines()
    comments = _comments(lines)
    names, rows = _table(path, lines)
    if "command" not in names:
        raise ValueError(f"{path}: no 'command' column (columns: {names})")
    command = rows[:, names.index("command")]
    checksum = comments.get("sha256", "")
    if checksum != profile_checksum(command):
        raise ValueError(f"{path}: the sha256 header does not match the command column")
    try:
        iteration = int(comments.get("iteration", ""))
    except ValueError:
        raise ValueError(f"{path}: needs a header line '# iteration = <number>'") from None
    return Profile(iteration, comments.get("kind", ""), _dt(path, comments), command, checksum)


def write_measurement(path: str | Path, profile: Profile, angle: Sequence[float],
                      wheel_speed: Sequence[float], open_loop: bool | None = None) -> None:
    """Write the rig's answer to ``profile`` atomically (the rig's side; used by tests).

    ``open_loop`` (True or False) writes the ``# open_loop`` header line: whether the command
    reached the wheel unaltered, with no loop of the rig's own feeding the output back.
    Without it the reply says nothing, and the campaign counts it as closed loop.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = Profile(1, "white", 0.05, np.zeros(2), profile_checksum([0.0, 0.0]))
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "measurement_01.csv"
    >>> write_measurement(target, p, [0.0, 1e-6], [0.0, 0.5])
    >>> target.read_text().splitlines()[-2:]  # doctest: +ELLIPSIS
    ['0.05,1e-06,0.5', '# end: rows = 2, data_sha256 = ...']
    """
    angle = np.asarray(angle, dtype=float)
    wheel = np.asarray(wheel_speed, dtype=float)
    rows = [f"{k * profile.dt!r},{a!r},{w!r}" for k, (a, w) in
            enumerate(zip(angle.tolist(), wheel.tolist(), strict=True))]
    header = [f"# profile_sha256 = {profile.checksum}", f"# dt = {profile.dt!r} s",
              *([] if open_loop is None else [f"# open_loop = {str(open_loop).lower()}"]),
              "# units: t [s], angle [rad], wheel_speed [rad/s]", "t,angle,wheel_speed"]
    text = "\n".join([*header, *rows, seal_line(rows)]) + "\n"
    atomic_write(Path(path), text.encode("utf-8"))


class FileExperimenter:
    """Experimenter that hands each profile to hardware through an outbox and an inbox folder.

    Parameters
    ----------
    outbox : str or Path
        Folder the command profiles are written to (created when missing).
    inbox : str or Path
        Folder the rig writes its measurement files to.
    timeout : float
        Seconds to wait for a measurement before raising ``TimeoutError``, >= 0.
    poll : float
        Seconds between looks into the inbox, > 0.
    units : str
        Unit of the command written in the profile header (the testbed: wheel speed, rad/s).
    output : {"angle", "delta_angle"}
        The identification output the campaign works with: the integrated gyro angle (the
        testbed) or the delta angle per sample (the spacecraft).  A measurement file may give
        either column; the other is derived (``cumsum`` of delta angles, or ``diff`` of angles
        with the angle before the first sample taken as 0).
    sensor : SensorLimits, optional
        The gyro's range and resolution a usable reply must respect.
    model : callable, optional
        ``model(f_hz)``: the complex response from the command to the output (in the
        ``output`` form) that the study predicts (:func:`runs.campaign.nominal_response`); a
        usable reply must respond to its profile with about that magnitude and sign
        (:func:`runs.experimenters.plausibility.reply_plausibility`).
    log : callable, optional
        Called with one line when a reply is rejected and moved aside.

    Examples
    --------
    >>> import tempfile
    >>> from identification import Excitation
    >>> e = Excitation([0.0, 2.0, 0.0], 0.05, "white", (1.0, 2.0), {"iteration": 3})
    >>> rig = FileExperimenter(tempfile.mkdtemp(), tempfile.mkdtemp(), timeout=0.0)
    >>> path = rig.write_profile(e)
    >>> path.name, rig.measurement_path(3).name
    ('profile_03.csv', 'measurement_03.csv')
    >>> print("\\n".join(path.read_text().splitlines()[:6]))
    # satid command profile
    # iteration = 3
    # kind = white
    # dt = 0.05 s
    # samples = 3
    # units: t [s], command [rad/s]
    >>> rig.run(e)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    TimeoutError: no measurement .../measurement_03.csv after 0 s for profile ...
    """

    def __init__(self, outbox: str | Path, inbox: str | Path, timeout: float = 3600.0,
                 poll: float = 1.0, units: str = "rad/s", output: str = "angle",
                 sensor: SensorLimits | None = None,
                 model: Callable[[np.ndarray], np.ndarray] | None = None,
                 log: Callable[[str], None] | None = None):
        if output not in ("angle", "delta_angle"):
            raise ValueError(f"output must be 'angle' or 'delta_angle', got {output!r}")
        self.output = output
        if not (isinstance(timeout, int | float) and math.isfinite(timeout) and timeout >= 0):
            raise ValueError(f"timeout must be a finite number of seconds >= 0, got {timeout!r}")
        if not (isinstance(poll, int | float) and math.isfinite(poll) and poll > 0):
            raise ValueError(f"poll must be a finite number of seconds > 0, got {poll!r}")
        self.outbox = Path(outbox)
        self.inbox = Path(inbox)
        self.timeout = float(timeout)
        self.poll = float(poll)
        self.units = units
        self.sensor = sensor
        self.model = model
        self.log = log

    def profile_path(self, iteration: int) -> Path:
        """Where the profile of an iteration is written."""
        return self.outbox / f"profile_{iteration:02d}.csv"

    def measurement_path(self, iteration: int) -> Path:
        """Where the measurement answering an iteration's profile is expected."""
        return self.inbox / f"measurement_{iteration:02d}.csv"

    def write_profile(self, excitation: Excitation) -> Path:
        """Write the excitation's profile atomically (left alone if already identical)."""
        iteration = int(excitation.metadata.get("iteration", 0))
        path = self.profile_path(iteration)
        data = _profile_text(excitation, iteration, self.units).encode("utf-8")
        if not (path.exists() and path.read_bytes() == data):
            atomic_write(path, data)
        return path

    def run(self, excitation: Excitation) -> Experiment:
        """Write the profile, wait for its measurement, validate it, return the experiment.

        Raises
        ------
        TimeoutError
            If no measurement arrives within ``timeout`` seconds.
        ValueError
            If the measurement is malformed or answers another profile.
        """
        profile = self.write_profile(excitation)
        iteration = int(excitation.metadata.get("iteration", 0))
        path = self.measurement_path(iteration)
        deadline = time.monotonic() + self.timeout
        rejected: str | None = None
        incomplete: str | None = None
        while True:
            if path.exists():
                try:
                    reply = self.read_measurement(path, excitation)
                    break
                except IncompleteMeasurementError as err:  # the rig may still be writing it
                    incomplete = str(err)
                except ValueError as err:
                    rejected = self.reject(path, str(err))[1]
            if time.monotonic() >= deadline:
                if rejected is not None:
                    raise ValueError(rejected)
                raise TimeoutError(incomplete or (
                    f"no measurement {path} after {self.timeout:g} s for profile {profile}; "
                    "rerun the campaign when the rig has written it (stored experiments are "
                    "kept and replayed)"))
            time.sleep(min(self.poll, max(deadline - time.monotonic(), 0.0)))
        metadata = {"iteration": iteration, "measurement": path.name,
                    "max_wheel_speed": float(np.max(np.abs(reply.wheel_speed)))}
        if reply.open_loop is not None:
            metadata["open_loop"] = reply.open_loop
        return Experiment(excitation.u, reply.output, excitation.dt,
                          name=f"{iteration:02d} {excitation.kind}", metadata=metadata)

    def discard_replies(self, first: int) -> list[Path]:
        """Move the inbox replies of iterations ``first``, ``first + 1``, ... aside; return them.

        Used by ``satid run --discard-from``: a discarded experiment is measured again, so its
        old reply must not be picked up again.

        Examples
        --------
        >>> import tempfile
        >>> rig = FileExperimenter(tempfile.mkdtemp(), tempfile.mkdtemp())
        >>> _ = rig.measurement_path(2).write_text("old reply")
        >>> [p.name for p in rig.discard_replies(2)], rig.measurement_path(2).exists()
        (['measurement_02.rejected-1.csv'], False)
        """
        moved = []
        for path in sorted(self.inbox.glob("measurement_[0-9][0-9].csv")):
            if int(path.stem.split("_")[1]) >= first:
                moved.append(self.reject(path, f"discarded by --discard-from {first}")[0])
        return moved

    def reject(self, path: Path, reason: str) -> tuple[Path, str]:
        """Move a rejected reply aside with its reason; return where, and the message saying so.

        The reply goes to ``measurement_NN.rejected-K.csv`` (K = 1, 2, ...), the reason to
        the ``.txt`` of the same name, so the rig can write a new reply under the old name.
        """
        number = 1
        while path.with_name(f"{path.stem}.rejected-{number}.csv").exists():
            number += 1
        aside = path.with_name(f"{path.stem}.rejected-{number}.csv")
        path.replace(aside)
        atomic_write(aside.with_suffix(".txt"), (reason + "\n").encode("utf-8"))
        message = (f"{reason}; moved aside to {aside.name}: waiting for a new reply (a rerun "
                   "keeps the stored experiments and waits for it too)")
        if self.log is not None:
            self.log(f"rejected {message}")
        return aside, message

    def usability_problem(self, y: np.ndarray, excitation: Excitation) -> str | None:
        """Why a well-formed reply's output cannot identify anything, or None if it can.

        ``y`` is the output in this experimenter's ``output`` form.  Refused: non-finite
        derived values (1e308 angles overflow their differences), a constant output (a dead
        or disconnected gyro), rates beyond the sensor's range, and delta angles that vary
        by less than the sensor's resolution (values scaled 1e-300); with a ``model``, a reply
        that is no response to the profile or one of implausible magnitude or sign
        (:meth:`Plausibility.problem <runs.experimenters.plausibility.Plausibility.problem>`).

        Examples
        --------
        >>> import tempfile
        >>> from identification import Excitation
        >>> e = Excitation([0.0, 1.0, 0.0, -1.0], 0.05, "white", (1.0, 2.0))
        >>> rig = FileExperimenter(tempfile.mkdtemp(), tempfile.mkdtemp(), output="delta_angle",
        ...                        sensor=SensorLimits(7.85, 6.5e-8))
        >>> rig.usability_problem(np.array([0.0, 1e-5, 3e-5, 2e-5]), e) is None
        True
        >>> rig.usability_problem(np.zeros(4), e)
        'the output is constant (0) over all 4 samples: a dead or disconnected gyro'
        >>> rig.usability_problem(np.array([0.0, 1e-300, 0.0, 2e-300]), e)  # doctest: +ELLIPSIS
        'the delta angles vary by only 2e-300 rad, below the gyro resolution 6.5e-08 rad...'
        """
        with np.errstate(over="ignore", invalid="ignore"):
            delta = y if self.output == "delta_angle" else np.diff(y, prepend=0.0)
            spread = float(np.max(delta) - np.min(delta))
            rate = float(np.max(np.abs(delta))) / excitation.dt
        if not (math.isfinite(spread) and math.isfinite(rate)):
            return "the output overflows (its per-sample changes are not finite numbers)"
        if np.all(y == y[0]):
            return (f"the output is constant ({float(y[0]):g}) over all {len(y)} samples: a "
                    "dead or disconnected gyro")
        if self.sensor is not None and rate > self.sensor.rate_range * (1.0 + 1e-9):
            return (f"the output turns at up to {rate:.3g} rad/s, beyond the gyro's range "
                    f"{self.sensor.rate_range:.3g} rad/s")
        if self.sensor is not None and spread < self.sensor.angle_resolution:
            return (f"the delta angles vary by only {spread:.3g} rad, below the gyro "
                    f"resolution {self.sensor.angle_resolution:.3g} rad: not a measurement "
                    "of the commanded motion")
        if self.model is None:
            return None
        return reply_plausibility(excitation.u, delta, excitation.dt, excitation.band_hz,
                                  self._delta_model(excitation.dt)).problem()

    def _delta_model(self, dt: float) -> Callable[[np.ndarray], np.ndarray]:
        """The model's response to delta angles (an angle's response times 1 - z^-1)."""
        if self.output == "delta_angle":
            return self.model
        return lambda f_hz: self.model(f_hz) * (1.0 - np.exp(-2j * np.pi * f_hz * dt))

    def read_measurement(self, path: str | Path, excitation: Excitation) -> Reply:
        """Validate a measurement file against the excitation; return what it measured.

        Raises
        ------
        ValueError
            Naming the file and the problem: missing column, wrong length, wrong or
            non-uniform sample times, wrong sample period, non-finite values, a checksum
            of another profile, an ``open_loop`` line other than true or false, a broken
            seal, or an unusable output (:meth:`usability_problem`).
            :class:`IncompleteMeasurementError` (a ValueError) if the end line is missing.
        """
        path = Path(path)
        try:
            lines = path.read_text(encoding="utf-8").splitlines()
        except UnicodeDecodeError as err:
            raise ValueError(f"{path} is not UTF-8 text ({err.reason} at byte "
                             f"{err.start})") from None
        filled = [line.strip() for line in lines if line.strip()]
        if not filled or not filled[-1].startswith("# end"):
            raise IncompleteMeasurementError(
                f"{path} has no end line '# end: rows = N, data_sha256 = ...' after its rows "
                f"after {self.timeout:g} s: the rig is still writing it or it was cut off; "
                "write it again (under another name, then rename it)")
        comments = _comments(lines)
        profile = self.profile_path(int(excitation.metadata.get("iteration", 0))).name
        expected = profile_checksum(excitation.u)
        found = comments.get("profile_sha256")
        if found is None:
            raise ValueError(f"{path}: needs a header line '# profile_sha256 = <hex>' naming "
                             "the profile it answers")
        if found != expected:
            raise ValueError(f"{path}: profile_sha256 {found[:16]}... does not match the "
                             f"profile {profile} "
                             f"({expected[:16]}...): it answers another profile")
        open_loop = _open_loop(path, lines)
        dt = _dt(path, comments)
        if abs(dt - excitation.dt) > _TIME_TOLERANCE * excitation.dt:
            raise ValueError(f"{path}: dt = {dt} s, the profile's sample period is "
                             f"{excitation.dt} s")
        names, rows = _table(path, lines)
        output = "angle" if "angle" in names else "delta_angle"
        for column in ("t", output, "wheel_speed"):
            if column not in names:
                raise ValueError(f"{path}: missing column {column!r} (columns: {names}; needs "
                                 "t, angle or delta_angle, wheel_speed)")
        if len(rows) != len(excitation):
            raise ValueError(f"{path}: {len(rows)} rows, the profile has {len(excitation)} "
                             "samples")
        bad = ~np.all(np.isfinite(rows), axis=1)
        if np.any(bad):
            raise ValueError(f"{path}: non-finite value (NaN or inf) in data row "
                             f"{int(np.argmax(bad)) + 1}")
        t = rows[:, names.index("t")]
        steps = np.diff(t)
        if np.any(steps <= 0):
            raise ValueError(f"{path}: time column is not increasing at data row "
                             f"{int(np.argmax(steps <= 0)) + 2}")
        times = np.arange(len(t)) * excitation.dt
        if np.max(np.abs(t - t[0] - times)) > _TIME_TOLERANCE * excitation.dt * len(t):
            raise ValueError(f"{path}: time column is not sampled every dt = {excitation.dt} s")
        _check_seal(path, lines, filled[-1])
        y = rows[:, names.index(output)]
        if output != self.output:
            with np.errstate(over="ignore", invalid="ignore"):
                y = np.cumsum(y) if output == "delta_angle" else np.diff(y, prepend=0.0)
        problem = self.usability_problem(y, excitation)
        if problem:
            raise ValueError(f"{path}: unusable reply: {problem}")
        return Reply(y, rows[:, names.index("wheel_speed")], open_loop)


def _check_seal(path: Path, lines: list[str], last: str) -> None:
    """The end line must count and checksum the data rows exactly as they are in the file."""
    match = _SEAL.match(last)
    if match is None:
        raise ValueError(f"{path}: the end line {last[:60]!r} is not '# end: rows = N, "
                         "data_sha256 = <64 hex digits>'")
    body = [line for line in lines if line.strip() and not line.lstrip().startswith("#")][1:]
    if int(match.group(1)) != len(body) or seal_line(body) != last:
        raise ValueError(f"{path}: its rows do not match its end line (rows = "
                         f"{match.group(1)}, {len(body)} found, or the data_sha256 differs): "
                         "the file was cut or changed after the rig wrote it")
