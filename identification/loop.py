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
met); or the iteration limit.  With ``confirm_modes`` (the default) every experiment designed
from a model also dwells over its physical in-band modes
(:func:`~identification.campaign_design.confirmation_bands`), and the campaign stops only on a
valid model below the target whose newest experiment dwelt over each of its modes
(:func:`~identification.campaign_design.confirms`) and which agrees with that dwell (the
``dwell`` check, :func:`~identification.validity.dwell_check`); a met model whose modes moved
elsewhere, or whose riding dwell disagrees with it, first gets a *confirmation*, a dwell over
its modes for the whole next experiment.  With
``stop = "certified"`` the dwell chirps go where the certification's index
``|T| k sigma_G / |G|`` is above 1 (identification for control) rather than where the
weighted uncertainty is above the threshold.  SYNTHESIZE
certifies the final model and VALIDATE hands it to the caller's validator (on the truth plant);
identification never sees the controller itself.

Iteration 1 excites with band-limited white noise, iteration 2 with a log chirp over the band,
every later iteration with linear dwell chirps over the bands where the weighted relative
uncertainty of the plant frequency response is highest (``design="heuristic"``), or with the
shortest stepped dwell (tones one after another, each at its limit) predicted to bring it
below the threshold everywhere in the band
(``design="optimal"``, :mod:`identification.input_design`; the prediction is recorded with the
iteration that designed it).  Every iteration refits the model
on *all* experiments so far (jointly, never concatenated) and records the model, its uncertainty
curve, its prediction-error statistics and the experiment that produced it.

Resuming: pass the experiments already collected as ``recorded``.  The campaign is a pure
function of its settings and the data, so replaying the recorded experiments rebuilds every
model and every designed excitation bit for bit; the experimenter is asked only for the rest.

The states' arithmetic lives beside the machine: what each experiment is in
:mod:`identification.campaign_design`, the fit and assessment of PROCESSING in
:mod:`identification.campaign_fit`, the stamp and replay checks in
:mod:`identification.replay`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Protocol

from identification.campaign_design import (
    CONFIRMATION,
    confirmation_bands,
    confirms,
    crossing_warning,
    design_excitation,
    next_dwell_bands,
    next_dwell_duration,
    optimal_design,
)
from identification.campaign_fit import evaluate_iteration, fresh_validation
from identification.certification import Certification, Certifier
from identification.data import Experiment
from identification.excitation import Excitation, crosses_zero
from identification.model import PolynomialModel
from identification.modes import classify_modes
from identification.records import CampaignResult, IterationRecord
from identification.reduction import ReducedModel, reduce
from identification.replay import check_measured, check_replay, stamped
from identification.settings import CampaignSettings
from identification.structures import model_notes
from identification.validity import Validation, dwell_check
from identification.weighting import weighted_uncertainty_db

