"""The validation gate: may a campaign stop on this model?

A model whose uncertainty is below the threshold has only *reached* something if it is also
valid.  The uncertainty is variance only; a structure too small to hold the truth is biased,
and its variance then means nothing.  Four checks, each a test with a stated false-alarm rate
(the probability that a correct model fails it):

``whiteness``
    Ljung-Box portmanteau p-value >= ``alpha`` and every residual autocorrelation within its
    family-wise (Šidák) bound (:func:`~identification.residuals.residual_tests`): at most
    ``2 alpha`` for a correct model.
``independence``
    Every residual-input cross-correlation at lags ``0..M`` within its family-wise bound:
    ``alpha``.
``etfe``
    Agreement with the nonparametric evidence where it is informative.  The Welch ETFE of the
    data is compared with the *same estimator* applied to the model's noise-free simulation,
    i.e. the ETFE ``D`` of the simulation error ``w = y - G u`` (the estimator is linear in
    ``y``, and its leakage at sharp resonances cancels).  For a correct model ``w`` is noise
    independent of ``u``, so ``D`` is zero-mean, and with ``n`` (``n_eff``) averages and
    ``s^2 = (1 - gamma_uw^2) P_ww / (P_uu (n - 1))`` the ratio ``|D|^2 / s^2`` is
    ``F(2, 2 n - 2)`` (Bendat & Piersol, Random Data, eq. 9.90: the H1 confidence region for
    ``u -> w``); the model's own ``sigma_G^2`` is added to ``s^2``.  Only bins inside the
    band where the data's coherence ``gamma_uy^2 >= COHERENCE_MIN`` (0.5) are judged.  The
    bound is ``k`` sigma, ``k^2`` the ``F(2, 2 n - 2)`` quantile at the Šidák level ``1 - (1
    - alpha)^(1/m)`` over the ``m`` judged bins (``k`` about 3.2 for 50 bins and 25
    averages at alpha = 0.01): family-wise ``alpha`` (less, as neighbouring bins are
    correlated).  A structure too small to hold a mode leaves a bias there that this check
    sees.  The Welch segments are long (:data:`ETFE_SEGMENT_FRACTION`): a merged pair of
    wing modes is wrong over a few hundredths of a hertz, which a coarser ETFE averages
    away; and the bins judged go down to coherence 0.5, because the merged model is wrong
    at the wing's anti-resonance, where the output, hence the coherence, is low.  Where the
    shortest record holds it, the check is also made with segments twice as long (half the
    bin width, half the averages), and the Šidák level is taken over the bins of both
    resolutions together: a zero 1.2 % off that the first resolution's bins straddle shows
    in the second's.
``fresh``
    Fresh-data validation: the previous iteration's model (fitted without this iteration's
    experiment) predicts it one step ahead, within its predicted error, inside the band of
    interest (both models' errors band-pass filtered: a model claims nothing outside the
    band, and a confirmation dwell over a mode at the band's edge reaches past it, where the
    earlier data said little).  The statistic is ``r = (mean e_prev^2 - mean e_now^2) /
    lambda``: how much more the previous model's one-step errors on the new record weigh
    than those of the same structure refitted with it (``lambda`` the refit's noise
    variance).  Measuring against the refit cancels the record's own noise level (a record
    noisier than the earlier ones, as a chirp is through the gyro's quantiser, would fail any
    test against the old ``lambda``).  For a correct structure ``e_prev - e_now = psi^T
    (theta_now - theta_prev)``, so ``r`` is the previous model's error increase ``sum w_i
    chi2(1)`` (``w`` the eigenvalues of ``P^(1/2) G P^(1/2) / lambda``, ``G = mean_t psi_t
    psi_t^T`` on *this* input, ``P`` the previous model's covariance, ``psi`` the gradient of
    the prediction errors), plus the refit's in-sample advantage on the record (the same
    form with the refit's covariance), plus cross terms ``2 mean(e psi^T delta)``.  Bound: the
    ``1 - alpha`` quantile ``q`` of the scaled chi-square with the quadratic part's mean and
    variance (Satterthwaite), plus the cross terms' ``2 z sqrt(q / n)``: false-alarm rate
    about ``alpha``.  The band is soft: the 4th-order Butterworth edges run forwards and
    backwards weigh the error power by 0.25 at the band's edges.  A new record that excites one
    direction the old data hardly saw puts the weight on one or two ``w_i``, and the
    quantile widens towards ``chi2(1)``'s (a ``(s / d) chi2(d)`` bound rejects such correct
    structures several times too often).  A biased structure makes ``r`` exceed what ``P``
    predicts.  Not available in iteration 1 (no fresh data), and a campaign cannot stop
    without it.
``dwell``
    Agreement with the confirmation data where they were designed to look: the ``etfe``
    comparison restricted to the bins inside the newest experiment's confirmation bands
    (its dwell over the designing model's physical modes, chosen before the experiment
    ran), at both resolutions, *every* bin there whatever its coherence, with its own
    Šidák level over those few bins (some 20-40, against some 300 of the whole band; ``k``
    about 3.2 instead of 3.9).  A model that merges a wing zero with an adjacent,
    near-cancelling pole/zero pair into one more heavily damped zero is wrong over a few
    hundredths of a hertz at the anti-resonance, where the coherence is low: the ``etfe``
    check skips those bins or drowns them in the band's family, and this one sees them.
    Made by the campaign only for a model that would otherwise stop
    (:func:`dwell_check`); false-alarm rate ``alpha`` for a correct model.

Whiteness binds every structure but one kind of fit (:func:`whiteness_binds`): a model whose
plant is parametrised apart from its noise model (OE, BJ), fitted to open-loop data.  Its
plant estimate is consistent whatever the noise's colour, and its covariance is Ljung's
sandwich form, which holds for coloured residuals: the two things whiteness guards.  The
check is still made and reported, as advisory.  The campaign fits all data so far, so ``N``
grows with every iteration and the test resolves residual correlations of about ``2.6 /
sqrt(N)``; a gyro's bias instability, a flicker no finite-order rational noise model
matches, then fails every noise model in the end, however right its plant.  ARMAX, whose
noise misfit biases the plant through the shared ``A``, and every closed-loop fit, where the
noise model's error biases any plant, keep the strict rule.

Criteria that suit the output: a model with a noise integrator (an integrated angle) is
judged on increments: the ETFE check differences ``y`` and the simulation before comparing,
and the residual and fresh checks use the one-step prediction errors, which the integrator
already differences.  No check uses a simulation fit, which drifts for such outputs.

The same whiteness, independence and ETFE checks also choose the structure
(:mod:`identification.search` keeps only candidates that pass them), so for the chosen model
their rates are those of a selected model: a correct structure fails them less often than
stated, a wrong one passes more often than an unselected test would.  The fresh-data check is
made on an experiment the model was not fitted to, after the choice, and keeps its rate.

With all five at ``alpha = 0.01`` a correct model fails the gate with probability
``1 - 0.99^5 = 4.9 %`` per iteration were the checks independent, at most ``5 x 1 % = 5 %``
by the union bound whatever their dependence, before the selection above lowers it; a false
alarm costs one more experiment, never a wrong stop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import signal, stats

from identification.data import Experiment
from identification.etfe import etfe
from identification.model import PolynomialModel
from identification.polynomials import Polynomials
from identification.residuals import ResidualTests

__all__ = ["ALPHA", "CHECKS", "COHERENCE_MIN", "ETFE_SEGMENT_FRACTION", "Check", "Validation",
           "dwell_check", "etfe_check", "fresh_check", "residual_checks", "validate",
           "whiteness_binds"]

ALPHA = 0.01
"""Significance level of every check (the false-alarm rate of each, see the module)."""

COHERENCE_MIN = 0.5
"""Magnitude-squared coherence above which an ETFE bin is informative enough to judge.

