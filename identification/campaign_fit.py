"""The campaign's PROCESSING state: fit every experiment so far and assess the model.

:func:`evaluate_iteration` fits the model (:func:`fit_model`: the fixed structure, or the
structure search started from the previous iteration's order), evaluates its uncertainty on
:func:`~identification.campaign_design.frequency_grid`, its residuals and the validation gate,
whose fresh-data check judges the model of the same structure fitted without the newest
experiment.  :func:`fresh_validation` is how well the previous model predicts that experiment.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
from scipy import signal

from identification.campaign_design import CONFIRMATION, frequency_grid
from identification.data import Experiment
from identification.excitation import Excitation
from identification.model import PolynomialModel
from identification.order import select_model
from identification.records import IterationRecord
from identification.residuals import residual_tests
from identification.search import RESCUE, StructureChoice, residual_lags, search_structure
from identification.settings import CampaignSettings
from identification.structures import fit_structure, model_notes, model_warnings
from identification.validity import Validation, fresh_check, validate
from identification.weighting import max_in_band, weighted_uncertainty_db

__all__ = ["evaluate_iteration", "fit_model", "fresh_validation", "refuted_dwell"]


def fit_model(experiments: Sequence[Experiment], settings: CampaignSettings) -> PolynomialModel:
    """Fit the campaign's model jointly to all ``experiments`` (structure, orders: ``settings``).

    ``order_selection="auto"`` chooses the orders (and with ``structure="auto"`` the
    structure): with ``criterion="bic"`` by the structure search
    (:func:`~identification.search.search_structure`, started from the settings' order),
    with ``"validation"`` by :func:`~identification.order.select_model`, whose choice is
    refitted on all the data.

    Examples
    --------
    A first-order plant with white output noise, fitted with the orders it has:

    >>> from scipy.signal import lfilter
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(1000)
    >>> y = lfilter([0.0, 0.05], [1.0, -0.9], u) + 0.01 * rng.standard_normal(1000)
    >>> settings = CampaignSettings(na=1, nb=1, nc=1, order_selection="fixed")
    >>> model = fit_model([Experiment(u, y, dt=0.05)], settings)
    >>> model.a.round(2).tolist(), model.b.round(3).tolist(), len(model.c)
    ([1.0, -0.9], [0.0, 0.05], 2)
    """
    return _fit(experiments, settings)[0]


def _fit(experiments: Sequence[Experiment], settings: CampaignSettings,
         previous: IterationRecord | None = None
         ) -> tuple[PolynomialModel, list[str], StructureChoice | None]:
    """The campaign's model, the warnings about it (instability, convergence, selection,
    and the notes of :func:`~identification.structures.model_notes`, which do not block),
    and the structure search's table (``order_selection = "auto"`` by BIC, else None)."""
    data = list(experiments)
    notes = []
    choice = None
    if settings.order_selection == "auto" and settings.criterion == "bic":
        start, grow = _search_start(settings, previous)
        choice = search_structure(data, _searched(settings, previous), start,
                                  settings.largest_order(), settings.band_hz, nk=settings.nk,
                                  integrator=settings.noise_integrator, grow=grow,
                                  rescue=RESCUE if settings.rescue else None,
                                  dwell_bands=refuted_dwell(previous))
        model = choice.model.model
    elif settings.order_selection == "auto":
        table = select_model(data, _structures(settings), criterion=settings.criterion,
                             nk=settings.nk, integrator=settings.noise_integrator)
        model = fit_structure(data, table.structures[table.chosen_index],
                              table.orders[table.chosen_index], settings.noise_integrator)
        if table.note:
            notes.append(f"order selection: {table.note}")
    else:
        model = fit_structure(data, settings.structure, settings.all_orders(),
                              settings.noise_integrator)
    return model, notes + model_warnings(model) + model_notes(model), choice


def refuted_dwell(previous: IterationRecord | None) -> tuple[tuple[float, float], ...]:
    """The bands of the full confirmation dwell that refuted a model of this campaign (the
    stop's ``dwell`` check failed there, :mod:`identification.loop`), carried from search to
    search once it happened; ``()`` before.

    Examples
    --------
    >>> refuted_dwell(None)
    ()
    """
    if previous is None or previous.structure is None:
        return ()
    if previous.structure.dwell_bands:
        return previous.structure.dwell_bands
    metadata = previous.excitation.metadata
    refuted = (metadata.get("purpose") == CONFIRMATION and previous.validation is not None
               and "dwell" in previous.validation.failed)
    return tuple((float(lo), float(hi)) for lo, hi in metadata.get("confirm_bands", ())
                 ) if refuted else ()


