"""The filter's fast path: the compiled form where it was built, else the readable Python form.

One switch, ``SATID_PURE_PYTHON=1`` in the environment (read once, at import), makes this
module take the Python form even where the extension (``acs/_mekf.c``) was built; the choice
is :data:`COMPILED`.  ``gyro.kernels`` makes the same choice (:mod:`tomlconfig.extensions`).
The compiled forms get the Python forms' constants (time tolerance, series cut-offs) here, at
construction.

Examples
--------
>>> [round(v, 12) for v in rotated_by((0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 3.141592653589793))]
[0.0, 0.0, 1.0, 0.0]
"""

from __future__ import annotations

import functools

from acs import filter_core, rotations
from acs.mekf_algebra import SERIES_BELOW
from tomlconfig.extensions import PURE_PYTHON, extension

__all__ = ["COMPILED", "PURE_PYTHON", "DelayedStateFilter", "rotated_by"]

_mekf = extension("acs._mekf")
COMPILED = _mekf is not None
"""True where the compiled form runs."""

# DelayedStateFilter(*, t0, q, bias, P, arw, rrw, max_latency, record): the filter
# (acs.filter_core.DelayedStateFilter, or compiled); rotated_by(q, phi): q * exp(phi)
# (acs.rotations.rotated_by, or compiled)
if _mekf is None:
    DelayedStateFilter = filter_core.DelayedStateFilter
    rotated_by = rotations.rotated_by
else:
    DelayedStateFilter = functools.partial(
        _mekf.DelayedStateFilter, time_tolerance=filter_core.TIME_TOLERANCE,
        series_below=SERIES_BELOW, small_angle=rotations.SMALL_ANGLE)
    rotated_by = functools.partial(_mekf.rotated_by, rotations.SMALL_ANGLE)