The ``F(2, 2 n - 2)`` region holds at any coherence; the floor only leaves out bins where
the input barely reaches the output.  At 0.9 the check skipped the anti-resonances, where a
model that merges two close wing modes is wrong."""

ETFE_SEGMENT_FRACTION = 4
"""The ETFE check's Welch segments are the largest power of two not above this fraction of
the shortest experiment (``1/4``: 512 samples, 0.039 Hz bins, for a 120 s record at 20 Hz;
the ETFE's own default of ``1/8`` gives 0.078 Hz, wider than a wing doublet)."""

CHECKS = ("whiteness", "independence", "etfe", "fresh", "dwell")
"""The checks of :class:`Validation`, in order (``dwell`` only where the campaign made it)."""

_OPTIONAL = ("etfe", "dwell")
"""Checks that may have nothing to judge without holding the stop (:attr:`Validation.valid`)."""


@dataclass(frozen=True)
class Check:
    """One check of the gate.

    Attributes
    ----------
    name : str
        One of :data:`CHECKS`.
    passed : bool or None
        None when the check has nothing to judge (no fresh data, no informative ETFE bin).
    statistic, bound : float
        The test statistic and the bound it must stay within (NaN when not applicable).
    frequency_hz : float
        Where an ETFE check is worst [Hz] (NaN for the other checks).
    detail : str
        One line saying what was compared.
    advisory : bool
        Reported, but a failure does not fail the gate (the whiteness of a model
        :func:`whiteness_binds` exempts; a refuted dwell no candidate of a structure search
        agrees with, :func:`identification.search.search_structure`).

    Examples
    --------
    >>> Check("fresh", None, math.nan, math.nan, detail="no fresh data").status
    'n/a'
    >>> Check("whiteness", False, 1e-5, 0.01, advisory=True).status
    'FAIL (advisory)'
    """

    name: str
    passed: bool | None
    statistic: float
    bound: float
    frequency_hz: float = math.nan
    detail: str = ""
    advisory: bool = False

    @property
    def status(self) -> str:
        """``"pass"``, ``"FAIL"`` (``"FAIL (advisory)"``) or ``"n/a"``."""
        if self.passed is None:
            return "n/a"
        return "pass" if self.passed else "FAIL (advisory)" if self.advisory else "FAIL"

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready dict (NaN as None)."""
        return {"name": self.name, "passed": self.passed,
                "statistic": _number(self.statistic), "bound": _number(self.bound),
                "frequency_hz": _number(self.frequency_hz), "detail": self.detail,
                "advisory": self.advisory}


@dataclass(frozen=True)
class Validation:
    """The gate's verdict on one model: its checks, in :data:`CHECKS` order (after a refuted
    confirmation, a search's ``dwell`` check comes before the fresh one, and a stop's own
    ``dwell`` check may follow it).

    Examples
    --------
    >>> v = Validation((Check("whiteness", True, 0.2, 0.01), Check("fresh", None, 0.0, 0.0)))
    >>> v.passed, v.complete, v.failed, v.summary
    (True, False, (), 'whiteness pass, fresh n/a')
    >>> Validation((Check("whiteness", False, 1e-5, 0.01, advisory=True),)).passed
    True
    """

    checks: tuple[Check, ...]

    @property
    def passed(self) -> bool:
        """No check failed (checks with nothing to judge and advisory ones do not count)."""
        return not self.failed

    @property
    def complete(self) -> bool:
        """Every check had something to judge."""
        return all(c.passed is not None for c in self.checks)

    @property
    def valid(self) -> bool:
        """Passed, every check judged but an uninformative ETFE: the model may end a campaign.

        The ETFE is judged only where it is informative (coherence >= :data:`COHERENCE_MIN`
        in band); a record with no such bin (a weak input or a noisy gyro) leaves that check
        with nothing to judge, which must not hold the campaign forever.  The fresh-data
        check must have been made.  So must a ``dwell`` check where it was made, but for a
        dwell band with no bin to judge.
        """
        return self.passed and all(c.passed is not None for c in self.checks
                                   if c.name not in _OPTIONAL)

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the failed checks (advisory ones left out)."""
        return tuple(c.name for c in self.checks if c.passed is False and not c.advisory)

    @property
    def advisory_failures(self) -> tuple[str, ...]:
        """Names of the failed advisory checks (which do not fail the gate).

        Examples
        --------
        >>> Validation((Check("whiteness", False, 1e-5, 0.01, advisory=True),
        ...             Check("etfe", False, 5.0, 3.0))).advisory_failures
        ('whiteness',)
        """
        return tuple(c.name for c in self.checks if c.passed is False and c.advisory)

    @property
    def summary(self) -> str:
        """One line: each check and its status."""
        return ", ".join(f"{c.name} {c.status}" for c in self.checks)

    def check(self, name: str) -> Check:
        """The check called ``name``."""
        return next(c for c in self.checks if c.name == name)

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready dict: ``passed``, ``complete`` and the checks."""
        return {"passed": self.passed, "complete": self.complete,
                "checks": [c.to_dict() for c in self.checks]}


def whiteness_binds(model: PolynomialModel, experiments: Sequence[Experiment]) -> bool:
    """Whether failing the whiteness check fails the gate for ``model`` fitted to
    ``experiments`` (the module docstring says why).

    It does unless the model's plant is parametrised apart from its noise model
    (``SEPARATE_PLANT``: OE, BJ) and every experiment is open loop, which its experimenter
    states as ``metadata["open_loop"] = True`` (a record that does not say so counts as
    closed loop).

    Examples
    --------
    >>> from identification.model import ArmaxModel, BjModel
    >>> bj = BjModel.from_polynomials(b=[0.0, 0.5], f=[1.0, -0.5], dt=0.1)
    >>> armax = ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 0.5], [1.0], dt=0.1)
    >>> free = Experiment(np.ones(4), np.ones(4), 0.1, metadata={"open_loop": True})
    >>> held = Experiment(np.ones(4), np.ones(4), 0.1)
    >>> whiteness_binds(bj, [free]), whiteness_binds(bj, [free, held])
    (False, True)
    >>> whiteness_binds(armax, [free])
    True
    """
    return not (model.SEPARATE_PLANT
                and all(e.metadata.get("open_loop") is True for e in experiments))


def residual_checks(tests: ResidualTests, binds: bool = True) -> tuple[Check, Check]:
    """The whiteness and independence checks from residual tests (whiteness advisory where it
    does not ``binds``, :func:`whiteness_binds`).

    Examples
    --------
    >>> from identification.model import ArmaxModel
    >>> from identification.residuals import residual_tests
    >>> rng = np.random.default_rng(3)
    >>> u, e = rng.standard_normal(2000), 0.1 * rng.standard_normal(2000)
    >>> y = signal.lfilter([0.0, 0.5], [1.0, -0.9], u) + e
    >>> wrong = ArmaxModel.from_polynomials([1.0, -0.8], [0.0, 0.5], [1.0], dt=0.1)
    >>> [c.status for c in residual_checks(residual_tests(wrong, Experiment(u, y, 0.1)))]
    ['FAIL', 'FAIL']
    """
    white = tests.whiteness_passed and tests.autocorrelation_passed
    worst_auto = float(np.max(np.abs(tests.autocorrelation[1:])))
    worst_cross = float(np.max(np.abs(tests.cross_correlation[tests.cross_lags >= 0])))
    return (
        Check("whiteness", bool(white), tests.ljung_box_p_value, tests.alpha,
              detail=f"Ljung-Box p = {tests.ljung_box_p_value:.3g} (>= {tests.alpha:g}), "
                     f"max |r_e| {worst_auto:.3g} (<= {tests.autocorrelation_family_bound:.3g})"
                     + ("" if binds else "; advisory: an open-loop plant apart from its noise "
                                         "model, with the sandwich covariance"),
              advisory=not binds),
        Check("independence", bool(tests.independence_passed), worst_cross,
              tests.cross_correlation_family_bound,
              detail=f"max |r_eu| {worst_cross:.3g} (<= "
                     f"{tests.cross_correlation_family_bound:.3g})"),
    )


def etfe_check(
    model: PolynomialModel,
    experiments: Sequence[Experiment],
    band_hz: tuple[float, float],
    alpha: float = ALPHA,
    coherence_min: float = COHERENCE_MIN,
) -> Check:
    """Compare the model with the ETFE where the data's coherence is high (module docstring).

    Examples
    --------
    The true model passes; a model with its resonance 1 % off fails:

    >>> from identification.model import ArmaxModel
    >>> rng = np.random.default_rng(0)
    >>> a = [1.0, -1.8 * np.cos(0.3), 0.81]
    >>> u = rng.standard_normal(8000)
    >>> y = signal.lfilter([0.0, 0.1], a, u) + 0.01 * rng.standard_normal(8000)
    >>> data = [Experiment(u, y, 0.1)]
    >>> truth = ArmaxModel.from_polynomials(a, [0.0, 0.1], [1.0], dt=0.1)
    >>> etfe_check(truth, data, (0.1, 1.0)).passed
    True
    >>> off = ArmaxModel.from_polynomials([1.0, -1.8 * np.cos(0.303), 0.81], [0.0, 0.1], [1.0],
    ...                                   dt=0.1)
    >>> check = etfe_check(off, data, (0.1, 1.0))
    >>> check.passed, round(check.frequency_hz, 2)
    (False, 0.3)
    """
    return _etfe_family("etfe", model, experiments, [band_hz], alpha, coherence_min,
                        f"with coherence >= {coherence_min:g}",
                        f"no in-band ETFE bin with coherence >= {coherence_min:g}")


def dwell_check(
    model: PolynomialModel,
    experiments: Sequence[Experiment],
    bands_hz: Sequence[Sequence[float]],
    alpha: float = ALPHA,
) -> Check:
    """The ETFE comparison inside the confirmation bands ``bands_hz`` (module docstring).

    Every bin inside a band is judged, whatever its coherence, with the Šidák level over
    those bins of both resolutions alone.

    Examples
    --------
    A resonance at 0.48 Hz and an anti-resonance at 0.32 Hz; the model's zero pair 2 % off
    fails a dwell over the zero, the true model passes it:

    >>> from identification.model import ArmaxModel
    >>> rng = np.random.default_rng(4)
    >>> a = [1.0, -1.8 * np.cos(0.3), 0.81]
    >>> def zeros(w, r=0.98):
    ...     return [0.0, *np.real(np.poly([r * np.exp(1j * w), r * np.exp(-1j * w)]))]
    >>> u = rng.standard_normal(12000)
    >>> y = signal.lfilter(zeros(0.2), a, u) + 0.02 * rng.standard_normal(u.size)
    >>> data = [Experiment(u, y, 0.1)]
    >>> truth = ArmaxModel.from_polynomials(a, zeros(0.2), [1.0], dt=0.1)
    >>> off = ArmaxModel.from_polynomials(a, zeros(0.204), [1.0], dt=0.1)
    >>> band = [(0.29, 0.35)]
    >>> dwell_check(truth, data, band).passed
    True
    >>> check = dwell_check(off, data, band)
    >>> check.passed, round(check.frequency_hz, 2)
    (False, 0.32)
    """
    bands = [(float(lo), float(hi)) for lo, hi in bands_hz]
    where = ", ".join(f"{lo:.3g}-{hi:.3g} Hz" for lo, hi in bands)
    return _etfe_family("dwell", model, experiments, bands, alpha, 0.0,
                        f"in the dwell bands {where}", f"no ETFE bin in the dwell bands {where}")


def _etfe_family(name: str, model: PolynomialModel, experiments: Sequence[Experiment],
                 bands: Sequence[tuple[float, float]], alpha: float, coherence_min: float,
                 judged: str, empty: str) -> Check:
    """The ETFE comparison over the bins of ``bands`` with coherence >= ``coherence_min`` at
    both resolutions, Šidák-corrected over all of them (the ``etfe`` and ``dwell`` checks)."""
    if not model.is_stable:  # its simulation diverges: nothing to compare, and it is wrong
        return Check(name, False, math.inf, math.nan,
                     detail="the plant model is unstable: its simulation diverges")
    increments = model.polynomials.integrator
    measured, errors = [], []
    for e in experiments:
        y = _difference(e.y) if increments else e.y
        simulated = model.simulate(e.u)
        error = _difference(e.y - simulated) if increments else e.y - simulated
        measured.append(Experiment(e.u, y, e.dt))
        errors.append(Experiment(e.u, error, e.dt))
    shortest = min(len(e) for e in experiments)
    nperseg = min(shortest, 2 ** max(int(math.log2(max(shortest // ETFE_SEGMENT_FRACTION, 1))),
                                      4))
    lengths = [nperseg, *([2 * nperseg] if 2 * nperseg <= shortest else [])]
    scores = [s for s in (_etfe_scores(model, measured, errors, n, bands, coherence_min)
                          for n in lengths) if s is not None]
    if not scores:
        return Check(name, None, math.nan, math.nan, detail=empty)
    m = sum(z.size for _, z, _, _ in scores)
    level = -math.expm1(math.log1p(-alpha) / m)  # Sidak: each of m bins at this level
    bounds = [math.sqrt(float(stats.f.isf(level, 2, max(2.0 * averages - 2.0, 1.0))))
              for _, _, averages, _ in scores]
    ranked = [(float(np.max(z)) / k, f, z, k, n)
              for (f, z, _, n), k in zip(scores, bounds, strict=True)]
    # the worst resolution by its ratio alone; a NaN one is the worst (and fails the check)
    ratio, f, z, k, n = max(ranked, key=lambda s: math.inf if math.isnan(s[0]) else s[0])
    worst = int(np.argmax(z))
    where = float(f[worst])
    return Check(name, bool(ratio <= 1.0), float(z[worst]), k, where,
                 detail=f"max |G_etfe - G_model| / sigma = {z[worst]:.2f} at {where:.3g} Hz "
                        f"with {n}-sample segments (<= {k:.2f} over {m} bins of "
                        f"{len(scores)} resolutions {judged})")


def _etfe_scores(model: PolynomialModel, measured: list[Experiment], errors: list[Experiment],
                 nperseg: int, bands: Sequence[tuple[float, float]], coherence_min: float
                 ) -> tuple[np.ndarray, np.ndarray, float, int] | None:
    """The ETFE comparison at one Welch segment length: the judged bins [Hz] (inside one of
    ``bands``, coherence defined and >= ``coherence_min``), each one's ``|D| / s``, the
    averages ``n`` and the segment length (None: no bin to judge)."""
    data, miss = etfe(measured, nperseg=nperseg), etfe(errors, nperseg=nperseg)
    f = data.f_hz
    inside = np.zeros(f.shape, dtype=bool)
    for low, high in bands:
        inside |= (f >= low) & (f <= high)
    judged = (inside & np.isfinite(data.coherence)
              & (np.nan_to_num(data.coherence) >= coherence_min))
    if not judged.any():
        return None
    _, sigma_g = model.frequency_response_uncertainty(f[judged])
    if model.polynomials.integrator:
        sigma_g = sigma_g * np.abs(1.0 - np.exp(-2j * np.pi * f[judged] * model.dt))
    averages = miss.n_effective
    spread = ((1.0 - miss.coherence[judged]) * miss.output_spectrum[judged]
              / (miss.input_spectrum[judged] * max(averages - 1.0, 1.0)))
    z = np.abs(miss.response[judged]) / np.sqrt(spread + sigma_g**2)
    return f[judged], z, float(averages), nperseg


def fresh_check(previous: PolynomialModel | None, current: PolynomialModel,
                experiment: Experiment, alpha: float = ALPHA,
                band_hz: tuple[float, float] | None = None) -> Check:
    """Does ``previous`` predict ``experiment`` (which it was not fitted to) within its error?

    ``previous`` is fitted to all data but ``experiment``: ``current``'s structure, or, where
    that refit cannot be made or is unstable, the previous iteration's own model (the judge
    is named in the check's detail).  ``current`` is fitted to all data, ``experiment``
    included; its one-step error on ``experiment`` is the noise the previous model is
    measured against (so a record noisier than the earlier ones is not held against it).
    With ``band_hz`` both models' errors are judged in that band, the campaign's band of
    interest (a model claims nothing outside it; the edges are soft, -6 dB); ``0 < low <
    high`` with ``low`` below the Nyquist frequency, or ValueError, in iteration 1 too (a
    ``high`` at or above 0.45 of the sample rate makes the band a high pass).

    Examples
    --------
    A model 1 % off in its pole, with a parameter covariance far too small to explain it:

    >>> from dataclasses import replace
    >>> from identification.armax import fit_armax
    >>> rng = np.random.default_rng(2)
    >>> u, e = rng.standard_normal(4000), 0.01 * rng.standard_normal(4000)
    >>> y = signal.lfilter([0.0, 0.5], [1.0, -0.9], u) + signal.lfilter([1.0], [1.0, -0.9], e)
    >>> fresh = Experiment(u, y, 0.1)
    >>> current = fit_armax(fresh, 1, 1, 0)
    >>> wrong = replace(current, a=np.array([1.0, -0.891]))
    >>> fresh_check(current, current, fresh).passed, fresh_check(wrong, current, fresh).passed
    (True, False)
    >>> fresh_check(wrong, current, fresh, band_hz=(0.1, 2.0)).passed
    False
    >>> fresh_check(None, current, fresh).status
    'n/a'
    """
    _check_band(band_hz, experiment.dt)
    if previous is None:
        return Check("fresh", None, math.nan, math.nan, detail="no fresh data (iteration 1)")
    passband = _passband(band_hz, experiment.dt)
    with np.errstate(over="ignore", invalid="ignore"):
        error = _fresh_errors(previous.polynomials, experiment, passband)
        floor = _fresh_errors(current.polynomials, experiment, passband)
        excess = (float(np.mean(error**2)) - float(np.mean(floor**2))) / current.noise_variance
        spread = _spread_weights(previous, experiment, error, passband) / current.noise_variance
        optimism = _spread_weights(current, experiment, floor, passband) / current.noise_variance
    bound = _excess_quantile(spread, optimism, error.size, alpha)
    excess = excess if math.isfinite(excess) else math.inf
    where = "" if band_hz is None else f" in {band_hz[0]:g}-{band_hz[1]:g} Hz"
    return Check("fresh", bool(excess <= bound), excess, bound,
                 detail=f"fresh one-step mean-square error{where} of {previous.label} above "
                        f"the refitted model's, / noise variance = {excess:.3g} (<= "
                        f"{bound:.3g}; predicted from the parameter errors "
                        f"{float(np.sum(spread) + np.sum(optimism)):.3g})")


def _check_band(band_hz: tuple[float, float] | None, dt: float) -> None:
    """Refuse a band with no pass band at sample time ``dt``: ``0 < low < high`` and ``low``
    below the Nyquist frequency (a ``high`` at or above 0.9 of it makes a high pass)."""
    if band_hz is None:
        return
    try:
        low, high = (float(edge) for edge in band_hz)
    except (TypeError, ValueError):
        low = high = math.nan
    if not (0.0 < low < high and low < 0.5 / dt):
        raise ValueError(f"band_hz must be (low, high) in Hz with 0 < low < high and low below "
                         f"the Nyquist frequency {0.5 / dt:.6g} Hz, got {band_hz!r}")


def _passband(band_hz: tuple[float, float] | None, dt: float) -> np.ndarray | None:
    """Second-order sections of a Butterworth pass band ``band_hz`` (4th-order edges; a high
    pass where the band reaches 0.45 of the sample rate), or None for the whole spectrum.
    Run forwards and backwards its power gain is ``|H|^4``: 1 well inside the band, 0.25 at
    its edges (-6 dB), 0.06 a tenth of the band's top above it."""
    if band_hz is None:
        return None
    nyquist = 0.5 / dt
    low, high = band_hz[0] / nyquist, band_hz[1] / nyquist
    if high >= 0.9:
        return signal.butter(4, low, btype="highpass", output="sos")
    return signal.butter(4, [low, high], btype="bandpass", output="sos")


