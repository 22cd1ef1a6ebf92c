"""The run folder: everything a campaign produced, written atomically, enough to resume.

Layout::

    RUN_DIR/
      study.toml              the resolved study (the folder belongs to exactly this study)
      experiments/NN.npz      u, y, dt and the excitation of iteration NN, as soon as it is measured
      iterations/NN.json      model, uncertainty curves, statistics, residual tests, validation
                              checks and structure search (candidates table) of iteration NN
      model.json              the final model (identification.load_model, satid export)
      summary.json            the campaign's outcome (docs/formats.md#summaryjson)
      figures/*.png, report.html
      .satid.lock             held (``fcntl.flock``) by the one process working in the folder

Every file is written to a temporary name in its folder and renamed into place, so a killed
process leaves either the old file or the new one, never half of one.

One process at a time: :func:`exclusive` holds an exclusive ``flock`` on the folder's
``.satid.lock`` for the whole run (the operating system releases it when the process ends,
however it ends, so a killed run leaves no stale lock) and refuses a second process with one
line naming the folder.  It also refuses a folder holding a symbolic link anywhere inside it,
so nothing written "into the folder" can land outside it.
"""

from __future__ import annotations

import dataclasses
import fcntl
import io
import json
import os
import tempfile
import threading
import tomllib
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from identification import Experiment, IterationRecord
from tomlconfig.echo import echo

__all__ = ["LOCK_FILE", "FolderBusyError", "RunFolder", "atomic_write", "claim", "exclusive",
           "first_difference", "jsonable", "refuse_links"]

LOCK_FILE = ".satid.lock"
_HELD: dict[Path, int] = {}  # folders this process holds, with their nesting depth
_HELD_GUARD = threading.Lock()


class FolderBusyError(ValueError):
    """Another process is working in the folder (it holds the folder's lock).

    Examples
    --------
    >>> print(FolderBusyError("out/run", "run folder", "4711"))  # doctest: +NORMALIZE_WHITESPACE
    run folder out/run is in use by another satid process (pid 4711); wait for it to end or
    choose another --out
    """

    def __init__(self, folder: str | Path, what: str, holder: str):
        who = f" (pid {holder})" if holder else ""
        super().__init__(f"{what} {folder} is in use by another satid process{who}; wait for "
                         "it to end or choose another --out")


@contextmanager
def exclusive(folder: str | Path, what: str = "run folder") -> Iterator[Path]:
    """Hold ``folder`` for this process until the block ends (created when missing).

    The lock is an exclusive, non-blocking ``fcntl.flock`` on ``folder/.satid.lock``; the
    file holds the owner's pid for the message another process gets.  Nesting in one process
    is allowed (a trade holds its folder while its points hold theirs).

    Raises
    ------
    FolderBusyError
        If another process holds the folder.
    ValueError
        If the folder holds a symbolic link (:func:`refuse_links`).

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp()) / "run"
    >>> with exclusive(folder) as held:
    ...     with exclusive(folder):
    ...         held == folder.resolve()
    True
    """
    path = Path(folder).resolve()
    with _HELD_GUARD:
        if path in _HELD:
            _HELD[path] += 1
            handle = None
        else:
            handle = _acquire(path, folder, what)
            _HELD[path] = 1
    try:
        refuse_links(path)
        yield path
    finally:
        with _HELD_GUARD:
            _HELD[path] -= 1
            if not _HELD[path]:
                del _HELD[path]
                if handle is not None:
                    os.close(handle)


def _acquire(path: Path, shown: str | Path, what: str) -> int:
    if path.is_symlink() or (path.exists() and not path.is_dir()):
        raise ValueError(f"{what} {shown} is not a folder")
    path.mkdir(parents=True, exist_ok=True)
    lock = path / LOCK_FILE
    if lock.is_symlink():
        raise ValueError(f"{what} {shown} holds a symbolic link {LOCK_FILE}; satid refuses "
                         "links inside its folders")
    handle = os.open(lock, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o666)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(handle, 32, 0).decode("ascii", "replace").strip()
        os.close(handle)
        raise FolderBusyError(shown, what, holder if holder.isdigit() else "") from None
    except BaseException:
        os.close(handle)
        raise
    os.ftruncate(handle, 0)
    os.pwrite(handle, f"{os.getpid()}\n".encode("ascii"), 0)
    return handle


