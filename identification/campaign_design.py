"""What each iteration of the automated campaign excites, and on which frequency grid.

Iteration 1 is band-limited white noise, iteration 2 a log chirp over the band
(:func:`design_excitation`); every later one either dwell chirps over the bands still uncertain
(:func:`next_dwell_bands`, sized by :func:`next_dwell_duration`, ``design = "heuristic"``) or
the least-costly stepped dwell of :mod:`identification.input_design` (:func:`optimal_design`,
``design = "optimal"``).  The state machine in :mod:`identification.loop` decides *whether*
another experiment is run; this module says *what* it is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from identification.certification import ROBUST_K, Certification
from identification.data import Experiment
from identification.excitation import (
    MIN_PERIODS,
    ActuatorLimits,
    Excitation,
    SpeedLimits,
    amplitude_limit,
    dwell_chirp,
    log_chirp,
    white_noise,
)
from identification.input_design import ExperimentDesign, design_experiment
from identification.model import PolynomialModel
from identification.modes import physical_modes
from identification.records import IterationRecord
from identification.settings import CampaignSettings
from identification.weighting import band_weighting, uncertain_bands

CONFIRM_WIDTH = 0.1
"""Half-width of a confirmation dwell's band around each physical mode, relative to its
frequency: two wing modes the model merged lie within a few per cent of the merged one."""

CONFIRM_MARGIN = 0.05
"""A model's mode counts as dwelt over when the band +- this share of its frequency lies
inside one of its experiment's confirmation bands (:func:`confirms`)."""

CONFIRM_SHARE = 0.5
"""Share of a designed dwell experiment's duration spent over the designing model's physical
modes (its confirmation bands); the log chirp of iteration 2 gives them
:data:`CONFIRM_CHIRP_SHARE`."""

CONFIRM_CHIRP_SHARE = 0.25
"""Share of iteration 2's duration dwelling over iteration 1's physical modes after the log
chirp."""

__all__ = [
    "CONFIRMATION",
    "CONFIRM_CHIRP_SHARE",
    "CONFIRM_MARGIN",
    "CONFIRM_SHARE",
    "CONFIRM_WIDTH",
    "band_energy",
    "confirmation_bands",
    "confirms",
    "crossing_warning",
    "design_excitation",
    "dwell_duration",
    "dwelt_over",
    "frequency_grid",
    "next_dwell_bands",
    "next_dwell_duration",
    "optimal_design",
]

