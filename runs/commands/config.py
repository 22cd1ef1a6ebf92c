"""``satid config [STUDY.toml]``: print the fully resolved study, to copy and edit."""

from __future__ import annotations

import argparse
from pathlib import Path

from runs.study import StudyConfig

__all__ = ["add_arguments", "execute"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the arguments of ``satid config``.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> parser.parse_args([]).study, parser.parse_args(["my.toml"]).study
    (None, PosixPath('my.toml'))
    """
    parser.add_argument("study", nargs="?", type=Path, help="study TOML file to resolve")


def execute(args: argparse.Namespace) -> int:
    """Print the resolved study as TOML and return 0.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> execute(parser.parse_args([]))  # doctest: +ELLIPSIS
    [spacecraft]
    control_period = 0.05
    ...
    [run]
    seed = 0
    plant = "spacecraft"
    ...
    0
    """
    study = StudyConfig.from_toml(args.study) if args.study else StudyConfig()
    print(study.to_toml(), end="")
    return 0