def refuse_links(folder: str | Path) -> None:
    """Raise ValueError naming the first symbolic link found anywhere inside ``folder``.

    A run folder is written and read as a whole: a linked ``figures/`` or ``experiments/``
    would make a report write, or a resume read, outside it.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> (folder / "figures").symlink_to(tempfile.mkdtemp())
    >>> refuse_links(folder)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: .../figures is a symbolic link; satid refuses links inside its folders ...
    """
    for root, directories, files in os.walk(folder, followlinks=False):
        for name in sorted(directories + files):
            if os.path.islink(os.path.join(root, name)):
                raise ValueError(f"{os.path.join(root, name)} is a symbolic link; satid refuses "
                                 "links inside its folders (replace it by a real folder or "
                                 "file)")


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and an atomic rename.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> atomic_write(target, b"hello")
    >>> target.read_bytes()
    b'hello'
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def claim(path: Path, text: str, what: str, hint: str = "") -> None:
    """Write ``text`` at ``path`` once; later calls check that the same text is there.

    This is how a folder is bound to one study (or one trade spec): resuming into it with
    another one would mix two campaigns.

    Raises
    ------
    ValueError
        If ``path`` holds other text; the message says it holds a different ``what``, names
        the first field (dotted path) whose value differs when both texts are TOML, and ends
        with the ways out (``hint`` adds one, e.g. ``", pass --fresh to replace it"``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "study.toml"
    >>> claim(target, "[run]\\nseed = 1\\n", "study")
    >>> claim(target, "[run]\\nseed = 1\\n", "study")
    >>> claim(target, "[run]\\nseed = 2\\n", "study")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: ... holds a different study (study.toml: run.seed is 1 there, 2 here); choose ...
    """
    if path.exists():
        held = path.read_text(encoding="utf-8")
        if held != text:
            differs = first_difference(held, text)
            detail = (f": {differs[0]} is {_shown(differs[1])} there, {_shown(differs[2])} here"
                      if differs else "")
            raise ValueError(f"{path.parent} holds a different {what} ({path.name}{detail}); "
                             f"choose another --out{hint} or delete the folder")
        return
    atomic_write(path, text.encode("utf-8"))


_MISSING = object()


def _shown(value: Any) -> str:
    return "not set" if value is _MISSING else json.dumps(value, default=str)


def first_difference(old_toml: str, new_toml: str) -> tuple[str, Any, Any] | None:
    """The first dotted field whose value differs between two TOML texts, and both values.

    A field one text lacks has a value that prints as "not set".  ``None`` when either text
    is not TOML or they hold the same values.

    Examples
    --------
    >>> first_difference("[a]\\nb = [1, 2]\\n", "[a]\\nb = [1, 3]\\n")
    ('a.b[1]', 2, 3)
    >>> first_difference("x = 1", "x = 1\\ny = 2")[0]
    'y'
    """
    try:
        return _difference(tomllib.loads(old_toml), tomllib.loads(new_toml), "")
    except tomllib.TOMLDecodeError:
        return None


