"""Checks of numeric arguments that name the argument in a one-line ``ValueError``.

The excitation signals, the band weighting and the stepped dwell take the same kinds of
argument (a finite number, a positive one, a band ``(f_lo, f_hi)``, an array of frequencies);
these checks give them the same messages.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["finite", "frequency_array", "number_pair", "positive"]


def finite(name: str, value: Any) -> float:
    """``value`` as a float, refused unless it is a finite number.

    Examples
    --------
    >>> finite("margin", "0.5")
    0.5
    >>> finite("margin", float("nan"))
    Traceback (most recent call last):
    ...
    ValueError: margin must be finite, got nan
    """
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return number


def positive(name: str, value: Any) -> float:
    """``value`` as a float, refused unless it is a finite number > 0.

    Examples
    --------
    >>> positive("dt", 0.05)
    0.05
    >>> positive("dt", 0)
    Traceback (most recent call last):
    ...
    ValueError: dt must be > 0, got 0
    """
    number = finite(name, value)
    if number <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return number


def number_pair(name: str, value: Any) -> tuple[float, float]:
    """``value`` as a pair of finite floats, e.g. a band ``(f_lo, f_hi)`` (order not checked).

    Examples
    --------
    >>> number_pair("band_hz", [0.1, 2])
    (0.1, 2.0)
    >>> number_pair("band_hz", 3.0)
    Traceback (most recent call last):
    ...
    ValueError: band_hz must be a pair (f_lo, f_hi) of numbers, got 3.0
    """
    try:
        first, second = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (f_lo, f_hi) of numbers, got {value!r}") from None
    if not (math.isfinite(first) and math.isfinite(second)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return first, second


def frequency_array(f_hz: Any) -> np.ndarray:
    """``f_hz`` as a float array, refused unless non-empty, finite and > 0 [Hz].

    Examples
    --------
    >>> frequency_array(0.5).tolist(), frequency_array([1, 2]).tolist()
    (0.5, [1.0, 2.0])
    >>> frequency_array([1.0, 0.0])
    Traceback (most recent call last):
    ...
    ValueError: f_hz must hold finite frequencies > 0 Hz
    """
    f = np.asarray(f_hz, dtype=float)
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ValueError("f_hz must hold finite frequencies > 0 Hz")
    return f
