"""Wheel sizing: which grid points meet every ``[[requirement]]``, and the smallest one.

Definitions (the trade's ``sizing.json``):

- A grid point's rows are its ``seeds x samples`` campaigns.  A requirement is *met* at a point
  when at least ``ceil(share x rows)`` of them meet it (:meth:`Requirement.meets`: an ok row
  whose metric lies within the bound, inclusive); a failed row, an empty cell or a row not yet
  run counts against it, so an unfinished point is never feasible by default.
- A point is *feasible* when it meets every requirement.
- Axis values are ordered by number (numeric axes) or by their order in the spec (any other
  axis).  The *smallest* feasible point is the one with the smallest value of the first axis,
  among those the smallest of the second, and so on: list the axis you most want small
  first (``sizing.json`` ``smallest_point``).  With one axis it is the smallest feasible
  value.  ``sizing.json`` ``smallest`` gives, for each axis separately, the smallest value any
  feasible point holds (together they need not be a feasible point), and ``pareto`` the
  feasible points no other feasible point undercuts on every axis (the choices between, say,
  a smaller rotor and a weaker motor).
- The support of a requirement at a point is how many of its rows meet it, with the one-sided
  95 % Clopper-Pearson lower bound on the share of all such campaigns that would (how much a
  ``9 of 10`` is worth).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scipy import stats

from runs.store import atomic_write, jsonable
from runs.trade.spec import Requirement, TradeSpec

__all__ = ["SIZING_FILE", "PointSizing", "Sizing", "Support", "size", "sizing_lines",
           "write_sizing"]

SIZING_FILE = "sizing.json"
CONFIDENCE = 0.95


@dataclass(frozen=True)
class Support:
    """How many of a grid point's rows meet one requirement.

    Examples
    --------
    >>> s = Support(Requirement("iterations", 4.0, at_most=True, share=0.9), meeting=9, rows=10)
    >>> s.needed, s.met, round(s.share_lower_95, 3)
    (9, True, 0.606)
    """

    requirement: Requirement
    meeting: int
    rows: int

    @property
    def needed(self) -> int:
        """Rows that must meet it: ``ceil(share x rows)`` (at least one)."""
        return max(1, math.ceil(self.requirement.share * self.rows - 1e-9))

    @property
    def met(self) -> bool:
        """Whether enough rows meet it."""
        return self.meeting >= self.needed

    @property
    def share_lower_95(self) -> float:
        """One-sided 95 % Clopper-Pearson lower bound of the share meeting it."""
        if self.meeting == 0:
            return 0.0
        return float(stats.beta.ppf(1.0 - CONFIDENCE, self.meeting,
                                    self.rows - self.meeting + 1))

    def to_dict(self) -> dict[str, Any]:
        """The ``sizing.json`` entry of this support."""
        return {"metric": self.requirement.metric, "requirement": self.requirement.text,
                "meeting": self.meeting, "rows": self.rows, "needed": self.needed,
                "met": self.met, "share_lower_95": self.share_lower_95}


@dataclass(frozen=True)
class PointSizing:
    """One grid point: its axis values and each requirement's support."""

    index: int
    values: tuple[tuple[str, Any], ...]
    support: tuple[Support, ...]

    @property
    def feasible(self) -> bool:
        """Every requirement met."""
        return all(s.met for s in self.support)

    def to_dict(self) -> dict[str, Any]:
        """The ``sizing.json`` ``points`` entry."""
        return {"point": self.index, "values": dict(self.values), "feasible": self.feasible,
                "support": [s.to_dict() for s in self.support]}


@dataclass(frozen=True)
class Sizing:
    """The sizing of a trade: every grid point's support, the feasible ones and the smallest."""

    requirements: tuple[Requirement, ...]
    points: tuple[PointSizing, ...]
    smallest_point: PointSizing | None
    smallest_values: dict[str, Any]
    pareto: tuple[PointSizing, ...]

    @property
    def feasible(self) -> list[PointSizing]:
        """The feasible grid points, in grid order."""
        return [p for p in self.points if p.feasible]

    def to_dict(self) -> dict[str, Any]:
        """``sizing.json``: ``feasible``, ``smallest`` and the details behind them."""
        smallest = self.smallest_point
        return {
            "requirements": [r.text for r in self.requirements],
            "feasible": [dict(p.values) for p in self.feasible],
            "smallest": self.smallest_values or None,
            "smallest_point": dict(smallest.values) if smallest is not None else None,
            "smallest_point_index": smallest.index if smallest is not None else None,
            "support": ([s.to_dict() for s in smallest.support] if smallest is not None
                        else None),
            "pareto": [dict(p.values) for p in self.pareto],
            "points": [p.to_dict() for p in self.points],
            "definition": "feasible: every requirement met by at least ceil(share x rows) of "
                          "the point's seeds x samples rows (failed or missing rows count "
                          "against); smallest: each axis's smallest value over the feasible "
                          "points (together not necessarily a feasible point); smallest_point: "
                          "the feasible point with the smallest first-axis value, then second, "
                          "... (numbers by value, others in spec order), whose support is given",
        }


