"""Overlapping segments that cover a whole record, for Welch spectra in which no sample is lost.

``scipy.signal.welch`` steps its segments from the first sample and leaves out the samples
after the last whole step (up to a segment's worth at the end of each record).  Here the
record is padded with zeros and segments of ``length`` samples start every ``hop`` samples
from ``hop - length`` until the record's end, so every sample lies in ``length / hop``
segments.  With a window whose square overlap-adds to a constant at that hop (the periodic
Hann window at ``hop = length / 4``: the squares sum to 3/2) every sample weighs the same.
"""

from __future__ import annotations

import numpy as np

__all__ = ["record_segments"]


def record_segments(x: np.ndarray, length: int, hop: int) -> np.ndarray:
    """Zero-padded segments of ``x`` of ``length`` samples starting every ``hop`` samples.

    Segment ``k`` holds samples ``k hop + hop - length`` ... ``k hop + hop - 1`` of ``x``
    (zeros outside the record); the segments run until the last one starting inside the
    record, so there are ``ceil((len(x) + length - hop) / hop)`` of them.

    Parameters
    ----------
    x : array_like, shape (N,)
        The record (its mean is not removed here).
    length : int
        Segment length [samples], >= 1.
    hop : int
        Step between segment starts [samples], 1 <= hop <= length.

    Returns
    -------
    ndarray, shape (K, length)

    Examples
    --------
    >>> record_segments(np.arange(1.0, 6.0), 4, 2)
    array([[0., 0., 1., 2.],
           [1., 2., 3., 4.],
           [3., 4., 5., 0.],
           [5., 0., 0., 0.]])
    """
    x = np.asarray(x, dtype=float)
    padded = np.concatenate([np.zeros(length - hop), x, np.zeros(length)])
    starts = np.arange(0, x.size + length - hop, hop)
    return padded[starts[:, None] + np.arange(length)]