def _structures(settings: CampaignSettings) -> tuple[str, ...]:
    """The structures auto selection tries (OE, with no noise model, not with an integrator)."""
    structures = settings.search_structures()
    if settings.structure == "auto" and settings.noise_integrator:
        structures = tuple(s for s in structures if s != "oe")
    return structures


def _searched(settings: CampaignSettings, previous: IterationRecord | None
              ) -> tuple[str, ...]:
    """The structures the search tries: the study's, after the previous iteration's choice
    where the search rescued it (:data:`~identification.search.RESCUE`), so the search
    starts from the structure that last held the data."""
    structures = _structures(settings)
    if previous is None or previous.structure is None:
        return structures
    chosen = previous.structure.model.structure
    return structures if chosen in structures else (chosen, *structures)


def _search_start(settings: CampaignSettings, previous: IterationRecord | None
                  ) -> tuple[int, bool]:
    """Where the structure search starts: the previous iteration's order (growing if its
    model failed the gate), or the settings' starting order."""
    if previous is None or previous.structure is None:
        return settings.start_order(), False
    failed = previous.validation is not None and not previous.validation.passed
    return previous.structure.model.order, failed


def _fresh_model(previous: IterationRecord | None, model: PolynomialModel,
                 experiments: Sequence[Experiment]) -> PolynomialModel | None:
    """``model``'s structure fitted to all experiments but the last: the previous iteration's
    model when the structure did not change, else the previous structure search's candidate of
    that structure (the same fit of the same data), else refitted (None in iteration 1).

    A refit the earlier data cannot support (refused, or unstable: the previous search had
    rejected it) is no judge of the new experiment; the previous iteration's own model, fitted
    to the same earlier data and validated on them, is.  (On seed 0 of the closed-loop study
    the search went armax(10) -> armax(8); armax(8) refitted to experiment 1 alone is
    unstable and failed the fresh check, 1.196 > 0.849, where armax(10) passes, 0.061 <=
    0.366.)
    """
    if previous is None:
        return None
    if _same_structure(previous.model, model):
        return previous.model
    fitted = [c.model for c in (previous.structure.candidates if previous.structure else ())
              if _same_structure(c.model, model)]
    if fitted:  # the previous search fitted this structure to these data: the refit, as is
        refit = fitted[0]
    else:
        try:
            refit = fit_structure(list(experiments[:-1]), model.STRUCTURE, model.orders,
                                  model.integrator)
        except ValueError:
            return previous.model
    return refit if refit.is_stable else previous.model


def _same_structure(one: PolynomialModel, other: PolynomialModel) -> bool:
    """Same structure, orders and noise integrator."""
    return (type(one) is type(other) and one.orders == other.orders
            and one.integrator == other.integrator)


def fresh_validation(model: PolynomialModel, experiment: Experiment) -> tuple[float, float]:
    """How well ``model`` predicts an experiment it was not fitted to: (RMS error, fit %).

    The one-step prediction error ``e = D (1 - q^-1)^i / C (A y - B / F u)`` is run from rest
    (the experiment starts with the plant at rest, as every campaign experiment does) and its
    RMS taken after the predictor's conditioning samples, as :func:`evaluate_iteration`
    leaves them out.  Starting from rest, not from the first samples: a model whose noise
    model C has a root near 1 (a rigid body's integrator) keeps an initial-state error in
    those samples as a near-constant error offset for the whole record.  The fit is the
    simulation fit ``100 (1 - |y - B/(A F) u| / |y - mean y|)`` from rest (``-inf`` if the
    simulation diverges).

    Examples
    --------
    The true first-order ARX model on fresh data, ``A y = B u + e`` with e of 0.01 RMS,
    predicts one step ahead to the innovation:

    >>> from scipy.signal import lfilter
    >>> rng = np.random.default_rng(3)
    >>> u, e = rng.standard_normal(4000), 0.01 * rng.standard_normal(4000)
    >>> y = lfilter([0.0, 0.05], [1.0, -0.9], u) + lfilter([1.0], [1.0, -0.9], e)
    >>> from identification import ArmaxModel
    >>> model = ArmaxModel.from_polynomials([1.0, -0.9], [0.0, 0.05], [1.0], dt=0.05)
    >>> rms, fit = fresh_validation(model, Experiment(u, y, 0.05))
    >>> round(rms, 3), bool(fit > 70.0)  # the output noise is a fifth of the output
    (0.01, True)
    """
    p = model.polynomials
    with np.errstate(over="ignore", invalid="ignore"):
        plant_error = signal.lfilter(p.a, [1.0], experiment.y) - signal.lfilter(
            p.b, p.f, experiment.u)
        error = signal.lfilter(p.noise_denominator, p.c, plant_error)[p.start:]
        simulated = signal.lfilter(p.b, np.convolve(p.a, p.f), experiment.u)
        miss = float(np.sum((experiment.y - simulated) ** 2))
        rms = float(np.sqrt(np.mean(error**2)))
    spread = float(np.sum((experiment.y - np.mean(experiment.y)) ** 2))
    fit = 100.0 * (1.0 - math.sqrt(miss / spread)) if math.isfinite(miss) else -math.inf
    return rms if math.isfinite(rms) else math.inf, fit


