"""One output of the streamed gyro on numpy arrays: the readable form of its per-period step.

Output ``m`` of a :class:`gyro.stream.GyroStream` is ``Q(E sum_s c_s x[end - S + s] + n_m)``:
the input rows weighted by the gyro's response, the scale-factor and misalignment matrix ``E``,
the output's noise ``n_m`` and the gyro's :class:`~gyro.quantizer.DeltaAngleQuantizer` ``Q``.
:mod:`gyro.kernels` runs the compiled form (``gyro/_stream.c``, the same arithmetic on plain
doubles and integers) where it was built, else this one; the two agree within one LSB (the
weighted sums are associated differently; ``tests/test_gyro_stream.py``).

Examples
--------
>>> step = DeltaAngleOutput([0.5, 0.5], None, [[0.0, 0.0, 0.0]], 1.0, quantize=False)
>>> step.output([[1.0, 2.0, 3.0], [3.0, 2.0, 1.0]], 2, 0)
[2.0, 2.0, 2.0]
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gyro.quantizer import DeltaAngleQuantizer

__all__ = ["DeltaAngleOutput"]


class DeltaAngleOutput:
    """The per-output arithmetic of a streamed gyro, with the quantizer's carried residual.

    Parameters
    ----------
    weights : sequence of float
        The ``S`` input weights ``c`` [rad per rad/s], oldest sample first.
    errors : sequence of 9 floats or None
        ``E`` row by row (None: the identity).
    noise : sequence of rows of 3 floats
        The noise angle of each output [rad].
    lsb : float
        Delta-angle LSB [rad].
    quantize : bool
        Round to whole LSBs with the residual carried (else the output is the angle).
    """

    def __init__(self, weights: Sequence[float], errors: Sequence[float] | None,
                 noise: Sequence[Sequence[float]], lsb: float, quantize: bool):
        self._weights = np.array(weights, dtype=float)
        self._errors = np.eye(3) if errors is None else np.reshape(errors, (3, 3))
        self._noise = np.array(noise, dtype=float).reshape(-1, 3)
        self._quantizer = DeltaAngleQuantizer(lsb) if quantize else None

    def output(self, recent: list[list[float]], end: int, m: int) -> list[float]:
        """Output ``m`` [rad] from the input rows ``recent[end - S:end]`` [rad/s]."""
        window = np.array(recent[end - len(self._weights):end], dtype=float)
        angle = self._errors @ (self._weights @ window) + self._noise[m]
        if self._quantizer is not None:
            angle = self._quantizer(angle[None])[0]
        return angle.tolist()
