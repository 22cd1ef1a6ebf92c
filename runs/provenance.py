"""Where a result came from: satid's version and commit, the command, the interpreter, packages.

:func:`provenance` is the ``provenance`` entry of ``summary.json`` (and the header of
``report.html``).  Nothing here spawns a process or can fail: the commit is read from the
checkout's ``.git`` files directly (``HEAD``, a loose ref or ``packed-refs``; a worktree's
``.git`` file is followed to its git directory), and is ``None`` outside a checkout or when
the files cannot be read; a package that is not installed has the version ``None``.

:func:`process_seconds` is how long this process has run (interpreter start-up and imports
included), read from ``/proc`` on Linux, else measured from this module's import.

Examples
--------
>>> sorted(provenance(["satid", "run"]))  # doctest: +NORMALIZE_WHITESPACE
['command', 'created_utc', 'git_commit', 'packages', 'platform', 'python', 'satid_version']
>>> sorted(provenance(["satid"])["packages"])
['control', 'exudyn', 'numpy', 'scipy']
"""

from __future__ import annotations

import datetime
import os
import platform
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["PACKAGES", "git_commit", "package_version", "process_seconds", "provenance",
           "set_command"]

PACKAGES = ("exudyn", "numpy", "scipy", "control")
"""The packages whose versions a result records."""

_IMPORTED = time.monotonic()
_COMMAND: list[str] | None = None
_SHA = re.compile(r"[0-9a-f]{40}")


def set_command(argv: Sequence[str]) -> None:
    """Record the command line this process runs (the ``satid`` entry point calls it).

    Without it :func:`provenance` records ``sys.argv``.
    """
    global _COMMAND
    _COMMAND = [str(a) for a in argv]


def package_version(name: str) -> str | None:
    """The installed version of a distribution, ``None`` when it is not installed.

    Examples
    --------
    >>> package_version("numpy") is not None, package_version("no-such-package-satid")
    (True, None)
    """
    from importlib import metadata  # ~40 ms of imports: only when a version is asked for

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def git_commit(root: str | Path | None = None) -> str | None:
    """The commit checked out in the repository ``root`` (default: the one satid runs from).

    ``None`` when ``root`` holds no ``.git`` (an installed copy, a source archive) or its files
    cannot be read.

    Examples
    --------
    >>> import tempfile
    >>> git_commit(tempfile.mkdtemp()) is None
    True
    >>> commit = git_commit()
    >>> commit is None or len(commit) == 40
    True
    """
    try:
        top = Path(root) if root is not None else Path(__file__).resolve().parents[1]
        dot_git = top / ".git"
        return _head_commit(_git_dir(dot_git)) if dot_git.exists() else None
    except (OSError, ValueError, UnicodeDecodeError):
        return None


def _git_dir(dot_git: Path) -> Path:
    """The git directory of a checkout: ``.git`` itself, or where a worktree's file points."""
    if dot_git.is_dir():
        return dot_git
    text = dot_git.read_text(encoding="utf-8").strip()
    if not text.startswith("gitdir:"):
        raise ValueError(f"{dot_git} is not a gitdir file")
    target = Path(text.removeprefix("gitdir:").strip())
    return target if target.is_absolute() else (dot_git.parent / target).resolve()


def _head_commit(git_dir: Path) -> str | None:
    head = (git_dir / "HEAD").read_text(encoding="utf-8").strip()
    if _SHA.fullmatch(head):
        return head  # a detached HEAD
    if not head.startswith("ref:"):
        return None
    ref = head.removeprefix("ref:").strip()
    common = git_dir
    if (git_dir / "commondir").exists():  # a worktree keeps its branches in the main repo
        common = (git_dir / (git_dir / "commondir").read_text(encoding="utf-8").strip()).resolve()
    for folder in dict.fromkeys((git_dir, common)):
        loose = folder / ref
        if loose.is_file():
            sha = loose.read_text(encoding="utf-8").strip()
            return sha if _SHA.fullmatch(sha) else None
        packed = folder / "packed-refs"
        if packed.is_file():
            for line in packed.read_text(encoding="utf-8").splitlines():
                sha, _, name = line.partition(" ")
                if name.strip() == ref and _SHA.fullmatch(sha):
                    return sha
    return None


def provenance(command: Sequence[str] | None = None) -> dict[str, Any]:
    """The ``provenance`` entry of ``summary.json``.

    Parameters
    ----------
    command : sequence of str, optional
        The command line; default the one :func:`set_command` recorded, else ``sys.argv``.

    Returns
    -------
    dict
        ``satid_version``, ``git_commit`` (or ``None``), ``created_utc`` (ISO 8601, seconds),
        ``command`` (list of str), ``python`` (version), ``platform`` (system, release,
        machine) and ``packages`` {name: version or ``None``} of :data:`PACKAGES`.

    Examples
    --------
    >>> doc = provenance(["satid", "run", "--seed", "3"])
    >>> doc["command"], doc["created_utc"].endswith("Z")
    (['satid', 'run', '--seed', '3'], True)
    """
    argv = list(command) if command is not None else (_COMMAND or list(sys.argv))
    now = datetime.datetime.now(datetime.UTC).replace(microsecond=0)
    return {
        "satid_version": package_version("satid"),
        "git_commit": git_commit(),
        "created_utc": now.isoformat().replace("+00:00", "Z"),
        "command": [str(a) for a in argv],
        "python": platform.python_version(),
        "platform": f"{platform.system()} {platform.release()} {platform.machine()}",
        "packages": {name: package_version(name) for name in PACKAGES},
    }


def process_seconds() -> float:
    """Seconds since this process started (start-up and imports included).

    Read from ``/proc/self/stat`` (start time in clock ticks since boot) against the boot
    clock; where that is not available, the time since this module was imported.

    Examples
    --------
    >>> 0.0 < process_seconds() < 1e6
    True
    """
    try:
        with open("/proc/self/stat", encoding="ascii") as handle:
            fields = handle.read().rpartition(")")[2].split()
        started = int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22 of stat(5)
        return max(0.0, time.clock_gettime(time.CLOCK_BOOTTIME) - started)
    except (OSError, ValueError, IndexError, AttributeError):
        return time.monotonic() - _IMPORTED