def evaluate_iteration(
    index: int,
    excitation: Excitation,
    experiments: Sequence[Experiment],
    settings: CampaignSettings,
    previous: IterationRecord | None = None,
) -> IterationRecord:
    """Fit all experiments so far and assess the model: the PROCESSING state of the campaign.

    Parameters
    ----------
    index : int
        1-based iteration number.
    excitation : Excitation
        The input of the last experiment (recorded with the iteration).
    experiments : sequence of Experiment
        All experiments so far, the last one being this iteration's.
    settings : CampaignSettings
    previous : IterationRecord, optional
        The previous iteration's record: where the structure search starts, and the model
        of the fresh-data check.

    Returns
    -------
    IterationRecord
        Model, uncertainty curves on :func:`frequency_grid`, the in-band worst point, RMS
        one-step prediction errors, residual tests on all data, the validation gate's
        checks and (``order_selection = "auto"``) the structure search's table.

    Examples
    --------
    With the true orders, the one-step prediction error is the output noise (0.01 RMS) and
    the residuals pass the whiteness and independence tests:

    >>> from scipy.signal import lfilter
    >>> settings = CampaignSettings(na=1, nb=1, nc=1, band_hz=(0.2, 2.0), grid_points=50,
    ...                             order_selection="fixed")
    >>> rng = np.random.default_rng(1)
    >>> u = rng.standard_normal(2000)
    >>> y = lfilter([0.0, 0.05], [1.0, -0.9], u) + 0.01 * rng.standard_normal(2000)
    >>> excitation = Excitation(u, 0.05, "white", (0.2, 2.0))
    >>> record = evaluate_iteration(1, excitation, [Experiment(u, y, dt=0.05)], settings)
    >>> round(record.rms_error_all, 3), record.residuals.passed
    (0.01, True)
    >>> bool(record.max_weighted_db < settings.threshold_db), record.validation.summary
    (True, 'whiteness pass, independence pass, etfe pass, fresh n/a')
    """
    started = time.perf_counter()
    model, warnings, choice = _fit(experiments, settings, previous)
    f_hz = frequency_grid(settings)
    relative = model.relative_uncertainty_db(f_hz)
    weighted = weighted_uncertainty_db(f_hz, relative, settings.band_hz,
                                       rolloff_decades=settings.rolloff_decades)
    worst_hz, worst_db = max_in_band(f_hz, weighted, settings.band_hz)
    # The first samples of each experiment condition the predictor; their residuals are zero.
    start = model.polynomials.start
    errors = [e[start:] for e in model.residuals(list(experiments))]
    if choice is not None:
        residuals = choice.model.residuals
    else:
        residuals = residual_tests(model, list(experiments), max_lag=residual_lags(model))
    fresh = _fresh_model(previous, model, experiments)
    if choice is not None:
        validation = Validation((*choice.model.validation.checks,
                                 fresh_check(fresh, model, experiments[-1],
                                             band_hz=settings.band_hz)))
    else:
        validation = validate(model, experiments, residuals, settings.band_hz, fresh)
    return IterationRecord(
        index=index,
        excitation=excitation,
        experiment=experiments[-1],
        model=model,
        f_hz=f_hz,
        relative_db=relative,
        weighted_db=weighted,
        max_weighted_db=worst_db,
        worst_frequency_hz=worst_hz,
        rms_errors=tuple(float(np.sqrt(np.mean(e**2))) for e in errors),
        rms_error_all=float(np.sqrt(np.mean(np.concatenate(errors) ** 2))),
        residuals=residuals,
        wall_seconds=time.perf_counter() - started,
        warnings=tuple(warnings),
        validation=validation,
        structure=choice,
    )