CONFIRMATION = "confirmation"
"""``metadata["purpose"]`` of a confirmation dwell's excitation."""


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
    confirm: Sequence[tuple[float, float]] = (),
) -> Excitation:
    """Design the input of iteration ``index`` (1-based).

    1: white noise over the band; 2: log chirp over the band; later: dwell chirps over
    ``bands`` (the worst first), one after the other, sharing ``experiment_duration`` equally
    (a band whose lowest frequency needs a longer record, ``MIN_PERIODS / f_lo``, gets it).
    ``confirm`` (the designing model's :func:`confirmation_bands`) adds dwell chirps over
    them after the rest: :data:`CONFIRM_CHIRP_SHARE` of iteration 2's duration,
    :data:`CONFIRM_SHARE` of a later one's (all of it with no ``bands``: a confirmation
    dwell); ``metadata["confirm_bands"]`` lists them for :func:`confirms`.

    Parameters
    ----------
    index : int
        Iteration number, >= 1.
    settings : CampaignSettings
        Its ``dt`` is the control period the signal is held over.
    bands : sequence of (float, float)
        Uncertain bands [Hz] for a dwell experiment (``bands`` or ``confirm`` is required for
        ``index >= 3``).
    duration : float, optional
        Length of a dwell experiment [s] (default ``settings.experiment_duration``).
    confirm : sequence of (float, float)
        Bands [Hz] around the designing model's physical modes (ignored at iteration 1).

    Examples
    --------
    >>> s = CampaignSettings(white_noise_duration=60.0)
    >>> e = design_excitation(1, s)
    >>> e.kind, e.duration, e.metadata["iteration"]
    ('white', 60.0, 1)
    >>> design_excitation(3, s, [(0.7, 0.9)]).kind
    'dwell_chirp'
    >>> e = design_excitation(2, s, confirm=[(0.7, 0.9)])
    >>> e.kind, e.duration, e.metadata["confirm_bands"]
    ('log_chirp', 240.0, [[0.7, 0.9]])
    """
    limits = settings.limits()
    dt = settings.dt
    band = _playable(settings.band_hz, dt)
    confirm = [_playable(b, dt) for b in confirm]
    if index == 1:
        rng = np.random.default_rng([settings.seed, index])
        excitation = white_noise(band, settings.white_noise_duration, dt, limits, rng)
    elif index == 2:
        length = settings.chirp_duration
        # the chirp keeps the periods its lowest frequency needs: a short one dwells less
        share = max(min(_whole(CONFIRM_CHIRP_SHARE * length, dt), length - _shortest(band, dt)),
                    0.0) if confirm else 0.0
        confirm = confirm if share > 0.0 else []
        excitation = log_chirp(band, length - share, dt, limits)
        if confirm:
            excitation = _joined(excitation, _dwell_sequence(confirm, share, dt, limits))
    else:
        if not bands and not confirm:
            raise ValueError(f"iteration {index} is a dwell experiment and needs bands")
        length = settings.experiment_duration if duration is None else duration
        share = 0.0 if not confirm else _whole(CONFIRM_SHARE * length, dt) if bands else length
        parts = [_dwell_sequence(bands, length - share, dt, limits)] if bands else []
        if confirm:
            parts.append(_dwell_sequence(confirm, share, dt, limits))
        excitation = parts[0] if len(parts) == 1 else _joined(*parts)
    metadata = {**excitation.metadata, "iteration": index}
    if confirm and index > 1:
        metadata["confirm_bands"] = [list(b) for b in confirm]
    return replace(excitation, metadata=metadata)


def confirms(record: IterationRecord, settings: CampaignSettings) -> bool:
    """Whether the iteration's experiment dwelt over every physical in-band mode of its model.

    True when each mode's band +- :data:`CONFIRM_MARGIN` lies inside one of the experiment's
    ``metadata["confirm_bands"]`` (the designing model's modes +- :data:`CONFIRM_WIDTH`);
    False for an experiment with none, or a model with no physical mode in band.

    Examples
    --------
    A well-determined 1 Hz resonance, dwelt over at 0.91-1.1 Hz, or with 1 Hz near the edge:

    >>> from types import SimpleNamespace
    >>> from identification.model import ArmaxModel
    >>> root = np.exp(2 * np.pi * 0.05 * (-0.02 + 1j))
    >>> m = ArmaxModel.from_polynomials(np.real(np.poly([root, np.conj(root)])), [0.0, 1.0],
    ...                                 [1.0], dt=0.05)
    >>> m = replace(m, parameter_covariance=1e-12 * np.eye(3))
    >>> def record(bands):
    ...     return SimpleNamespace(model=m, excitation=SimpleNamespace(
    ...         metadata={"confirm_bands": bands}))
    >>> confirms(record([[0.91, 1.1]]), CampaignSettings())
    True
    >>> confirms(record([[0.98, 1.2]]), CampaignSettings())
    False

    A 9.2 Hz mode, within 5 % of 0.95 x Nyquist, counts when the dwell reaches that top:

    >>> root = np.exp(2 * np.pi * 0.05 * 9.2 * (-0.02 + 1j))
    >>> m = ArmaxModel.from_polynomials(np.real(np.poly([root, np.conj(root)])), [0.0, 1.0],
    ...                                 [1.0], dt=0.05)
    >>> m = replace(m, parameter_covariance=1e-12 * np.eye(3))
    >>> confirms(record([[7.92, 9.5]]), CampaignSettings(band_hz=(0.05, 9.8)))
    True
    """
    return dwelt_over(record.model, record.excitation.metadata.get("confirm_bands", ()),
                      settings.band_hz, settings.dt)


