"""Automatic order selection over a grid (MATLAB ``selstruc`` / ``arxstruc``).

:func:`select_order` chooses ARMAX orders over any grid; :func:`select_model` chooses over
structures and orders, leaving out unstable and non-converged fits.

Every order ``(na, nb, nc)`` of the grid is fitted by :func:`~identification.armax.fit_armax`
with the same delay ``nk``, and one criterion picks the order:

- ``"bic"`` (default) / ``"aic"``: the smallest BIC / AIC of the fit on all the data
  (``ArmaxModel.bic`` / ``.aic``, MATLAB's definitions). BIC is consistent; AIC tends to pick
  orders above the true one.
- ``"validation"``: fits on estimation data and scores the one-step-ahead prediction error on
  held-out data (given, or else the last third of each experiment, the first two thirds being
  the estimation data). Held-out losses of orders at and above the true one differ by noise
  only, so the plain minimum often over-fits; the *one-standard-error rule* (Hastie,
  Tibshirani & Friedman, Elements of Statistical Learning, sec. 7.10) picks the order with the
  fewest parameters whose held-out loss is within one standard error of the smallest, the
  error taken from the sample-by-sample differences of squared prediction errors (a paired
  comparison on identical samples).

Held-out errors are compared over identical samples: each validation experiment from the
largest conditioning index of the grid, ``max(na, nb + nk - 1)``, on. The validation fit is
``100 (1 - |e| / |y - mean y|)`` over those samples (each experiment its own mean).
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from identification.armax import MIN_SAMPLES_PER_PARAMETER, fit_armax
from identification.data import Experiment, as_experiments
from identification.model import ArmaxModel, PolynomialModel
from identification.predictor import start_index
from identification.structures import fit_structure, structure_orders

__all__ = ["CRITERIA", "DEFAULT_MAX_ORDER", "ModelSelection", "OrderSelection", "select_model",
           "select_order"]

CRITERIA = ("bic", "aic", "validation")
"""Accepted values of ``select_order(criterion=...)``."""

DEFAULT_MAX_ORDER = 10
"""The default grid is ``na = nb = nc = n`` for ``n = 1 .. DEFAULT_MAX_ORDER`` (as supported)."""

Order = tuple[int, int, int]


@dataclass(frozen=True, eq=False)
class OrderSelection:
    """The table of fitted orders and the chosen one.

    Attributes
    ----------
    orders : ndarray of int, shape (K, 3)
        ``(na, nb, nc)`` of each row, in the order of the grid.
    n_parameters : ndarray of int, shape (K,)
        ``na + nb + nc``.
    loss, aic, bic : ndarray, shape (K,)
        Mean squared one-step prediction error, AIC and BIC of each fit on estimation data.
    validation_loss, validation_fit : ndarray, shape (K,)
        Mean squared one-step prediction error and its fit [%] on held-out data (NaN when
        there is none: criterion AIC/BIC without ``validation``).
    criterion : str
        The criterion used.
    nk : int
        Input delay used for every fit.
    chosen : tuple of int
        The chosen ``(na, nb, nc)``.
    chosen_index : int
        Its row in the table.
    model : ArmaxModel
        The chosen model, as fitted on the estimation data.

    Examples
    --------
    The table of a BIC selection over three orders of a first-order plant:

    >>> from scipy import signal
    >>> rng = np.random.default_rng(0)
    >>> u, e = rng.standard_normal(800), 0.1 * rng.standard_normal(800)
    >>> y = signal.lfilter([0.0, 0.5], [1.0, -0.9], u) + e
    >>> table = select_order(Experiment(u, y, dt=0.1), orders=[(1, 1, 0), (1, 1, 1), (2, 2, 2)])
    >>> table.orders.tolist(), table.n_parameters.tolist(), table.criterion, table.nk
    ([[1, 1, 0], [1, 1, 1], [2, 2, 2]], [2, 3, 6], 'bic', 1)
    >>> table.chosen, int(np.argmin(table.bic)) == table.chosen_index
    ((1, 1, 1), True)
    >>> bool(np.all(np.isnan(table.validation_loss))), (table.model.na, table.model.nc)
    (True, (1, 1))
    """

    orders: np.ndarray
    n_parameters: np.ndarray
    loss: np.ndarray
    aic: np.ndarray
    bic: np.ndarray
    validation_loss: np.ndarray
    validation_fit: np.ndarray
    criterion: str
    nk: int
    chosen: Order
    chosen_index: int
    model: ArmaxModel


def select_order(
    data: Experiment | Sequence[Experiment],
    orders: Sequence[Sequence[int]] | None = None,
    criterion: str = "bic",
    nk: int = 1,
    validation: Experiment | Sequence[Experiment] | None = None,
    workers: int | None = None,
) -> OrderSelection:
    """Fit ARMAX models over a grid of orders and choose one by a criterion.

    Parameters
    ----------
    data : Experiment or sequence of Experiment
        Estimation data (with ``criterion="validation"`` and no ``validation``, its last
        third of each experiment is held out instead).
    orders : sequence of (na, nb, nc), optional
        The grid, distinct triples with na >= 0, nb >= 1, nc >= 0. Default: ``(n, n, n)`` for
        n = 1..10, leaving out orders with too few samples (fewer than
        ``MIN_SAMPLES_PER_PARAMETER`` prediction errors per parameter).
    criterion : {"bic", "aic", "validation"}
        How to choose (module docstring).
    nk : int
        Input delay [samples] of every fit, >= 0.
    validation : Experiment or sequence of Experiment, optional
        Held-out data; scored whatever the criterion.
    workers : int, optional
        Fit in this many processes (``ProcessPoolExecutor``) when > 1; default serial. Fits
        are deterministic, so the result is identical either way.

    Returns
    -------
    OrderSelection

    Raises
    ------
    ValueError
        For an unknown criterion, an empty or malformed grid, an order the data cannot
        support (named), bad ``nk`` or ``workers``, or validation data of another period.

    Examples
    --------
    >>> from scipy import signal
    >>> rng = np.random.default_rng(0)
    >>> u, e = rng.standard_normal(800), 0.1 * rng.standard_normal(800)
    >>> y = signal.lfilter([0.0, 0.5], [1.0, -0.9], u) + signal.lfilter([1.0], [1.0, -0.9], e)
    >>> result = select_order(Experiment(u, y, dt=0.1), orders=[(1, 1, 0), (2, 2, 1), (3, 3, 2)])
    >>> result.chosen, result.orders[result.chosen_index].tolist()
    ((1, 1, 0), [1, 1, 0])
    """
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {CRITERIA}, got {criterion!r}")
    nk = _delay(nk)
    workers = _workers(workers)
    experiments = as_experiments(data)
    if validation is None and criterion == "validation":
        estimation, held_out = _split(experiments)
    else:
        estimation = experiments
        held_out = None if validation is None else as_experiments(validation)
    if held_out is not None and held_out[0].dt != estimation[0].dt:
        raise ValueError(
            f"validation data have dt = {held_out[0].dt} s, estimation data dt = "
            f"{estimation[0].dt} s; they must be equal"
        )
    grid = _grid(orders, estimation, nk)
    models = _fit_all(estimation, grid, nk, workers)
    losses = np.full(len(grid), np.nan)
    fits = np.full(len(grid), np.nan)
    squared = None
    if held_out is not None:
        start = _validation_start(grid, nk, held_out)
        squared, losses, fits = _held_out_scores(models, held_out, start)
    n_parameters = np.array([sum(order) for order in grid])
    table = {
        "loss": np.array([m.loss for m in models]),
        "aic": np.array([m.aic for m in models]),
        "bic": np.array([m.bic for m in models]),
    }
    if criterion == "validation":
        index = _one_standard_error_choice(squared, losses, n_parameters)
    else:
        index = int(np.argmin(table[criterion]))
    return OrderSelection(
        orders=np.array(grid, dtype=int).reshape(-1, 3),
        n_parameters=n_parameters,
        validation_loss=losses,
        validation_fit=fits,
        criterion=criterion,
        nk=nk,
        chosen=grid[index],
        chosen_index=index,
        model=models[index],
        **table,
    )


def _delay(nk: int) -> int:
    if isinstance(nk, bool) or not isinstance(nk, numbers.Integral) or nk < 0:
        raise ValueError(f"nk must be an integer >= 0, got {nk!r}")
    return int(nk)


def _workers(workers: int | None) -> int:
    if workers is None:
        return 1
    if isinstance(workers, bool) or not isinstance(workers, numbers.Integral) or workers < 1:
        raise ValueError(f"workers must be None or an integer >= 1, got {workers!r}")
    return int(workers)


def _split(experiments: list[Experiment]) -> tuple[list[Experiment], list[Experiment]]:
    """First two thirds of each experiment for estimation, the last third held out."""
    cuts = [len(e) - len(e) // 3 for e in experiments]
    estimation = [e.segment(0, cut) for e, cut in zip(experiments, cuts, strict=True)]
    held_out = [e.segment(cut, len(e)) for e, cut in zip(experiments, cuts, strict=True)]
    return estimation, held_out


def _grid(orders: Sequence[Sequence[int]] | None, data: list[Experiment], nk: int) -> list[Order]:
    if orders is None:
        default = [(n, n, n) for n in range(1, DEFAULT_MAX_ORDER + 1)]
        supported = [order for order in default if _unsupported(order, nk, data) is None]
        if not supported:
            raise ValueError(
                f"orders: the data are too short even for (1, 1, 1): "
                f"{_unsupported(default[0], nk, data)}"
            )
        return supported
    grid = [_order(index, order) for index, order in enumerate(orders)]
    if not grid:
        raise ValueError("orders must hold at least one (na, nb, nc), got an empty grid")
    if len(set(grid)) < len(grid):
        raise ValueError(f"orders must be distinct, got {grid}")
    for index, order in enumerate(grid):
        problem = _unsupported(order, nk, data)
        if problem is not None:
            raise ValueError(f"orders[{index}] = {order} is too high for the data: {problem}")
    return grid


def _order(index: int, order: Sequence[int]) -> Order:
    values = tuple(order) if isinstance(order, Sequence | np.ndarray) else ()
    valid = len(values) == 3 and all(
        isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in values
    )
    if not valid or values[0] < 0 or values[1] < 1 or values[2] < 0:
        raise ValueError(
            f"orders[{index}] must be integers (na, nb, nc) with na >= 0, nb >= 1, nc >= 0, "
            f"got {order!r}"
        )
    return int(values[0]), int(values[1]), int(values[2])


def _unsupported(order: Order, nk: int, data: list[Experiment]) -> str | None:
    """Why ``fit_armax`` would refuse this order on ``data``, or None."""
    k0 = start_index(order[0], order[1], nk)
    shortest = min(len(e) for e in data)
    if shortest <= k0:
        return f"an experiment has {shortest} samples, not more than max(na, nb + nk - 1) = {k0}"
    needed = MIN_SAMPLES_PER_PARAMETER * sum(order)
    available = sum(len(e) - k0 for e in data)
    if available < needed:
        return f"{sum(order)} parameters need {needed} prediction errors, the data give {available}"
    return None


def _fit_one(task: tuple[list[Experiment], Order, int]) -> ArmaxModel:
    data, (na, nb, nc), nk = task
    return fit_armax(data, na, nb, nc, nk)


def _fit_all(data: list[Experiment], grid: list[Order], nk: int, workers: int) -> list[ArmaxModel]:
    tasks = [(data, order, nk) for order in grid]
    if workers == 1:
        return [_fit_one(task) for task in tasks]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_fit_one, tasks))


def _validation_start(grid: list[Order], nk: int, held_out: list[Experiment]) -> int:
    start = max(start_index(na, nb, nk) for na, nb, _ in grid)
    shortest = min(len(e) for e in held_out)
    if shortest <= start + 1:
        raise ValueError(
            f"validation data: an experiment has {shortest} samples; the grid's largest "
            f"conditioning index max(na, nb + nk - 1) = {start} leaves too few to score"
        )
    return start


def _held_out_scores(
    models: list[ArmaxModel], held_out: list[Experiment], start: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Squared one-step errors (K, M) from ``start`` on, their means and the fits [%]."""
    centred = np.concatenate([e.y[start:] - e.y[start:].mean() for e in held_out])
    errors = np.array([np.concatenate([r[start:] for r in m.residuals(held_out)]) for m in models])
    squared = errors**2
    fits = 100.0 * (1.0 - np.sqrt(squared.sum(axis=1)) / np.linalg.norm(centred))
    return squared, squared.mean(axis=1), fits


