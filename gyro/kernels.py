"""The gyro's fast path: the compiled form where it was built, else the readable Python form.

One switch, ``SATID_PURE_PYTHON=1`` in the environment (read once, at import), makes this
module take the Python form even where the extension (``gyro/_stream.c``) was built; the
choice is :data:`COMPILED`.  ``acs.kernels`` makes the same choice (:mod:`tomlconfig.extensions`).

Examples
--------
>>> step = DeltaAngleOutput([1.0], None, [[0.0, 0.0, 0.0]], 1.0, quantize=True)
>>> step.output([[0.4, 0.6, -0.4]], 1, 0)
[0.0, 1.0, 0.0]
"""

from __future__ import annotations

import functools

from gyro import stream_output
from gyro.quantizer import FRACTION_BITS, LIMIT_LSB
from tomlconfig.extensions import PURE_PYTHON, extension

__all__ = ["COMPILED", "PURE_PYTHON", "DeltaAngleOutput"]

_stream = extension("gyro._stream")
COMPILED = _stream is not None
"""True where the compiled form runs."""

DeltaAngleOutput = stream_output.DeltaAngleOutput if _stream is None else functools.partial(
    _stream.DeltaAngleOutput, fraction_bits=FRACTION_BITS, limit=LIMIT_LSB)
"""One streamed gyro output (:class:`gyro.stream_output.DeltaAngleOutput`, or compiled)."""
