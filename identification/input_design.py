"""Least-costly experiment design: the shortest experiment that brings the uncertainty down.

The information an experiment adds and the uncertainty it predicts are first-order theory of
the prediction-error method (:mod:`identification.information`); the programme that chooses
the tones is :mod:`identification.design_programme`.

:func:`design_experiment` solves the least-costly design problem on a frequency grid:
minimise the duration ``T`` over the seconds ``T_k`` spent at candidate frequencies ``f_k``
such that ``g_j^H (I_0 + T R + sum_k T_k p a_k^2 M_k)^-1 g_j <= gamma_j`` at every grid
frequency of the band (convex: a matrix-fractional function of the ``T_k``), with
``sum_k T_k <= T``.  The experiment is a stepped dwell (:func:`identification.stepped.
stepped_dwell`): one tone after the other, each at the peak ``a_k`` the torque and momentum
limits allow (:func:`~identification.stepped.tone_limit`), carrying ``p a_k^2`` per second at
``f_k`` (``p = 8 / pi^2`` for the square waves of a torque command).  Time-sharing keeps all of
the peak limit for every tone; a multisine shares it between its tones (the earlier design
realised one, with crest factors 2.2-2.8, i.e. a quarter of the power of a dwell chirp).  The
dwell is realised, its information recomputed *from the realised signal* (harmonics included),
and the time scaled up until the realised experiment meets the target.  When no experiment
within ``max_experiment_duration`` can, the design is the longest one that minimises the
worst ratio, and says so.

:mod:`identification.time_bound` solves the same programme for a lower bound on the time *any*
input within the peak limit needs (its energy per second is at most the peak squared).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from identification.data import Experiment
from identification.design_programme import DesignProgramme
from identification.excitation import Excitation
from identification.information import input_information, predicted_uncertainty
from identification.model import ArmaxModel
from identification.settings import CampaignSettings

__all__ = [
    "DESIGN_MARGIN_DB",
    "ExperimentDesign",
    "design_experiment",
]

DESIGN_MARGIN_DB = 1.0
"""The design aims this far below the target [dB]: the refitted model moves a little."""

_ROUNDS = 5


@dataclass(frozen=True, eq=False)
class ExperimentDesign:
    """A designed experiment and what it is predicted to achieve.

    Attributes
    ----------
    excitation : Excitation
        The realised stepped dwell (``kind="stepped_dwell"``).
    duration : float
        Its length [s].
    f_hz : ndarray
        Frequency grid [Hz] of the prediction.
    predicted_relative_db : ndarray
        Predicted ``20 log10(sigma_G / |G|)`` after the experiment, from the realised signal.
    target_db : ndarray
        The relative uncertainty aimed at on ``f_hz`` [dB] (NaN outside the band).
    feasible : bool
        False when the realised experiment is predicted to miss the target somewhere: no
        experiment within ``max_experiment_duration`` meets it, and the design is the
        longest one, with the largest worst-case margin.
    reason : str
        One line saying what was designed and, when infeasible, why.

    Examples
    --------
    See :func:`design_experiment`.
    """

    excitation: Excitation
    duration: float
    f_hz: np.ndarray
    predicted_relative_db: np.ndarray
    target_db: np.ndarray
    feasible: bool
    reason: str


def design_experiment(
    model: ArmaxModel,
    experiments: Sequence[Experiment],
    settings: CampaignSettings,
    f_hz: np.ndarray,
    target_db: np.ndarray,
) -> ExperimentDesign:
    """The shortest stepped dwell after which the predicted uncertainty meets ``target_db``.

    Parameters
    ----------
    model : ArmaxModel
        The current model (fitted to ``experiments``).
    experiments : sequence of Experiment
        The data so far (for the noise information per sample).
    settings : CampaignSettings
        Band, limits, ``dt`` and ``max_experiment_duration``.
    f_hz : ndarray
        Frequency grid [Hz] of the prediction.
    target_db : ndarray
        Allowed ``20 log10(sigma_G / |G|)`` on ``f_hz`` [dB]; NaN where unconstrained.  The
        design aims :data:`DESIGN_MARGIN_DB` below it.

    Returns
    -------
    ExperimentDesign

    Examples
    --------
    A first-order plant after a short white-noise record; the target asks for 10 dB less
    uncertainty than the model has:

    >>> from identification.armax import fit_armax
    >>> from scipy import signal
    >>> rng = np.random.default_rng(0)
    >>> u = 0.007 * np.sign(rng.standard_normal(1200))
    >>> y = signal.lfilter([0.0, 1.0], [1.0, -0.9], u) + 1e-3 * rng.standard_normal(1200)
    >>> data = [Experiment(u, y, 0.05)]
    >>> model = fit_armax(data, 1, 1, 1)
    >>> s = CampaignSettings(na=1, nb=1, nc=1, band_hz=(0.2, 2.0), grid_points=40)
    >>> f = np.geomspace(0.2, 2.0, 40)
    >>> G, sigma = model.frequency_response_uncertainty(f)
    >>> target = 20 * np.log10(sigma / np.abs(G)) - 10.0
    >>> design = design_experiment(model, data, s, f, target)
    >>> design.feasible, bool(np.all(design.predicted_relative_db <= target + 1e-9))
    (True, True)
    >>> design.excitation.kind, bool(np.max(np.abs(design.excitation.u)) <= s.torque_limit)
    ('stepped_dwell', True)
    """
    f = np.asarray(f_hz, dtype=float)
    limit = np.asarray(target_db, dtype=float) - DESIGN_MARGIN_DB
    constrained = np.isfinite(limit)
    if not np.any(constrained):
        raise ValueError("target_db must be finite at one frequency at least")
    problem = DesignProgramme.build(model, experiments, settings, f[constrained],
                                    limit[constrained])
    loss = 1.0
    for _ in range(_ROUNDS):
        duration, seconds, feasible = problem.solve(problem.energy_rate / loss)
        excitation = problem.realise(duration, seconds)
        added = (input_information(model, excitation.u)
                 + len(excitation) * problem.noise_rate)
        gain, sigma = predicted_uncertainty(model, added, f)
        relative = 20.0 * np.log10(sigma / gain)
        shortfall = float(np.max(relative[constrained] - limit[constrained]))
        if shortfall <= 0.0 or not feasible:
            break
        loss *= 10.0 ** (shortfall / 10.0) * 1.02
    worst = float(np.max(relative[constrained] - limit[constrained] - DESIGN_MARGIN_DB))
    feasible = worst <= 0.0
    tones = len(excitation.metadata["tones"])
    if feasible:
        reason = (f"optimal stepped dwell of {excitation.duration:g} s ({tones} tones), "
                  f"predicted worst margin {-worst:.1f} dB below target")
    else:
        reason = (f"infeasible within max_experiment_duration "
                  f"{settings.max_experiment_duration:g} s: the longest experiment "
                  f"({tones} tones) is predicted to stay {worst:.1f} dB above target")
    return ExperimentDesign(excitation, excitation.duration, f, relative, np.asarray(target_db),
                            feasible, reason)