def dwelt_over(model: PolynomialModel, bands: Sequence[Sequence[float]],
               band_hz: tuple[float, float], dt: float) -> bool:
    """Whether the dwell ``bands`` [Hz] hold every physical mode of ``model`` in ``band_hz``
    (each +- :data:`CONFIRM_MARGIN`, clipped where the dwells are, below Nyquist for the
    sample period ``dt`` [s]): :func:`confirms` on the parts of a record it reads.

    Examples
    --------
    >>> from identification.model import ArmaxModel
    >>> root = np.exp(2 * np.pi * 0.05 * (-0.02 + 1j))
    >>> m = ArmaxModel.from_polynomials(np.real(np.poly([root, np.conj(root)])), [0.0, 1.0],
    ...                                 [1.0], dt=0.05)
    >>> m = replace(m, parameter_covariance=1e-12 * np.eye(3))
    >>> dwelt_over(m, [(0.91, 1.1)], (0.05, 5.0), 0.05), dwelt_over(m, [], (0.05, 5.0), 0.05)
    (True, False)
    """
    modes = physical_modes(model, band_hz)
    margin = 1.0 + CONFIRM_MARGIN
    top = _playable_top(dt)  # the dwell bands are clipped there too
    return bool(modes) and all(
        any(lo <= mode.frequency_hz / margin and min(mode.frequency_hz * margin, top) <= hi
            for lo, hi in bands)
        for mode in modes)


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


def next_dwell_bands(record: IterationRecord, settings: CampaignSettings
                     ) -> tuple[tuple[float, float], ...]:
    """Where the next dwell chirps go [Hz], from the iteration just assessed.

    With a certification (``stop = "certified"``): where its robust index is above 1; else
    where the weighted uncertainty is above the threshold; else (below it) around the worst
    in-band point, or the frequency where the ETFE check failed.  At most
    ``settings.max_bands`` bands, each clipped so that a chirp can be sampled at ``dt``.

    Examples
    --------
    A first-order plant seen through 60 s of white noise and output noise a fifth of its
    output: its uncertainty is above a -40 dB threshold over the whole band, so the dwell
    goes over the whole band:

    >>> from scipy.signal import lfilter
    >>> from identification.campaign_fit import evaluate_iteration
    >>> settings = CampaignSettings(na=1, nb=1, nc=0, order_selection="fixed",
    ...                             band_hz=(0.2, 2.0), grid_points=50, white_noise_duration=60.0,
    ...                             threshold_db=-40.0)
    >>> excitation = design_excitation(1, settings)
    >>> rng = np.random.default_rng(0)
    >>> y = lfilter([0.0, 0.05], [1.0, -0.9], excitation.u)
    >>> noisy = Experiment(excitation.u, y + 0.2 * np.std(y) * rng.standard_normal(y.size), 0.05)
    >>> record = evaluate_iteration(1, excitation, [noisy], settings)
    >>> bool(record.max_weighted_db > settings.threshold_db)
    True
    >>> [(round(lo, 3), round(hi, 3)) for lo, hi in next_dwell_bands(record, settings)]
    [(0.2, 2.0)]
    """
    bands: list[tuple[float, float]] = []
    certification = record.certification
    if certification is not None:
        bands = uncertain_bands(certification.f_hz, _index_db(certification), 0.0,
                                max_bands=settings.max_bands,
                                band_hz=settings.band_hz)
    if not bands:
        bands = uncertain_bands(record.f_hz, record.weighted_db, settings.threshold_db,
                                max_bands=settings.max_bands,
                                band_hz=settings.band_hz)
    if not bands:  # below the threshold: excite where the model is worst
        centre = record.worst_frequency_hz
        if record.validation is not None and "etfe" in record.validation.failed:
            where = record.validation.check("etfe").frequency_hz
            centre = where if math.isfinite(where) else centre  # NaN: an unstable model
        bands = [(centre / 1.1, centre * 1.1)]
    return tuple(_playable(band, settings.dt) for band in bands)


