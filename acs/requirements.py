"""What a synthesised attitude controller must meet: the ``[control]`` requirements, validated."""

from __future__ import annotations

import math
from dataclasses import dataclass

from identification import SettingError

__all__ = ["Requirements"]


@dataclass(frozen=True)
class Requirements:
    """Requirements on the loop ``L = z^-1 C P`` designed from an identified model.

    Parameters
    ----------
    gain_margin_db : float
        Smallest gain margin [dB], in (0, 40).
    phase_margin_deg : float
        Smallest phase margin [deg], in (0, 90) (a sampled loop with delay cannot have 90).
    peak_sensitivity_db : float
        Largest ``|S| = |1 / (1 + L)|`` [dB], > 0 (``|S| <= 1`` everywhere is impossible).
    delay_margin_periods : float
        Smallest delay margin [control periods], >= 0.
    flex_attenuation_db : float
        A flexible mode is gain-stabilised when ``|L|`` is at most this over its band [dB], < 0.
    flex_band : float
        Half-width of that band as a fraction of the mode frequency, in (0, 1).
    step_deg : float
        Attitude step [deg] whose response must stay within the wheel's limits, > 0.
    torque_limit : float
        Wheel torque limit [N m], > 0.
    momentum_capacity : float
        Wheel momentum capacity [N m s], > 0.
    min_crossover_hz : float
        Lowest crossover allowed [Hz], >= 0: a study sets the lower edge of the band the model
        was identified in, so that no design rests on the model's extrapolation below it
        (where its delta-method uncertainty is not to be trusted).
    max_overshoot_percent : float
        Largest overshoot of the ``step_deg`` attitude step [% of the step], >= 0; ``inf``
        checks none.  The default, 25 %, is a 12U slew-and-settle figure (a second-order loop
        with 40 % damping overshoots by 25 %).
    max_settling_s : float
        Longest 2 % settling time of that step [s], > 0; ``inf`` (the default) checks none
        (the settling time scales with the crossover the design chooses).

    Both slew requirements are checked on the linear step on the identified model by the
    design search (:func:`acs.synthesize`) and on the validation slew on the truth.

    Examples
    --------
    >>> Requirements().phase_margin_deg
    35.0
    >>> Requirements(phase_margin_deg=90.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    identification.settings.SettingError: phase_margin_deg must be in (0, 90) deg, got 90.0
    """

    gain_margin_db: float = 6.0
    phase_margin_deg: float = 35.0
    peak_sensitivity_db: float = 6.0
    delay_margin_periods: float = 2.0
    flex_attenuation_db: float = -12.0
    flex_band: float = 0.2
    step_deg: float = 1.0
    torque_limit: float = 0.007
    momentum_capacity: float = 0.05
    min_crossover_hz: float = 0.0
    max_overshoot_percent: float = 25.0
    max_settling_s: float = math.inf

    def __post_init__(self) -> None:
        for name, low, high, unit in (
            ("gain_margin_db", 0.0, 40.0, " dB"),
            ("phase_margin_deg", 0.0, 90.0, " deg"),
            ("flex_band", 0.0, 1.0, ""),
        ):
            value = getattr(self, name)
            if not (_finite(value) and low < value < high):
                raise SettingError(name, f"must be in ({low:g}, {high:g}){unit}, got {value!r}")
        for name in ("peak_sensitivity_db", "step_deg", "torque_limit", "momentum_capacity"):
            value = getattr(self, name)
            if not (_finite(value) and value > 0):
                raise SettingError(name, f"must be a finite number > 0, got {value!r}")
        if not (_finite(self.min_crossover_hz) and self.min_crossover_hz >= 0):
            raise SettingError("min_crossover_hz",
                               f"must be a finite number >= 0, got {self.min_crossover_hz!r}")
        if not (_number(self.max_overshoot_percent) and self.max_overshoot_percent >= 0):
            raise SettingError("max_overshoot_percent", "must be a number >= 0 [%] (inf: not "
                               f"checked), got {self.max_overshoot_percent!r}")
        if not (_number(self.max_settling_s) and self.max_settling_s > 0):
            raise SettingError("max_settling_s", "must be a number > 0 [s] (inf: not checked), "
                               f"got {self.max_settling_s!r}")
        if not (_finite(self.delay_margin_periods) and self.delay_margin_periods >= 0):
            raise SettingError("delay_margin_periods",
                               f"must be a finite number >= 0, got {self.delay_margin_periods!r}")
        if not (_finite(self.flex_attenuation_db) and self.flex_attenuation_db < 0):
            raise SettingError("flex_attenuation_db",
                               f"must be a finite number < 0, got {self.flex_attenuation_db!r}")


def _number(value: object) -> bool:
    """A real number, +inf allowed, NaN not."""
    return isinstance(value, int | float) and not isinstance(value, bool) and value == value


def _finite(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
