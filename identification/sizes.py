"""One guard for every array size a configuration drives: refuse it before allocating.

A duration of 1e9 s, ``grid_points = 1e7`` or ``allan --hours 1e9`` used to end in NumPy's
``ArrayMemoryError`` (or a ``MemoryError`` traceback) after work had started.  Every such size
goes through :func:`size_problem` when the configuration is read: the error names the field,
its value, and the memory it would need against :data:`MEMORY_LIMIT`.
"""

from __future__ import annotations

import math

__all__ = ["MEMORY_LIMIT", "memory_text", "sample_count", "size_problem"]

MEMORY_LIMIT = 4 * 2**30  # bytes one configured array family may take
_LOG10_2 = math.log10(2.0)


def memory_text(nbytes: int | float) -> str:
    """A byte count for a message: ``'1.5 GB'``, or ``'about 10^302 bytes'`` when enormous.

    Examples
    --------
    >>> memory_text(1.5e9), memory_text(512), memory_text(10 ** 400)
    ('1.5 GB', '512 bytes', 'about 10^400 bytes')
    """
    nbytes = int(nbytes) if isinstance(nbytes, int) or math.isfinite(nbytes) else 10**400
    if nbytes >= 10**24:
        return f"about 10^{round((nbytes.bit_length() - 1) * _LOG10_2)} bytes"
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if nbytes >= size:
            return f"{nbytes / size:.3g} {unit}"
    return f"{nbytes} bytes"


def sample_count(duration: float, dt: float) -> int:
    """Samples of a record of ``duration`` seconds at period ``dt`` (a Python int, never inf).

    Examples
    --------
    >>> sample_count(120.0, 0.05), sample_count(1e300, 0.05) > 10**300
    (2400, True)
    """
    return math.ceil(duration / dt) if math.isfinite(duration / dt) else 10**400


def size_problem(value: object, count: int, bytes_per_count: int, what: str) -> str | None:
    """What is wrong with a size of ``count`` items, or None if it fits :data:`MEMORY_LIMIT`.

    The caller puts the field (or option) in front and raises its own error type, so every
    configured size is judged by this one rule.

    Parameters
    ----------
    value : object
        The configured value, quoted in the message.
    count : int
        How many items it asks for (samples, grid points, ...).
    bytes_per_count : int
        Memory each item takes in the arrays it drives.
    what : str
        What the items are, e.g. ``"samples"``.

    Examples
    --------
    >>> size_problem(400, 400, 1000, "frequency points") is None
    True
    >>> print(size_problem(10**7, 10**7, 1000, "frequency points"))  # doctest: +ELLIPSIS
    = 1e+07 asks for 1e+07 frequency points, which would need 10 GB of memory (limit 4.29 GB)...
    """
    need = int(count) * int(bytes_per_count)
    if need <= MEMORY_LIMIT:
        return None
    return (f"= {_short(value)} asks for {_short(count)} {what}, which would need "
            f"{memory_text(need)} of memory (limit {memory_text(MEMORY_LIMIT)}); lower it")


def _short(value: object) -> str:
    if isinstance(value, int) and value.bit_length() > 64:
        return f"about 10^{round((value.bit_length() - 1) * _LOG10_2)}"
    if isinstance(value, int) and value >= 10**6:
        return f"{float(value):.3g}"
    return f"{value:g}" if isinstance(value, float) else str(value)