def _difference(old: Any, new: Any, path: str) -> tuple[str, Any, Any] | None:
    if isinstance(old, dict) and isinstance(new, dict):
        for key in [*old, *(k for k in new if k not in old)]:
            found = _difference(old.get(key, _MISSING), new.get(key, _MISSING),
                                f"{path}.{key}" if path else key)
            if found:
                return found
        return None
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        for index, (a, b) in enumerate(zip(old, new, strict=True)):
            found = _difference(a, b, f"{path}[{index}]")
            if found:
                return found
        return None
    return None if old == new and type(old) is type(new) else (path, old, new)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def jsonable(value: Any) -> Any:
    """Return ``value`` as plain JSON types (dataclasses and arrays become dicts and lists).

    Complex numbers become ``[re, im]`` pairs; non-finite floats become ``null``.

    Examples
    --------
    >>> jsonable({"a": np.array([1.0, np.inf]), "b": (1, 2), "c": np.float64(0.5)})
    {'a': [1.0, None], 'b': [1, 2], 'c': 0.5}
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, complex):
        return [jsonable(value.real), jsonable(value.imag)]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


class RunFolder:
    """A campaign's run folder (see the module docstring for its layout).

    Parameters
    ----------
    path : str or Path
        The folder; created when missing.

    Examples
    --------
    >>> import tempfile
    >>> from identification import Excitation
    >>> folder = RunFolder(Path(tempfile.mkdtemp()) / "run")
    >>> folder.claim("[run]\\nseed = 0\\n")
    >>> e = Excitation([0.0, 1.0, 0.0], 0.05, "white", (1.0, 2.0))
    >>> folder.save_experiment(1, e, Experiment(e.u, [0.0, 0.0, 1e-6], 0.05, name="01 white"))
    >>> [(x.name, x.y.tolist()) for x in folder.experiments()]
    [('01 white', [0.0, 0.0, 1e-06])]
    >>> folder.experiment_kinds()[0]["kind"], folder.study_text()
    ('white', '[run]\\nseed = 0\\n')
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)

    @property
    def figures(self) -> Path:
        """Folder of the report's PNG figures."""
        return self.path / "figures"

    def claim(self, study_toml: str, hint: str = "") -> None:
        """Make the folder hold this study, or check that it already does.

        Raises
        ------
        ValueError
            If the folder holds another study (resuming it would mix two campaigns), naming
            the first field that differs (:func:`claim`; ``hint`` as there).
        """
        claim(self.path / "study.toml", study_toml, "study", hint)

    def study_text(self) -> str:
        """The resolved study this folder belongs to, as TOML text."""
        path = self.path / "study.toml"
        if not path.exists():
            raise FileNotFoundError(f"{self.path} is not a run folder (no study.toml)")
        return path.read_text(encoding="utf-8")

    def save_experiment(self, index: int, excitation: Any, experiment: Experiment) -> None:
        """Store the measured experiment of iteration ``index`` (1-based)."""
        meta = {"kind": excitation.kind, "band_hz": list(excitation.band_hz),
                "name": experiment.name, "excitation": jsonable(excitation.metadata),
                "experiment": jsonable(experiment.metadata)}
        buffer = _npz_bytes(u=experiment.u, y=experiment.y, dt=np.float64(experiment.dt),
                            metadata=np.array(json.dumps(meta)))
        atomic_write(self.path / "experiments" / f"{index:02d}.npz", buffer)

    def save_flight(self, index: int, arrays: dict[str, np.ndarray]) -> None:
        """Store the flight record (attitude estimate, errors, torques) of experiment ``index``."""
        atomic_write(self.path / "attitude" / f"{index:02d}.npz", _npz_bytes(**arrays))

    def flights(self) -> dict[int, dict[str, np.ndarray]]:
        """The stored flight records by experiment index (empty for an open-loop run).

        Examples
        --------
        >>> import tempfile
        >>> folder = RunFolder(tempfile.mkdtemp())
        >>> folder.save_flight(1, {"t": np.arange(3.0)})
        >>> folder.flights()[1]["t"].tolist()
        [0.0, 1.0, 2.0]
        """
        found = {}
        for path in sorted((self.path / "attitude").glob("[0-9][0-9].npz")):
            with np.load(path) as data:
                found[int(path.stem)] = {name: data[name] for name in data.files}
        return found

    def experiments(self) -> list[Experiment]:
        """Load the stored experiments 1, 2, ... up to the first missing one."""
        found = []
        for index in range(1, 1000):
            path = self.path / "experiments" / f"{index:02d}.npz"
            if not path.exists():
                break
            meta, arrays = _read_npz(path)
            try:
                found.append(Experiment(arrays["u"], arrays["y"], float(arrays["dt"]),
                                        meta["name"], meta["experiment"]))
            except ValueError as err:
                raise ValueError(f"{path} is not a usable experiment ({err}); delete it to "
                                 "run that experiment again") from None
        return found

    def experiment_kinds(self) -> list[dict[str, Any]]:
        """The stored excitation facts (kind, band, metadata) of each experiment."""
        kinds = []
        for path in sorted((self.path / "experiments").glob("[0-9][0-9].npz")):
            kinds.append(_read_npz(path)[0])
        return kinds

    def discard_from(self, first: int) -> list[str]:
        """Delete stored experiments and iterations ``first``, ``first + 1``, ... and the summary.

        A resumed campaign then measures them again (``satid run --discard-from``).  Returns
        the names of the deleted files.

        Raises
        ------
        ValueError
            If ``first`` is not a whole number >= 1.

        Examples
        --------
        >>> import tempfile
        >>> folder = RunFolder(Path(tempfile.mkdtemp()))
        >>> folder.write_json("iterations/01.json", {})
        >>> folder.write_json("iterations/02.json", {})
        >>> folder.discard_from(2), [p.name for p in (folder.path / "iterations").iterdir()]
        (['iterations/02.json'], ['01.json'])
        """
        if isinstance(first, bool) or not isinstance(first, int) or first < 1:
            raise ValueError(f"--discard-from must be a whole number >= 1, got {first!r}")
        deleted = []
        for kind, pattern in (("experiments", "[0-9][0-9].npz"), ("iterations", "[0-9][0-9].json")):
            for path in sorted((self.path / kind).glob(pattern)):
                if int(path.stem) >= first:
                    path.unlink()
                    deleted.append(f"{kind}/{path.name}")
        summary = self.path / "summary.json"
        if summary.exists():
            summary.unlink()
            deleted.append(summary.name)
        return deleted

    def save_iteration(self, record: IterationRecord) -> None:
        """Store an iteration's model, uncertainty curves and statistics as JSON."""
        document = {
            "index": record.index,
            "excitation": {"kind": record.excitation.kind,
                           "band_hz": list(record.excitation.band_hz),
                           "duration": record.excitation.duration,
                           "metadata": jsonable(record.excitation.metadata)},
            "model": json.loads(record.model.to_json()),
            "f_hz": jsonable(record.f_hz),
            "relative_db": jsonable(record.relative_db),
            "weighted_db": jsonable(record.weighted_db),
            "max_weighted_db": record.max_weighted_db,
            "worst_frequency_hz": record.worst_frequency_hz,
            "rms_errors": list(record.rms_errors),
            "rms_error_all": record.rms_error_all,
            "residuals": jsonable(record.residuals),
            "next_bands": jsonable(record.next_bands),
            "next_duration": record.next_duration,
            "wall_seconds": record.wall_seconds,
            "certification": (None if record.certification is None
                              else record.certification.to_dict()),
            "predicted_weighted_db": (None if record.predicted_weighted_db is None
                                      else jsonable(record.predicted_weighted_db)),
            "design_reason": record.design_reason,
            "warnings": list(record.warnings),
            "fresh_rms_error": jsonable(record.fresh_rms_error),
            "fresh_fit_percent": jsonable(record.fresh_fit_percent),
            "design_crosses_zero": record.design_crosses_zero,
            "validation": (None if record.validation is None
                           else jsonable(record.validation.to_dict())),
            "structure": (None if record.structure is None
                          else jsonable(record.structure.to_dict())),
        }
        self.write_json(f"iterations/{record.index:02d}.json", document)

    def save_model(self, model: Any) -> None:
        """Store the final model as ``model.json`` (``identification.load_model`` reads it)."""
        self.write_json("model.json", json.loads(model.to_json()))

    def iterations(self) -> list[dict[str, Any]]:
        """Load every stored iteration document, in order."""
        paths = sorted((self.path / "iterations").glob("[0-9][0-9].json"))
        return [_read_json(p) for p in paths]

    def write_json(self, name: str, document: Any) -> None:
        """Write a JSON document at ``name`` inside the folder, atomically."""
        text = json.dumps(jsonable(document), indent=2, allow_nan=False) + "\n"
        atomic_write(self.path / name, text.encode("utf-8"))

    def read_json(self, name: str) -> Any:
        """Read the JSON document at ``name`` inside the folder (shape-checked, see below).

        ``truth.json`` must hold equally long number lists ``f_hz``, ``re``, ``im`` (and its
        ``modes``, if any, a list of objects); a ``summary.json`` ``band_hz`` must be two
        numbers ``0 < low < high``.

        Examples
        --------
        >>> import tempfile
        >>> folder = RunFolder(tempfile.mkdtemp())
        >>> folder.write_json("truth.json", {"f_hz": [1.0], "re": [0.0], "modes": []})
        >>> folder.read_json("truth.json")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: .../truth.json: 'im' must be a list of numbers; delete the file to have it ...
        """
        path = self.path / name
        document = _read_json(path)
        problem = _shape_problem(name, document)
        if problem:
            raise ValueError(f"{path}: {problem}; delete the file to have it rebuilt")
        return document