def _fresh_errors(p: Polynomials, experiment: Experiment,
                  passband: np.ndarray | None = None) -> np.ndarray:
    """One-step prediction errors ``D (1 - q^-1)^i / C (A y - B / F u)`` from rest, in the
    pass band (zero-phase filtered) where one is given."""
    plant_error = signal.lfilter(p.a, [1.0], experiment.y) - signal.lfilter(p.b, p.f,
                                                                            experiment.u)
    errors = signal.lfilter(p.noise_denominator, p.c, plant_error)[p.start:]
    return errors if passband is None else signal.sosfiltfilt(passband, errors)


def _spread_weights(model: PolynomialModel, experiment: Experiment, error: np.ndarray,
                    passband: np.ndarray | None) -> np.ndarray:
    """Eigenvalues ``w`` of ``P^(1/2) G P^(1/2)``, ``G = mean_t psi_t psi_t^T``: the one-step
    error's mean-square change on this record from the parameter error is ``sum w_i
    chi2(1)`` (``psi`` the errors' gradient, by forward differences; ``P`` the covariance,
    its negative eigenvalues, if any, taken as 0).  ``[nan]`` where the gradient or the
    covariance is not finite."""
    p = model.polynomials
    theta, covariance = p.vector(), model.parameter_covariance
    if theta.size == 0 or not np.any(covariance):
        return np.zeros(0)
    steps = 1e-7 * np.maximum(np.abs(theta), 1e-3)
    gradient = np.empty((theta.size, error.size))
    for index, step in enumerate(steps):
        moved = theta.copy()
        moved[index] += step
        gradient[index] = (_fresh_errors(p.with_vector(moved), experiment, passband)
                           - error) / step
    if not (np.all(np.isfinite(gradient)) and np.all(np.isfinite(covariance))):
        return np.array([math.nan])  # no law to judge by: the check fails (_excess_quantile)
    values, vectors = np.linalg.eigh(0.5 * (covariance + covariance.T))
    root = vectors * np.sqrt(np.clip(values, 0.0, None))  # a covariance not quite PSD
    return np.linalg.svd(root.T @ gradient, compute_uv=False) ** 2 / error.size