def size(spec: TradeSpec, rows: Sequence[Mapping[str, str]]) -> Sizing:
    """Size a trade from its table rows (strings, as in ``trade.csv``).

    Examples
    --------
    >>> from runs.trade.spec import parse_spec
    >>> spec = parse_spec({"seeds": 2, "axis": [
    ...     {"path": "spacecraft.wheels[0].torque_limit", "values": [0.002, 0.005, 0.01]}],
    ...     "requirement": [{"metric": "iterations", "at_most": 3}]})
    >>> rows = [{"point": str(p), "status": "ok", "iterations": it}
    ...         for p, it in ((0, "5"), (0, "3"), (1, "3"), (1, "2"), (2, "1"), (2, "3"))]
    >>> sizing = size(spec, rows)
    >>> sizing.to_dict()["feasible"], sizing.to_dict()["smallest"]
    ([{'spacecraft.wheels[0].torque_limit': 0.005}, {'spacecraft.wheels[0].torque_limit': 0.01}], \
{'spacecraft.wheels[0].torque_limit': 0.005})
    >>> [(s.meeting, s.rows) for s in sizing.points[0].support]
    [(1, 2)]
    """
    expected = spec.seeds * spec.samples
    paths = [a.path for a in spec.axes]
    by_point: dict[int, list[Mapping[str, str]]] = {}
    for row in rows:
        by_point.setdefault(int(row["point"]), []).append(row)
    points = []
    for index, combo in enumerate(spec.grid()):
        mine = by_point.get(index, [])
        support = tuple(Support(r, sum(r.meets(row) for row in mine), max(expected, len(mine)))
                        for r in spec.requirements)
        points.append(PointSizing(index, tuple(zip(paths, combo, strict=True)), support))
    feasible = [p for p in points if p.feasible]
    keys = {p.index: _order_key(spec, p) for p in feasible}
    smallest = min(feasible, key=lambda p: keys[p.index]) if feasible else None
    each = {path: min((p for p in feasible), key=lambda p, k=k: keys[p.index][k]).values[k][1]
            for k, path in enumerate(paths)} if feasible else {}
    pareto = tuple(p for p in feasible if not any(
        q is not p and all(a <= b for a, b in zip(keys[q.index], keys[p.index], strict=True))
        and keys[q.index] != keys[p.index] for q in feasible))
    return Sizing(spec.requirements, tuple(points), smallest, each, pareto)


def _order_key(spec: TradeSpec, point: PointSizing) -> tuple[float, ...]:
    """Each axis value as a number to order by: itself, or its position in the spec."""
    key = []
    for axis, (_, value) in zip(spec.axes, point.values, strict=True):
        numeric = isinstance(value, int | float) and not isinstance(value, bool)
        key.append(float(value) if numeric else float(axis.values.index(value)))
    return tuple(key)


def write_sizing(out: str | Path, spec: TradeSpec, rows: Sequence[Mapping[str, str]]
                 ) -> Sizing | None:
    """Write ``out/sizing.json`` atomically when the spec has requirements; return the sizing.

    Without requirements there is nothing to size, and a ``sizing.json`` of earlier ones goes.

    Examples
    --------
    >>> import tempfile
    >>> from runs.trade.spec import parse_spec
    >>> spec = parse_spec({"axis": [{"path": "identification.na", "values": [4]}]})
    >>> write_sizing(tempfile.mkdtemp(), spec, []) is None  # no requirement: nothing to size
    True
    """
    if not spec.requirements:
        (Path(out) / SIZING_FILE).unlink(missing_ok=True)  # of requirements since removed
        return None
    sizing = size(spec, rows)
    atomic_write(Path(out) / SIZING_FILE,
                 (json.dumps(jsonable(sizing.to_dict()), indent=2) + "\n").encode("utf-8"))
    return sizing


def sizing_lines(sizing: Sizing) -> list[str]:
    """The sizing answer in words: the smallest feasible point and its support.

    Each line names what it shows as ``sizing.json`` does: ``smallest_point`` (the feasible
    point, lexicographic over the axes) and, with two axes or more, ``smallest`` (each axis's
    smallest feasible value).

    Examples
    --------
    >>> from runs.trade.spec import parse_spec
    >>> spec = parse_spec({"axis": [{"path": "spacecraft.wheels[0].torque_limit",
    ...     "values": [0.002, 0.005]}], "requirement": [{"metric": "iterations", "at_most": 3}]})
    >>> print("\\n".join(sizing_lines(size(spec, [{"point": "0", "status": "ok",
    ...     "iterations": "4"}, {"point": "1", "status": "ok", "iterations": "2"}]))))
    sizing: 1 of 2 grid points meet every requirement
    smallest_point: spacecraft.wheels[0].torque_limit = 0.005
      iterations <= 3 in every row: 1 of 1 rows (95 % lower bound on the share 0.05)
    """
    feasible = sizing.feasible
    lines = [f"sizing: {len(feasible)} of {len(sizing.points)} grid points meet every "
             "requirement"]
    if sizing.smallest_point is None:
        lines.append("no grid point meets every requirement: widen the axes")
        return lines
    lines.append("smallest_point: " + ", ".join(f"{path} = {_text(value)}"
                                                 for path, value in sizing.smallest_point.values))
    for s in sizing.smallest_point.support:
        lines.append(f"  {s.requirement.text}: {s.meeting} of {s.rows} rows (95 % lower bound "
                     f"on the share {s.share_lower_95:.2g})")
    if len(sizing.smallest_values) > 1:
        lines.append("smallest (each axis on its own, together not necessarily feasible): "
                     + ", ".join(f"{path} = {_text(value)}"
                                 for path, value in sizing.smallest_values.items()))
    if len(sizing.pareto) > 1:
        lines.append("other smallest choices (no feasible point is smaller on every axis): "
                     + "; ".join(", ".join(f"{path} = {_text(v)}" for path, v in p.values)
                                 for p in sizing.pareto if p is not sizing.smallest_point))
    return lines


def _text(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)
