"""Fit any structure by name: the dispatch the campaign, order selection and CLI share.

``fit_structure(data, "bj", {"nb": 4, "nc": 2, "nd": 2, "nf": 4, "nk": 1})`` calls
:func:`~identification.output_error.fit_bj`, and so on for ``"armax"``, ``"arx"`` and
``"oe"``; :func:`structure_orders` picks each structure's orders out of a full set.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from identification.armax import fit_armax
from identification.arx import fit_arx
from identification.data import Experiment
from identification.model import MODEL_CLASSES, PolynomialModel
from identification.output_error import fit_bj, fit_oe
from identification.pem import MAX_ROOT_RADIUS, roots_at_limit

__all__ = ["ORDER_NAMES", "STRUCTURES", "fit_structure", "model_notes", "model_warnings",
           "structure_orders"]

STRUCTURES = ("armax", "bj", "oe", "arx")
"""The structure names, as in ``[identification] structure``."""

ORDER_NAMES = {name: (*(f"n{p}" for p in cls.FREE), "nk") for name, cls in MODEL_CLASSES.items()}
"""The orders each structure takes, in its fit function's argument order."""


def structure_orders(structure: str, orders: Mapping[str, int]) -> dict[str, int]:
    """The orders of ``structure`` out of a mapping that holds (at least) all of them.

    Examples
    --------
    >>> structure_orders("oe", {"na": 2, "nb": 3, "nc": 1, "nd": 1, "nf": 2, "nk": 1})
    {'nb': 3, 'nf': 2, 'nk': 1}
    """
    return {name: int(orders[name]) for name in ORDER_NAMES[_known(structure)]}


def fit_structure(data: Experiment | Sequence[Experiment], structure: str,
                  orders: Mapping[str, int], integrator: bool = False) -> PolynomialModel:
    """Fit ``structure`` with ``orders`` (see :func:`structure_orders`).

    Raises ValueError for an unknown structure, an integrator with OE (no noise model) and
    whatever the fit refuses (orders the data cannot support, named).

    Examples
    --------
    >>> import numpy as np
    >>> from scipy import signal
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(1000)
    >>> y = signal.lfilter([0.0, 0.5], [1.0, -0.9], u) + 0.01 * rng.standard_normal(1000)
    >>> m = fit_structure(Experiment(u, y, 0.1), "oe", {"nb": 1, "nf": 1, "nk": 1})
    >>> type(m).__name__, np.round(m.parameters, 2).tolist()
    ('OeModel', [0.5, -0.9])
    >>> fit_structure(Experiment(u, y, 0.1), "oe", {"nb": 1, "nf": 1, "nk": 1}, True)
    Traceback (most recent call last):
    ...
    ValueError: noise_integrator: structure 'oe' has no noise model to hold it; use 'bj' or 'armax'
    """
    chosen = structure_orders(structure, orders)
    if structure == "armax":
        return fit_armax(data, chosen["na"], chosen["nb"], chosen["nc"], chosen["nk"],
                         integrator=integrator)
    if structure == "arx":
        return fit_arx(data, chosen["na"], chosen["nb"], chosen["nk"], integrator=integrator)
    if structure == "bj":
        return fit_bj(data, chosen["nb"], chosen["nc"], chosen["nd"], chosen["nf"],
                      chosen["nk"], integrator=integrator)
    if integrator:
        raise ValueError("noise_integrator: structure 'oe' has no noise model to hold it; "
                         "use 'bj' or 'armax'")
    return fit_oe(data, chosen["nb"], chosen["nf"], chosen["nk"])


def model_warnings(model: PolynomialModel) -> list[str]:
    """What a user must be told about a fitted model: instability and non-convergence.

    A model with either has not "reached" anything, whatever its uncertainty says.

    Examples
    --------
    >>> from identification.model import ArmaxModel
    >>> model_warnings(ArmaxModel.from_polynomials([1.0, -1.11], [0.0, 1.0], [1.0], 1.0))
    ['model has a plant pole outside the unit circle (|z| = 1.11): unstable']
    """
    out = []
    if not model.is_stable:
        radius = float(np.max(np.abs(model.poles())))
        out.append(f"model has a plant pole outside the unit circle (|z| = {radius:.4g}): "
                   "unstable")
    if not model.converged:
        out.append(f"model fit did not converge ({model.termination} after "
                   f"{model.iterations} iterations)")
    return out


def model_notes(model: PolynomialModel) -> list[str]:
    """What a user is told about a fitted model that does not make it wrong: a noise zero
    held on the unit circle.

    A root of C at the search's limit (``MAX_ROOT_RADIUS``) is a constrained optimum: the
    noise model says the disturbance vanishes at that frequency, which is right when the
    noise is integrated like the plant (white noise on the output of an integrating plant
    gives ``C = A``, with A's root at z = 1) and wrong for an over-differenced output
    (``noise_integrator`` on a record that is not integrated). The plant and its band are
    still valid; C's own covariance is not.

    Examples
    --------
    >>> from identification.model import ArmaxModel
    >>> model_notes(ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0],
    ...                                         [1.0, -MAX_ROOT_RADIUS], 1.0))[0][:58]
    'noise model C has a zero on the unit circle (z = 1, held a'
    """
    pinned = roots_at_limit(model.c)
    if not pinned.size:
        return []
    where = ", ".join(f"z = {z.real:.4g}" if abs(z.imag) < 1e-9 else
                      f"|z| = {abs(z):.6g} at {np.angle(z) / (2 * np.pi * model.dt):.4g} Hz"
                      for z in pinned)
    return [f"noise model C has a zero on the unit circle ({where}, held at the search's "
            f"limit |z| = {MAX_ROOT_RADIUS}): the model says the disturbance vanishes there "
            "(right for noise integrated like the plant; check noise_integrator is not "
            "over-differencing the output)"]


def _known(structure: str) -> str:
    if structure not in STRUCTURES:
        raise ValueError(f"structure must be one of {', '.join(STRUCTURES)}, got {structure!r}")
    return structure
