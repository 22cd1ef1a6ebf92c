"""Study field paths of a trade: ``[*]`` over list entries, derived fields, setting values.

A trade's axes, dispersions and overrides name study fields by dotted paths
(``spacecraft.wheels[0].torque_limit``).  :func:`expand_path` turns ``[*]`` into every entry
of its list; two derived fields are accepted besides the stored ones
(``spacecraft.wheels[i].momentum_capacity`` sets ``spin_inertia = H / speed_limit``,
``spacecraft.panels[i].damping_ratio`` sets ``hinge_damping``); :func:`apply_values` sets them
all, :func:`check_path` and :func:`check_distinct` refuse a path that names nothing or a field
set twice.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Iterable, Sequence
from typing import Any

from runs.study import StudyConfig
from spacecraft.config import clamped_panel_inertia
from tomlconfig import ConfigError

__all__ = ["EVERY", "STORED", "apply_values", "check_distinct", "check_path", "derived_field",
           "expand_path", "lookup", "stored_path"]

EVERY = "[*]"
"""In a path, ``[*]`` addresses every entry of a list (``spacecraft.panels[*].mass``)."""
_DERIVED = re.compile(r"^(spacecraft\.wheels\[(\d+)\])\.(momentum_capacity)$"
                      r"|^(spacecraft\.panels\[(\d+)\])\.(damping_ratio)$")
STORED = {"momentum_capacity": "spin_inertia", "damping_ratio": "hinge_damping"}
"""The stored field each derived field sets."""


def apply_values(study: StudyConfig, values: Iterable[tuple[str, Any]]) -> StudyConfig:
    """Return the study with each ``(path, value)`` set; derived capacities go last.

    Raises
    ------
    ConfigError
        Naming the path, if the study rejects a value.

    Examples
    --------
    >>> study = apply_values(StudyConfig(), [("spacecraft.wheels[0].momentum_capacity", 0.1),
    ...                                      ("spacecraft.wheels[0].speed_limit", 500.0)])
    >>> wheel = study.spacecraft.wheels[0]
    >>> wheel.spin_inertia, round(wheel.momentum_capacity, 12)
    (0.0002, 0.1)
    >>> apply_values(StudyConfig(), [("spacecraft.wheels[0].torque_limit", -0.001)])
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: spacecraft.wheels[0].torque_limit must be > 0, got -0.001
    """
    pairs = [(concrete, value) for path, value in values
             for concrete in expand_path(study, path)]
    derived = [(p, v) for p, v in pairs if derived_field(p)]
    for path, value in [(p, v) for p, v in pairs if not derived_field(p)]:
        study = study.with_value(path, value)
    for path, value in derived:
        study = _set_derived(study, path, value)
    return study


def expand_path(study: StudyConfig, path: str) -> list[str]:
    """The concrete field paths a path stands for: ``[*]`` addresses every entry of its list.

    Raises
    ------
    ConfigError
        Naming the path, if what precedes a ``[*]`` is not a non-empty list of the study.

    Examples
    --------
    >>> expand_path(StudyConfig(), "spacecraft.panels[*].mass")
    ['spacecraft.panels[0].mass', 'spacecraft.panels[1].mass']
    >>> expand_path(StudyConfig(), "spacecraft.bus.mass")
    ['spacecraft.bus.mass']
    """
    if EVERY not in path:
        return [path]
    head, _, tail = path.partition(EVERY)
    entries = lookup(study.to_dict(), head)
    if not isinstance(entries, list) or not entries:
        raise ConfigError(path, f"{EVERY} must follow a non-empty list of the study; {head} "
                                f"holds {entries!r}")
    return [concrete for index in range(len(entries))
            for concrete in expand_path(study, f"{head}[{index}]{tail}")]


def derived_field(path: str) -> tuple[str, int, str] | None:
    """``(owner path, list index, derived field name)`` of a derived field's path, else None.

    Examples
    --------
    >>> derived_field("spacecraft.wheels[2].momentum_capacity")
    ('spacecraft.wheels[2]', 2, 'momentum_capacity')
    >>> derived_field("spacecraft.wheels[2].spin_inertia") is None
    True
    """
    match = _DERIVED.match(path)
    if match is None:
        return None
    owner, index, name = match.group(1, 2, 3) if match.group(1) else match.group(4, 5, 6)
    return owner, int(index), name


def stored_path(path: str) -> str:
    """The stored field a concrete path sets: a derived field's stored field, else the path.

    Examples
    --------
    >>> stored_path("spacecraft.panels[1].damping_ratio"), stored_path("spacecraft.bus.mass")
    ('spacecraft.panels[1].hinge_damping', 'spacecraft.bus.mass')
    """
    derived = derived_field(path)
    return path if derived is None else f"{derived[0]}.{STORED[derived[2]]}"


def _set_derived(study: StudyConfig, path: str, value: Any) -> StudyConfig:
    owner, index, name = derived_field(path)
    if name == "momentum_capacity":
        unit, told = "N m s", "spin_inertia = H / speed_limit"
    else:
        unit, told = "1 (of critical)", "hinge_damping = 2 zeta sqrt(k I_h)"
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(path, f"must be a number [{unit}], got {value!r}")
    if name == "momentum_capacity":
        stored = float(value) / study.spacecraft.wheels[index].speed_limit
        told += f" = {stored:g} kg m^2"
    else:
        panel = study.spacecraft.panels[index]
        stored = 2.0 * float(value) * math.sqrt(
            panel.hinge_stiffness * clamped_panel_inertia(panel.mass, panel.size))
        told += f" = {stored:g} N m s/rad"
    try:
        return study.with_value(f"{owner}.{STORED[name]}", stored)
    except ConfigError as err:
        shown = f"{value!r} N m s" if name == "momentum_capacity" else f"{value!r}"
        raise ConfigError(path, f"= {shown} gives {told}, which {err.problem}") from None


def check_path(study: StudyConfig, path: str, where: str) -> None:
    """Raise unless ``path`` names a study field (or a derived field), every entry of a ``[*]``
    list included; the error names ``where``.

    Examples
    --------
    >>> check_path(StudyConfig(), "spacecraft.panels[*].mass", "axis[0].path")
    >>> check_path(StudyConfig(), "spacecraft.wheels[0].momentum", "axis[0].path")
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: axis[0].path names no setting: ...; \
spacecraft.wheels[0].momentum_capacity is accepted too (it sets spin_inertia)
    """
    try:
        concrete = expand_path(study, path)
    except ConfigError as err:
        raise ConfigError(where, f"names no setting: {err}") from None
    for each in concrete:
        target = stored_path(each)
        try:
            study.with_value(target, lookup(study.to_dict(), target))
        except ConfigError as err:
            raise ConfigError(where, f"names no setting: {err}{_capacity_hint(each)}") from None


def _capacity_hint(path: str) -> str:
    """Point at the derived wheel capacity when an unknown wheel field's name is close to it."""
    match = re.fullmatch(r"(spacecraft\.wheels\[\d+\])\.(\w+)", path)
    if match and difflib.get_close_matches(match.group(2), ["momentum_capacity"], cutoff=0.6):
        return f"; {match.group(1)}.momentum_capacity is accepted too (it sets spin_inertia)"
    return ""


