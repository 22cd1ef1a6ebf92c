"""Certification of an identified model for control: is the model good enough to close a loop on?

A controller designed from the identified plant ``G`` gives a complementary sensitivity ``T``.
The loop stays stable for every plant of the 95 % confidence region of the delta method when

    |T(f)| k sigma_G(f) / |G(f)| < 1  at every frequency,  k = sqrt(chi2_2(0.95)) = 2.448,

(the small-gain theorem on the multiplicative error ``(G_true - G) / G``, whose magnitude the
2-D Gaussian of Re/Im of ``G`` keeps within ``k sigma_G`` with 95 % probability when the two
directions have equal variance; with unequal ones ``sigma_G`` (the root of the trace / 2) is
the RMS over directions, see :func:`robust_index_curve`).  The maximum over the grid is the
*robust stability index*.  This module holds the seam between the identification campaign
and the controller synthesis: the campaign only sees a :data:`Certifier` (a callable from a
model to a :class:`Certification`), built elsewhere (``acs``) and passed to
:func:`identification.run_campaign`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from identification.model import ArmaxModel

__all__ = ["ROBUST_K", "Certification", "Certifier", "robust_index_curve"]

ROBUST_K = math.sqrt(-2.0 * math.log(0.05))
"""``sqrt(chi2_2(0.95))``: the radius, in standard deviations, of the 95 % region in 2-D."""


@dataclass(frozen=True, eq=False)
class Certification:
    """Whether a controller designed from a model meets every requirement, and why not.

    Attributes
    ----------
    certified : bool
        Every requirement met (margins, flexible mode, actuator, robust index < 1).
    f_hz : ndarray
        Frequency grid [Hz].
    complementary_sensitivity : ndarray
        ``|T(f)|`` of the controller designed from the model, on ``f_hz``.
    index : ndarray
        ``|T| k sigma_G / |G|`` on ``f_hz`` (``k`` = :data:`ROBUST_K`).
    reasons : tuple of str
        One line per failed requirement; empty when certified.

    Examples
    --------
    >>> f = np.array([0.1, 1.0])
    >>> c = Certification(False, f, np.array([1.0, 0.5]), np.array([0.2, 1.3]),
    ...                   ("robust stability index 1.3 >= 1",))
    >>> c.robust_index, c.worst_frequency_hz
    (1.3, 1.0)
    >>> Certification.from_dict(c.to_dict()).reasons
    ('robust stability index 1.3 >= 1',)
    """

    certified: bool
    f_hz: np.ndarray
    complementary_sensitivity: np.ndarray
    index: np.ndarray
    reasons: tuple[str, ...] = ()

    @property
    def robust_index(self) -> float:
        """The robust stability index: the largest ``index`` on the grid."""
        return float(np.max(self.index))

    @property
    def worst_frequency_hz(self) -> float:
        """Where the index is largest [Hz]."""
        return float(self.f_hz[int(np.argmax(self.index))])

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready document (lists of floats), the inverse of :meth:`from_dict`."""
        return {"certified": bool(self.certified), "robust_index": self.robust_index,
                "f_hz": self.f_hz.tolist(),
                "complementary_sensitivity": self.complementary_sensitivity.tolist(),
                "index": self.index.tolist(), "reasons": list(self.reasons)}

    @classmethod
    def from_dict(cls, document: Mapping[str, Any]) -> Certification:
        """Rebuild a certification written by :meth:`to_dict`."""
        return cls(bool(document["certified"]), np.asarray(document["f_hz"], dtype=float),
                   np.asarray(document["complementary_sensitivity"], dtype=float),
                   np.asarray(document["index"], dtype=float),
                   tuple(str(r) for r in document["reasons"]))


Certifier = Callable[[ArmaxModel], Certification]
"""Designs a controller from a model and certifies it (built by ``acs``, called by the loop)."""


def robust_index_curve(model: ArmaxModel, f_hz: Any, complementary: Any) -> np.ndarray:
    """``|T(f)| k sigma_G(f) / |G(f)|`` of ``model`` on ``f_hz``.

    Parameters
    ----------
    model : ArmaxModel
        The identified plant ``G`` and its parameter covariance.
    f_hz : array_like
        Frequencies [Hz] below the Nyquist frequency of ``model.dt``.
    complementary : array_like
        ``|T|`` (or complex ``T``) of the closed loop on ``f_hz``.

    Examples
    --------
    A static gain of 2 known to 10 % (sigma of b = 0.2) under ``|T| = 0.5``: the index is
    ``0.5 x 2.448 x 0.1`` at every frequency:

    >>> model = ArmaxModel(np.array([1.0]), np.array([0.0, 2.0]), np.array([1.0]), 1, 1.0,
    ...                    1.0, np.array([[0.04]]), 1.0, 100)
    >>> robust_index_curve(model, [0.1, 0.3], [0.5, 0.5]).round(4)
    array([0.1224, 0.1224])
    """
    f = np.asarray(f_hz, dtype=float)
    response, sigma = model.frequency_response_uncertainty(f)
    return np.abs(np.asarray(complementary)) * ROBUST_K * sigma / np.abs(response)
