"""Read and write :class:`~identification.data.Experiment` records as CSV or NumPy ``.npz`` files.

CSV layout written by :func:`write_csv` (and read by :func:`read_csv`)::

    # dt = 0.05 s
    # units: t [s], u [N m], y [rad]
    # name = white noise 1
    # metadata = {"seed": 3}
    t,u,y
    0,0.001,0.0
    0.05,-0.002,1e-06

Comment lines start with ``#``; the recognised ones are ``dt = <value> s``, ``units: ...``
(column units, free text kept in the metadata under ``"units"``), ``name = ...`` and
``metadata = <JSON object>`` (``"open_loop": true`` says the input was not fed back from
the output, which lets an OE or BJ fit's whiteness be advisory:
:func:`identification.validity.whiteness_binds`); other comments are ignored.  The first
other line is the header of column names; ``u`` and ``y`` are required (other names can be
chosen), a time column ``t`` [s] is optional. The sample period comes from, in this order
of precedence, the ``dt`` argument, the ``# dt`` header line, or a uniformly spaced time
column; all that are present must agree. Files with only ``u`` and ``y`` columns and no
``# dt`` line (for example data from other groups) need ``dt=`` from the caller.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from identification.data import Experiment

__all__ = ["read_csv", "read_npz", "write_csv", "write_npz"]

_DT_TOLERANCE = 1e-6
# Time stamps printed to a few digits round each step by much more than _DT_TOLERANCE: a time
# column may deviate from uniform by this fraction of a step.
_STEP_TOLERANCE = 1e-3


def write_csv(
    experiment: Experiment,
    path: str | Path,
    *,
    units: Mapping[str, str] | None = None,
    time_column: bool = True,
) -> None:
    """Write ``experiment`` as CSV with a ``# dt`` header, column units and (optionally) time.

    Floats are written with ``repr`` so :func:`read_csv` restores them exactly.

    Parameters
    ----------
    experiment : Experiment
    path : str or Path
    units : mapping, optional
        Units of ``u`` and ``y`` (e.g. ``{"u": "N m", "y": "rad"}``); defaults to
        ``experiment.metadata["units"]`` when that is a mapping, else no units.
    time_column : bool
        Write the sample times ``t = k dt`` [s] as the first column.

    Examples
    --------
    >>> import tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "e.csv")
    >>> write_csv(Experiment([1.0, 2.0], [0.5, 0.25], dt=0.1, name="demo"), path,
    ...           units={"u": "N m", "y": "rad"})
    >>> print(open(path).read(), end="")
    # dt = 0.1 s
    # units: t [s], u [N m], y [rad]
    # name = demo
    # metadata = {}
    t,u,y
    0.0,1.0,0.5
    0.1,2.0,0.25
    """
    if "\n" in experiment.name or "\r" in experiment.name:
        raise ValueError(
            f"experiment name must be one line to go in a CSV header, got {experiment.name!r}"
        )
    if units is None:
        stored = experiment.metadata.get("units")
        units = stored if isinstance(stored, Mapping) else {}
    metadata = {k: v for k, v in experiment.metadata.items() if k != "units"}
    names = (["t"] if time_column else []) + ["u", "y"]
    unit_text = ", ".join(
        f"{n} [{'s' if n == 't' else units.get(n, '')}]".replace(" []", "") for n in names
    )
    columns = [experiment.t] if time_column else []
    columns += [experiment.u, experiment.y]
    with Path(path).open("w", encoding="utf-8", newline="") as handle:
        handle.write(f"# dt = {experiment.dt!r} s\n")
        handle.write(f"# units: {unit_text}\n")
        handle.write(f"# name = {experiment.name}\n")
        handle.write(f"# metadata = {json.dumps(metadata, sort_keys=True)}\n")
        handle.write(",".join(names) + "\n")
        for row in zip(*columns, strict=True):
            handle.write(",".join(repr(float(v)) for v in row) + "\n")


def read_csv(
    path: str | Path,
    dt: float | None = None,
    *,
    u_column: str = "u",
    y_column: str = "y",
    time_column: str = "t",
    dt_name: str = "the dt argument",
) -> Experiment:
    """Read one experiment from CSV (layout in the module docstring).

    Parameters
    ----------
    path : str or Path
    dt : float, optional
        Sample period [s]; required when the file has neither a ``# dt`` line nor a time column.
    u_column, y_column, time_column : str
        Column names of input, output and (optional) time [s].
    dt_name : str
        What messages call ``dt`` (a command line passes its flag, e.g. ``"--dt"``).

    Raises
    ------
    OSError
        If the file cannot be read.
    ValueError
        Naming the line and column of a malformed entry, a missing column, a non-uniform
        time column, disagreeing sample periods, or a missing sample period.

    Examples
    --------
    >>> import tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "d.csv")
    >>> _ = open(path, "w").write("u,y\\n1,2\\n3,4\\n")
    >>> read_csv(path, dt=0.5).y
    array([2., 4.])
    >>> read_csv(path)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: ...d.csv: no '# dt = ... s' header line and no 't' column: give the ...
    """
    path = Path(path)
    header: dict[str, str] = {}
    names: list[str] | None = None
    rows: list[list[float]] = []
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()
    except UnicodeDecodeError as err:
        raise ValueError(f"{path} is not UTF-8 text ({err.reason} at byte {err.start})") from None
    comment: list[str] = []  # the column names of the last comment line, if it names u and y
    for number, line in enumerate(lines, start=1):
        text = line.strip()
        if not text:
            continue
        if text.startswith("#"):
            _header_line(text[1:].strip(), header)
            comment = [name.strip() for name in next(csv.reader([text[1:].strip()]), [])]
        elif names is None and _numeric(text) and {u_column, y_column} <= set(comment):
            names = comment  # numpy's savetxt(..., header="u,y") writes "# u,y"
            _check_columns(path, names, (u_column, y_column))
            rows.append(_data_row(path, number, text, names))
        elif names is None:
            names = [name.strip() for name in next(csv.reader([text]))]
            _check_columns(path, names, (u_column, y_column))
        else:
            rows.append(_data_row(path, number, text, names))
    if names is None or not rows:
        raise ValueError(f"{path}: no header line of column names followed by data rows")
    table = np.array(rows)
    column = {name: table[:, i] for i, name in enumerate(names)}
    period = _sample_period(path, (dt_name, dt), header.get("dt"), column.get(time_column),
                            time_column)
    metadata = _metadata(path, header)
    if "units" in header:
        metadata.setdefault("units", _units(header["units"]))
    return Experiment(
        column[u_column], column[y_column], period, header.get("name", path.stem), metadata
    )


def write_npz(experiment: Experiment, path: str | Path) -> None:
    """Write ``experiment`` to an ``.npz`` file (``u``, ``y``, ``dt``, ``name``, JSON metadata).

    Examples
    --------
    >>> import tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "e.npz")
    >>> write_npz(Experiment([1.0, 2.0], [0.5, 0.25], dt=0.1, metadata={"seed": 1}), path)
    >>> read_npz(path).metadata
    {'seed': 1}
    """
    np.savez(
        Path(path),
        u=experiment.u,
        y=experiment.y,
        dt=np.float64(experiment.dt),
        name=np.str_(experiment.name),
        metadata=np.str_(json.dumps(dict(experiment.metadata), sort_keys=True)),
    )


def read_npz(path: str | Path) -> Experiment:
    """Read an experiment written by :func:`write_npz` (no pickles are loaded).

    Examples
    --------
    >>> import tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "bad.npz")
    >>> np.savez(path, u=np.ones(3))
    >>> read_npz(path)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: ...bad.npz: missing arrays ['dt', 'y'] (need u, y, dt)
    """
    with np.load(Path(path), allow_pickle=False) as archive:
        missing = sorted({"u", "y", "dt"} - set(archive.files))
        if missing:
            raise ValueError(f"{path}: missing arrays {missing} (need u, y, dt)")
        name = str(archive["name"]) if "name" in archive.files else Path(path).stem
        metadata = json.loads(str(archive["metadata"])) if "metadata" in archive.files else {}
        return Experiment(archive["u"], archive["y"], float(archive["dt"]), name, metadata)


def _header_line(text: str, header: dict[str, str]) -> None:
    for key, separator in (("dt", "="), ("name", "="), ("metadata", "="), ("units", ":")):
        prefix, found, rest = text.partition(separator)
        if found and prefix.strip() == key:
            header[key] = rest.strip()
            return


def _numeric(text: str) -> bool:
    """Whether every field of a CSV line reads as a number (a data row, not a header)."""
    try:
        [float(field) for field in next(csv.reader([text]))]
    except ValueError:
        return False
    return True


def _check_columns(path: Path, names: list[str], required: tuple[str, ...]) -> None:
    duplicated = sorted({n for n in names if names.count(n) > 1})
    if duplicated:
        raise ValueError(f"{path}: header names columns {duplicated} more than once")
    missing = [n for n in required if n not in names]
    if missing:
        raise ValueError(f"{path}: header has columns {names}, missing {missing}")


def _data_row(path: Path, number: int, text: str, names: list[str]) -> list[float]:
    fields = next(csv.reader([text]))
    if len(fields) != len(names):
        raise ValueError(
            f"{path}, line {number}: {len(fields)} fields, the header names {len(names)}"
        )
    values = []
    for name, field in zip(names, fields, strict=True):
        try:
            value = float(field)
        except ValueError:
            raise ValueError(
                f"{path}, line {number}, column '{name}': cannot read {field.strip()!r} as a number"
            ) from None
        if not math.isfinite(value):
            raise ValueError(f"{path}, line {number}, column '{name}': {field.strip()} not finite")
        values.append(value)
    return values


def _sample_period(
    path: Path,
    argument: tuple[str, float | None],
    header: str | None,
    times: np.ndarray | None,
    time_column: str,
) -> float:
    candidates: list[tuple[str, float]] = []
    name, given = argument
    if given is not None:
        if not isinstance(given, int | float) or not (math.isfinite(given) and given > 0):
            raise ValueError(f"{name.removeprefix('the ').removesuffix(' argument')} must be a "
                             f"finite number > 0 (seconds), got {given!r}")
        candidates.append((name, float(given)))
    if header is not None:
        value = header.removesuffix("s").strip()
        try:
            number = float(value)
        except ValueError:
            raise ValueError(f"{path}: '# dt = {header}' is not a number of seconds") from None
        if not (math.isfinite(number) and number > 0):
            raise ValueError(f"{path}: '# dt = {header}' must be a finite number of seconds > 0")
        candidates.append(("the '# dt' line", number))
    if times is not None:
        candidates.append((f"the '{time_column}' column", _uniform_step(path, times, time_column)))
    if not candidates:
        raise ValueError(
            f"{path}: no '# dt = ... s' header line and no '{time_column}' column: "
            "give the sample period in s (--dt on the command line, dt= in Python)"
        )
    source, period = candidates[0]
    for other, value in candidates[1:]:
        if abs(value - period) > _DT_TOLERANCE * period:
            raise ValueError(f"{path}: {source} gives dt = {period} s but {other} gives {value} s")
    return period


def _uniform_step(path: Path, times: np.ndarray, name: str) -> float:
    if times.size < 2:
        raise ValueError(f"{path}: column '{name}' needs two samples to give the sample period")
    with np.errstate(over="ignore", invalid="ignore"):  # steps of huge times overflow
        steps = np.diff(times)
        step = (times[-1] - times[0]) / (times.size - 1)
        deviation = np.abs(steps - step)
    if not (math.isfinite(step) and np.all(np.isfinite(steps))):
        raise ValueError(f"{path}: column '{name}' holds times whose differences overflow "
                         f"(from {float(np.min(times)):g} to {float(np.max(times)):g} s)")
    worst = int(np.argmax(deviation))
    if not step > 0 or deviation[worst] > _STEP_TOLERANCE * abs(step):
        raise ValueError(
            f"{path}: column '{name}' is not uniformly increasing (step {worst} to {worst + 1} "
            f"is {float(steps[worst]):g} s, mean step {float(step):g} s)"
        )
    # The mean of rounded time stamps is the nominal period up to rounding: 12 digits.
    return float(f"{step:.12g}")


_METADATA_DEPTH = 32  # nesting levels a '# metadata' object may have
_METADATA_TYPES = {"units": "an object of strings (column -> unit)",
                   "wheel_zero_crossings": "a whole number >= 0",
                   "excitation_sha256": "a string",
                   "open_loop": "true or false"}
"""Metadata keys the tools read, and the JSON type each must have."""


def _metadata(path: Path, header: dict[str, str]) -> dict:
    if "metadata" not in header:
        return {}
    try:
        metadata = json.loads(header["metadata"])
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: '# metadata' line is not JSON: {error}") from None
    except RecursionError:
        metadata = None  # nested far too deeply: refused below
    if metadata is None or _depth(metadata) > _METADATA_DEPTH:
        raise ValueError(f"{path}: '# metadata' line nests deeper than {_METADATA_DEPTH} levels")
    if not isinstance(metadata, dict):
        raise ValueError(f"{path}: '# metadata' line must hold a JSON object")
    for key, wanted in _METADATA_TYPES.items():
        if key in metadata and not _has_type(key, metadata[key]):
            raise ValueError(f"{path}: '# metadata' {key} must be {wanted}, got "
                             f"{json.dumps(metadata[key])[:60]}")
    return metadata


def _has_type(key: str, value: object) -> bool:
    if key == "units":
        return isinstance(value, dict) and all(isinstance(v, str) for v in value.values())
    if key == "wheel_zero_crossings":
        return isinstance(value, int) and not isinstance(value, bool) and value >= 0
    if key == "open_loop":
        return isinstance(value, bool)
    return isinstance(value, str)


def _depth(value: object) -> int:
    """Nesting depth of a JSON value (a scalar is 0), without recursion."""
    deepest, level = 0, [(value, 0)]
    while level:
        node, depth = level.pop()
        children = (node.values() if isinstance(node, dict)
                    else node if isinstance(node, list) else ())
        for child in children:
            level.append((child, depth + 1))
        deepest = max(deepest, depth + (1 if isinstance(node, dict | list) else 0))
        if deepest > _METADATA_DEPTH:
            break
    return deepest


def _units(text: str) -> dict[str, str]:
    units = {}
    for item in text.split(","):
        name, _, rest = item.strip().partition("[")
        if rest.endswith("]"):
            units[name.strip()] = rest[:-1].strip()
    return units