def _one_standard_error_choice(
    squared: np.ndarray, losses: np.ndarray, n_parameters: np.ndarray
) -> int:
    best = int(np.argmin(losses))
    differences = squared - squared[best]
    standard_error = differences.std(axis=1, ddof=1) / np.sqrt(squared.shape[1])
    candidates = np.flatnonzero(losses <= losses[best] + standard_error)
    fewest = n_parameters[candidates].min()
    simplest = candidates[n_parameters[candidates] == fewest]
    return int(simplest[np.argmin(losses[simplest])])


@dataclass(frozen=True, eq=False)
class ModelSelection:
    """The candidates of :func:`select_model` (structures x orders) and the chosen one.

    Attributes
    ----------
    structures : tuple of str
        Structure of each row.
    orders : tuple of dict
        Orders of each row (the structure's own names, e.g. ``{"nb": 2, "nf": 2, "nk": 1}``).
    n_parameters : ndarray of int
    bic : ndarray
        BIC of each fit on the estimation data.
    validation_loss, validation_fit : ndarray
        Held-out one-step mean squared error and fit [%] (NaN without held-out data).
    stable, converged : ndarray of bool
        ``model.is_stable`` and ``model.converged`` of each row.
    criterion : str
    chosen_index : int
    model : PolynomialModel
        The chosen model, as fitted on the estimation data.
    note : str
        Empty, or why the choice fell back on an unstable or non-converged candidate.

    Examples
    --------
    See :func:`select_model`.
    """

    structures: tuple[str, ...]
    orders: tuple[dict[str, int], ...]
    n_parameters: np.ndarray
    bic: np.ndarray
    validation_loss: np.ndarray
    validation_fit: np.ndarray
    stable: np.ndarray
    converged: np.ndarray
    criterion: str
    chosen_index: int
    model: PolynomialModel
    note: str = ""


