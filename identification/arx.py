"""ARX estimation ``A(q) y(t) = B(q) u(t - nk) + e(t)`` (MATLAB ``arx``): linear least squares.

The ARX criterion is quadratic in the parameters, so :func:`fit_arx` is the ARMAX fit with
``nc = 0``, whose Hannan-Rissanen start already is the least-squares solution (the search
then confirms it in one step). Same data forms as ARMAX: several experiments jointly, each
conditioned on its own first ``max(na, nb + nk - 1)`` samples.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from identification.armax import fit_armax
from identification.data import Experiment
from identification.model import ArxModel

__all__ = ["fit_arx"]


def fit_arx(
    data: Experiment | Sequence[Experiment],
    na: int = 8,
    nb: int = 8,
    nk: int = 1,
    *,
    integrator: bool = False,
) -> ArxModel:
    """Estimate ``A(q) y(t) = B(q) u(t - nk) + e(t)`` by least squares.

    Parameters
    ----------
    data : Experiment or sequence of Experiment
        Estimation data (means removed).
    na : int
        Order of A (>= 0).
    nb : int
        Number of B coefficients (>= 1).
    nk : int
        Input delay in samples (>= 0).
    integrator : bool
        Noise model ``1 / (A (1 - q^-1))`` (ARIX): least squares on the differenced records.

    Returns
    -------
    ArxModel

    Examples
    --------
    >>> import numpy as np
    >>> from scipy import signal
    >>> rng = np.random.default_rng(0)
    >>> u, e = rng.standard_normal(2000), 0.05 * rng.standard_normal(2000)
    >>> y = signal.lfilter([0.0, 0.5], [1.0, -0.9], u) + signal.lfilter([1.0], [1.0, -0.9], e)
    >>> np.round(fit_arx(Experiment(u, y, dt=0.1), 1, 1).parameters, 2).tolist()
    [-0.9, 0.5]
    """
    model = fit_armax(data, na, nb, 0, nk, integrator=integrator)
    return ArxModel(**{f.name: getattr(model, f.name) for f in dataclasses.fields(model)})
