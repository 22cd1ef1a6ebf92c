"""Rounding of delta angles to the delta-angle LSB with the residual carried forward.

The sensor's accumulator is modelled in fixed point with :data:`FRACTION_BITS` bits below the
delta-angle LSB: each delta angle is first rounded to that resolution, the residual of the
previous output is added, and the output is the nearest whole number of LSB; what is left
over (less than half an LSB) is carried into the next output.  Integer arithmetic makes the
result independent of how a record is split into pieces, and the sum of the outputs never
drifts from the accumulated true angle by more than half an LSB plus ``2**-(FRACTION_BITS+1)``
LSB per sample.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FRACTION_BITS", "LIMIT_LSB", "DeltaAngleQuantizer"]

FRACTION_BITS = 24
LIMIT_LSB = 2.0**26
"""Largest |delta angle| [LSB] (the delta-angle word): ``_BLOCK * LIMIT_LSB * 2**FRACTION_BITS``
stays below 2**63."""
_ONE = 1 << FRACTION_BITS
_HALF = 1 << (FRACTION_BITS - 1)
_BLOCK = 4096  # outputs per int64 cumulative sum


class DeltaAngleQuantizer:
    """Stateful rounding of delta angles [rad] to whole LSBs.

    Parameters
    ----------
    lsb : float
        Delta-angle LSB [rad].

    Examples
    --------
    >>> q = DeltaAngleQuantizer(1.0)
    >>> q(np.array([[0.4], [0.4], [0.4]])).ravel().tolist()
    [0.0, 1.0, 0.0]
    """

    def __init__(self, lsb: float):
        self.lsb = float(lsb)
        self._residual: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the carried residual."""
        self._residual = None

    def __call__(self, angles: np.ndarray) -> np.ndarray:
        """Quantize ``angles`` (M, k) [rad], continuing from the previous call.

        Raises
        ------
        ValueError
            If a delta angle reaches :data:`LIMIT_LSB` (the fixed-point accumulator's range).
        """
        if np.any(np.abs(angles) >= LIMIT_LSB * self.lsb):
            raise ValueError(f"delta angles must stay below {LIMIT_LSB * self.lsb:g} rad "
                             f"({LIMIT_LSB:.0f} LSB) per output sample to be quantized")
        fixed = np.rint(angles / self.lsb * _ONE).astype(np.int64)
        if self._residual is None:
            self._residual = np.zeros(fixed.shape[1:], dtype=np.int64)
        counts = np.empty_like(fixed)
        for start in range(0, len(fixed), _BLOCK):
            running = self._residual + np.cumsum(fixed[start:start + _BLOCK], axis=0)
            whole = (running + _HALF) >> FRACTION_BITS
            counts[start:start + _BLOCK] = np.diff(whole, axis=0, prepend=0)
            self._residual = running[-1] - whole[-1] * _ONE
        return counts * self.lsb
