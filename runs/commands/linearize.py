"""``satid linearize``: flexible modes of the Exudyn-linearized and analytic roll models.

Prints one row per flexible pole and zero (kind, frequency [Hz], damping) for both models and
their relative differences; optionally writes the frequency response of the Exudyn-linearized
model (f_hz, magnitude, phase_deg, re, im) to a CSV file.

Examples
--------
>>> from runs.cli import main
>>> main(["linearize"])  # doctest: +ELLIPSIS, +NORMALIZE_WHITESPACE
kind  exudyn_hz  exudyn_damping  analytic_hz  analytic_damping  rel_diff_hz  rel_diff_damping
pole  1.437602   0.017970        1.437602     0.017970          ...
zero  0.800000   0.010000        0.800000     0.010000          ...
0
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

from runs.study import StudyConfig
from spacecraft.config import SpacecraftConfig
from spacecraft.linear import Mode, analytic_model, frequency_response, linear_model, modes
from spacecraft.testbed import TestbedConfig, testbed_linear_model

__all__ = ["add_arguments", "execute", "read_spacecraft_config"]

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the ``linearize`` options on ``parser``.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> parser.parse_args(["study.toml", "--points", "50"]).points
    50
    """
    parser.add_argument("config", nargs="?", metavar="CONFIG",
                        help="study TOML (its [spacecraft] table is read) or a bare spacecraft "
                             "table; default: the built-in 12U spacecraft")
    parser.add_argument("--plant", choices=("spacecraft", "testbed"), default="spacecraft",
                        help="which plant: the 12U spacecraft (default) or the laboratory "
                             "testbed (CONFIG is then a study file whose [testbed] is read)")
    parser.add_argument("--csv", metavar="PATH", help="write the frequency response to PATH")
    parser.add_argument("--fmin", type=float, default=0.01, help="lowest frequency [Hz]")
    parser.add_argument("--fmax", type=float, default=10.0, help="highest frequency [Hz]")
    parser.add_argument("--points", type=int, default=400,
                        help="number of log-spaced frequencies")


def read_spacecraft_config(path: str | Path | None) -> SpacecraftConfig:
    """The built-in default for no path, else :meth:`SpacecraftConfig.from_toml` of the file.

    Examples
    --------
    >>> read_spacecraft_config(None) == SpacecraftConfig()
    True
    """
    return SpacecraftConfig() if path is None else SpacecraftConfig.from_toml(path)


def _frequencies(fmin: float, fmax: float, points: int) -> np.ndarray:
    if not (math.isfinite(fmin) and fmin > 0):
        raise ValueError(f"--fmin must be a finite frequency > 0 Hz, got {fmin}")
    if not (math.isfinite(fmax) and fmax > fmin):
        raise ValueError(f"--fmax must be finite and > --fmin ({fmin} Hz), got {fmax}")
    if points < 2:
        raise ValueError(f"--points must be >= 2, got {points}")
    return np.logspace(math.log10(fmin), math.log10(fmax), points)


def _relative(a: float, b: float) -> float:
    return abs(a - b) / abs(b) if b else abs(a - b)


def _table(exudyn: list[Mode], analytic: list[Mode]) -> list[str]:
    header = ("kind", "exudyn_hz", "exudyn_damping", "analytic_hz", "analytic_damping",
              "rel_diff_hz", "rel_diff_damping")
    rows = [header]
    count = max(len(exudyn), len(analytic))
    for index in range(count):
        left = exudyn[index] if index < len(exudyn) else None
        right = analytic[index] if index < len(analytic) else None
        kind = (left or right).kind
        cells = [kind]
        for mode in (left, right):
            cells += ["-", "-"] if mode is None else [f"{mode.frequency_hz:.6f}",
                                                      f"{mode.damping:.6f}"]
        if left is not None and right is not None and left.kind == right.kind:
            cells += [f"{_relative(left.frequency_hz, right.frequency_hz):.2e}",
                      f"{_relative(left.damping, right.damping):.2e}"]
        else:
            cells += ["-", "-"]
        rows.append(tuple(cells))
    widths = [max(len(row[i]) for row in rows) for i in range(len(header))]
    return ["  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True)).rstrip()
            for row in rows]


def _write_csv(path: str, f_hz: np.ndarray, response: np.ndarray) -> None:
    if not Path(path).parent.is_dir():
        raise ValueError(f"--csv {path}: the folder {Path(path).parent} does not exist")
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["f_hz", "magnitude", "phase_deg", "re", "im"])
        for f, g in zip(f_hz, response, strict=True):
            writer.writerow([repr(float(f)), repr(float(abs(g))),
                             repr(float(np.degrees(np.angle(g)))), repr(float(g.real)),
                             repr(float(g.imag))])


def execute(args: argparse.Namespace) -> int:
    """Run ``satid linearize``; returns the exit code (0).

    Examples
    --------
    >>> args = argparse.Namespace(config=None, csv=None, fmin=0.01, fmax=10.0, points=400)
    >>> execute(args)  # doctest: +ELLIPSIS
    kind  exudyn_hz ...
    0
    """
    f_hz = _frequencies(args.fmin, args.fmax, args.points) if args.csv else None
    if getattr(args, "plant", "spacecraft") == "testbed":
        testbed = StudyConfig.from_toml(args.config).testbed if args.config else TestbedConfig()
        exudyn = testbed_linear_model(testbed)
        analytic = []
        print("note: testbed, wheel torque to block rate (the closed-form roll-sway model is "
              "derived in tests/test_testbed.py)")
    else:
        config = read_spacecraft_config(args.config)
        exudyn = linear_model(config)
        try:
            analytic = modes(analytic_model(config))
        except ValueError as err:
            analytic = []
            print(f"note: no analytic model for this configuration ({err})")
    for line in _table(modes(exudyn), analytic):
        print(line)
    if args.csv:
        _write_csv(args.csv, f_hz, frequency_response(exudyn, f_hz))
    return 0
