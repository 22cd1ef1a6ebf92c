"""The structure the campaign chooses at each iteration: a local search among validated fits.

Every candidate has all its orders equal, ``n`` (``na = nb = nc = n`` for ARMAX, ``nb = nc =
nd = nf = n`` for BJ, ``nb = nf = n`` for OE), with the campaign's delay and noise
integrator.  A candidate is *validated* when it is stable, its search converged, and it
passes the gate's checks on the data it was fitted to (whiteness, advisory for an open-loop
OE or BJ fit, independence and the ETFE check of :mod:`identification.validity`; the
fresh-data check needs the next experiment and is made by the campaign for the chosen model
only).  Among validated candidates the smallest BIC wins (parsimony).

The search starts from the previous iteration's order ``n`` and tries ``n - 2, n, n + 2``
(``n + 4`` as well when the previous model failed the gate), for every allowed structure:

- **grow**: if no candidate is validated, orders ``+2`` above the largest tried are added
  until one is (or ``max_order`` is reached: then the smallest BIC of the stable, converged
  fits is kept, and the record says none was valid); if the best validated candidate is the
  largest tried, the next order up is tried while the BIC keeps falling;
- **shrink**: if the best validated candidate is the smallest tried, the next order down is
  tried while the BIC keeps falling: modes the data do not support cost more in BIC
  (``d log N``) than they gain in fit, so they go.

So a structure too small to hold the plant's modes (the ETFE check or independence fails, and
whiteness where it binds) grows, and one with modes the data do not support shrinks, without a
full grid each iteration; the search is a pure function of the data and its start, so a
replay rebuilds it bit for bit.

- **rescue**: if no candidate of the study's structures is validated up to ``max_order``,
  :data:`RESCUE` (Box-Jenkins) is fitted at the orders ``m - 2, m, m + 2`` around the
  smallest-BIC failed candidate's ``m``, and the smallest BIC of all validated candidates
  wins; if none of those validates either, the choice is the study's structures' as
  without the rescue (the record says the rescue was tried).  ARMAX shares its denominator
  between plant and noise; on spacecraft whose two wings differ a little (a pole between two
  close zeros) and whose gyro noise is coloured, its prediction-error minimum merges the
  cluster into one zero at every order up to 20, and the data refute it (independence and
  the ETFE check fail), while Box-Jenkins keeps it.  The campaign then starts the next search
  from the rescued structure.
- **refuted dwell**: once a full confirmation dwell has refuted a model of the campaign (the
  stop's ``dwell`` check failed over its bands, :mod:`identification.loop`), every later
  search also judges each candidate by the dwell check over those bands (``dwell_bands``).
  Where no candidate of the local search agrees, every order of the start's parity up to
  ``max_order`` is fitted, the rescue structure too; where none of those agrees either, the
  dwell check is advisory and the choice is the smallest BIC of the candidates that pass the
  other checks, over every order and structure fitted.  The model such a dwell refutes
  merges a wing zero with a near-cancelling pole/zero pair into one zero: the ETFE check
  skips the anti-resonance's low-coherence bins, independence and whiteness pass, and the
  BIC prefers the smaller merged model, while a larger BJ holds all three (population B draw
  51: ARMAX(16), the 0.433 Hz zero 1.40 % off, against BJ(10) and BJ(12), within 0.05 %, on
  the same data).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from identification.data import Experiment
from identification.model import PolynomialModel
from identification.residuals import ResidualTests, residual_tests
from identification.structures import fit_structure, structure_orders
from identification.validity import (
    ALPHA,
    Validation,
    dwell_check,
    etfe_check,
    residual_checks,
    whiteness_binds,
)

__all__ = ["RESCUE", "Candidate", "StructureChoice", "residual_lags", "search_structure"]

RESCUE = "bj"
"""The structure :func:`search_structure` tries when none of the study's validates: a
Box-Jenkins model's plant has its own denominator, so a noise model that needs other poles
does not bias it (as ARMAX's shared ``A`` can), and :func:`~identification.fit_bj` starts it
from an output-error fit as well."""


@dataclass(frozen=True, eq=False)
class Candidate:
    """One fitted candidate of a :func:`search_structure`.

    Attributes
    ----------
    structure : str
    order : int
        The common order ``n``.
    bic : float
    stable, converged : bool
    validation : Validation
        Its whiteness, independence and ETFE checks.
    model : PolynomialModel
    residuals : ResidualTests
    """

    structure: str
    order: int
    bic: float
    stable: bool
    converged: bool
    validation: Validation
    model: PolynomialModel
    residuals: ResidualTests

    @property
    def validated(self) -> bool:
        """Stable, converged and no check failed."""
        return self.stable and self.converged and self.validation.passed

    @property
    def label(self) -> str:
        """E.g. ``"armax(8)"``."""
        return f"{self.structure}({self.order})"

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready row of the candidates' table."""
        return {"structure": self.structure, "order": self.order,
                "orders": self.model.orders, "bic": self.bic, "stable": self.stable,
                "converged": self.converged, "validated": self.validated,
                "checks": {c.name: c.passed for c in self.validation.checks},
                "advisory": list(self.validation.advisory_failures)}


@dataclass(frozen=True, eq=False)
class StructureChoice:
    """The candidates' table of one iteration and the chosen one.

    Attributes
    ----------
    candidates : tuple of Candidate
        In the order they were fitted.
    chosen : int
        Index of the chosen candidate.
    reason : str
        Why this one (and why it changed from the start).
    start : (str, int)
        Structure and order the search started from.
    dwell_bands : tuple of (float, float)
        The refuted confirmation dwell's bands [Hz] every candidate was also judged in
        (:func:`search_structure`), or ``()``.

    Examples
    --------
    See :func:`search_structure`.
    """

    candidates: tuple[Candidate, ...]
    chosen: int
    reason: str
    start: tuple[str, int]
    dwell_bands: tuple[tuple[float, float], ...] = ()

    @property
    def model(self) -> Candidate:
        """The chosen candidate."""
        return self.candidates[self.chosen]

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready dict: the chosen structure and order, the reason and the table."""
        chosen = self.model
        return {"structure": chosen.structure, "order": chosen.order,
                "start": {"structure": self.start[0], "order": self.start[1]},
                "reason": self.reason, "dwell_bands": [list(b) for b in self.dwell_bands],
                "candidates": [c.to_dict() for c in self.candidates]}


def residual_lags(model: PolynomialModel) -> int:
    """The largest lag the campaign's residual tests use: ``max(25, n_c + n_d + 10)``.

    Examples
    --------
    >>> from identification.model import ArmaxModel
    >>> residual_lags(ArmaxModel.from_polynomials([1.0], [0.0, 1.0], [1.0] + [0.0] * 20, 1.0))
    30
    """
    return max(25, model.nc + model.nd + 10)


def search_structure(
    experiments: Sequence[Experiment],
    structures: Sequence[str],
    start: int,
    max_order: int,
    band_hz: tuple[float, float],
    *,
    nk: int = 1,
    integrator: bool = False,
    grow: bool = False,
    alpha: float = ALPHA,
    rescue: str | None = RESCUE,
    dwell_bands: Sequence[Sequence[float]] = (),
) -> StructureChoice:
    """Choose a structure and order by the local search of the module docstring.

    Parameters
    ----------
    experiments : sequence of Experiment
        All data so far (fitted jointly).
    structures : sequence of str
        Structures to try at every order (``"armax"``, ``"bj"``, ``"oe"``, ``"arx"``).
    start : int
        The previous iteration's order (the first iteration: the settings' order).
    max_order : int
        Largest order tried.
    band_hz : (float, float)
        Band of the ETFE check [Hz].
    nk : int
        Input delay [samples].
    integrator : bool
        Fixed noise integrator (not with ``"oe"``).
    grow : bool
        The previous model failed the gate: try ``start + 4`` too.
    alpha : float
        Level of every check.
    rescue : str or None
        A structure not in ``structures`` tried at the orders around the best failed one
        when no candidate of ``structures`` is validated (module docstring); None: none.
    dwell_bands : sequence of (float, float)
        The bands [Hz] of a confirmation dwell that refuted an earlier model: every
        candidate is also judged by the dwell check there (module docstring, **refuted
        dwell**); ``()``: no such check.

    Examples
    --------
    A second-order plant with white output noise: starting from order 4, the search shrinks
    to the true order 2 (the OE structure, whose noise model is right, has the smaller BIC):

    >>> import numpy as np
    >>> from scipy import signal
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(4000)
    >>> a = [1.0, -1.8 * np.cos(0.3), 0.81]
    >>> y = signal.lfilter([0.0, 0.1, 0.05], a, u) + 0.01 * rng.standard_normal(4000)
    >>> choice = search_structure([Experiment(u, y, 0.1)], ("armax", "oe"), 4, 10, (0.1, 1.0))
    >>> choice.model.label, [c.label for c in choice.candidates]
    ('oe(2)', ['armax(2)', 'oe(2)', 'armax(4)', 'oe(4)', 'armax(6)', 'oe(6)', 'armax(1)', 'oe(1)'])
    >>> choice.reason
    'oe(2): smallest BIC of 6 validated candidates (started from armax(4): shrank)'
    """
    experiments = list(experiments)
    first = structures[0]
    table: dict[tuple[str, int], Candidate | None] = {}
    dwell = tuple((float(lo), float(hi)) for lo, hi in dwell_bands)

    def fit(orders: Sequence[int], among: Sequence[str] = structures) -> None:
        for n in orders:
            if not 1 <= n <= max_order:
                continue
            for structure in among:
                if (structure, n) not in table:
                    table[(structure, n)] = _candidate(experiments, structure, n, nk,
                                                       integrator, band_hz, alpha, dwell)

    fit([start - 2, start, start + 2, *([start + 4] if grow else [])])
    while not _validated(table) and _highest(table) < max_order:
        fit([min(_highest(table) + 2, max_order)])  # max_order itself when 1 short of it
    best = _best(table)
    if best is not None:
        for step in (-2, 2):  # follow the BIC down (shrink) or up (grow) while it falls
            while True:
                edge = max(best.order + step, 1)
                if edge > max_order or edge in {n for _, n in table}:
                    break
                fit([edge])
                better = _best(table)
                if better is best:
                    break
                best = better
    studied = tuple(c for c in table.values() if c is not None)
    if not studied:
        raise ValueError("max_order: the data support no candidate order")
    highest = _highest(table)
    settled = [c for c in studied if c.stable and c.converged]
    tried: tuple[int, ...] = ()
    if best is None and rescue is not None and rescue not in structures and settled:
        failed = min(settled, key=lambda c: c.bic)
        tried = tuple(n for n in (failed.order - 2, failed.order, failed.order + 2)
                      if 1 <= n <= max_order)
        fit(tried, among=(rescue,))
        best = _best(table)
    grid = ()
    if best is None and dwell:  # every order of the start's parity, before giving up
        grid = tuple(range(2 - start % 2, max_order + 1, 2))
        fit(grid, among=(*structures, *([rescue] if rescue and rescue not in structures
                                        else [])))
        best = _best(table)
    if best is None and dwell:  # none agrees with the dwell: judged as if it were not made
        table = {key: _without_dwell(c) for key, c in table.items()}
        best = _best(table)
        settled, studied = ([table[(c.structure, c.order)] for c in group]
                            for group in (settled, studied))
    candidates = tuple(c for c in table.values() if c is not None)
    if best is None:  # the study's structures only: a rescue that failed changes nothing
        best = min(settled or studied, key=lambda c: c.bic)
        nor = f", nor {rescue} at orders {tried[0]}-{tried[-1]}" if tried else ""
        why = (f"{best.label}: no candidate up to order {highest} passed the checks{nor}; "
               "the smallest BIC kept")
    else:
        count = sum(c.validated for c in candidates)
        why = f"{best.label}: smallest BIC of {count} validated candidates"
        if tried:
            why += (f"; no {'/'.join(structures)} candidate up to order {highest} passed the "
                    f"checks, so {rescue} was tried")
        if dwell:
            agrees = best.validation.check("dwell").passed is not False
            why += ("; judged by the refuted dwell too" if agrees else
                    f"; none agrees with the refuted dwell at orders {grid[0]}-{grid[-1]}, "
                    "so it is advisory")
    change = ("kept" if (best.structure, best.order) == (first, start) and len(structures) == 1
              else "grew" if best.order > start else "shrank" if best.order < start
              else "changed structure" if best.structure != first else "kept")
    why += f" (started from {first}({start}): {change})"
    return StructureChoice(candidates, candidates.index(best), why, (first, start), dwell)


def _candidate(experiments: list[Experiment], structure: str, n: int, nk: int,
               integrator: bool, band_hz: tuple[float, float], alpha: float,
               dwell: tuple[tuple[float, float], ...] = ()) -> Candidate | None:
    orders = structure_orders(structure, dict.fromkeys(("na", "nb", "nc", "nd", "nf"), n)
                              | {"nk": nk})
    try:
        model = fit_structure(experiments, structure, orders, integrator)
    except ValueError:
        return None  # orders the data cannot support
    tests = residual_tests(model, experiments, max_lag=residual_lags(model), alpha=alpha)
    validation = Validation((*residual_checks(tests, whiteness_binds(model, experiments)),
                             etfe_check(model, experiments, band_hz, alpha),
                             *([dwell_check(model, experiments, dwell, alpha)] if dwell else [])))
    return Candidate(structure, n, float(model.bic), bool(model.is_stable),
                     bool(model.converged), validation, model, tests)


def _without_dwell(candidate: Candidate | None) -> Candidate | None:
    """The candidate with its dwell check advisory (none of the search agrees with it)."""
    if candidate is None:
        return None
    checks = tuple(replace(c, advisory=True) if c.name == "dwell" else c
                   for c in candidate.validation.checks)
    return replace(candidate, validation=Validation(checks))


def _validated(table: dict[tuple[str, int], Candidate | None]) -> bool:
    return any(c is not None and c.validated for c in table.values())


def _highest(table: dict[tuple[str, int], Candidate | None]) -> int:
    return max(n for _, n in table)


def _best(table: dict[tuple[str, int], Candidate | None]) -> Candidate | None:
    valid = [c for c in table.values() if c is not None and c.validated]
    return min(valid, key=lambda c: (c.bic, c.order)) if valid else None
