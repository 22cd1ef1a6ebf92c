"""``satid report DIR``: rebuild the figures and the HTML report of a run or a trade folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from runs.report.page import write_report
from runs.store import RunFolder, exclusive
from runs.trade.report import write_trade_report

__all__ = ["add_arguments", "execute"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``DIR`` argument (a run or a trade folder).

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> parser.parse_args(["out/default"]).run_dir
    'out/default'
    """
    parser.add_argument("run_dir", metavar="DIR",
                        help="run folder written by 'satid run' or 'satid identify' (with "
                             "study.toml and iterations/), or trade folder of 'satid trade' "
                             "(with trade_spec.toml)")


def execute(args: argparse.Namespace) -> int:
    """Write the figures and the report page into ``args.run_dir``; print the page's path.

    A folder holding ``trade_spec.toml`` is a trade folder: its ``trade_report.html`` is
    rebuilt (:func:`runs.trade.report.write_trade_report`); any other folder is read as a run
    folder (:func:`runs.report.page.write_report`).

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
    if (Path(args.run_dir) / "trade_spec.toml").is_file():
        with exclusive(args.run_dir, "trade folder"):
            page = write_trade_report(args.run_dir)
    else:
        folder = RunFolder(args.run_dir)
        folder.study_text()  # a folder that is not a run folder is refused before it is locked
        with exclusive(folder.path):
            page = write_report(folder.path)
    print(f"report written to {page}")
    return 0
