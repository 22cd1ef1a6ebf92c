"""What a campaign records: one :class:`IterationRecord` per iteration, and the
:class:`CampaignResult` that holds them and says why the campaign stopped."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from identification.certification import Certification
from identification.data import Experiment
from identification.excitation import Excitation
from identification.model import PolynomialModel
from identification.reduction import ReducedModel
from identification.residuals import ResidualTests
from identification.search import StructureChoice
from identification.settings import CampaignSettings
from identification.validity import Validation

__all__ = ["CampaignResult", "IterationRecord"]


@dataclass(frozen=True, eq=False)
class IterationRecord:
    """Everything one iteration produced.

    Attributes
    ----------
    index : int
        1-based iteration number.
    excitation : Excitation
        The designed input of this iteration's experiment.
    experiment : Experiment
        The measured record.
    model : PolynomialModel
        The model (ArmaxModel, BjModel, ...) fitted to all experiments so far, this one included.
    f_hz : ndarray
        Frequency grid [Hz] of the uncertainty curves.
    relative_db : ndarray
        20 log10(sigma_G / |G|) on ``f_hz`` [dB].
    weighted_db : ndarray
        ``relative_db`` plus the band weighting [dB].
    max_weighted_db : float
        Largest ``weighted_db`` inside the band of interest [dB].
    worst_frequency_hz : float
        Where that maximum lies [Hz].
    rms_errors : tuple of float
        RMS one-step prediction error on each experiment so far.
    rms_error_all : float
        RMS one-step prediction error on all data so far.
    residuals : ResidualTests
        Whiteness and independence tests of the residuals on all data so far.
    next_duration : float
        Length [s] of the next experiment (0 when there is none); with ``design="optimal"``
        the predicted duration the design needs.
    next_bands : tuple of (float, float)
        Bands [Hz] the next dwell experiment will excite (empty when the campaign stops or
        the next experiment is designed).
    predicted_weighted_db : ndarray or None
        With ``design="optimal"``: the weighted uncertainty on ``f_hz`` [dB] predicted after
        the next experiment, from its realised signal (None otherwise).
    design_reason : str
        With ``design="optimal"``: what was designed, or why no experiment within
        ``max_experiment_duration`` can reach the threshold (then the longest one is run).
    wall_seconds : float
        Wall time of the iteration's processing [s] (not part of the result's identity).
    certification : Certification or None
        The certification of this iteration's model (``stop = "certified"`` only).
    warnings : tuple of str
        What is wrong with this iteration's model: a plant pole outside the unit circle, a
        search that did not converge, an order selection that had to fall back
        (:func:`~identification.structures.model_warnings`). A model with warnings never
        counts as having reached the threshold. Also the notes of
        :func:`~identification.structures.model_notes` (a noise zero held on the unit
        circle), which are shown with them but do not block the threshold.
    fresh_rms_error : float or None
        Validation on fresh data (the paper's Figure 8): RMS one-step prediction error of the
        previous iteration's model on this iteration's experiment, which that model was not
        fitted to (:func:`fresh_validation`; None for iteration 1).
    fresh_fit_percent : float or None
        Simulation fit ``100 (1 - |y - y_sim| / |y - mean y|)`` [%] of the previous model on
        this experiment (None for iteration 1).
    design_crosses_zero : bool
        Whether the designed excitation takes the wheel, from ``settings.bias_momentum``,
        across zero speed (:func:`~identification.excitation.crosses_zero`, checked when the
        excitation is designed, before the experiment runs; False in folders written before
        the check).
    validation : Validation or None
        The validation gate's checks of this iteration's model
        (:func:`~identification.validity.validate`): a model reaches the threshold only if
        it is valid (None in folders written before the gate).
    structure : StructureChoice or None
        With ``order_selection = "auto"``: the candidates' table of the structure search
        (:func:`~identification.search.search_structure`), the chosen one and why.

    Examples
    --------
    The record of a first iteration on a first-order plant:

    >>> from scipy.signal import lfilter
    >>> from identification.campaign_design import design_excitation
    >>> from identification.campaign_fit import evaluate_iteration
    >>> settings = CampaignSettings(na=1, nb=1, nc=0, order_selection="fixed",
    ...                             band_hz=(0.2, 2.0), grid_points=50, white_noise_duration=60.0)
    >>> excitation = design_excitation(1, settings)
    >>> measured = Experiment(excitation.u, lfilter([0.0, 0.05], [1.0, -0.9], excitation.u),
    ...                       excitation.dt)
    >>> record = evaluate_iteration(1, excitation, [measured], settings)
    >>> record.index, record.experiment is measured, record.f_hz.shape, len(record.rms_errors)
    (1, True, (50,), 1)
    >>> bool(0.2 <= record.worst_frequency_hz <= 2.0), record.next_bands
    (True, ())
    """

    index: int
    excitation: Excitation
    experiment: Experiment
    model: PolynomialModel
    f_hz: np.ndarray
    relative_db: np.ndarray
    weighted_db: np.ndarray
    max_weighted_db: float
    worst_frequency_hz: float
    rms_errors: tuple[float, ...]
    rms_error_all: float
    residuals: ResidualTests
    next_bands: tuple[tuple[float, float], ...] = ()
    next_duration: float = 0.0
    wall_seconds: float = 0.0
    certification: Certification | None = None
    predicted_weighted_db: np.ndarray | None = None
    design_reason: str = ""
    warnings: tuple[str, ...] = ()
    fresh_rms_error: float | None = None
    fresh_fit_percent: float | None = None
    design_crosses_zero: bool = False
    validation: Validation | None = None
    structure: StructureChoice | None = None


@dataclass(frozen=True, eq=False)
class CampaignResult:
    """The history of a campaign and why it stopped.

    Attributes
    ----------
    settings : CampaignSettings
    iterations : tuple of IterationRecord
    reached_threshold : bool
        True when the last model's weighted uncertainty is at or below the threshold in band
        and the model is valid (its :attr:`IterationRecord.validation`).
    stop_reason : str
        ``"threshold"``, ``"certified"`` or ``"iteration limit"``.
    transitions : tuple of (str, str, str)
        Every state transition as (from, to, reason).
    reduced : ReducedModel or None
        The reduced plant, when ``settings.reduce``.
    certification : Certification or None
        The final model's certification (``stop = "certified"`` or a SYNTHESIZE state).
    validation : str or None
        The validator's one-line verdict (VALIDATE state), else None.

    Examples
    --------
    A one-iteration history, assembled by hand from :func:`evaluate_iteration`
    (:func:`run_campaign` builds it in practice):

    >>> from scipy.signal import lfilter
    >>> from identification.campaign_design import design_excitation
    >>> from identification.campaign_fit import evaluate_iteration
    >>> settings = CampaignSettings(na=1, nb=1, nc=0, order_selection="fixed",
    ...                             band_hz=(0.2, 2.0), grid_points=50, white_noise_duration=60.0)
    >>> excitation = design_excitation(1, settings)
    >>> measured = Experiment(excitation.u, lfilter([0.0, 0.05], [1.0, -0.9], excitation.u),
    ...                       excitation.dt)
    >>> record = evaluate_iteration(1, excitation, [measured], settings)
    >>> result = CampaignResult(settings, (record,), True, "threshold", ())
    >>> result.model is record.model, result.experiments == [measured]
    (True, True)
    >>> result.experiment_seconds, result.reduced is None
    (60.0, True)
    """

    settings: CampaignSettings
    iterations: tuple[IterationRecord, ...]
    reached_threshold: bool
    stop_reason: str
    transitions: tuple[tuple[str, str, str], ...]
    reduced: ReducedModel | None = None
    certification: Certification | None = None
    validation: str | None = None

    @property
    def model(self) -> PolynomialModel:
        """The final identified model."""
        return self.iterations[-1].model

    @property
    def experiments(self) -> list[Experiment]:
        """Every experiment of the campaign, in order."""
        return [record.experiment for record in self.iterations]

    @property
    def experiment_seconds(self) -> float:
        """Total duration of all experiments [s]."""
        return float(sum(e.duration for e in self.experiments))