__all__ = ["CONFIRMATION", "Experimenter", "State", "Validator", "confirmation_warning",
           "run_campaign"]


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

    >>> import numpy as np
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

    >>> import numpy as np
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
    EXPERIMENT: iteration 2: WARNING: the designed log_chirp takes the wheel across zero speed ...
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
    next_confirm: tuple[tuple[float, float], ...] = ()
    confirming: bool = False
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
                                           self.next_duration, self.next_confirm)
        if self.confirming:
            excitation = replace(excitation, metadata={**excitation.metadata,
                                                       "purpose": CONFIRMATION})
        crosses = crosses_zero(excitation.momentum(), self.settings.bias_momentum)
        if crosses and self.log is not None:
            self.log(f"{State.EXPERIMENT.value}: iteration {index}: WARNING: "
                     f"{crossing_warning(excitation.kind, self.settings.bias_momentum)}")
        if index <= len(self.recorded):
            measured = self.recorded[index - 1]
            check_replay(index, excitation, measured)
            why = f"iteration {index}: replayed recorded {excitation.kind} experiment"
        else:
            measured = self.experimenter.run(excitation)
            check_measured(index, excitation, measured)
            measured = stamped(measured, excitation)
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
        spurious = _spurious(record, self.settings)
        valid = (record.validation is None or record.validation.valid) and not spurious
        sound = not [w for w in record.warnings if w not in notes]
        below = record.max_weighted_db <= self.settings.threshold_db and sound
        certification = record.certification
        self.certification = certification
        certified = certification is not None and certification.certified and sound
        met = valid and (below if self.settings.stop == "threshold" else certified)
        modes = confirmation_bands(record, self.settings) if self.settings.confirm_modes else ()
        confirm = modes if met and not self._confirmed() else ()
        if met and not confirm and not self._dwell_agrees():
            # a full confirmation first: over the new model's modes, or, where it has none in
            # the band (the disagreeing pair now classed cancelling), over the refuted dwell's
            record = self.records[-1]
            confirm = modes or tuple(tuple(band) for band in
                                     record.excitation.metadata["confirm_bands"])
        self.reached = below and valid and not confirm
        self.confirming = False
        if self.settings.stop == "threshold" and self.reached:
            self.stop_reason = "threshold"
            target, why = finish, "threshold reached"
        elif certified and valid and not confirm:
            self.stop_reason = "certified"
            target, why = finish, "controller certified"
        elif record.index >= self.settings.max_iterations:
            pending = " (stop target met, its confirmation pending)" if confirm else ""
            target, why = finish, f"iteration limit reached{pending}"
        elif record.index == 1:
            self.next_confirm = modes
            self.records[-1] = replace(record, next_bands=modes)
            target, why = State.EXPERIMENT, "next: log chirp over the band" + _dwelling(modes)
        elif confirm:
            self.confirming = True
            self.next_bands, self.next_confirm = (), confirm
            self.next_duration = self.settings.experiment_duration
            self.next_design = None
            self.records[-1] = replace(record, next_bands=confirm,
                                       next_duration=self.next_duration)
            bands = ", ".join(f"{lo:.3g}-{hi:.3g} Hz" for lo, hi in confirm)
            over = "its physical modes" if confirm == modes else "the refuted dwell's bands"
            target, why = (State.EXPERIMENT,
                           f"{_met(record)}: next, its confirmation, a dwell chirp over {over} "
                           f"{bands}, {self.next_duration:g} s")
        elif self.settings.design == "optimal":
            design = optimal_design(record, self.experiments(), self.settings)
            self.next_design, self.next_confirm = design.excitation, ()
            weighted = weighted_uncertainty_db(record.f_hz, design.predicted_relative_db,
                                               self.settings.band_hz,
                                               rolloff_decades=self.settings.rolloff_decades)
            self.records[-1] = replace(record, next_duration=design.duration,
                                       predicted_weighted_db=weighted,
                                       design_reason=design.reason)
            target, why = State.EXPERIMENT, f"next: {design.reason}"
        else:
            self.next_bands = next_dwell_bands(record, self.settings)
            self.next_duration = next_dwell_duration(record, self.experiments(),
                                                     self.next_bands, self.settings)
            self.next_confirm = modes
            self.records[-1] = replace(record, next_bands=self.next_bands + modes,
                                       next_duration=self.next_duration)
            bands = ", ".join(f"{lo:.3g}-{hi:.3g} Hz" for lo, hi in self.next_bands)
            target, why = (State.EXPERIMENT, f"next: dwell chirp over {bands}, "
                           f"{self.next_duration:g} s{_dwelling(modes)}")
        if (below or certified) and not valid and target is State.EXPERIMENT:
            why = f"{self._invalid(record, spurious)}; {why}"
        if self.on_iteration is not None:
            self.on_iteration(self.records[-1])
        return self._go(State.DECIDE, target, why)

    def _confirmed(self) -> bool:
        """No confirmation is asked for, or the experiment just run dwelt over this model's
        physical modes (:func:`~identification.campaign_design.confirms`).

        Only the experiment just run counts, and only where it dwelt: a confirmation dwelt
        over an earlier model's modes does not confirm a model the search has since changed
        unless the new model's modes lie where the dwell went.
        """
        return not self.settings.confirm_modes or confirms(self.records[-1], self.settings)

    def _dwell_agrees(self) -> bool:
        """A model about to stop on a dwell that rode on a designed experiment agrees with
        it: the ``dwell`` check (:func:`~identification.validity.dwell_check`) inside the
        bands that experiment dwelt over, added to the record's validation.

        True with no such bands.  After a full confirmation dwell it is judged once: its
        disagreement refuses the stop, and every later structure search judges its
        candidates by that dwell too (:func:`~identification.search.search_structure`'s
        ``dwell_bands``), so a later model either agrees with it or none of the search does
        (then it is advisory and the stop carries :func:`confirmation_warning`).  Without a
        structure search (fixed orders, or ``criterion = "validation"``) a full confirmation
        is not judged: the gate's own checks decide and the warning tells.  Only a stop is
        judged so: a campaign that never reaches one runs as it would without the check.
        The caller answers a disagreement with a full confirmation dwell.
        """
        record = self.records[-1]
        bands = record.excitation.metadata.get("confirm_bands", ())
        confirmation = record.excitation.metadata.get("purpose") == CONFIRMATION
        if (not bands or record.validation is None or (confirmation and (
                record.structure is None or record.structure.dwell_bands))):
            return True
        check = dwell_check(record.model, self.experiments(), bands)
        self.records[-1] = replace(record, validation=Validation(
            (*record.validation.checks, check)))
        return check.passed is not False

    def _invalid(self, record: IterationRecord, spurious: list[str]) -> str:
        """Why a model below the stop target does not stop the campaign, and what is done."""
        failed = record.validation.failed if record.validation is not None else ()
        what = (f"failed {', '.join(failed)}" if failed
                else f"spurious in-band {', '.join(spurious)}" if spurious
                else "not yet validated on fresh data")
        if spurious and not failed:
            action = "more data"
        elif not failed:
            action = "the next experiment is its fresh data"
        elif self.settings.order_selection == "fixed":
            action = "fixed structure: more data"
        else:
            action = f"the next structure search grows from {record.structure.model.label}" \
                if record.structure is not None else "the next selection refits"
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

    def _go(self, source: State, target: State, why: str) -> State:
        self.transitions.append((source.value, target.value, why))
        if self.log is not None:
            self.log(f"{source.value} -> {target.value}: {why}")
        return target



