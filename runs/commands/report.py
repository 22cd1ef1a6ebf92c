"""``satid report RUN_DIR``: rebuild the figures and the HTML report of a run folder."""

from __future__ import annotations

import argparse

from runs.report.page import write_report
from runs.store import RunFolder, exclusive

__all__ = ["HELP", "add_arguments", "execute"]

HELP = "rebuild the figures and the HTML report of a run folder"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``RUN_DIR`` argument.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> parser.parse_args(["out/default"]).run_dir
    'out/default'
    """
    parser.add_argument("run_dir", metavar="RUN_DIR",
                        help="run folder written by 'satid run' (with study.toml and iterations/)")


def execute(args: argparse.Namespace) -> int:
    """Write ``figures/*.png`` and ``report.html`` into ``args.run_dir``; print the page's path.

    Raises
    ------
    FileNotFoundError
        If ``args.run_dir`` is not a run folder.
    ValueError
        If it holds no iteration yet.

    Examples
    --------
    >>> import tempfile
    >>> execute(argparse.Namespace(run_dir=tempfile.mkdtemp()))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    FileNotFoundError: ... is not a run folder (no study.toml)
    """
    folder = RunFolder(args.run_dir)
    folder.study_text()  # a folder that is not a run folder is refused before it is locked
    with exclusive(folder.path):
        page = write_report(folder.path)
    print(f"report written to {page}")
    return 0