def _excess_quantile(spread: np.ndarray, optimism: np.ndarray, n: int, alpha: float) -> float:
    """The ``1 - alpha`` quantile of the fresh excess of a correct structure.

    The excess is the previous model's error increase ``sum w_i chi2(1)`` (``w`` its
    ``spread``), plus the refit's in-sample advantage on the record (mean ``sum
    optimism``, the same form), plus the cross terms ``2 mean(e psi^T delta)``, about
    normal with variance ``4 / n`` times the quadratic part.  The quadratic part's mean
    ``m`` and variance ``v`` are matched by ``g chi2(h)``, ``g = v / 2 m``, ``h = 2 m^2 /
    v`` (Satterthwaite's approximation; with ``d`` equal weights it is the exact ``(m / d)
    chi2(d)``, and one dominant weight gives the wide ``chi2(1)``); its quantile ``q`` gets
    the cross terms' ``2 z sqrt(q / n)`` on top (a short record, ``n sum w`` small, is then
    judged mainly on them).  Zero where there is no parameter error to expect, 0 (the check
    fails) where the weights are not finite.

    Examples
    --------
    Four equal weights and a long record: the exact ``(m / 4) chi2(4)`` quantile.

    >>> q = _excess_quantile(np.full(4, 0.25), np.zeros(0), 10**12, 0.01)
    >>> math.isclose(q, 0.25 * stats.chi2.ppf(0.99, 4), rel_tol=1e-5)
    True
    >>> _excess_quantile(np.array([math.nan]), np.zeros(0), 1000, 0.01)
    0.0
    """
    weights = np.concatenate((spread, optimism))
    mean = float(np.sum(weights))
    if not (math.isfinite(mean) and mean > 0.0):
        return 0.0
    dof = 1.0 / float(np.sum((weights / mean) ** 2))  # m^2 / sum w^2, safe from underflow
    quantile = mean / dof * float(stats.chi2.ppf(1.0 - alpha, dof))
    return quantile + 2.0 * float(stats.norm.ppf(1.0 - alpha)) * math.sqrt(quantile / n)


