"""The automated identification campaign: a state machine with no person in the loop.

States and transitions (each state is one small function)::

    EXPERIMENT -> PROCESSING -> DECIDE -> EXPERIMENT   (not done yet)
                                       -> REDUCE       (done, and a reduced model is wanted)
                                       -> SYNTHESIZE   (done, and a validator is given)
                                       -> DONE
    REDUCE -> SYNTHESIZE | DONE
    SYNTHESIZE -> VALIDATE -> DONE

"Done" is ``stop = "threshold"``: the weighted uncertainty is below the threshold in band;
``stop = "certified"``: the controller a :data:`~identification.certification.Certifier`
designs from the current model is certified (robust stability index below 1 with every margin
met); or the iteration limit.  With ``stop = "certified"`` the dwell chirps go where the
certification's index ``|T| k sigma_G / |G|`` is above 1 (identification for control) rather
than where the weighted uncertainty is above the threshold.  SYNTHESIZE certifies the final
model and VALIDATE hands it to the caller's validator (on the truth plant); identification never
sees the controller itself.

Iteration 1 excites with band-limited white noise, iteration 2 with a log chirp over the band,
every later iteration with linear dwell chirps over the bands where the weighted relative
uncertainty of the plant frequency response is highest (``design="heuristic"``), or with the
shortest stepped dwell (tones one after another, each at its limit) predicted to bring it
below the threshold everywhere in the band
(``design="optimal"``, :mod:`identification.input_design`; the prediction is recorded with the
iteration that designed it).  Every iteration refits the ARMAX model
on *all* experiments so far (jointly, never concatenated) and records the model, its uncertainty
curve, its prediction-error statistics and the experiment that produced it.

Resuming: pass the experiments already collected as ``recorded``.  The campaign is a pure
function of its settings and the data, so replaying the recorded experiments rebuilds every
model and every designed excitation bit for bit; the experimenter is asked only for the rest.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Protocol

import numpy as np
from scipy import signal

from identification.certification import ROBUST_K, Certification, Certifier
from identification.data import Experiment
from identification.excitation import (
    MIN_PERIODS,
    ActuatorLimits,
    Excitation,
    SpeedLimits,
    amplitude_limit,
    crosses_zero,
    dwell_chirp,
    log_chirp,
    white_noise,
)
from identification.input_design import ExperimentDesign, design_experiment
from identification.model import PolynomialModel
from identification.order import select_model
from identification.records import CampaignResult, IterationRecord
from identification.reduction import ReducedModel, reduce
from identification.residuals import residual_tests
from identification.search import StructureChoice, residual_lags, search_structure
from identification.settings import CampaignSettings
from identification.structures import (
    fit_structure,
    model_notes,
    model_warnings,
)
from identification.validity import Validation, fresh_check, validate
from identification.weighting import (
    band_weighting,
    max_in_band,
    uncertain_bands,
    weighted_uncertainty_db,
)

__all__ = [
    "CampaignResult",
    "Experimenter",
    "IterationRecord",
    "State",
    "Validator",
    "band_energy",
    "crossing_warning",
    "design_excitation",
    "dwell_duration",
    "evaluate_iteration",
    "fit_model",
    "frequency_grid",
    "fresh_validation",
    "run_campaign",
]


Validator = Callable[[PolynomialModel, Certification], str]
"""Validates the final model's controller (on the truth plant); returns a one-line verdict."""


class State(Enum):
    """The states of the campaign's state machine.

    Examples
    --------
    >>> [state.value for state in State]
    ['EXPERIMENT', 'PROCESSING', 'DECIDE', 'REDUCE', 'SYNTHESIZE', 'VALIDATE', 'DONE']
    >>> State("DECIDE") is State.DECIDE
    True
    """

    EXPERIMENT = "EXPERIMENT"
    PROCESSING = "PROCESSING"
    DECIDE = "DECIDE"
    REDUCE = "REDUCE"
    SYNTHESIZE = "SYNTHESIZE"
    VALIDATE = "VALIDATE"
    DONE = "DONE"


