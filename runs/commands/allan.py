"""``satid allan``: simulate a static gyro record, fit its noise coefficients, plot its ADEV.

The record is simulated directly at the output rate (:func:`gyro.simulate_static`, the same
model as :meth:`gyro.Gyro.measure` for a body at rest); ``--full`` runs the 2 kHz path instead.
The coefficients of the x axis (and the y and z values) are printed next to the preset's.

Examples
--------
>>> import argparse, tempfile
>>> from pathlib import Path
>>> parser = argparse.ArgumentParser()
>>> add_arguments(parser)
>>> with tempfile.TemporaryDirectory() as folder:
...     args = parser.parse_args(["--hours", "0.05", "--out", str(Path(folder) / "a.png")])
...     execute(args)  # doctest: +ELLIPSIS
coefficient ...
arw ...
0
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from tomlconfig import ConfigError

if TYPE_CHECKING:
    from gyro import GyroConfig, NoiseCoefficients

__all__ = ["add_arguments", "execute", "preset_values"]

_NAMES = ("arw", "bias_instability", "rate_random_walk", "quantization")
_ARRAYS_PER_SAMPLE = 16  # rate, angle, noise terms and Allan clusters held at once


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the ``allan`` options on ``parser``.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> args = parser.parse_args(["--hours", "0.5"])
    >>> args.preset, args.hours, args.rate, args.full
    ('G364PDC0', 0.5, 100.0, False)
    """
    parser.add_argument("--preset", default="G364PDC0",
                        help="device preset (default G364PDC0; an unknown name is refused with "
                             "the list of presets)")
    parser.add_argument("--hours", type=float, default=2.0, help="record length [h]")
    parser.add_argument("--rate", type=float, default=100.0,
                        help="output data rate [Sps], one the device offers")
    parser.add_argument("--seed", type=int, default=0, help="noise seed")
    parser.add_argument("--out", default="allan.png", metavar="PNG", help="figure to write")
    parser.add_argument("--full", action="store_true",
                        help="simulate at the 2 kHz internal rate (slower, same model)")


def preset_values(config: GyroConfig) -> dict[str, float]:
    """The noise coefficients a config specifies, in the units of :class:`NoiseCoefficients`.

    Quantization is the angle quantization noise of rounding to the delta-angle LSB,
    ``LSB / sqrt(12)`` [deg] (0 without quantization).

    Examples
    --------
    >>> from gyro import GyroConfig
    >>> preset_values(GyroConfig())["bias_instability"]
    2.2
    """
    from gyro.config import INTERNAL_RATE

    full = config.resolved()
    lsb = full.rate_lsb / INTERNAL_RATE
    return {"arw": full.arw, "bias_instability": full.bias_instability,
            "rate_random_walk": full.rate_random_walk,
            "quantization": lsb / math.sqrt(12.0) if full.quantize else 0.0}


def execute(args: argparse.Namespace) -> int:
    """Simulate, fit, print and plot; return 0.

    Raises
    ------
    ValueError
        For an unknown preset, an output rate the device does not offer (both as a
        ``ConfigError`` naming the field), or a record too short for the analysis.

    Examples
    --------
    A record of a few minutes runs in well under a second (see the module example); a
    record length that is no length is refused before anything is simulated:

    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> execute(parser.parse_args(["--hours", "0"]))
    Traceback (most recent call last):
    ...
    ValueError: --hours must be a positive number, got 0.0
    >>> execute(parser.parse_args(["--hours", "1e9"]))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: --hours = 1e+09 asks for 3.6e+14 samples at 100 Sps, which would need ...
    """
    import numpy as np

    from gyro import Gyro, GyroConfig, allan_deviation, noise_coefficients, simulate_static
    from gyro.plot import plot_allan
    from identification.sizes import sample_count, size_problem

    if not (math.isfinite(args.hours) and args.hours > 0):
        raise ValueError(f"--hours must be a positive number, got {args.hours!r}")
    if args.seed < 0:
        raise ValueError(f"--seed must be a whole number >= 0, got {args.seed}")
    try:
        config = GyroConfig(preset=args.preset, output_rate=args.rate)
    except ConfigError as err:  # named by the flag the user typed, not the config field
        flag = {"output_rate": "--rate", "preset": "--preset"}.get(err.field, err.field)
        raise ConfigError(flag, err.problem) from None
    rng = np.random.default_rng(args.seed)
    duration = args.hours * 3600.0
    # three axes of rate, angle and Allan working arrays, 8 bytes each, per output sample
    problem = size_problem(args.hours, sample_count(duration, 1.0 / config.output_rate),
                           3 * 8 * _ARRAYS_PER_SAMPLE, f"samples at {config.output_rate:g} Sps")
    if problem:
        raise ValueError(f"--hours {problem}")
    if args.full:
        steps = math.floor(duration * config.output_rate) + 1
        record = Gyro(config, rng).measure(np.zeros((steps, 3)), 1.0 / config.output_rate)
    else:
        record = simulate_static(config, duration, rng)
    if len(record.t) < 2 * config.output_rate + 1:
        raise ValueError("--hours is too short: the analysis needs the Allan deviation at 1 s")
    taus, adev = allan_deviation(record.rate(), record.dt)
    fits = [noise_coefficients(taus, adev[:, axis], duration) for axis in range(3)]
    print(_table(preset_values(config), fits))
    path = plot_allan(Path(args.out), taus, adev, fits[0], duration,
                      title=f"{args.preset} at {config.output_rate:g} Sps, "
                            f"{args.hours:g} h static, seed {args.seed}",
                      datasheet=preset_values(config))
    print(f"wrote {path}")
    return 0


def _table(expected: dict[str, float], fits: list[NoiseCoefficients]) -> str:
    """The coefficients of the three axes; a term the data do not resolve is ``< bound``."""
    header = (f"{'coefficient':<17} {'unit':<14} {'preset':>10} {'x':>11} "
              f"{'x 68% interval':>23} {'y':>11} {'z':>11}")
    rows = [header]
    for name in _NAMES:
        first = getattr(fits[0], name)
        values = [getattr(fit, name) for fit in fits]
        cells = [f"< {v.value:.4g}" if v.upper_bound else f"{v.value:.4g}" for v in values]
        interval = ("not resolved" if first.upper_bound
                    else f"[{first.low:.4g}, {first.high:.4g}]")
        rows.append(f"{name:<17} {first.unit:<14} {expected[name]:>10.4g} {cells[0]:>11} "
                    f"{interval:>23} {cells[1]:>11} {cells[2]:>11}")
    rows.append("(< X: not resolved by the data, hidden by the other terms; they only bound it "
                "below X)")
    return "\n".join(rows)
