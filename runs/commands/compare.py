"""``satid compare RUN_DIR RUN_DIR ... --out DIR``: runs side by side in DIR/compare.html."""

from __future__ import annotations

import argparse
from pathlib import Path

from runs.report.compare import write_compare

__all__ = ["add_arguments", "execute"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the arguments of ``satid compare``.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> args = parser.parse_args(["out/a", "out/b", "--out", "out/ab"])
    >>> args.runs, args.out
    ([PosixPath('out/a'), PosixPath('out/b')], PosixPath('out/ab'))
    """
    parser.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR",
                        help="run folders written by 'satid run' or 'satid identify'")
    parser.add_argument("--out", type=Path, default=Path("out/compare"),
                        help="folder for compare.html and its figures (default: out/compare)")


def execute(args: argparse.Namespace) -> int:
    """Write ``args.out / "compare.html"`` and print its path.

    Examples
    --------
    >>> import tempfile
    >>> execute(argparse.Namespace(runs=[Path(tempfile.mkdtemp())], out=Path("unused")))
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    FileNotFoundError: ... is not a run folder (no study.toml)
    """
    page = write_compare(args.runs, args.out)
    print(f"comparison written to {page}")
    return 0
