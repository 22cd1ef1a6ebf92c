"""Values a study accepts but a 12U spacecraft would not have: warnings, not errors.

A study field holds any value its type and limits allow, so a 1000x typo (``torque_limit =
7.0`` for 7 mN m) runs, and may even end in ``ACCEPT``.  :data:`PLAUSIBLE` is one table of
the ranges a 12U CubeSat's hardware spans, generously wide (an order of magnitude or more
around today's parts), and :func:`plausibility_warnings` names every field outside it; the run
prints them and lists them in ``summary.json`` ``warnings``.  A ``[*]`` in a path stands for
every entry of a list (every wheel, every panel, every component of a vector).

Examples
--------
>>> from runs.study import StudyConfig
>>> plausibility_warnings(StudyConfig())
[]
>>> typo = StudyConfig().with_value("spacecraft.wheels[0].torque_limit", 7.0)
>>> print(plausibility_warnings(typo)[0])  # doctest: +NORMALIZE_WHITESPACE
spacecraft.wheels[0].torque_limit = 7 N m is far outside a 12U's range (0.0001 to 0.1 N m):
a typo? (the run goes on)
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from typing import Any, NamedTuple

__all__ = ["PLAUSIBLE", "Plausible", "implausible_fields", "plausibility_warnings"]


class Plausible(NamedTuple):
    """The range a 12U's value of one field lies in, and its unit."""

    low: float
    high: float
    unit: str


PLAUSIBLE: dict[str, Plausible] = {
    "spacecraft.control_period": Plausible(1e-3, 2.0, "s"),
    "spacecraft.bus.mass": Plausible(4.0, 40.0, "kg"),
    "spacecraft.bus.size[*]": Plausible(0.05, 0.8, "m"),
    "spacecraft.panels[*].mass": Plausible(0.02, 10.0, "kg"),
    "spacecraft.panels[*].size[*]": Plausible(1e-4, 3.0, "m"),
    "spacecraft.panels[*].hinge_stiffness": Plausible(1e-3, 1e3, "N m/rad"),
    "spacecraft.wheels[*].mass": Plausible(0.01, 3.0, "kg"),
    "spacecraft.wheels[*].spin_inertia": Plausible(1e-7, 1e-2, "kg m^2"),
    "spacecraft.wheels[*].torque_limit": Plausible(1e-4, 0.1, "N m"),
    "spacecraft.wheels[*].speed_limit": Plausible(50.0, 2500.0, "rad/s"),
    "testbed.wheel.torque_limit": Plausible(1e-4, 0.1, "N m"),
    "testbed.wheel.speed_limit": Plausible(50.0, 2500.0, "rad/s"),
    "star_tracker.latency_s": Plausible(0.0, 2.0, "s"),
    "star_tracker.update_rate_hz": Plausible(0.05, 50.0, "Hz"),
    "star_tracker.cross_boresight_arcsec": Plausible(0.1, 500.0, "arcsec"),
    "star_tracker.about_boresight_arcsec": Plausible(0.5, 3000.0, "arcsec"),
}
"""Field path (``[*]``: any index) -> the range a 12U's value lies in."""

_INDEX = re.compile(r"\[\d+\]")


def _leaves(node: Any, path: str) -> Iterator[tuple[str, Any]]:
    if isinstance(node, Mapping):
        for key, value in node.items():
            yield from _leaves(value, f"{path}.{key}" if path else str(key))
    elif isinstance(node, list | tuple):
        for index, value in enumerate(node):
            yield from _leaves(value, f"{path}[{index}]")
    else:
        yield path, node


def implausible_fields(study: Mapping[str, Any]) -> list[tuple[str, float, Plausible]]:
    """Every number of a study document (``StudyConfig.to_dict()``) outside :data:`PLAUSIBLE`.

    Examples
    --------
    >>> implausible_fields({"star_tracker": {"latency_s": 100.0}})
    [('star_tracker.latency_s', 100.0, Plausible(low=0.0, high=2.0, unit='s'))]
    """
    found = []
    for path, value in _leaves(study, ""):
        plausible = PLAUSIBLE.get(_INDEX.sub("[*]", path))
        if (plausible is not None and isinstance(value, int | float)
                and not isinstance(value, bool)
                and not plausible.low <= value <= plausible.high):
            found.append((path, float(value), plausible))
    return found


def plausibility_warnings(study: Any) -> list[str]:
    """One warning line per field of ``study`` (a :class:`runs.study.StudyConfig`) outside
    the range a 12U's value lies in (:data:`PLAUSIBLE`); see the module example."""
    return [f"{path} = {value:g} {plausible.unit} is far outside a 12U's range "
            f"({plausible.low:g} to {plausible.high:g} {plausible.unit}): a typo? (the run goes on)"
            for path, value, plausible in implausible_fields(study.to_dict())]