def _numbers(value: Any) -> bool:
    return isinstance(value, list) and all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value)


def _shape_problem(name: str, document: Any) -> str | None:
    """What is wrong with the shape of a known run-folder document, or None."""
    if name not in ("truth.json", "summary.json"):
        return None
    if not isinstance(document, dict):
        return "must hold a JSON object"
    if name == "truth.json":
        for key in ("f_hz", "re", "im"):
            if not _numbers(document.get(key)):
                return f"{key!r} must be a list of numbers"
        if not len(document["f_hz"]) == len(document["re"]) == len(document["im"]):
            return "'f_hz', 're' and 'im' must have the same length"
        modes = document.get("modes", [])
        if not (isinstance(modes, list) and all(isinstance(m, dict) for m in modes)):
            return "'modes' must be a list of mode objects"
    band = document.get("band_hz", [1.0, 2.0])
    if not (_numbers(band) and len(band) == 2 and 0 < band[0] < band[1]):
        return f"'band_hz' must be two numbers 0 < low < high [Hz], got {echo(band)}"
    return None


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path} is not a valid JSON document ({err}); delete it to have "
                         "it rebuilt") from None
    except RecursionError:
        raise ValueError(f"{path} nests JSON too deeply to be a satid document; delete it to "
                         "have it rebuilt") from None