def confirmation_bands(record: IterationRecord, settings: CampaignSettings
                       ) -> tuple[tuple[float, float], ...]:
    """The bands [Hz] of a confirmation dwell: each physical in-band mode of the iteration's
    model +- :data:`CONFIRM_WIDTH`, overlapping bands merged, lowest first (empty when the
    model has no physical mode in band).

    Examples
    --------
    A model with a 1 Hz resonance and a 0.7 Hz anti-resonance, both well determined:

    >>> from types import SimpleNamespace
    >>> from identification.model import ArmaxModel
    >>> def pair(f, zeta, dt=0.05):
    ...     r = np.exp(2 * np.pi * f * dt * (-zeta + 1j * np.sqrt(1 - zeta**2)))
    ...     return np.real(np.poly([r, np.conj(r)]))
    >>> m = ArmaxModel.from_polynomials(pair(1.0, 0.02), np.r_[0.0, pair(0.7, 0.02)], [1.0],
    ...                                 dt=0.05)
    >>> m = replace(m, parameter_covariance=1e-12 * np.eye(5))
    >>> bands = confirmation_bands(SimpleNamespace(model=m), CampaignSettings())
    >>> [(round(lo, 3), round(hi, 3)) for lo, hi in bands]
    [(0.636, 0.77), (0.909, 1.1)]
    """
    width = 1.0 + CONFIRM_WIDTH
    centres = sorted(mode.frequency_hz for mode in physical_modes(record.model, settings.band_hz))
    bands: list[tuple[float, float]] = []
    for f in centres:
        low, high = f / width, f * width
        if bands and low <= bands[-1][1]:
            bands[-1] = (bands[-1][0], high)
        else:
            bands.append((low, high))
    return tuple(_playable(band, settings.dt) for band in bands)


def next_dwell_duration(record: IterationRecord, experiments: Sequence[Experiment],
                        bands: Sequence[tuple[float, float]], settings: CampaignSettings
                        ) -> float:
    """The next dwell experiment's length [s]: fixed, or sized for the worst band.

    With ``adaptive_duration`` the first (worst) band gets :func:`dwell_duration` for the
    excess of the weighted uncertainty over the threshold (or of the robust index over 1),
    every band the same share, the total clipped to ``[experiment_duration,
    max_experiment_duration]``; without it, ``experiment_duration``.

    Examples
    --------
    The record of :func:`next_dwell_bands`' example, 14.4 dB above its threshold:

    >>> from scipy.signal import lfilter
    >>> from identification.campaign_fit import evaluate_iteration
    >>> settings = CampaignSettings(na=1, nb=1, nc=0, order_selection="fixed",
    ...                             band_hz=(0.2, 2.0), grid_points=50, white_noise_duration=60.0,
    ...                             threshold_db=-40.0, adaptive_duration=True)
    >>> excitation = design_excitation(1, settings)
    >>> rng = np.random.default_rng(0)
    >>> y = lfilter([0.0, 0.05], [1.0, -0.9], excitation.u)
    >>> noisy = Experiment(excitation.u, y + 0.2 * np.std(y) * rng.standard_normal(y.size), 0.05)
    >>> record = evaluate_iteration(1, excitation, [noisy], settings)
    >>> bands = next_dwell_bands(record, settings)
    >>> bool(record.max_weighted_db - settings.threshold_db > 14.0)
    True
    >>> next_dwell_duration(record, [noisy], bands, settings)
    268.75
    >>> next_dwell_duration(record, [noisy], bands, replace(settings, adaptive_duration=False))
    120.0
    """
    if not settings.adaptive_duration:
        return settings.experiment_duration
    excess = record.max_weighted_db - settings.threshold_db
    if record.certification is not None and record.certification.robust_index > 1.0:
        excess = 20.0 * math.log10(record.certification.robust_index)
    one = dwell_duration(experiments, bands[0], excess, settings)
    total = one * len(bands)
    return min(max(total, settings.experiment_duration),
               settings.max_experiment_duration)