def validate(
    model: PolynomialModel,
    experiments: Sequence[Experiment],
    residuals: ResidualTests,
    band_hz: tuple[float, float],
    previous: PolynomialModel | None = None,
    alpha: float = ALPHA,
) -> Validation:
    """Run every check of the gate on ``model`` (fitted to ``experiments``).

    ``previous`` is fitted to all experiments but the last (None in iteration 1), as
    :func:`fresh_check` says; ``residuals`` are the model's residual tests on ``experiments``.
    Whiteness is advisory where :func:`whiteness_binds` says it does not bind.

    Examples
    --------
    >>> from identification.model import ArmaxModel
    >>> from identification.residuals import residual_tests
    >>> rng = np.random.default_rng(1)
    >>> u = rng.standard_normal(6000)
    >>> y = signal.lfilter([0.0, 0.5], [1.0, -0.9], u) + 0.01 * rng.standard_normal(6000)
    >>> data = [Experiment(u, y, 0.1)]
    >>> truth = ArmaxModel.from_polynomials([1.0, -0.9], [0.0, 0.5], [1.0, -0.9], dt=0.1,
    ...                                     noise_variance=1e-4)
    >>> v = validate(truth, data, residual_tests(truth, data), (0.1, 1.0))
    >>> v.summary, v.valid
    ('whiteness pass, independence pass, etfe pass, fresh n/a', False)
    """
    _check_band(band_hz, experiments[-1].dt)
    whiteness, independence = residual_checks(residuals, whiteness_binds(model, experiments))
    return Validation((whiteness, independence,
                       etfe_check(model, experiments, band_hz, alpha),
                       fresh_check(previous, model, experiments[-1], alpha, band_hz)))


def _difference(x: np.ndarray) -> np.ndarray:
    """``x(k) - x(k - 1)`` from rest."""
    return signal.lfilter([1.0, -1.0], [1.0], x)


def _number(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None