def _spurious(record: IterationRecord, settings: CampaignSettings) -> list[str]:
    """The model's modes classed spurious (a mode its data do not support: the stop would
    take it for a claim), e.g. ``["zero at 4.77 Hz"]``; in band by the class rules, which
    class a mode outside ``settings.band_hz`` out of band first."""
    return [f"{c.mode.kind} at {c.mode.frequency_hz:.3g} Hz"
            for c in classify_modes(record.model, settings.band_hz)
            if c.mode_class == "spurious"]


def confirmation_warning(result: CampaignResult) -> str | None:
    """The warning of a campaign that stopped on a model disagreeing with a confirmation
    dwell, else None: with the refuted dwell a search made advisory (no candidate agreed
    with it, :func:`~identification.search.search_structure`), or with the full
    confirmation it stopped on, which is not judged again once a search carries a refuted
    dwell, nor ever without a structure search (fixed orders, ``criterion =
    "validation"``).

    The ETFE check drops bins of coherence below 0.5 and takes the whole band's Šidák
    family, so a model that merged a near-cancelling pole/zero pair at an anti-resonance can
    pass it and still disagree with the dwell there; the engineer is told
    (``summary.json`` ``warnings`` and the console).

    Examples
    --------
    A campaign that stops on its model's first dwell has nothing to say:

    >>> from identification.records import CampaignResult
    >>> confirmation_warning(CampaignResult(CampaignSettings(), (), False, "iteration limit", ()))
    """
    if not result.reached_threshold or not result.iterations:
        return None
    final = result.iterations[-1]
    advisory = [c for c in (final.validation.checks if final.validation else ())
                if c.name == "dwell" and c.advisory and c.passed is False]
    if advisory:
        return ("the model disagrees with the confirmation dwell that refuted an earlier "
                f"model (max |G_etfe - G| / sigma {advisory[0].statistic:.2f} > "
                f"{advisory[0].bound:.2f} at {advisory[0].frequency_hz:.3g} Hz), as did "
                "every candidate of the search: a mode near there may be merged with a "
                "near-cancelling pair")
    metadata = final.excitation.metadata
    bands = metadata.get("confirm_bands", ())
    if metadata.get("purpose") != CONFIRMATION or not bands:
        return None
    check = dwell_check(result.model, result.experiments, bands)
    if check.passed is not False:
        return None
    return ("the model disagrees with the confirmation dwell it stopped on (max |G_etfe - G| "
            f"/ sigma {check.statistic:.2f} > {check.bound:.2f} at {check.frequency_hz:.3g} Hz, "
            "inside the dwell's bands): a mode near there may be merged with a "
            "near-cancelling pair")


def _met(record: IterationRecord) -> str:
    """The log's reason for a confirmation: the stop target met, and the dwell check's
    disagreement where it failed."""
    if record.validation is None or "dwell" not in record.validation.failed:
        return "stop target met on a valid model"
    check = next(c for c in record.validation.checks  # the stop's, not the search's
                 if c.name == "dwell" and c.passed is False and not c.advisory)
    return ("stop target met, but the model disagrees with the dwell its experiment rode on "
            f"(dwell check {check.statistic:.2f} > {check.bound:.2f} at "
            f"{check.frequency_hz:.3g} Hz)")


def _dwelling(bands: tuple[tuple[float, float], ...]) -> str:
    """The log's note of an experiment's dwell over the designing model's physical modes."""
    if not bands:
        return ""
    return ", then dwells over its physical modes " + ", ".join(
        f"{lo:.3g}-{hi:.3g} Hz" for lo, hi in bands)