def _read_npz(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The metadata and arrays of a stored experiment, or a ValueError naming the file."""
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {name: np.array(archive[name]) for name in ("u", "y", "dt")}
            meta = json.loads(str(archive["metadata"]))
    except (OSError, ValueError, KeyError, EOFError, RecursionError,
            zipfile.BadZipFile) as err:
        raise ValueError(f"{path} is not a readable experiment file ({type(err).__name__}: "
                         f"{err}); delete it to run that experiment again") from None
    problem = _experiment_problem(meta, arrays)
    if problem:
        raise ValueError(f"{path} is not a usable experiment file ({problem}); delete it to "
                         "run that experiment again")
    return meta, arrays


def _experiment_problem(meta: Any, arrays: dict[str, np.ndarray]) -> str | None:
    """What is wrong with a stored experiment's metadata and arrays, or None."""
    if not isinstance(meta, dict):
        return "its metadata must be a JSON object"
    if not isinstance(meta.get("name"), str):
        return "its metadata needs a 'name' string"
    if not isinstance(meta.get("experiment", {}), dict):
        return "its 'experiment' metadata must be a JSON object"
    if not isinstance(meta.get("kind", ""), str):
        return "its 'kind' must be a string"
    u, y = arrays["u"], arrays["y"]
    if arrays["dt"].shape != () or u.ndim != 1 or u.shape != y.shape:
        return "dt must be one number and u, y equally long 1-D arrays"
    return None


def _npz_bytes(**arrays: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()
