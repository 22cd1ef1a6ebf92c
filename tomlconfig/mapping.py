"""Build configuration dataclasses from mappings (parsed TOML) and back."""

from __future__ import annotations

import dataclasses
import difflib
import re
import typing
from typing import Any, TypeVar

from tomlconfig.echo import echo, safe_text
from tomlconfig.errors import ConfigError

__all__ = ["from_dict", "replace_path", "to_dict"]

T = TypeVar("T")
KEY_LIMIT = 60  # characters of an unknown key quoted in an error


def from_dict(cls: type[T], mapping: Any, base: T | None = None) -> T:
    """Build a configuration dataclass from a nested mapping.

    Keys that are not fields are rejected; fields that are absent keep their
    value in ``base`` (or the class default).  A list of tables replaces the
    whole list (so every configuration round-trips through TOML); entry ``i``
    starts from entry ``i`` of the base list when there is one, so two
    ``[[panels]]`` tables with only ``mass`` keep each panel's own hinge
    position.

    Parameters
    ----------
    cls : type
        A dataclass type whose fields are numbers, strings, booleans, tuples
        of numbers, nested dataclasses or tuples of nested dataclasses.
    mapping : dict
        The values to set.
    base : cls instance, optional
        Values for the fields the mapping does not give.

    Returns
    -------
    cls instance

    Raises
    ------
    ConfigError
        Naming the field path of the first unknown key or bad value.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Point:
    ...     x: float = 0.0
    ...     y: float = 0.0
    >>> from_dict(Point, {"x": 2})
    Point(x=2.0, y=0.0)
    >>> from_dict(Point, {"z": 1})
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: z is not a known setting (known: x, y)
    """
    if not isinstance(mapping, dict):
        raise ConfigError("", f"must be a table of settings, got {echo(mapping)}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    for key in mapping:
        if key not in names:
            raise ConfigError(safe_text(str(key), KEY_LIMIT), _unknown(str(key), names))
    current = base if base is not None else cls()
    values = {}
    for name in names:
        old = getattr(current, name)
        if name not in mapping:
            values[name] = old
            continue
        try:
            values[name] = _convert(mapping[name], hints[name], old)
        except ConfigError as err:
            raise err.within(name) from None
    return cls(**values)


def to_dict(obj: Any) -> dict[str, Any]:
    """Return a configuration dataclass as a nested dict of plain values.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Point:
    ...     x: float = 0.0
    ...     tags: tuple[str, ...] = ("a",)
    >>> to_dict(Point())
    {'x': 0.0, 'tags': ['a']}
    """
    return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}


_STEP = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")


def replace_path(obj: T, path: str, value: Any) -> T:
    """Return a copy of ``obj`` with the field at a dotted path set to ``value``.

    Parameters
    ----------
    obj : configuration dataclass instance
    path : str
        Dotted path with list indices, e.g. ``wheels[0].torque_limit``.
    value : object
        New value; it is validated like any configuration value.

    Raises
    ------
    ConfigError
        If the path names no field (with the closest names) or the value is bad.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Point:
    ...     x: float = 0.0
    >>> replace_path(Point(), "x", 3.0)
    Point(x=3.0)
    """
    steps = _parse_path(path)
    tree = to_dict(obj)
    node: Any = tree
    walked = ""
    for position, step in enumerate(steps):
        last = position == len(steps) - 1
        node = _descend(node, step, walked, assign=value if last else None, last=last)
        walked = _join(walked, step)
    return from_dict(type(obj), tree)


def _parse_path(path: str) -> list[str | int]:
    steps: list[str | int] = []
    position = 0
    for match in _STEP.finditer(path):
        gap = path[position:match.start()]
        if gap not in ("", ".") or (gap == "" and position and match.group(1)):
            raise ConfigError(path, "is not a dotted field path like wheels[0].torque_limit")
        steps.append(match.group(1) if match.group(1) else int(match.group(2)))
        position = match.end()
    if not steps or position != len(path) or not isinstance(steps[0], str):
        raise ConfigError(path, "is not a dotted field path like wheels[0].torque_limit")
    return steps


def _descend(node: Any, step: str | int, walked: str, assign: Any, last: bool) -> Any:
    here = _join(walked, step)
    if isinstance(step, int):
        if not isinstance(node, list) or not 0 <= step < len(node):
            size = len(node) if isinstance(node, list) else 0
            raise ConfigError(here, f"is out of range (the list has {size} entries)")
    elif not isinstance(node, dict) or step not in node:
        known = list(node) if isinstance(node, dict) else []
        raise ConfigError(here, _unknown(step, known))
    if last:
        node[step] = assign
    return node[step]


def _join(walked: str, step: str | int) -> str:
    if isinstance(step, int):
        return f"{walked}[{step}]"
    return f"{walked}.{step}" if walked else step


def _unknown(key: str, names: list[str]) -> str:
    close = difflib.get_close_matches(key[:KEY_LIMIT], names, n=3, cutoff=0.5)
    if close:
        return f"is not a known setting (did you mean {', '.join(close)}?)"
    return f"is not a known setting (known: {', '.join(names)})"


def _convert(value: Any, hint: Any, old: Any) -> Any:
    origin = typing.get_origin(hint)
    if dataclasses.is_dataclass(hint):
        return from_dict(hint, value, base=old)
    if origin is tuple:
        return _convert_tuple(value, hint, old)
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        try:
            return float(value)
        except OverflowError:
            raise ConfigError("", f"must be a finite number, got {echo(value)}") from None
    return value


def _convert_tuple(value: Any, hint: Any, old: Any) -> tuple[Any, ...]:
    if not isinstance(value, list | tuple):
        raise ConfigError("", f"must be a list, got {echo(value)}")
    element = typing.get_args(hint)[0]
    items = []
    for index, item in enumerate(value):
        previous = old[index] if isinstance(old, tuple) and index < len(old) else None
        if dataclasses.is_dataclass(element) and previous is None:
            previous = element()
        try:
            items.append(_convert(item, element, previous))
        except ConfigError as err:
            raise err.within(f"[{index}]") from None
    return tuple(items)


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value):
        return to_dict(value)
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value