def select_model(
    data: Experiment | Sequence[Experiment],
    structures: Sequence[str] = ("armax",),
    max_order: int = DEFAULT_MAX_ORDER,
    criterion: str = "bic",
    nk: int = 1,
    integrator: bool = False,
) -> ModelSelection:
    """Fit every structure at orders ``n = 1..max_order`` (all its orders n) and choose one.

    ``criterion="bic"``: the smallest BIC on all the data; ``"validation"``: the one-step
    error on the last third of each experiment (fits on the first two thirds), by the
    one-standard-error rule (module docstring). Candidates with a plant pole outside the unit
    circle or a search that did not converge are left out, unless no other is left: then the
    best of all is chosen and :attr:`ModelSelection.note` says so. Orders the data cannot
    support are left out of the grid (an error if none is left).

    Examples
    --------
    >>> from scipy import signal
    >>> rng = np.random.default_rng(0)
    >>> u, e = rng.standard_normal(1500), 0.1 * rng.standard_normal(1500)
    >>> y = signal.lfilter([0.0, 0.5], [1.0, -0.9], u) + signal.lfilter([1.0], [1.0, -0.5], e)
    >>> table = select_model(Experiment(u, y, dt=0.1), ("oe", "bj"), max_order=2)
    >>> table.structures, [sum(o.values()) - 1 for o in table.orders]
    (('oe', 'oe', 'bj', 'bj'), [2, 4, 4, 8])
    >>> table.structures[table.chosen_index], table.orders[table.chosen_index], table.note
    ('bj', {'nb': 1, 'nc': 1, 'nd': 1, 'nf': 1, 'nk': 1}, '')
    """
    if criterion not in ("bic", "validation"):
        raise ValueError(f"criterion must be 'bic' or 'validation', got {criterion!r}")
    if isinstance(max_order, bool) or not isinstance(max_order, numbers.Integral) or max_order < 1:
        raise ValueError(f"max_order must be an integer >= 1, got {max_order!r}")
    nk = _delay(nk)
    if not structures:
        raise ValueError("structures must name at least one structure")
    for structure in structures:
        structure_orders(structure, dict.fromkeys(("na", "nb", "nc", "nd", "nf", "nk"), 1))
    experiments = as_experiments(data)
    estimation, held_out = (_split(experiments) if criterion == "validation"
                            else (experiments, None))
    rows: list[tuple[str, dict[str, int], PolynomialModel]] = []
    refused = ""
    for structure in structures:
        for n in range(1, int(max_order) + 1):
            orders = {name: n for name in ("na", "nb", "nc", "nd", "nf")} | {"nk": nk}
            try:
                model = fit_structure(estimation, structure, orders, integrator)
            except ValueError as err:
                refused = refused or str(err)
                break  # higher orders need even more data
            rows.append((structure, structure_orders(structure, orders), model))
    if not rows:
        raise ValueError(f"orders: the data support no candidate: {refused}")
    models = [m for _, _, m in rows]
    losses = np.full(len(rows), np.nan)
    fits = np.full(len(rows), np.nan)
    n_parameters = np.array([m.parameters.size for m in models])
    squared = None
    if held_out is not None:
        start = max(m.polynomials.start for m in models)
        squared, losses, fits = _held_out_scores(models, held_out, start)
    stable = np.array([m.is_stable for m in models])
    converged = np.array([m.converged for m in models])
    eligible = np.flatnonzero(stable & converged)
    note = ""
    if eligible.size == 0:
        eligible = np.arange(len(rows))
        note = ("every candidate is unstable or did not converge; chose the best of them "
                "anyway")
    bic = np.array([m.bic for m in models])
    if squared is not None:
        pick = _one_standard_error_choice(squared[eligible], losses[eligible],
                                          n_parameters[eligible])
    else:
        pick = int(np.argmin(bic[eligible]))
    index = int(eligible[pick])
    return ModelSelection(
        structures=tuple(s for s, _, _ in rows),
        orders=tuple(o for _, o, _ in rows),
        n_parameters=n_parameters,
        bic=bic,
        validation_loss=losses,
        validation_fit=fits,
        stable=stable,
        converged=converged,
        criterion=criterion,
        chosen_index=index,
        model=models[index],
        note=note,
    )