class Experimenter(Protocol):
    """Anything that runs one excitation on a plant and returns the measured record.

    ``run`` gets the designed :class:`Excitation` (its ``metadata["iteration"]`` is the
    1-based iteration number) and returns an :class:`Experiment` whose ``u`` is the input as
    applied and ``y`` the measured output, sampled every ``excitation.dt``.

    Examples
    --------
    Any class with such a ``run`` method will do, here a static gain of 2:

    >>> class Gain:
    ...     def run(self, excitation):
    ...         return Experiment(excitation.u, 2.0 * excitation.u, excitation.dt)
    >>> excitation = design_excitation(1, CampaignSettings(white_noise_duration=60.0))
    >>> measured = Gain().run(excitation)
    >>> len(measured), measured.dt, bool(np.array_equal(measured.y, 2.0 * excitation.u))
    (1200, 0.05, True)
    """

    def run(self, excitation: Excitation) -> Experiment:
        """Apply ``excitation`` and return the measured experiment."""
        ...


def frequency_grid(settings: CampaignSettings) -> np.ndarray:
    """Return the log-spaced grid [Hz] on which uncertainty is evaluated.

    It spans a third of the band's lower edge up to the smaller of 1.5 x its upper edge and
    0.98 x the Nyquist frequency, so the band weighting's roll-off is visible around the band.

    Examples
    --------
    >>> f = frequency_grid(CampaignSettings(band_hz=(0.1, 2.0), grid_points=50, dt=0.05))
    >>> len(f), round(float(f[0]), 4), round(float(f[-1]), 4)
    (50, 0.0333, 3.0)
    """
    low, high = settings.band_hz
    top = min(1.5 * high, 0.98 * 0.5 / settings.dt)
    return np.geomspace(low / 3.0, top, settings.grid_points)


def design_excitation(
    index: int,
    settings: CampaignSettings,
    bands: Sequence[tuple[float, float]] = (),
    duration: float | None = None,
) -> Excitation:
    """Design the input of iteration ``index`` (1-based).

    1: white noise over the band; 2: log chirp over the band; later: dwell chirps over
    ``bands`` (the worst first), one after the other, sharing ``experiment_duration`` equally
    (a band whose lowest frequency needs a longer record, ``MIN_PERIODS / f_lo``, gets it).

    Parameters
    ----------
    index : int
        Iteration number, >= 1.
    settings : CampaignSettings
        Its ``dt`` is the control period the signal is held over.
    bands : sequence of (float, float)
        Uncertain bands [Hz] for a dwell experiment (required for ``index >= 3``).
    duration : float, optional
        Length of a dwell experiment [s] (default ``settings.experiment_duration``).

    Examples
    --------
    >>> s = CampaignSettings(white_noise_duration=60.0)
    >>> e = design_excitation(1, s)
    >>> e.kind, e.duration, e.metadata["iteration"]
    ('white', 60.0, 1)
    >>> design_excitation(3, s, [(0.7, 0.9)]).kind
    'dwell_chirp'
    """
    limits = settings.limits()
    dt = settings.dt
    band = _playable(settings.band_hz, dt)
    if index == 1:
        rng = np.random.default_rng([settings.seed, index])
        excitation = white_noise(band, settings.white_noise_duration, dt, limits, rng)
    elif index == 2:
        excitation = log_chirp(band, settings.chirp_duration, dt, limits)
    else:
        if not bands:
            raise ValueError(f"iteration {index} is a dwell experiment and needs bands")
        length = settings.experiment_duration if duration is None else duration
        excitation = _dwell_sequence(bands, length, dt, limits)
    return replace(excitation, metadata={**excitation.metadata, "iteration": index})


