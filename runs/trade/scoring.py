"""How a finished campaign did against its truth: identifiable modes, errors, false accepts.

The truth modes are a summary's ``truth_modes`` (the linear truth model's, ``truth.json``).
A truth mode is **identifiable** when it lies in the campaign's band and its nearest truth
mode of the other kind (a pole's nearest zero, a zero's nearest pole) is farther away than the
pair's half-power bandwidth ``2 max(zeta_1 f_1, zeta_2 f_2)``: closer, the pole and zero
nearly cancel, the response hardly shows them and no experiment of the campaign's length
places them, so they are not required.

Identified modes are paired one to one with the truth modes of their kind, by the least total
``|log(f_identified / f_truth)|`` (:func:`scipy.optimize.linear_sum_assignment`), pairs more
than :data:`PAIR_RADIUS` apart left unpaired: one identified mode that stands for two merged
truth modes matches only one of them.  A truth mode is **off** when it is identifiable and
unpaired or paired with a frequency error above the tolerance (1 % by default).

Where ``summary.json`` classes its modes, only the ``"physical"`` ones are the model's claims:
they alone are paired with the truth, and a **spurious** mode is an in-band one classed
``"spurious"`` or a lightly damped (``zeta <`` :data:`LIGHT_DAMPING`) ``"physical"`` one
paired with no truth mode (a resonance claimed that the truth does not bear out).  A summary
without mode classes pairs every identified mode, and counts as spurious every in-band lightly
damped identified mode paired with no truth mode, unless it cancels: an identified mode of the
other kind lies within the pair's half-power bandwidth (the rule of the identifiable truth
modes applied to the model; such a pair is ``"cancelling"`` in the mode classes, not
spurious).

A **false accept** is a campaign that ends ACCEPT or reached (its stop took the model for
final) with an off mode or a spurious mode; a **false stop** one that ends reached with an
off mode.

Examples
--------
Two truth poles 10 % apart and one identified pole, at the first (the model merged them):

>>> truth = [{"kind": "pole", "frequency_hz": 1.0, "damping": 0.01},
...          {"kind": "pole", "frequency_hz": 1.1, "damping": 0.01},
...          {"kind": "zero", "frequency_hz": 0.7, "damping": 0.01}]
>>> modes = [{"kind": "pole", "frequency_hz": 1.003, "damping": 0.01},
...          {"kind": "zero", "frequency_hz": 0.7001, "damping": 0.01}]
>>> s = score({"truth_modes": truth, "modes": modes, "band_hz": [0.05, 5.0],
...            "reached_threshold": True, "verdict": {"status": "ACCEPT", "reasons": []}})
>>> s.identifiable, [(m.kind, m.truth_hz) for m in s.off], s.false_accept, s.false_stop
(3, [('pole', 1.1)], True, True)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from runs.trade.execution import verdict_status

__all__ = ["LIGHT_DAMPING", "PAIR_RADIUS", "Miss", "Score", "identifiable", "pair_modes",
           "score"]

PAIR_RADIUS = 0.10
"""Largest relative frequency difference of an identified mode paired with a truth mode."""
LIGHT_DAMPING = 0.1
"""Damping ratio below which an unpaired identified (or physical) mode counts as spurious."""
_FAR = 1.0e6


@dataclass(frozen=True)
class Miss:
    """An identifiable truth mode the model misses: unpaired, or paired too far off.

    Examples
    --------
    >>> Miss("zero", 0.8, None).error_percent is None
    True
    """

    kind: str
    truth_hz: float
    error_percent: float | None


@dataclass(frozen=True)
class Score:
    """One campaign against its truth (see the module text for the definitions).

    Examples
    --------
    >>> s = Score(accept=True, reached=True, identifiable=2, off=(), spurious=())
    >>> s.modes_ok, s.good, s.false_accept, s.false_stop
    (True, True, False, False)
    """

    accept: bool
    reached: bool
    identifiable: int
    off: tuple[Miss, ...]
    spurious: tuple[tuple[str, float, float], ...]
    worst_error_percent: float | None = None

    @property
    def modes_ok(self) -> bool:
        """Every identifiable truth mode within the tolerance."""
        return not self.off

    @property
    def good(self) -> bool:
        """ACCEPT, every identifiable mode within the tolerance and no spurious mode."""
        return self.accept and self.modes_ok and not self.spurious

    @property
    def false_accept(self) -> bool:
        """ACCEPT or reached with an off or a spurious mode."""
        return (self.accept or self.reached) and (bool(self.off) or bool(self.spurious))

    @property
    def false_stop(self) -> bool:
        """Reached with an off mode."""
        return self.reached and bool(self.off)


def identifiable(truth: Sequence[Mapping[str, Any]], band_hz: Sequence[float]) -> list[bool]:
    """Which truth modes are identifiable: in band and clear of their other-kind neighbour.

    Examples
    --------
    A pole 0.5 % from a zero, both 1 % damped (half-power bandwidth 2 %): neither counts.

    >>> identifiable([{"kind": "pole", "frequency_hz": 1.005, "damping": 0.01},
    ...               {"kind": "zero", "frequency_hz": 1.0, "damping": 0.01},
    ...               {"kind": "pole", "frequency_hz": 2.0, "damping": 0.01}], (0.05, 5.0))
    [False, False, True]
    """
    low, high = band_hz
    flags = []
    for mode in truth:
        f = mode["frequency_hz"]
        others = [m for m in truth if m["kind"] != mode["kind"]]
        clear = True
        if others:
            near = min(others, key=lambda m: abs(m["frequency_hz"] - f))
            width = 2.0 * max(mode["damping"] * f, near["damping"] * near["frequency_hz"])
            clear = abs(near["frequency_hz"] - f) > width
        flags.append(bool(low <= f <= high and clear))
    return flags


def pair_modes(identified: Sequence[Mapping[str, Any]], truth: Sequence[Mapping[str, Any]]
               ) -> dict[int, int]:
    """One-to-one pairs ``{truth index: identified index}`` of the same kind, nearest in log
    frequency overall, none farther apart than :data:`PAIR_RADIUS`.

    Examples
    --------
    >>> pair_modes([{"kind": "pole", "frequency_hz": 1.05}],
    ...            [{"kind": "pole", "frequency_hz": 1.0}, {"kind": "pole", "frequency_hz": 1.04}])
    {1: 0}

    A truth mode far from every identified one does not take the one another truth mode is at:

    >>> found = [{"kind": "pole", "frequency_hz": 1.161}, {"kind": "pole", "frequency_hz": 4.4}]
    >>> pair_modes(found, [{"kind": "pole", "frequency_hz": 0.674},
    ...                    {"kind": "pole", "frequency_hz": 1.1613}])
    {1: 0}
    """
    pairs: dict[int, int] = {}
    for kind in sorted({m["kind"] for m in truth}):
        rows = [i for i, m in enumerate(truth) if m["kind"] == kind]
        columns = [j for j, m in enumerate(identified) if m["kind"] == kind]
        if not columns:
            continue
        cost = np.abs(np.log([[identified[j]["frequency_hz"] / truth[i]["frequency_hz"]
                               for j in columns] for i in rows]))
        allowed = cost <= math.log1p(PAIR_RADIUS)
        # a pair out of reach costs more than any set of pairs in reach
        chosen = linear_sum_assignment(np.where(allowed, cost, _FAR))
        for r, c in zip(*chosen, strict=True):
            if allowed[r, c]:
                pairs[rows[r]] = columns[c]
    return pairs


def score(summary: Mapping[str, Any], tolerance: float = 0.01) -> Score:
    """Score a campaign's ``summary.json`` against its truth modes.

    Parameters
    ----------
    summary : mapping
        ``truth_modes``, ``modes`` (with ``class`` where the mode classes are recorded),
        ``band_hz``, ``reached_threshold``, ``stop_reason`` and the verdict (``verdict`` or
        what the console derives it from).
    tolerance : float
        Largest relative frequency error of an identifiable mode.

    Examples
    --------
    >>> truth = [{"kind": "pole", "frequency_hz": 1.0, "damping": 0.01}]
    >>> found = [{"kind": "pole", "frequency_hz": 1.002, "damping": 0.01},
    ...          {"kind": "pole", "frequency_hz": 3.0, "damping": 0.02}]
    >>> s = score({"truth_modes": truth, "modes": found, "band_hz": [0.05, 5.0],
    ...            "reached_threshold": False, "verdict": {"status": "CHECK"}})
    >>> s.modes_ok, s.spurious, s.false_accept
    (True, (('pole', 3.0, 0.02),), False)
    """
    truth, found = summary["truth_modes"], summary["modes"]
    band = summary["band_hz"]
    classed = any("class" in m for m in found)
    claimed = [j for j, m in enumerate(found) if not classed or m["class"] == "physical"]
    pairs = {i: claimed[j] for i, j in pair_modes([found[j] for j in claimed], truth).items()}
    off, errors = [], []
    for i, flag in enumerate(identifiable(truth, band)):
        if not flag:
            continue
        mode = truth[i]
        error = (None if i not in pairs else
                 100.0 * (found[pairs[i]]["frequency_hz"] / mode["frequency_hz"] - 1.0))
        errors.append(math.inf if error is None else abs(error))
        if error is None or abs(error) > 100.0 * tolerance:
            off.append(Miss(mode["kind"], mode["frequency_hz"], error))
    paired = set(pairs.values())
    clear = identifiable(found, (0.0, math.inf))
    spurious = tuple(
        (m["kind"], m["frequency_hz"], m["damping"]) for j, m in enumerate(found)
        if band[0] <= m["frequency_hz"] <= band[1] and j not in paired
        and (m["class"] == "spurious" if classed and m["class"] != "physical"
             else m["damping"] < LIGHT_DAMPING and (classed or clear[j])))
    reached = bool(summary.get("reached_threshold")) or summary.get("stop_reason") == "certified"
    return Score(verdict_status(summary) == "ACCEPT", reached, len(errors), tuple(off), spurious,
                 max(errors) if errors else None)
