"""The one switch between compiled extensions and their Python forms: ``SATID_PURE_PYTHON``.

``SATID_PURE_PYTHON=1`` in the environment (read once, at import) makes every module take its
Python form even where pip built the compiled extension; :func:`extension` is how the fast
paths (``acs.kernels``, ``gyro.kernels``) load theirs.  It lives here because both packages
may import ``tomlconfig`` and neither may import the other.

Examples
--------
>>> extension("no_such_module_here") is None
True
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType

__all__ = ["PURE_PYTHON", "extension"]

PURE_PYTHON = os.environ.get("SATID_PURE_PYTHON", "") == "1"
"""True when ``SATID_PURE_PYTHON=1``: no compiled extension is loaded."""


def extension(name: str) -> ModuleType | None:
    """The compiled module ``name``, or None (not built, or ``SATID_PURE_PYTHON=1``).

    Examples
    --------
    >>> extension("json") is None or not PURE_PYTHON
    True
    """
    try:
        return None if PURE_PYTHON else importlib.import_module(name)
    except ImportError:
        return None
