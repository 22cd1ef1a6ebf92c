"""Field declarations with limits, and the check that enforces them."""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Sequence
from typing import Any

from tomlconfig.echo import echo
from tomlconfig.errors import ConfigError

__all__ = ["check_fields", "setting"]

_LIMITS = "tomlconfig"


def setting(
    default: Any,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: Sequence[Any] | None = None,
    length: int | None = None,
    allow_inf: bool = False,
    doc: str = "",
) -> Any:
    """Declare a dataclass field with a default and the values it allows.

    Parameters
    ----------
    default : object
        Default value (immutable: numbers, strings, tuples, frozen dataclasses).
    gt, ge, lt, le : float, optional
        Bounds on a number, or on every element of a tuple of numbers.
    choices : sequence, optional
        The only values allowed.
    length : int, optional
        Required length of a tuple.
    allow_inf : bool
        Accept +-inf for a float field (NaN is never accepted).
    doc : str
        One line saying what the field means, with its unit.

    Returns
    -------
    dataclasses.Field

    Examples
    --------
    >>> from dataclasses import dataclass, fields
    >>> @dataclass(frozen=True)
    ... class Bus:
    ...     mass: float = setting(20.0, gt=0, doc="bus mass [kg]")
    >>> fields(Bus)[0].metadata["tomlconfig"]["gt"]
    0
    """
    limits = {
        "gt": gt,
        "ge": ge,
        "lt": lt,
        "le": le,
        "choices": tuple(choices) if choices is not None else None,
        "length": length,
        "allow_inf": allow_inf,
        "doc": doc,
    }
    return dataclasses.field(default=default, metadata={_LIMITS: limits})


def check_fields(obj: Any) -> None:
    """Check every field of a dataclass instance against its type and limits.

    Call it from ``__post_init__``.  Nested dataclasses check themselves when
    they are built, so only this level is checked here.

    Parameters
    ----------
    obj : dataclass instance

    Raises
    ------
    ConfigError
        Naming the first offending field and what it allows.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Gain:
    ...     k: float = setting(1.0, ge=0)
    ...     def __post_init__(self):
    ...         check_fields(self)
    >>> Gain(k=float("nan"))
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: k must be a finite number, got nan
    """
    hints = typing.get_type_hints(type(obj))
    for field in dataclasses.fields(obj):
        limits = field.metadata.get(_LIMITS, {})
        value = getattr(obj, field.name)
        try:
            _check_value(value, hints[field.name], limits)
        except ConfigError as err:
            raise err.within(field.name) from None


def _check_value(value: Any, hint: Any, limits: dict[str, Any]) -> None:
    origin = typing.get_origin(hint)
    if origin is tuple:
        _check_tuple(value, hint, limits)
    elif dataclasses.is_dataclass(hint):
        if not isinstance(value, hint):
            raise ConfigError("", f"must be a {hint.__name__} table, got {echo(value)}")
    elif hint is bool:
        if not isinstance(value, bool):
            raise ConfigError("", f"must be true or false, got {echo(value)}")
    elif hint is str:
        if not isinstance(value, str):
            raise ConfigError("", f"must be a string, got {echo(value)}")
    elif hint in (int, float):
        _check_number(value, hint, limits)
    choices = limits.get("choices")
    if choices is not None and value not in choices:
        allowed = ", ".join(echo(c) for c in choices)
        raise ConfigError("", f"must be one of {allowed}, got {echo(value)}")


def _check_tuple(value: Any, hint: Any, limits: dict[str, Any]) -> None:
    if not isinstance(value, tuple):
        raise ConfigError("", f"must be a list, got {echo(value)}")
    length = limits.get("length")
    if length is not None and len(value) != length:
        raise ConfigError("", f"must have {length} entries, got {len(value)}")
    element = typing.get_args(hint)[0]
    element_limits = {k: v for k, v in limits.items() if k not in ("length", "choices")}
    for index, item in enumerate(value):
        try:
            _check_value(item, element, element_limits)
        except ConfigError as err:
            raise err.within(f"[{index}]") from None


def _check_number(value: Any, kind: type, limits: dict[str, Any]) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError("", f"must be a number, got {echo(value)}")
    if kind is int and not isinstance(value, int):
        raise ConfigError("", f"must be a whole number, got {echo(value)}")
    if isinstance(value, float) and (
            math.isnan(value) or (math.isinf(value) and not limits.get("allow_inf"))):
        raise ConfigError("", f"must be a finite number, got {echo(value)}")
    bounds = (("gt", ">", lambda v, b: v > b), ("ge", ">=", lambda v, b: v >= b),
              ("lt", "<", lambda v, b: v < b), ("le", "<=", lambda v, b: v <= b))
    for key, symbol, holds in bounds:
        bound = limits.get(key)
        if bound is not None and not holds(value, bound):
            raise ConfigError("", f"must be {symbol} {bound:g}, got {echo(value)}")