def band_energy(u: np.ndarray, dt: float, band_hz: tuple[float, float]) -> float:
    """Energy of a held input inside a band: the band's share of ``sum(u**2) dt`` [unit^2 s].

    Examples
    --------
    A sinusoid of amplitude 2 for 100 s carries ``A^2 T / 2 = 200`` at its frequency:

    >>> t = np.arange(2000) * 0.05
    >>> round(band_energy(2.0 * np.sin(2 * np.pi * 1.0 * t), 0.05, (0.9, 1.1)), 6)
    200.0
    """
    u = np.asarray(u, dtype=float)
    spectrum = np.fft.rfft(u)
    f = np.fft.rfftfreq(u.size, dt)
    weight = np.where((f == 0) | (2 * f == 1 / dt), 1.0, 2.0)
    inside = (f >= band_hz[0]) & (f <= band_hz[1])
    return float(np.sum(weight[inside] * np.abs(spectrum[inside]) ** 2) * dt / u.size)


def dwell_duration(
    experiments: Sequence[Experiment],
    band_hz: tuple[float, float],
    excess_db: float,
    settings: CampaignSettings,
) -> float:
    """Length [s] of a dwell chirp over ``band_hz`` that should remove ``excess_db`` of uncertainty.

    The variance of a frequency response estimate falls as the inverse of the input energy at
    that frequency (Ljung's asymptotic result), so bringing the relative uncertainty down by
    ``excess_db`` needs ``10^(excess_db / 10) - 1`` times the energy the experiments so far put
    in the band.  A dwell chirp at the amplitude the limits allow at the band's centre, ``A``,
    adds ``A^2 / 2`` per second.  The result is clipped to ``[experiment_duration,
    max_experiment_duration]`` and rounded up to whole periods ``dt``; for a parametric model
    the law is optimistic, so the campaign may still need another iteration.

    Examples
    --------
    >>> s = CampaignSettings(experiment_duration=60.0, max_experiment_duration=600.0)
    >>> t = np.arange(1200) * 0.05
    >>> past = [Experiment(0.007 * np.sin(2 * np.pi * 0.8 * t), np.zeros(1200), 0.05)]
    >>> dwell_duration(past, (0.7, 0.9), 10.0, s)  # 9 more times the 60 s already there
    540.0
    >>> dwell_duration(past, (0.7, 0.9), 1.0, s)  # never shorter than experiment_duration
    60.0
    """
    energy = sum(band_energy(e.u, e.dt, band_hz) for e in experiments)
    centre = math.sqrt(band_hz[0] * band_hz[1])
    amplitude = float(amplitude_limit([centre], settings.limits())[0])
    needed = energy * (10.0 ** (excess_db / 10.0) - 1.0) / (0.5 * amplitude**2)
    length = min(max(needed, settings.experiment_duration), settings.max_experiment_duration)
    return math.ceil(round(length / settings.dt, 9)) * settings.dt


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
        choice = search_structure(data, _structures(settings), start, settings.largest_order(),
                                  settings.band_hz, nk=settings.nk,
                                  integrator=settings.noise_integrator, grow=grow)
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


