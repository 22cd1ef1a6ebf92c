"""Echoing user values in error messages: one line, no control characters, bounded length.

A message that quotes what the user gave must stay one line on the terminal whatever the
input holds: a key with a newline, an ANSI escape sequence, a 100 kB string, a 5000-digit
integer (whose ``repr`` Python refuses).  :func:`safe_text` makes any text safe to print;
:func:`echo` is the ``repr`` of a value made safe and cut to a length, saying how long it was.
"""

from __future__ import annotations

import math
import reprlib
from typing import Any

__all__ = ["ECHO_LIMIT", "echo", "safe_text"]

ECHO_LIMIT = 80  # characters of an echoed value
_DIGITS_PER_BIT = math.log10(2.0)
_SHORT = reprlib.Repr()
_SHORT.maxlevel = 3
_SHORT.maxstring = _SHORT.maxother = ECHO_LIMIT
_SHORT.maxlist = _SHORT.maxtuple = _SHORT.maxdict = 6


def safe_text(text: str, limit: int | None = None) -> str:
    """``text`` with every control character written as an escape, cut to ``limit`` characters.

    Parameters
    ----------
    text : str
    limit : int, optional
        Longest result; a longer text keeps its start and says how many characters it had.

    Examples
    --------
    >>> safe_text("bad\\nkey\\x1b[31m")
    'bad\\\\nkey\\\\x1b[31m'
    >>> safe_text("x" * 100, limit=10)
    'xxxxxxxxxx... (100 characters)'
    """
    escaped = "".join(_escape(char) for char in text)
    if limit is not None and len(escaped) > limit:
        return f"{escaped[:limit]}... ({len(escaped)} characters)"
    return escaped


def _escape(char: str) -> str:
    code = ord(char)
    if char == "\n":
        return "\\n"
    if char == "\r":
        return "\\r"
    if char == "\t":
        return "\\t"
    if code < 0x20 or 0x7F <= code < 0xA0 or char in "\u2028\u2029":
        return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"
    return char


def echo(value: Any, limit: int = ECHO_LIMIT) -> str:
    """The ``repr`` of a user value for an error message: safe, one line, at most ~``limit``.

    Nested lists and dicts are shortened (``reprlib``), huge integers are described by their
    number of digits, and the result is passed through :func:`safe_text`.

    Examples
    --------
    >>> echo(5.0), echo("a\\nb")
    ('5.0', "'a\\\\nb'")
    >>> echo("x" * 1000)[75:]
    'xxxxx... (1002 characters)'
    >>> echo(10 ** 5000)
    'an integer of 5001 digits'
    >>> echo([[[[[1]]]]])
    '[[[[...]]]]'
    """
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 256:
        digits = math.floor((value.bit_length() - 1) * _DIGITS_PER_BIT) + 1
        if abs(value) >= 10**digits:
            digits += 1
        return f"an integer of {digits} digits"
    if isinstance(value, str):
        return safe_text(repr(value), limit)
    try:
        text = _SHORT.repr(value)
    except (ValueError, RecursionError):
        text = f"a {type(value).__name__}"
    return safe_text(text, limit)