def optimal_design(record: IterationRecord, experiments: Sequence[Experiment],
                   settings: CampaignSettings) -> ExperimentDesign:
    """The least-costly experiment that should bring the uncertainty to the stop target.

    ``stop = "threshold"``: the weighted uncertainty at the threshold in the band;
    ``stop = "certified"``: the robust index ``|T| k sigma_G / |G|`` below 1 wherever the
    certification evaluates it, i.e. ``20 log10(sigma_G / |G|) <= -20 log10(k |T|)``.
    The design itself is :func:`~identification.input_design.design_experiment`'s.

    Examples
    --------
    The record of :func:`next_dwell_bands`' example; its stepped dwell is 173 s long:

    >>> from scipy.signal import lfilter
    >>> from identification.campaign_fit import evaluate_iteration
    >>> settings = CampaignSettings(na=1, nb=1, nc=0, order_selection="fixed",
    ...                             band_hz=(0.2, 2.0), grid_points=50, white_noise_duration=60.0,
    ...                             threshold_db=-40.0, design="optimal")
    >>> excitation = design_excitation(1, settings)
    >>> rng = np.random.default_rng(0)
    >>> y = lfilter([0.0, 0.05], [1.0, -0.9], excitation.u)
    >>> noisy = Experiment(excitation.u, y + 0.2 * np.std(y) * rng.standard_normal(y.size), 0.05)
    >>> record = evaluate_iteration(1, excitation, [noisy], settings)
    >>> design = optimal_design(record, [noisy], settings)
    >>> design.excitation.kind, round(design.duration, 6)
    ('stepped_dwell', 173.1)
    """
    if record.certification is not None:
        target = _certified_target(record.certification, record.f_hz)
    else:
        weight = band_weighting(record.f_hz, settings.band_hz,
                                settings.rolloff_decades)
        low, high = settings.band_hz
        inside = (record.f_hz >= low) & (record.f_hz <= high)
        target = np.where(inside, settings.threshold_db - weight, np.nan)
    return design_experiment(record.model, experiments, settings,
                             record.f_hz, target)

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
    joined = _joined(*parts)
    return replace(joined, metadata={"bands_hz": [list(b) for b in bands], **joined.metadata})


def _joined(*parts: Excitation) -> Excitation:
    """The parts played one after the other: the first one's kind and the widest band."""
    u = np.concatenate([p.u for p in parts])
    low = min(p.band_hz[0] for p in parts)
    high = max(p.band_hz[1] for p in parts)
    metadata = {"parts": [dict(p.metadata) for p in parts]}
    return Excitation(u, parts[0].dt, parts[0].kind, (low, high), metadata)


def _whole(seconds: float, dt: float) -> float:
    """``seconds`` rounded to whole periods ``dt``."""
    return round(seconds / dt) * dt


def _shortest(band: tuple[float, float], dt: float) -> float:
    """Shortest record [s] a chirp over ``band`` may have (whole periods ``dt``)."""
    return math.ceil(MIN_PERIODS / band[0] / dt) * dt


def _playable(band: tuple[float, float], dt: float) -> tuple[float, float]:
    """Clip a band below :func:`_playable_top` so that a chirp can be sampled at ``dt``."""
    top = _playable_top(dt)
    low, high = band
    return (min(low, top / 1.2), min(high, top))


def _playable_top(dt: float) -> float:
    """The highest frequency a chirp sampled at ``dt`` may reach: 0.95 x Nyquist [Hz]."""
    return 0.95 * 0.5 / dt