def _structures(settings: CampaignSettings) -> tuple[str, ...]:
    """The structures auto selection tries (OE, with no noise model, not with an integrator)."""
    structures = settings.search_structures()
    if settings.structure == "auto" and settings.noise_integrator:
        structures = tuple(s for s in structures if s != "oe")
    return structures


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
    model when the structure did not change, else refitted (None in iteration 1)."""
    if previous is None:
        return None
    same = (type(previous.model) is type(model) and previous.model.orders == model.orders
            and previous.model.integrator == model.integrator)
    if same:
        return previous.model
    try:
        return fit_structure(list(experiments[:-1]), model.STRUCTURE, model.orders,
                             model.integrator)
    except ValueError:
        return None  # the earlier data cannot support the new orders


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
                                 fresh_check(fresh, model, experiments[-1])))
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



def crossing_warning(kind: str, bias_momentum: float) -> str:
    """The warning of a designed experiment that takes the wheel across zero speed.

    The campaign's log prints it as the experiment starts; ``summary.json`` lists it too.

    Examples
    --------
    >>> crossing_warning("chirp", 0.0)
    'the designed chirp takes the wheel across zero speed (bias momentum 0 N m s): friction is \
nonlinear there'
    """
    return (f"the designed {kind} takes the wheel across zero speed (bias momentum "
            f"{bias_momentum:g} N m s): friction is nonlinear there")

def run_campaign(
    experimenter: Experimenter,
    settings: CampaignSettings,
    *,
    recorded: Sequence[Experiment] = (),
    on_experiment: Callable[[int, Excitation, Experiment], None] | None = None,
    on_iteration: Callable[[IterationRecord], None] | None = None,
    log: Callable[[str], None] | None = None,
    certifier: Certifier | None = None,
    validator: Validator | None = None,
) -> CampaignResult:
    """Run the automated identification campaign until it is done or at the iteration limit.

    Parameters
    ----------
    experimenter : Experimenter
        Runs each designed excitation on the plant (simulated, testbed, or hardware via files).
    settings : CampaignSettings
        Its ``dt`` is the control (and output sample) period.
    recorded : sequence of Experiment
        Experiments of an earlier, interrupted run of the same campaign, replayed instead of
        run again; each must come from the excitation this campaign designs for its iteration
        (its ``excitation_sha256`` metadata stamp, or else its input, is checked).
    on_experiment : callable, optional
        Called as ``on_experiment(index, excitation, experiment)`` after each *new* experiment
        (before it is processed): the place to save it.
    on_iteration : callable, optional
        Called with each :class:`IterationRecord` when it is complete.
    log : callable, optional
        Called with one line per state transition.
    certifier : Certifier, optional
        Designs a controller from a model and certifies it; required for
        ``settings.stop = "certified"`` (called on every iteration's model) and with a
        ``validator`` (called once, in SYNTHESIZE, on the final model).
    validator : callable, optional
        ``validator(model, certification) -> str``: validates the final model's controller
        (on the truth plant) in the VALIDATE state and returns a one-line verdict; adds the
        SYNTHESIZE and VALIDATE states.

    Returns
    -------
    CampaignResult

    Raises
    ------
    ValueError
        If a recorded experiment does not match the excitation this campaign designs, or a
        certifier is needed and not given.

    Examples
    --------
    A simulated first-order plant with seeded output noise; the first (white-noise)
    experiment already brings the uncertainty below the threshold, but the model is valid
    only once it has predicted fresh data, the second experiment:

    >>> from scipy.signal import lfilter
    >>> class Plant:
    ...     def __init__(self, seed):
    ...         self.rng = np.random.default_rng(seed)
    ...     def run(self, excitation):
    ...         y = lfilter([0.0, 0.05], [1.0, -0.9], excitation.u)
    ...         noise = 1e-5 * self.rng.standard_normal(len(y))
    ...         return Experiment(excitation.u, y + noise, excitation.dt)
    >>> settings = CampaignSettings(na=1, nb=1, nc=1, band_hz=(0.2, 2.0), grid_points=50,
    ...                             white_noise_duration=60.0, chirp_duration=60.0,
    ...                             order_selection="fixed")
    >>> result = run_campaign(Plant(seed=0), settings, log=print)  # doctest: +ELLIPSIS
    EXPERIMENT: iteration 1: WARNING: the designed white takes the wheel across zero speed ...
    EXPERIMENT -> PROCESSING: iteration 1: ran white 60 s
    PROCESSING -> DECIDE: iteration 1: max weighted uncertainty ... dB at ... Hz; checks: ...
    DECIDE -> EXPERIMENT: stop target met but the model is not valid (not yet validated on \
fresh data): the next experiment is its fresh data; next: log chirp over the band
    EXPERIMENT -> PROCESSING: iteration 2: ran log_chirp 60 s
    PROCESSING -> DECIDE: iteration 2: ... fresh pass
    DECIDE -> DONE: threshold reached
    >>> len(result.iterations), result.stop_reason, result.reached_threshold
    (2, 'threshold', True)
    >>> result.model.a.round(3).tolist(), result.model.b.round(3).tolist()
    ([1.0, -0.9], [0.0, 0.05])
    """
    if certifier is None and (settings.stop == "certified" or validator is not None):
        needs = "a validator" if validator is not None else "stop = 'certified'"
        raise ValueError(f"{needs} needs a certifier (a controller synthesis) to run")
    run = _Run(experimenter, settings, list(recorded), on_experiment, on_iteration, log,
               certifier, validator)
    handlers = {
        State.EXPERIMENT: run.experiment,
        State.PROCESSING: run.processing,
        State.DECIDE: run.decide,
        State.REDUCE: run.reduce,
        State.SYNTHESIZE: run.synthesize,
        State.VALIDATE: run.validate,
    }
    state = State.EXPERIMENT
    while state is not State.DONE:
        state = handlers[state]()
    return CampaignResult(
        settings=settings,
        iterations=tuple(run.records),
        reached_threshold=run.reached,
        stop_reason=run.stop_reason,
        transitions=tuple(run.transitions),
        reduced=run.reduced,
        certification=run.certification,
        validation=run.validation,
    )


@dataclass
class _Run:
    """Mutable state of one campaign; each public method is one state of the machine."""

    experimenter: Experimenter
    settings: CampaignSettings
    recorded: list[Experiment]
    on_experiment: Callable[[int, Excitation, Experiment], None] | None
    on_iteration: Callable[[IterationRecord], None] | None
    log: Callable[[str], None] | None
    certifier: Certifier | None = None
    validator: Validator | None = None
    records: list[IterationRecord] = field(default_factory=list)
    transitions: list[tuple[str, str, str]] = field(default_factory=list)
    pending: tuple[Excitation, Experiment, bool] | None = None
    next_bands: tuple[tuple[float, float], ...] = ()
    next_duration: float | None = None
    next_design: Excitation | None = None
    reached: bool = False
    stop_reason: str = "iteration limit"
    reduced: ReducedModel | None = None
    certification: Certification | None = None
    validation: str | None = None

    def experiment(self) -> State:
        index = len(self.records) + 1
        if self.next_design is not None:
            excitation = replace(self.next_design,
                                 metadata={**self.next_design.metadata, "iteration": index})
        else:
            excitation = design_excitation(index, self.settings, self.next_bands,
                                           self.next_duration)
        crosses = crosses_zero(excitation.momentum(), self.settings.bias_momentum)
        if crosses and self.log is not None:
            self.log(f"{State.EXPERIMENT.value}: iteration {index}: WARNING: "
                     f"{crossing_warning(excitation.kind, self.settings.bias_momentum)}")
        if index <= len(self.recorded):
            measured = self.recorded[index - 1]
            _check_replay(index, excitation, measured)
            why = f"iteration {index}: replayed recorded {excitation.kind} experiment"
        else:
            measured = self.experimenter.run(excitation)
            _check_measured(index, excitation, measured)
            measured = _stamped(measured, excitation)
            if self.on_experiment is not None:
                self.on_experiment(index, excitation, measured)
            why = f"iteration {index}: ran {excitation.kind} {excitation.duration:g} s"
        self.pending = (excitation, measured, crosses)
        return self._go(State.EXPERIMENT, State.PROCESSING, why)

    def processing(self) -> State:
        assert self.pending is not None
        excitation, measured, crosses = self.pending
        previous = self.records[-1] if self.records else None
        record = evaluate_iteration(len(self.records) + 1, excitation,
                                    [*self.experiments(), measured], self.settings, previous)
        record = replace(record, design_crosses_zero=crosses)
        if self.records:  # the previous model meets this experiment before it is fitted
            rms, fit = fresh_validation(self.records[-1].model, measured)
            record = replace(record, fresh_rms_error=rms, fresh_fit_percent=fit)
        why = (f"iteration {record.index}: max weighted uncertainty "
               f"{record.max_weighted_db:.1f} dB at {record.worst_frequency_hz:.3g} Hz")
        if self.settings.stop == "certified":
            assert self.certifier is not None
            certification = self.certifier(record.model)
            record = replace(record, certification=certification)
            why += (f", robust stability index {certification.robust_index:.3g}"
                    f"{', certified' if certification.certified else ''}")
        if record.structure is not None:
            why += f"; structure {record.structure.reason}"
        if record.validation is not None:
            why += f"; checks: {record.validation.summary}"
        if record.warnings:
            why += "; WARNING: " + "; ".join(record.warnings)
        self.records.append(record)
        self.pending = None
        return self._go(State.PROCESSING, State.DECIDE, why)

    def decide(self) -> State:
        record = self.records[-1]
        finish = self._finish()
        # A model with warnings (unstable, not converged) has not reached anything; a note
        # (a noise zero held on the unit circle) is shown but does not make the model wrong.
        # A model that fails the validation gate (or has no fresh data yet) reaches nothing.
        notes = model_notes(record.model)
        valid = record.validation is None or record.validation.valid
        sound = not [w for w in record.warnings if w not in notes]
        below = record.max_weighted_db <= self.settings.threshold_db and sound
        self.reached = below and valid
        certification = record.certification
        self.certification = certification
        certified = certification is not None and certification.certified and sound
        if self.settings.stop == "threshold" and self.reached:
            self.stop_reason = "threshold"
            target, why = finish, "threshold reached"
        elif certified and valid:
            self.stop_reason = "certified"
            target, why = finish, "controller certified"
        elif record.index >= self.settings.max_iterations:
            target, why = finish, "iteration limit reached"
        elif record.index == 1:
            target, why = State.EXPERIMENT, "next: log chirp over the band"
        elif self.settings.design == "optimal":
            design = self._design(record)
            self.next_design = design.excitation
            weighted = weighted_uncertainty_db(record.f_hz, design.predicted_relative_db,
                                               self.settings.band_hz,
                                               rolloff_decades=self.settings.rolloff_decades)
            self.records[-1] = replace(record, next_duration=design.duration,
                                       predicted_weighted_db=weighted,
                                       design_reason=design.reason)
            target, why = State.EXPERIMENT, f"next: {design.reason}"
        else:
            self.next_bands = self._uncertain_bands(record)
            self.next_duration = self._dwell_duration(record)
            self.records[-1] = replace(record, next_bands=self.next_bands,
                                       next_duration=self.next_duration)
            bands = ", ".join(f"{lo:.3g}-{hi:.3g} Hz" for lo, hi in self.next_bands)
            target, why = (State.EXPERIMENT,
                           f"next: dwell chirp over {bands}, {self.next_duration:g} s")
        if (below or certified) and not valid and target is State.EXPERIMENT:
            why = f"{self._invalid(record)}; {why}"
        if self.on_iteration is not None:
            self.on_iteration(self.records[-1])
        return self._go(State.DECIDE, target, why)

    def _invalid(self, record: IterationRecord) -> str:
        """Why a model below the stop target does not stop the campaign, and what is done."""
        assert record.validation is not None
        failed = record.validation.failed
        what = (f"failed {', '.join(failed)}" if failed
                else "not yet validated on fresh data")
        if self.settings.order_selection == "fixed":
            action = "fixed structure: more data"
        elif failed:
            action = f"the next structure search grows from {record.structure.model.label}" \
                if record.structure is not None else "the next selection refits"
        else:
            action = "the next experiment is its fresh data"
        return f"stop target met but the model is not valid ({what}): {action}"

    def reduce(self) -> State:
        self.reduced = reduce(self.records[-1].model, keep_band=self.settings.band_hz)
        why = f"reduced plant to order {self.reduced.order}"
        target = State.SYNTHESIZE if self.validator is not None else State.DONE
        return self._go(State.REDUCE, target, why)

    def synthesize(self) -> State:
        assert self.certifier is not None
        record = self.records[-1]
        self.certification = record.certification or self.certifier(record.model)
        verdict = "certified" if self.certification.certified else "not certified: " + "; ".join(
            self.certification.reasons)
        why = (f"controller from iteration {record.index}'s model, robust stability index "
               f"{self.certification.robust_index:.3g}, {verdict}")
        return self._go(State.SYNTHESIZE, State.VALIDATE, why)

    def validate(self) -> State:
        assert self.validator is not None and self.certification is not None
        self.validation = self.validator(self.records[-1].model, self.certification)
        return self._go(State.VALIDATE, State.DONE, self.validation)

    def _finish(self) -> State:
        """Where a finished identification goes: REDUCE, SYNTHESIZE or DONE."""
        if self.settings.reduce:
            return State.REDUCE
        return State.SYNTHESIZE if self.validator is not None else State.DONE

    def experiments(self) -> list[Experiment]:
        return [record.experiment for record in self.records]

    def _uncertain_bands(self, record: IterationRecord) -> tuple[tuple[float, float], ...]:
        """Where the next dwell goes: the index above 1 (stop "certified"), else the weighted
        uncertainty above the threshold, else around the worst point."""
        bands: list[tuple[float, float]] = []
        certification = record.certification
        if certification is not None:
            bands = uncertain_bands(certification.f_hz, _index_db(certification), 0.0,
                                    max_bands=self.settings.max_bands,
                                    band_hz=self.settings.band_hz)
        if not bands:
            bands = uncertain_bands(record.f_hz, record.weighted_db, self.settings.threshold_db,
                                    max_bands=self.settings.max_bands,
                                    band_hz=self.settings.band_hz)
        if not bands:  # below the threshold: excite where the model is worst
            centre = record.worst_frequency_hz
            if record.validation is not None and "etfe" in record.validation.failed:
                centre = record.validation.check("etfe").frequency_hz
            bands = [(centre / 1.1, centre * 1.1)]
        return tuple(_playable(band, self.settings.dt) for band in bands)

    def _design(self, record: IterationRecord) -> ExperimentDesign:
        """The least-costly experiment that should bring the uncertainty to the stop target.

        ``stop = "threshold"``: the weighted uncertainty at the threshold in the band;
        ``stop = "certified"``: the robust index ``|T| k sigma_G / |G|`` below 1 wherever the
        certification evaluates it, i.e. ``20 log10(sigma_G / |G|) <= -20 log10(k |T|)``.
        """
        if record.certification is not None:
            target = _certified_target(record.certification, record.f_hz)
        else:
            weight = band_weighting(record.f_hz, self.settings.band_hz,
                                    self.settings.rolloff_decades)
            low, high = self.settings.band_hz
            inside = (record.f_hz >= low) & (record.f_hz <= high)
            target = np.where(inside, self.settings.threshold_db - weight, np.nan)
        return design_experiment(record.model, self.experiments(), self.settings,
                                 record.f_hz, target)

    def _dwell_duration(self, record: IterationRecord) -> float:
        """The next dwell's length: fixed, or sized for the worst band (each band its share)."""
        if not self.settings.adaptive_duration:
            return self.settings.experiment_duration
        excess = record.max_weighted_db - self.settings.threshold_db
        if record.certification is not None and record.certification.robust_index > 1.0:
            excess = 20.0 * math.log10(record.certification.robust_index)
        one = dwell_duration(self.experiments(), self.next_bands[0], excess, self.settings)
        total = one * len(self.next_bands)
        return min(max(total, self.settings.experiment_duration),
                   self.settings.max_experiment_duration)

    def _go(self, source: State, target: State, why: str) -> State:
        self.transitions.append((source.value, target.value, why))
        if self.log is not None:
            self.log(f"{source.value} -> {target.value}: {why}")
        return target


def _index_db(certification: Certification) -> np.ndarray:
    """The certification's robust index curve in dB (0 dB = the robust stability limit)."""
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.maximum(certification.index, 1e-300))


