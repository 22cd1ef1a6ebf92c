"""Gyro configuration: the G364-class presets, the device timing tables and their validation.

A :class:`GyroConfig` names a ``preset`` and may override any preset-governed field (``arw``,
``bias_instability``, ``rate_random_walk``, ``rate_lsb``, ``rate_range``, ``quantize``); the
string ``"preset"`` means "the preset's value" and :meth:`GyroConfig.resolved` fills it in, so
a study that gives only ``preset`` and ``arw`` reads back as exactly that.  Output rates are
the device's (2000 Sps divided by 1 ... 128); ``filter = "paired"`` uses the moving average the
device pairs with the output rate (the smallest power-of-two tap count not below the decimation
factor, capped at 128).

Notes
-----
The presets' values and the filters: docs/gyro.md#model.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from tomlconfig import ConfigError, TomlConfig, check_fields, setting
from tomlconfig.echo import echo

__all__ = [
    "INTERNAL_RATE",
    "KAISER_CUTOFFS",
    "KAISER_TAPS",
    "MOVING_AVERAGE_TAPS",
    "OUTPUT_RATES",
    "PRESETS",
    "GyroConfig",
    "paired_taps",
]

INTERNAL_RATE = 2000.0
"""Internal sampling rate of the sensor [Hz]."""

OUTPUT_RATES = (2000.0, 1000.0, 500.0, 400.0, 250.0, 200.0, 125.0, 100.0, 80.0, 62.5, 50.0,
                40.0, 31.25, 25.0, 20.0, 15.625)
"""Output data rates the device offers [Sps]."""

MOVING_AVERAGE_TAPS = (0, 2, 4, 8, 16, 32, 64, 128)
KAISER_TAPS = (32, 64, 128)
KAISER_CUTOFFS = (25.0, 50.0, 100.0, 200.0, 400.0)

PRESET = "preset"
"""Value of a preset-governed field that means "take the preset's value"."""

PRESETS: dict[str, dict[str, Any]] = {
    "G364PDC0": {"rate_lsb": 0.0075, "rate_range": 450.0, "arw": 0.09,
                 "bias_instability": 2.2, "rate_random_walk": 0.0, "quantize": True},
    "G364PDCA": {"rate_lsb": 0.00375, "rate_range": 32768 * 0.00375, "arw": 0.09,
                 "bias_instability": 2.2, "rate_random_walk": 0.0, "quantize": True},
    "ideal": {"rate_lsb": 0.0075, "rate_range": math.inf, "arw": 0.0,
              "bias_instability": 0.0, "rate_random_walk": 0.0, "quantize": False},
}
"""Values each preset gives its preset-governed fields (datasheet units)."""

# Limits of the preset-governed fields: (lower-bound kind, bound, allow inf, unit text).
_GOVERNED = {
    "arw": ("ge", 0.0, False),
    "bias_instability": ("ge", 0.0, False),
    "rate_random_walk": ("ge", 0.0, False),
    "rate_lsb": ("gt", 0.0, False),
    "rate_range": ("gt", 0.0, True),
}


def paired_taps(output_rate: float) -> int:
    """Moving-average tap count the device pairs with an output rate.

    Parameters
    ----------
    output_rate : float
        One of :data:`OUTPUT_RATES` [Sps].

    Returns
    -------
    int
        Smallest power of two not below ``2000 / output_rate``, capped at 128; 0 (no filter)
        at 2000 Sps.

    Examples
    --------
    >>> paired_taps(20.0), paired_taps(100.0), paired_taps(2000.0)
    (128, 32, 0)
    """
    decimation = round(INTERNAL_RATE / output_rate)
    if decimation == 1:
        return 0
    return min(128, 1 << (decimation - 1).bit_length())


@dataclass(frozen=True)
class GyroConfig(TomlConfig):
    """Settings of one EPSON G364-class delta-angle gyro (three axes).

    Preset-governed fields accept a value or ``"preset"`` (see the module text); every other
    field has a plain default.  No arguments give the G364PDC0 at 20 Sps.

    Examples
    --------
    >>> config = GyroConfig(preset="G364PDCA", arw=0.1)
    >>> full = config.resolved()
    >>> full.arw, full.rate_lsb, full.bias_instability
    (0.1, 0.00375, 2.2)
    >>> GyroConfig(arw=-1.0)
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: arw must be >= 0 or "preset", got -1.0
    """

    preset: str = setting("G364PDC0", choices=tuple(PRESETS), doc="device preset")
    arw: float | str = setting(PRESET, doc="angle random walk [deg/sqrt(h)]")
    bias_instability: float | str = setting(PRESET, doc="bias instability B [deg/h]")
    rate_random_walk: float | str = setting(PRESET, doc="rate random walk [deg/h/sqrt(h)]")
    rate_lsb: float | str = setting(PRESET, doc="LSB of the 16-bit rate word [deg/s]")
    rate_range: float | str = setting(PRESET, doc="saturation of the sensed rate [deg/s]")
    quantize: bool | str = setting(PRESET, doc="round delta angles to the delta-angle LSB")
    bias: tuple[float, ...] = setting((0.0, 0.0, 0.0), length=3,
                                      doc="constant turn-on bias per axis [deg/s]")
    scale_factor_error: tuple[float, ...] = setting((0.0, 0.0, 0.0), length=3,
                                                    doc="scale-factor error per axis [ppm]")
    misalignment: tuple[float, ...] = setting(
        (0.0,) * 6, length=6,
        doc="cross-axis coupling xy, xz, yx, yz, zx, zy [rad]: axis a senses m_ab * rate_b")
    output_rate: float = setting(20.0, choices=OUTPUT_RATES, doc="output data rate [Sps]")
    filter: str = setting("paired", choices=("paired", "moving_average", "kaiser"),
                          doc="internal filter before decimation")
    filter_taps: int = setting(128, doc="taps of the moving_average or kaiser filter")
    kaiser_cutoff: float = setting(100.0, choices=KAISER_CUTOFFS,
                                   doc="cutoff of the kaiser filter [Hz]")
    flicker_tau_min: float = setting(10.0, gt=0, doc="start of the flat bias plateau [s]")
    flicker_tau_max: float = setting(1.0e4, gt=0, doc="end of the flat bias plateau [s]")

    def __post_init__(self) -> None:
        for name in (*_GOVERNED, "quantize"):
            object.__setattr__(self, name, _checked_governed(name, getattr(self, name)))
        check_fields(self)
        self._check_filter()
        self._check_word()
        if not self.flicker_tau_max >= 10 * self.flicker_tau_min:
            raise ConfigError("flicker_tau_max", f"must be >= 10 * flicker_tau_min "
                              f"({10 * self.flicker_tau_min:g}), got {self.flicker_tau_max!r}")

    def _check_word(self) -> None:
        """The quantized delta-angle word (2**26 LSB) must hold a full-range output sample."""
        preset = PRESETS[self.preset]
        lsb, rate_range, quantize = (preset[name] if getattr(self, name) == PRESET
                                     else getattr(self, name)
                                     for name in ("rate_lsb", "rate_range", "quantize"))
        if not quantize or not math.isfinite(rate_range):
            return
        word = 2.0**26 * lsb / INTERNAL_RATE  # [deg] per output sample
        reach = rate_range / self.output_rate
        if reach >= word:
            need = reach / 2.0**26 * INTERNAL_RATE
            raise ConfigError("rate_lsb", f"= {lsb:g} deg/s makes the delta-angle "
                              f"word (2**26 LSB of rate_lsb / {INTERNAL_RATE:g}) hold only "
                              f"{word:.3g} deg per output sample, less than rate_range "
                              f"{rate_range:g} deg/s turns in one ({reach:.3g} deg): it "
                              f"must be > {need:.3g} deg/s")

    def _check_filter(self) -> None:
        allowed = {"moving_average": MOVING_AVERAGE_TAPS, "kaiser": KAISER_TAPS}.get(self.filter)
        if allowed is not None and self.filter_taps not in allowed:
            listed = ", ".join(str(t) for t in allowed)
            raise ConfigError("filter_taps", f"must be one of {listed} for filter "
                              f"{self.filter!r}, got {self.filter_taps!r}")

    def resolved(self) -> GyroConfig:
        """Return the same config with every ``"preset"`` field replaced by the preset's value.

        Examples
        --------
        >>> GyroConfig(preset="ideal").resolved().quantize
        False
        """
        values = {name: PRESETS[self.preset][name] for name in PRESETS[self.preset]
                  if getattr(self, name) == PRESET}
        return dataclasses.replace(self, **values)

    @property
    def decimation(self) -> int:
        """Internal samples per output sample (2000 Sps / output rate).

        Examples
        --------
        >>> GyroConfig().decimation
        100
        """
        return round(INTERNAL_RATE / self.output_rate)

    @property
    def taps(self) -> int:
        """Tap count of the internal filter in use (the paired one for ``"paired"``).

        Examples
        --------
        >>> GyroConfig().taps, GyroConfig(filter="kaiser", filter_taps=64).taps
        (128, 64)
        """
        return paired_taps(self.output_rate) if self.filter == "paired" else self.filter_taps


def _from_preset(cls: type[GyroConfig], name: str, **overrides: Any) -> GyroConfig:
    """Return the config of a named preset with optional field overrides.

    Parameters
    ----------
    name : str
        One of ``G364PDC0``, ``G364PDCA``, ``ideal``.
    **overrides
        Any other :class:`GyroConfig` fields.

    Examples
    --------
    >>> GyroConfig.preset("ideal", quantize=True).resolved().quantize
    True
    """
    return cls(preset=name, **overrides)


# ``preset`` is both a field (read on instances, where the instance value wins) and, as the
# issue asks, a constructor on the class: set after the dataclass is built so that the field
# keeps its string default.
GyroConfig.preset = classmethod(_from_preset)  # type: ignore[assignment,method-assign]


def _checked_governed(name: str, value: Any) -> Any:
    if value == PRESET and isinstance(value, str):
        return value
    if name == "quantize":
        if not isinstance(value, bool):
            raise ConfigError(name, f'must be true, false or "preset", got {echo(value)}')
        return value
    kind, bound, allow_inf = _GOVERNED[name]
    symbol = ">=" if kind == "ge" else ">"
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(name, f'must be a number {symbol} {bound:g} or "preset", got '
                                f'{echo(value)}')
    try:
        number = float(value)
    except OverflowError:  # an integer beyond any float
        number = math.inf
    finite_ok = math.isfinite(number) or (allow_inf and number == math.inf)
    if not finite_ok or (number < bound if kind == "ge" else number <= bound):
        raise ConfigError(name, f'must be {symbol} {bound:g} or "preset", got {echo(value)}')
    return number
