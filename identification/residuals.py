"""Residual analysis of an identified model: whiteness and independence tests (MATLAB ``resid``).

The residuals are the one-step prediction errors from the first sample whose regressors are all
measured; each experiment's means are removed and lagged products never pair samples of two
experiments.  The verdicts hold their level: family-wise (Sidak) bounds over the lags tested
(lags 1..M for whiteness, 0..M for independence), and the Ljung-Box statistic with
``M - n_c`` degrees of freedom (the noise-only parameters).  The pointwise bounds are those
MATLAB's ``resid`` draws.

Notes
-----
The statistics, the bounds (Ljung, *System Identification*, eq. 16.63) and the Monte Carlo
behind the degrees of freedom: docs/identification.md#residual-tests.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from identification.data import Experiment, as_experiments

__all__ = ["ResidualTests", "residual_tests"]


@dataclass(frozen=True, eq=False)
class ResidualTests:
    """Correlations of the residuals, their confidence bounds and the test verdicts.

    Attributes
    ----------
    auto_lags : ndarray of int, shape (M + 1,)
        Lags 0..M of the autocorrelation [samples].
    autocorrelation : ndarray, shape (M + 1,)
        Normalised residual autocorrelation ``r_e(k)`` (``r_e(0) = 1``).
    cross_lags : ndarray of int, shape (2 M + 1,)
        Lags -M..M of the cross-correlation [samples]; positive = past inputs.
    cross_correlation : ndarray, shape (2 M + 1,)
        Normalised residual-input cross-correlation ``r_eu(tau)``.
    autocorrelation_bound, cross_correlation_bound : float
        Pointwise ``1 - alpha`` bounds (what MATLAB ``resid`` draws).
    autocorrelation_family_bound, cross_correlation_family_bound : float
        Family-wise ``1 - alpha`` bounds used for the verdicts.
    ljung_box : float
        Ljung-Box statistic Q over lags 1..M.
    ljung_box_dof : int
        Its chi-square degrees of freedom, ``M - n_c - n_d``.
    ljung_box_p_value : float
        ``P(chi^2 > Q)``.
    whiteness_passed, autocorrelation_passed, independence_passed, passed : bool
        Ljung-Box p-value >= alpha; every ``|r_e(k)|``, k = 1..M, within the family bound;
        every ``|r_eu(tau)|``, tau = 0..M, within the family bound; all three.
    n_samples : int
        Residual samples used, over all experiments.
    alpha : float
        Significance level of every test.

    Examples
    --------
    The true model of simulated ARX data leaves its white driving noise as residuals:

    >>> from scipy.signal import lfilter
    >>> from identification.model import ArmaxModel
    >>> rng = np.random.default_rng(3)
    >>> u, e = rng.standard_normal(1000), 0.1 * rng.standard_normal(1000)
    >>> y = lfilter([0.0, 0.5], [1.0, -0.9], u) + lfilter([1.0], [1.0, -0.9], e)
    >>> truth = ArmaxModel.from_polynomials([1.0, -0.9], [0.0, 0.5], [1.0], dt=0.1)
    >>> tests = residual_tests(truth, Experiment(u, y, dt=0.1), max_lag=5)
    >>> tests.auto_lags.tolist(), tests.cross_lags[[0, -1]].tolist(), tests.n_samples
    ([0, 1, 2, 3, 4, 5], [-5, 5], 999)
    >>> float(tests.autocorrelation[0]), tests.ljung_box_dof, tests.alpha, tests.passed
    (1.0, 5, 0.01, True)
    """

    auto_lags: np.ndarray
    autocorrelation: np.ndarray
    cross_lags: np.ndarray
    cross_correlation: np.ndarray
    autocorrelation_bound: float
    cross_correlation_bound: float
    autocorrelation_family_bound: float
    cross_correlation_family_bound: float
    ljung_box: float
    ljung_box_dof: int
    ljung_box_p_value: float
    whiteness_passed: bool
    autocorrelation_passed: bool
    independence_passed: bool
    passed: bool
    n_samples: int
    alpha: float


def residual_tests(
    model: Any,
    data: Experiment | Sequence[Experiment],
    max_lag: int = 25,
    alpha: float = 0.01,
) -> ResidualTests:
    """Test the model's one-step prediction errors for whiteness and independence of the input.

    Parameters
    ----------
    model : ArmaxModel
        Any model with ``residuals(list_of_experiments) -> list of arrays`` and polynomial
        arrays ``a``, ``b`` and ``c`` in powers of ``q^-1`` (``a`` and ``c`` monic; their orders
        set the Ljung-Box degrees of freedom, ``a`` and ``b`` the conditioning samples).
    data : Experiment or sequence of Experiment
        Data to test on (estimation or, better, validation data).
    max_lag : int
        Largest lag M [samples], 1 <= M < shortest experiment minus ``k0``, and M > n_a + n_c.
    alpha : float
        Significance level, 0 < alpha < 1 (MATLAB draws 99 % bounds: alpha = 0.01).

    Returns
    -------
    ResidualTests
        Formulas, bounds and verdicts are given in the module docstring.

    Raises
    ------
    ValueError
        If ``max_lag`` or ``alpha`` is out of range, or the model returns residuals of the
        wrong length.

    Examples
    --------
    A model whose residuals are exactly the white noise that drove the data passes:

    >>> from types import SimpleNamespace
    >>> rng = np.random.default_rng(1)
    >>> data = Experiment(rng.standard_normal(2000), rng.standard_normal(2000), dt=0.05)
    >>> truth = SimpleNamespace(a=np.ones(1), b=np.ones(1), c=np.ones(1),
    ...                         residuals=lambda d: [d[0].y])
    >>> result = residual_tests(truth, data, max_lag=10)
    >>> result.passed, result.ljung_box_dof, round(result.autocorrelation_bound, 4)
    (True, 10, 0.0576)
    """
    experiments = as_experiments(data)
    polynomials = getattr(model, "polynomials", None)
    start = (polynomials.start if polynomials is not None
             else max(len(model.a), len(model.b)) - 1)
    max_lag = _max_lag(max_lag, min(len(e) for e in experiments) - start)
    alpha = _alpha(alpha)
    dof = max_lag - (len(model.c) - 1) - (len(getattr(model, "d", (1.0,))) - 1)
    if dof < 1:
        raise ValueError(
            f"max_lag must exceed n_c + n_d = {max_lag - dof} of the model (Ljung-Box degrees "
            f"of freedom max_lag - n_c - n_d must be >= 1), got max_lag={max_lag}"
        )
    residuals = _residual_arrays(model, experiments)
    errors = [e[start:] - e[start:].mean() for e in residuals]
    inputs = [x.u[start:] - x.u[start:].mean() for x in experiments]
    n = sum(e.size for e in errors)

    auto_lags = np.arange(max_lag + 1)
    cross_lags = np.arange(-max_lag, max_lag + 1)
    r_e = _pooled_covariance(errors, errors, auto_lags, n)
    r_u = _pooled_covariance(inputs, inputs, auto_lags, n)
    r_eu = _pooled_covariance(errors, inputs, cross_lags, n)
    scale_e = r_e[0] if r_e[0] > 0 else 1.0
    scale_u = r_u[0] if r_u[0] > 0 else 1.0
    rho_e, rho_u = r_e / scale_e, r_u / scale_u
    rho_eu = r_eu / np.sqrt(scale_e * scale_u)

    bartlett = 1.0 - auto_lags[1:] / (max_lag + 1)
    p = rho_e[0] * rho_u[0] + 2.0 * float(np.sum(bartlett * rho_e[1:] * rho_u[1:]))
    cross_sd = np.sqrt(max(p, 0.0) / n)
    auto_sd = 1.0 / np.sqrt(n)
    z = float(stats.norm.ppf(1.0 - alpha / 2.0))
    z_auto = _family_quantile(alpha, max_lag)
    z_cross = _family_quantile(alpha, max_lag + 1)

    pair_counts = np.array([sum(max(e.size - k, 0) for e in errors) for k in auto_lags[1:]])
    q = float(n * (n + 2) * np.sum(rho_e[1:] ** 2 / pair_counts))
    p_value = float(stats.chi2.sf(q, dof))
    whiteness = p_value >= alpha
    auto_ok = bool(np.all(np.abs(rho_e[1:]) <= z_auto * auto_sd))
    independent = bool(np.all(np.abs(rho_eu[max_lag:]) <= z_cross * cross_sd))
    return ResidualTests(
        auto_lags=auto_lags,
        autocorrelation=rho_e,
        cross_lags=cross_lags,
        cross_correlation=rho_eu,
        autocorrelation_bound=float(z * auto_sd),
        cross_correlation_bound=float(z * cross_sd),
        autocorrelation_family_bound=float(z_auto * auto_sd),
        cross_correlation_family_bound=float(z_cross * cross_sd),
        ljung_box=q,
        ljung_box_dof=dof,
        ljung_box_p_value=p_value,
        whiteness_passed=whiteness,
        autocorrelation_passed=auto_ok,
        independence_passed=independent,
        passed=whiteness and auto_ok and independent,
        n_samples=n,
        alpha=alpha,
    )


def _max_lag(max_lag: int, shortest: int) -> int:
    if isinstance(max_lag, bool) or not isinstance(max_lag, int | np.integer):
        raise ValueError(f"max_lag must be an integer, got {max_lag!r}")
    if not 1 <= max_lag < shortest:
        raise ValueError(
            f"max_lag must be between 1 and {shortest - 1} (the shortest experiment's residual "
            f"count minus 1), got {max_lag}"
        )
    return int(max_lag)


def _alpha(alpha: float) -> float:
    if not (isinstance(alpha, int | float) and 0.0 < alpha < 1.0):
        raise ValueError(f"alpha must be a significance level in (0, 1), got {alpha!r}")
    return float(alpha)


def _residual_arrays(model: Any, experiments: list[Experiment]) -> list[np.ndarray]:
    residuals = model.residuals(experiments)
    arrays = [np.asarray(r, dtype=float) for r in residuals]
    for index, (r, experiment) in enumerate(zip(arrays, experiments, strict=True)):
        if r.shape != (len(experiment),):
            raise ValueError(
                f"model.residuals returned shape {r.shape} for data[{index}] of length "
                f"{len(experiment)}"
            )
    return arrays


def _pooled_covariance(
    first: list[np.ndarray], second: list[np.ndarray], lags: np.ndarray, n: int
) -> np.ndarray:
    """``sum_i sum_t first_i(t) second_i(t - lag) / n`` for each lag, within experiments only."""
    total = np.zeros(lags.size)
    for x, w in zip(first, second, strict=True):
        for index, lag in enumerate(lags):
            if lag >= 0:
                total[index] += np.dot(x[lag:], w[: w.size - lag])
            else:
                total[index] += np.dot(x[: x.size + lag], w[-lag:])
    return total / n


def _family_quantile(alpha: float, count: int) -> float:
    """Normal quantile giving ``count`` independent two-sided tests a joint level 1 - alpha."""
    return float(stats.norm.ppf(0.5 * (1.0 + (1.0 - alpha) ** (1.0 / count))))