def _certified_target(certification: Certification, f_hz: np.ndarray) -> np.ndarray:
    """``-20 log10(k |T|)`` [dB] interpolated in log frequency onto ``f_hz`` (NaN outside)."""
    f = np.asarray(certification.f_hz, dtype=float)
    magnitude = np.maximum(np.asarray(certification.complementary_sensitivity, dtype=float),
                           1e-12)
    allowed = -20.0 * np.log10(ROBUST_K * magnitude)
    inside = (f_hz >= f[0]) & (f_hz <= f[-1])
    values = np.interp(np.log(f_hz), np.log(f), allowed)
    return np.where(inside, values, np.nan)


def _dwell_sequence(
    bands: Sequence[tuple[float, float]], duration: float, dt: float,
    limits: ActuatorLimits | SpeedLimits,
) -> Excitation:
    share = duration / len(bands)
    parts = [dwell_chirp(band, max(share, _shortest(band, dt)), dt, limits) for band in bands]
    if len(parts) == 1:
        return parts[0]
    u = np.concatenate([p.u for p in parts])
    low = min(b[0] for b in bands)
    high = max(b[1] for b in bands)
    metadata = {"bands_hz": [list(b) for b in bands],
                "parts": [dict(p.metadata) for p in parts]}
    return Excitation(u, dt, "dwell_chirp", (low, high), metadata)


