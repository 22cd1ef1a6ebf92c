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

__all__ = ["FRACTION_BITS", "DeltaAngleQuantizer"]

FRACTION_BITS = 24
_ONE = 1 << FRACTION_BITS
_HALF = 1 << (FRACTION_BITS - 1)
_BLOCK = 4096  # outputs per int64 cumulative sum
_LIMIT = 2.0**26  # largest |delta angle| [LSB]: _BLOCK * _LIMIT * _ONE stays below 2**63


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
        self._residual: np.ndarray | list[int] | None = None

    def reset(self) -> None:
        """Forget the carried residual."""
        self._residual = None

    def __call__(self, angles: np.ndarray) -> np.ndarray:
        """Quantize ``angles`` (M, k) [rad], continuing from the previous call.

        Raises
        ------
        ValueError
            If a delta angle reaches 2**26 LSB (the fixed-point accumulator's range).
        """
        if np.any(np.abs(angles) >= _LIMIT * self.lsb):
            raise ValueError(f"delta angles must stay below {_LIMIT * self.lsb:g} rad "
                             "(2**26 LSB) per output sample to be quantized")
        fixed = np.rint(angles / self.lsb * _ONE).astype(np.int64)
        if self._residual is None:
            self._residual = np.zeros(fixed.shape[1:], dtype=np.int64)
        self._residual = np.asarray(self._residual, dtype=np.int64)
        counts = np.empty_like(fixed)
        for start in range(0, len(fixed), _BLOCK):
            running = self._residual + np.cumsum(fixed[start:start + _BLOCK], axis=0)
            whole = (running + _HALF) >> FRACTION_BITS
            counts[start:start + _BLOCK] = np.diff(whole, axis=0, prepend=0)
            self._residual = running[-1] - whole[-1] * _ONE
        return counts * self.lsb

    def carried(self, k: int) -> list[int]:
        """The residuals carried to the next output, ``k`` plain ints: the list :meth:`one`
        updates in place (a compiled stream, :mod:`gyro.stream`, updates it the same way).

        Examples
        --------
        >>> q = DeltaAngleQuantizer(1.0)
        >>> state = q.carried(1)
        >>> q.one([0.4]), state
        ([0.0], [6710886])
        """
        if not isinstance(self._residual, list):
            self._residual = ([0] * k if self._residual is None
                              else self._residual.tolist())
        return self._residual

    def one(self, angles: list[float]) -> list[float]:
        """Quantize one output (a list of k angles [rad]) in plain integers: the same numbers
        as ``self(np.array([angles]))[0]`` without the array overhead (a gyro stepped once per
        control period).

        Examples
        --------
        >>> q = DeltaAngleQuantizer(1.0)
        >>> [q.one([0.4]) for _ in range(3)]
        [[0.0], [1.0], [0.0]]
        """
        residual = self.carried(len(angles))
        out = []
        for i, angle in enumerate(angles):
            if not abs(angle) < _LIMIT * self.lsb:
                raise ValueError(f"delta angles must stay below {_LIMIT * self.lsb:g} rad "
                                 "(2**26 LSB) per output sample to be quantized")
            running = residual[i] + round(angle / self.lsb * _ONE)
            whole = (running + _HALF) >> FRACTION_BITS
            residual[i] = running - whole * _ONE
            out.append(whole * self.lsb)
        return out