def lookup(tree: Any, path: str) -> Any:
    """The value at a dotted path of a plain study dict, or None if the path names nothing.

    Examples
    --------
    >>> tree = {"spacecraft": {"wheels": [{"torque_limit": 0.007}]}}
    >>> lookup(tree, "spacecraft.wheels[0].torque_limit"), lookup(tree, "spacecraft.bus")
    (0.007, None)
    """
    node = tree
    for name, index in re.findall(r"([A-Za-z_]\w*)|\[(\d+)\]", path):
        key: Any = name if name else int(index)
        try:
            node = node[key]
        except (KeyError, IndexError, TypeError):
            return None
    return node


def check_distinct(paths: Sequence[tuple[str, str]]) -> None:
    """Refuse two ``(where, path)`` entries (axes, dispersions) that set the same field.

    Examples
    --------
    >>> check_distinct([("axis[0]", "spacecraft.panels[*].mass"),
    ...                 ("dispersion[0]", "spacecraft.panels[1].mass")])
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: dispersion[0].path spacecraft.panels[1].mass sets the same \
field as axis[0]
    """
    seen: list[tuple[str, str]] = []
    for where, path in paths:
        derived = derived_field(path.replace(EVERY, "[0]"))
        field = path if derived is None else f"{path.rsplit('.', 1)[0]}.{STORED[derived[2]]}"
        for other, owner in seen:
            if _overlap(field, other):
                raise ConfigError(f"{where}.path", f"{path} sets the same field as {owner}")
        seen.append((field, where))


def _overlap(first: str, second: str) -> bool:
    """Whether two field paths can name the same field (``[*]`` matches any index)."""
    a, b = re.split(r"(\[[^\]]*\])", first), re.split(r"(\[[^\]]*\])", second)
    return len(a) == len(b) and all(
        x == y or (x.startswith("[") and y.startswith("[") and EVERY in (x, y))
        for x, y in zip(a, b, strict=True))