def _shortest(band: tuple[float, float], dt: float) -> float:
    """Shortest record [s] a chirp over ``band`` may have (whole periods ``dt``)."""
    return math.ceil(MIN_PERIODS / band[0] / dt) * dt


def _playable(band: tuple[float, float], dt: float) -> tuple[float, float]:
    """Clip a band below 0.95 x Nyquist so that a chirp can be sampled at ``dt``."""
    top = 0.95 * 0.5 / dt
    low, high = band
    return (min(low, top / 1.2), min(high, top))


def _digest(u: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(u, dtype="<f8").tobytes()).hexdigest()


def _stamped(measured: Experiment, excitation: Excitation) -> Experiment:
    """The experiment with the SHA-256 of the excitation that produced it in its metadata.

    In closed loop the measured input is excitation plus controller, so the replay check
    compares this stamp rather than the input itself.  The period is the excitation's (the
    experimenter's may differ from it in the last bits, and joint fits need one period).
    """
    metadata = {**measured.metadata, "excitation_sha256": _digest(excitation.u)}
    return Experiment(measured.u, measured.y, excitation.dt, measured.name, metadata)


def _check_replay(index: int, excitation: Excitation, measured: Experiment) -> None:
    stamp = measured.metadata.get("excitation_sha256")
    same = (stamp == _digest(excitation.u) if stamp is not None
            else np.array_equal(measured.u, excitation.u))
    if len(measured) != len(excitation) or not same:
        raise ValueError(
            f"recorded experiment {index} does not hold the input this study designs for "
            f"iteration {index}; it was made by a different study, seed or satid version "
            "(use another --out, or delete the folder to start over)"
        )


def _check_measured(index: int, excitation: Excitation, measured: Experiment) -> None:
    if len(measured) != len(excitation):
        raise ValueError(f"experiment {index} returned {len(measured)} samples for an "
                         f"excitation of {len(excitation)}")
    if not np.isclose(measured.dt, excitation.dt, rtol=1e-9):
        raise ValueError(f"experiment {index} has dt = {measured.dt} s, expected {excitation.dt}")
