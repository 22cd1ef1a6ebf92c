"""What every report figure shares: the colours, signal names and units, and axis helpers.

Colours: the model is blue, the truth black, the ETFE orange, the threshold red, the band of
interest a light green shade, and iteration ``k`` (and experiment ``k``, which iteration ``k``
added) has the ``k``-th colour of a viridis map.  Frequencies are in Hz on log axes, labelled
in plain numbers (:func:`frequency_ticks`).  The names and units of the input and output come
from a :class:`Signals` (a run folder's ``summary.json`` ``signals``); the default claims no
unit, so labels then say "input units" and "output units" where a unit is needed.  Time series
and RMS values are shown with an SI prefix chosen from the data (:func:`scaled_unit`).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, Literal

import numpy as np
from matplotlib import colormaps, rcParams
from matplotlib.ticker import FuncFormatter, NullFormatter

__all__ = ["BAND", "BAND_ALPHA", "COHERENCE_MIN", "CONFIDENCE_Z", "ETFE", "GENERIC_SIGNALS",
           "LOW_COHERENCE", "MODEL", "THRESHOLD", "TRUTH", "Signals", "bode_grid", "db",
           "floats", "frequency_ticks", "iteration_colours", "scaled_unit", "shade_band"]


CONFIDENCE_Z = 1.959963984540054  # two-sided 95 % quantile of the standard normal


COHERENCE_MIN = 0.5  # ETFE points below this coherence are drawn grey and small


MODEL = "#1f5fa8"


TRUTH = "#111111"


ETFE = "#e07b00"


LOW_COHERENCE = "#b0b0b0"


THRESHOLD = "#c62828"


BAND = "#2e7d32"


BAND_ALPHA = 0.10


_SI_PREFIXES = {-12: "p", -9: "n", -6: "µ", -3: "m", 0: "", 3: "k", 6: "M", 9: "G"}


_PREFIXABLE = re.compile(r"(?:N|m|s|rad|V|A|W|J|Pa|Hz|T|K)(?=$|[ /^*])")  # bare SI symbol


_Which = Literal["input", "output"]


@dataclass(frozen=True)
class Signals:
    """Names and units of the identified system's input and output, for every label.

    An empty unit means "not recorded": names and directions then carry no unit, and compound
    units (responses, spectra) say ``input units`` / ``output units``.  The default is that
    generic pair, which claims no unit.

    Examples
    --------
    >>> s = Signals("wheel speed command", "rad/s", "gyro integrated angle", "rad")
    >>> s.direction, s.response_unit
    ('wheel speed command [rad/s] to gyro integrated angle [rad]', 'rad/(rad/s)')
    >>> Signals().direction, Signals().response_unit, Signals().squared("input")
    ('input to output', 'output units/(input units)', '(input units)$^2$')
    """

    input_name: str = "input"
    input_unit: str = ""
    output_name: str = "output"
    output_unit: str = ""

    def unit(self, which: _Which) -> str:
        """The unit of the input or output, or ``"input units"`` / ``"output units"``."""
        return getattr(self, f"{which}_unit") or f"{which} units"

    def described(self, which: _Which) -> str:
        """``name [unit]``, or the bare name when the unit is not recorded."""
        name, unit = getattr(self, f"{which}_name"), getattr(self, f"{which}_unit")
        return f"{name} [{unit}]" if unit else name

    @property
    def direction(self) -> str:
        """``input [unit] to output [unit]``."""
        return f"{self.described('input')} to {self.described('output')}"

    @property
    def response_unit(self) -> str:
        """Unit of a frequency response, output per input: ``rad/(N m)``."""
        return f"{self.unit('output')}/{_grouped(self.unit('input'))}"

    def squared(self, which: _Which) -> str:
        """Squared unit in matplotlib mathtext, for power spectral densities: ``(N m)$^2$``."""
        return f"{_grouped(self.unit(which))}$^2$"

    def mathtext_safe(self) -> Signals:
        """A copy whose ``$`` are escaped, so matplotlib draws them instead of parsing math."""
        return replace(self, **{f.name: getattr(self, f.name).replace("$", r"\$")
                                for f in fields(self)})


GENERIC_SIGNALS = Signals()
"""The fallback when a run folder records no signals: "input" and "output", no unit."""


def _grouped(unit: str) -> str:
    """Parenthesise a compound unit (``N m``, ``rad/s``) where it is divided or squared."""
    return f"({unit})" if any(c in unit for c in " /*^") else unit


def scaled_unit(peak: float, unit: str) -> tuple[float, str]:
    """Factor and SI-prefixed unit that show values up to ``peak`` between 1 and 1000.

    Only a unit starting with a bare SI symbol (N, m, s, rad, V, A, W, J, Pa, Hz, T, K) gets a
    prefix (on that symbol); any other unit, and a zero or non-finite peak, keep factor 1.

    Examples
    --------
    >>> scaled_unit(6.9e-3, "N m"), scaled_unit(14.0, "rad/s"), scaled_unit(4.2e-6, "rad")
    ((1000.0, 'mN m'), (1.0, 'rad/s'), (1000000.0, 'µrad'))
    >>> scaled_unit(0.02, "counts"), scaled_unit(0.0, "V")
    ((1.0, 'counts'), (1.0, 'V'))
    """
    if not (np.isfinite(peak) and peak > 0.0) or not _PREFIXABLE.match(unit):
        return 1.0, unit
    exponent = int(np.clip(3 * np.floor(np.log10(peak) / 3), -12, 9))
    return 10.0 ** -exponent, _SI_PREFIXES[exponent] + unit


def frequency_ticks(ax: Any) -> None:
    """Plain-number frequency ticks (0.1, 1, 10); also 2 and 5 when under three decades show."""
    low, high = ax.get_xlim()
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
    if np.log10(high / low) < 3.0:
        ax.xaxis.set_minor_formatter(FuncFormatter(_two_and_five))
        lift = rcParams["xtick.major.size"] - rcParams["xtick.minor.size"]
        ax.tick_params(axis="x", which="minor", pad=rcParams["xtick.major.pad"] + lift)
    else:
        ax.xaxis.set_minor_formatter(NullFormatter())


def _two_and_five(x: float, _: int) -> str:
    mantissa = x / 10.0 ** np.floor(np.log10(x) + 1e-9)
    return f"{x:g}" if np.isclose(mantissa, 2.0) or np.isclose(mantissa, 5.0) else ""


def iteration_colours(count: int) -> list[tuple[float, float, float, float]]:
    """Return the colours of iterations 1..count (viridis, dark to light, last one yellow-green).

    Examples
    --------
    >>> len(iteration_colours(3)), iteration_colours(1) == iteration_colours(1)
    (3, True)
    """
    cmap = colormaps["viridis"]
    if count == 1:
        return [cmap(0.0)]
    return [cmap(0.9 * k / (count - 1)) for k in range(count)]


def shade_band(ax: Any, band_hz: Sequence[float], label: bool = True) -> None:
    low, high = band_hz
    ax.axvspan(low, high, color=BAND, alpha=BAND_ALPHA, lw=0,
               label=f"band of interest {low:.3g}-{high:.3g} Hz" if label else None)


def bode_grid(band_hz: Sequence[float], dt: float) -> np.ndarray:
    return np.geomspace(band_hz[0] / 10.0, 0.999 * 0.5 / dt, 800)


def db(x: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(x)


def floats(values: Sequence[float | None]) -> np.ndarray:
    """JSON lists hold ``null`` where a value was not finite; read those as NaN."""
    return np.array([np.nan if v is None else v for v in values], dtype=float)
