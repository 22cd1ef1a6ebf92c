"""The trade spec: a base study, Monte Carlo seeds and the axes whose product is the grid.

A trade spec is a TOML file::

    study = "default"            # or a study file, relative to the spec file
    seeds = 3                    # Monte Carlo seeds per grid point: seed_start .. seed_start+2
    seed_start = 0               # optional, default 0

    [overrides]                  # optional: dotted paths applied to the base study
    "identification.max_iterations" = 4
    "spacecraft.wheels[0].mass" = 0.3

    [[axis]]
    path = "spacecraft.wheels[0].momentum_capacity"
    values = [0.02, 0.05, 0.1]   # optional: scale = "log" draws this axis on log scale

    [[axis]]
    path = "spacecraft.wheels[0].torque_limit"
    range = {start = 0.002, stop = 0.02, num = 4, scale = "log"}

The grid is the product of the axes (the last axis varies fastest) and every grid point runs once
per seed, the seed set as ``run.seed``.  Unquoted dotted keys in ``[overrides]`` arrive as nested
tables and are flattened back to dotted paths, so ``identification.max_iterations = 4`` works
too; a path with a list index must be quoted.

Monte Carlo dispersions (docs/trades.md#monte-carlo-dispersions) draw study fields at random
instead::

    samples = 20                 # draws per grid point
    [[dispersion]]
    path = "spacecraft.bus.mass"
    distribution = "normal"      # mean, sd
    mean = 20.0
    sd = 1.0
    [[dispersion]]
    path = "spacecraft.panels[0].hinge_damping"
    distribution = "lognormal"   # median, sigma (of the natural log)
    median = 0.06
    sigma = 0.3
    # "uniform": low, high

Every grid point (there may be no axis: one point) runs ``samples`` draws times ``seeds``; draw
``j`` of every dispersion is the same at every grid point, drawn from a generator seeded with
``(DRAW_STREAM, seed_start, dispersion index)``, so adding a dispersion leaves the others' draws
alone and the same spec draws the same values.  A dispersion's path must name a real-valued
(float) field, not one an axis sets.  A draw the field refuses (a negative mass) is never
clipped: that row fails with the field's reason.

``[*]`` in place of a list index addresses every entry of that list with the one value (in
axes, dispersions and overrides): ``spacecraft.panels[*].hinge_stiffness`` sets both panels to
the same draw, so a symmetric spacecraft stays symmetric.

Two derived fields are accepted (in axes, dispersions and overrides) although the study
stores neither; each is applied after every other value of the point, so the values it is
derived from are the point's own:

- ``spacecraft.wheels[N].momentum_capacity`` sets ``spin_inertia = H / speed_limit`` with the
  wheel's speed limit, so capacity, inertia and speed limit stay consistent; the rotor's
  ``transverse_inertia`` and ``mass`` are left as they are.
- ``spacecraft.panels[N].damping_ratio`` sets ``hinge_damping = 2 zeta sqrt(k I_h)``, the
  damping ratio ``zeta`` of the panel clamped at its hinge, with the point's hinge stiffness
  ``k`` and the plate's hinge inertia ``I_h`` (:func:`spacecraft.config.clamped_panel_inertia`
  of its mass and size), so a population whose stiffness, mass and span vary keeps its modes'
  damping in the range drawn.

Wheel sizing: ``[[requirement]]`` tables say what a grid point must achieve::

    [[requirement]]
    metric = "certified"         # a trade.csv column (yes/no columns count as 1/0)
    at_least = 1                 # or at_most = ...: exactly one, the bound inclusive
    share = 0.9                  # optional: fraction of the point's rows, default 1.0

    [[requirement]]
    metric = "slew_torque_fraction"
    at_most = 1.0

A requirement names an outcome column of the trade's ``trade.csv`` (not an identity, axis,
status or timing column; the controller's columns need ``[control] synthesize = true``).
Requirements are applied to the finished table (:mod:`runs.trade.sizing`), so changing them and
running the trade again into its folder re-sizes without running a campaign.

Unknown spec keys and field paths are spec errors (raised by :func:`load_spec`, naming the key or
path and the closest valid names); so is an axis value that no grid point can take (every point
holding it is rejected by its study: :func:`check_grid`, run before a trade starts).  A value
only some combinations reject is not: those points fail alone when they run.  ``study`` may
also be a table holding a whole study, which is how the resolved spec that
:meth:`TradeSpec.to_toml` writes reads back to an equal spec.
"""

from __future__ import annotations

import dataclasses
import difflib
import itertools
import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from runs.study import StudyConfig
from runs.trade.paths import (
    apply_values,
    check_distinct,
    check_path,
    expand_path,
    lookup,
    stored_path,
)
from runs.trade.table import TIMING, table_columns
from spacecraft import linear_model, modes
from tomlconfig import ConfigError, dumps_toml

__all__ = ["DISTRIBUTIONS", "DRAW_STREAM", "Axis", "Dispersion", "Requirement", "TradePoint",
           "TradeSpec", "check_grid", "load_spec", "parse_spec"]

_SPEC_KEYS = ("study", "seeds", "seed_start", "overrides", "axis", "samples", "dispersion",
              "requirement")
_REQUIREMENT_KEYS = ("metric", "at_most", "at_least", "share")
DISTRIBUTIONS = {"normal": ("mean", "sd"), "uniform": ("low", "high"),
                 "lognormal": ("median", "sigma")}
"""Each distribution's parameters, in order."""
DRAW_STREAM = 0xD15
"""First word of the seed of every dispersion draw."""
_AXIS_KEYS = ("path", "values", "range", "scale")
_RANGE_KEYS = ("start", "stop", "num", "scale")
_SCALES = ("linear", "log")


@dataclass(frozen=True)
class Axis:
    """One axis of the grid: a dotted field path and its values.

    Examples
    --------
    >>> Axis("spacecraft.wheels[0].torque_limit", (0.005, 0.01), "log").values
    (0.005, 0.01)
    """

    path: str
    values: tuple[Any, ...]
    scale: str = "linear"


@dataclass(frozen=True)
class Dispersion:
    """A study field drawn at random: its path, distribution and the distribution's parameters.

    Examples
    --------
    >>> d = Dispersion("spacecraft.bus.mass", "uniform", (("low", 18.0), ("high", 22.0)))
    >>> values = d.draw(0, 0, 1000)
    >>> bool(18.0 <= values.min() and values.max() < 22.0)
    True
    >>> bool(np.array_equal(d.draw(0, 0, 3), values[:3]))  # the same seed, the same draws
    True
    """

    path: str
    distribution: str
    parameters: tuple[tuple[str, float], ...]

    def draw(self, seed_start: int, index: int, samples: int) -> np.ndarray:
        """The ``samples`` draws of dispersion number ``index`` of a spec."""
        rng = np.random.default_rng([DRAW_STREAM, seed_start, index])
        p = dict(self.parameters)
        if self.distribution == "normal":
            return rng.normal(p["mean"], p["sd"], samples)
        if self.distribution == "uniform":
            return rng.uniform(p["low"], p["high"], samples)
        return p["median"] * np.exp(p["sigma"] * rng.standard_normal(samples))

    def to_dict(self) -> dict[str, Any]:
        """The ``[[dispersion]]`` table of this dispersion."""
        return {"path": self.path, "distribution": self.distribution, **dict(self.parameters)}


@dataclass(frozen=True)
class Requirement:
    """What every grid point must achieve: a metric within a bound in a share of its rows.

    A row meets the requirement when its ``metric`` is a number (``yes``/``no`` read as 1/0)
    with ``value <= bound`` (``at_most``) or ``value >= bound`` (``at_least``); a failed row
    or an empty cell never meets it.

    Examples
    --------
    >>> r = Requirement("slew_torque_fraction", 1.0, at_most=True)
    >>> r.meets({"status": "ok", "slew_torque_fraction": "0.99"}), r.text
    (True, 'slew_torque_fraction <= 1 in every row')
    >>> Requirement("certified", 1.0, at_most=False, share=0.9).meets(
    ...     {"status": "ok", "certified": "no"})
    False
    """

    metric: str
    bound: float
    at_most: bool
    share: float = 1.0

    def meets(self, row: dict[str, str]) -> bool:
        """Whether one ``trade.csv`` row (strings) meets the requirement."""
        text = row.get(self.metric, "")
        if row.get("status") != "ok" or text == "":
            return False
        try:
            value = {"yes": 1.0, "no": 0.0}[text] if text in ("yes", "no") else float(text)
        except ValueError:
            return False
        if math.isnan(value):
            return False
        return value <= self.bound if self.at_most else value >= self.bound

    @property
    def text(self) -> str:
        """``metric <= bound in every row`` (or ``in 90 % of rows``)."""
        share = "every row" if self.share == 1.0 else f"{100 * self.share:g} % of rows"
        return f"{self.metric} {'<=' if self.at_most else '>='} {self.bound:g} in {share}"

    def to_dict(self) -> dict[str, Any]:
        """The ``[[requirement]]`` table of this requirement."""
        return {"metric": self.metric, "at_most" if self.at_most else "at_least": self.bound,
                "share": self.share}


@dataclass(frozen=True)
class TradePoint:
    """One campaign of the trade: a grid point (its axis values) and a seed.

    Examples
    --------
    >>> point = TradePoint("p0-s0", 0, 0, (("run.plant", "spacecraft"),))
    >>> point.id, point.seed
    ('p0-s0', 0)
    """

    id: str
    index: int
    seed: int
    values: tuple[tuple[str, Any], ...]
    sample: int | None = None


@dataclass(frozen=True)
class TradeSpec:
    """A resolved trade spec: the base study (overrides applied), seeds and axes.

    Examples
    --------
    >>> spec = parse_spec({"seeds": 2, "axis": [
    ...     {"path": "spacecraft.wheels[0].torque_limit", "values": [0.005, 0.01]}]})
    >>> [p.id for p in spec.points()]
    ['p0-s0', 'p0-s1', 'p1-s0', 'p1-s1']
    >>> spec.points()[3].values
    (('spacecraft.wheels[0].torque_limit', 0.01),)
    """

    study: StudyConfig
    axes: tuple[Axis, ...]
    seeds: int = 1
    seed_start: int = 0
    dispersions: tuple[Dispersion, ...] = ()
    samples: int = 1
    requirements: tuple[Requirement, ...] = ()

    @property
    def synthesizes(self) -> bool:
        """Whether the trade's campaigns synthesise controllers (its rows carry their columns)."""
        return self.study.control.synthesize or any(
            a.path == "control.synthesize" and any(a.values) for a in self.axes)

    def columns(self) -> list[str]:
        """The columns of this trade's ``trade.csv`` (:func:`runs.trade.table.table_columns`).

        Examples
        --------
        >>> spec = parse_spec({"axis": [{"path": "run.plant", "values": ["spacecraft"]}]})
        >>> spec.columns()[:4]
        ['id', 'point', 'seed', 'run.plant']
        """
        kinds = [m.kind for m in modes(linear_model(self.study.spacecraft))]
        paths = [a.path for a in self.axes] + [d.path for d in self.dispersions]
        return table_columns(paths, kinds, sampled=bool(self.dispersions),
                             control=self.synthesizes)

    def metric_columns(self) -> list[str]:
        """The columns a requirement may name: every numeric or yes/no outcome column of
        :meth:`columns` (not the text ``verdict``)."""
        given = {"id", "point", "sample", "seed", "status", "reason", "verdict", *TIMING,
                 *(a.path for a in self.axes), *(d.path for d in self.dispersions)}
        return [c for c in self.columns() if c not in given]

    @property
    def seed_values(self) -> range:
        """The seeds every grid point runs with."""
        return range(self.seed_start, self.seed_start + self.seeds)

    def grid(self) -> list[tuple[Any, ...]]:
        """The axis values of every grid point, last axis varying fastest."""
        return list(itertools.product(*(axis.values for axis in self.axes)))

    def draws(self) -> np.ndarray:
        """The drawn values, shape (samples, dispersions): row ``j`` is draw ``j``.

        Examples
        --------
        >>> spec = parse_spec({"samples": 3, "dispersion": [{"path": "spacecraft.bus.mass",
        ...     "distribution": "normal", "mean": 20.0, "sd": 1.0}]})
        >>> spec.draws().shape, [p.id for p in spec.points()]
        ((3, 1), ['p0-d0-s0', 'p0-d1-s0', 'p0-d2-s0'])
        """
        return np.column_stack([np.zeros(self.samples)] + [
            d.draw(self.seed_start, k, self.samples) for k, d in enumerate(self.dispersions)
        ])[:, 1:]

    def points(self) -> list[TradePoint]:
        """Every (grid point, draw, seed) campaign, in table order, with stable ids."""
        grid = self.grid()
        width = len(str(len(grid) - 1))
        seed_width = len(str(self.seed_values[-1]))
        paths = [axis.path for axis in self.axes]
        if not self.dispersions:
            return [TradePoint(f"p{index:0{width}d}-s{seed:0{seed_width}d}", index, seed,
                               tuple(zip(paths, combo, strict=True)))
                    for index, combo in enumerate(grid) for seed in self.seed_values]
        draws = self.draws().tolist()
        drawn = [d.path for d in self.dispersions]
        sample_width = len(str(self.samples - 1))
        return [TradePoint(f"p{index:0{width}d}-d{j:0{sample_width}d}-s{seed:0{seed_width}d}",
                           index, seed, (*zip(paths, combo, strict=True),
                                         *zip(drawn, draws[j], strict=True)), j)
                for index, combo in enumerate(grid) for j in range(self.samples)
                for seed in self.seed_values]

    def to_dict(self) -> dict[str, Any]:
        """The resolved spec as plain values (the study written out in full)."""
        document = {"seeds": self.seeds, "seed_start": self.seed_start,
                    "study": self.study.to_dict(),
                    "axis": [{"path": a.path, "values": list(a.values), "scale": a.scale}
                             for a in self.axes]}
        if self.dispersions:
            document["samples"] = self.samples
            document["dispersion"] = [d.to_dict() for d in self.dispersions]
        if self.requirements:
            document["requirement"] = [r.to_dict() for r in self.requirements]
        if not self.axes:
            del document["axis"]
        return document

    def to_toml(self) -> str:
        """The resolved spec as TOML text; :func:`parse_spec` of it gives an equal spec."""
        return dumps_toml(self.to_dict())

    def campaigns_toml(self) -> str:
        """The resolved spec without its requirements: what decides the campaigns and rows.

        Examples
        --------
        >>> spec = parse_spec({"axis": [{"path": "identification.na", "values": [4]}],
        ...     "requirement": [{"metric": "iterations", "at_most": 3}]})
        >>> "requirement" in spec.to_toml(), "requirement" in spec.campaigns_toml()
        (True, False)
        """
        return dumps_toml({k: v for k, v in self.to_dict().items() if k != "requirement"})


def load_spec(path: str | Path) -> TradeSpec:
    """Read and validate a trade spec file (see the module text for the format).

    Raises
    ------
    ConfigError
        For an unreadable file, invalid TOML, an unknown key or field path, or a bad axis.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "spec.toml"
    >>> _ = path.write_text('seeds = 2\\n[[axis]]\\npath = "identification.na"\\n'
    ...                     'values = [4, 6]\\n')
    >>> [p.id for p in load_spec(path).points()]
    ['p0-s0', 'p0-s1', 'p1-s0', 'p1-s1']
    >>> load_spec(path.parent / "missing.toml")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: cannot read trade spec .../missing.toml: No such file ...
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError("", f"cannot read trade spec {path}: {err.strerror}") from None
    try:
        mapping = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError("", f"{path} is not valid TOML: {err}") from None
    return parse_spec(mapping, path.parent)


def parse_spec(mapping: dict[str, Any], base_dir: str | Path = ".") -> TradeSpec:
    """Validate a parsed trade spec; a ``study`` path is taken relative to ``base_dir``.

    Examples
    --------
    >>> parse_spec({"axis": [{"path": "spacecraft.wheels[0].torque_limt", "values": [1]}]})
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: axis[0].path names no setting: spacecraft.wheels[0].torque_limt \
is not a known setting (did you mean torque_limit, torque_lsb, torque_noise?)
    >>> parse_spec({"axes": []})
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: axes is not a trade spec key (did you mean axis, samples?)
    """
    _check_keys(mapping, _SPEC_KEYS, "")
    study = _base_study(mapping.get("study", "default"), Path(base_dir))
    overrides = _flatten(_table(mapping.get("overrides", {}), "overrides"))
    for path in overrides:
        check_path(study, path, "overrides")
    try:
        study = apply_values(study, overrides.items())
    except ConfigError as err:
        raise ConfigError("overrides", f"give a bad value: {err}") from None
    raw_axes = mapping.get("axis", [] if "dispersion" in mapping else None)
    if not isinstance(raw_axes, list) or not (raw_axes or "dispersion" in mapping):
        raise ConfigError("axis", "must be one or more [[axis]] tables with path and values "
                                  "or range (or give [[dispersion]] tables)")
    axes = tuple(_axis(raw, f"axis[{i}]", study) for i, raw in enumerate(raw_axes))
    dispersions = _dispersions(mapping, study)
    check_distinct([(f"axis[{i}]", a.path) for i, a in enumerate(axes)]
                    + [(f"dispersion[{i}]", d.path) for i, d in enumerate(dispersions)])
    seeds = _whole(mapping.get("seeds", 1), "seeds", 1)
    seed_start = _whole(mapping.get("seed_start", 0), "seed_start", 0)
    samples = _whole(mapping.get("samples", 1), "samples", 1)
    if "samples" in mapping and not dispersions:
        raise ConfigError("samples", "needs [[dispersion]] tables to draw from")
    spec = TradeSpec(study, axes, seeds, seed_start, dispersions, samples)
    if "requirement" not in mapping:
        return spec
    raw = mapping["requirement"]
    if not isinstance(raw, list) or not raw:
        raise ConfigError("requirement", "must be one or more [[requirement]] tables with "
                                         "metric and at_most or at_least")
    allowed = spec.metric_columns()
    return dataclasses.replace(spec, requirements=tuple(
        _requirement(table, f"requirement[{i}]", allowed) for i, table in enumerate(raw)))


def _requirement(raw: Any, where: str, allowed: Sequence[str]) -> Requirement:
    """One ``[[requirement]]`` table, its metric one of the trade's outcome columns."""
    table = _table(raw, where)
    _check_keys(table, _REQUIREMENT_KEYS, where)
    metric = table.get("metric")
    if metric not in allowed:
        close = difflib.get_close_matches(str(metric), allowed, n=3, cutoff=0.5)
        hint = f"did you mean {', '.join(close)}? " if close else ""
        synthesis = "" if "certified" in allowed else (
            "; the controller's columns need [control] synthesize = true")
        raise ConfigError(f"{where}.metric", f"must be a trade.csv column of this trade, got "
                          f"{metric!r} ({hint}allowed: {', '.join(allowed)}{synthesis})")
    if ("at_most" in table) == ("at_least" in table):
        raise ConfigError(where, "must give exactly one of at_most or at_least")
    key = "at_most" if "at_most" in table else "at_least"
    bound = float(_number(table[key], f"{where}.{key}"))
    share = table.get("share", 1.0)
    if isinstance(share, bool) or not isinstance(share, int | float) or not 0 < share <= 1:
        raise ConfigError(f"{where}.share", f"must be a fraction of rows in (0, 1], got "
                                            f"{share!r}")
    return Requirement(metric, bound, key == "at_most", float(share))


def _dispersions(mapping: dict[str, Any], study: StudyConfig) -> tuple[Dispersion, ...]:
    raw = mapping.get("dispersion", [])
    if not isinstance(raw, list) or ("dispersion" in mapping and not raw):
        raise ConfigError("dispersion", "must be one or more [[dispersion]] tables")
    return tuple(_dispersion(table, f"dispersion[{i}]", study) for i, table in enumerate(raw))


def _dispersion(raw: Any, where: str, study: StudyConfig) -> Dispersion:
    table = _table(raw, where)
    distribution = _choice(table.get("distribution"), tuple(DISTRIBUTIONS),
                           f"{where}.distribution")
    names = DISTRIBUTIONS[distribution]
    _check_keys(table, ("path", "distribution", *names), where)
    path = table.get("path")
    if not isinstance(path, str):
        raise ConfigError(f"{where}.path", f"must be a dotted field path string, got {path!r}")
    check_path(study, path, f"{where}.path")
    first = expand_path(study, path)[0]  # [*]: every entry holds the same kind of field
    current = lookup(study.to_dict(), stored_path(first))
    if current == "preset" and path.startswith("gyro."):  # the preset's number, resolved
        current = getattr(study.gyro.resolved(), path.removeprefix("gyro."), None)
    if not isinstance(current, float):
        raise ConfigError(f"{where}.path", f"must name a real-valued (float) field, {path} "
                                           f"holds {current!r}")
    values = []
    for name in names:
        if name not in table:
            raise ConfigError(f"{where}.{name}", f"is missing ({distribution} needs "
                                                 f"{', '.join(names)})")
        values.append(float(_number(table[name], f"{where}.{name}")))
    first, second = values
    if distribution == "uniform" and not first < second:
        raise ConfigError(f"{where}.high", f"must be > low ({first:g}), got {second:g}")
    if distribution != "uniform" and second <= 0:
        raise ConfigError(f"{where}.{names[1]}", f"must be > 0, got {second:g}")
    if distribution == "lognormal" and first <= 0:
        raise ConfigError(f"{where}.median", f"must be > 0, got {first:g}")
    return Dispersion(path, distribution, tuple(zip(names, values, strict=True)))


def check_grid(spec: TradeSpec) -> None:
    """Refuse an axis value that every grid point holding it makes an invalid study.

    Each grid point's study (base study, overrides, axis values) is built and its campaign
    settings resolved, as a point does before it runs; nothing runs.

    Raises
    ------
    ValueError
        Naming the axis value and the first reason its points gave.

    Examples
    --------
    >>> check_grid(parse_spec({"axis": [
    ...     {"path": "identification.white_noise_duration", "values": [120.0, -60.0]}]}))
    Traceback (most recent call last):
    ...
    ValueError: axis identification.white_noise_duration = -60.0 is refused by every grid ...
    >>> check_grid(parse_spec({"axis": [{"path": "identification.na", "values": [4, 6]}]}))
    """
    reasons: dict[tuple[int, int], str] = {}
    grid = spec.grid()
    for combo in grid:
        try:
            apply_values(spec.study, zip((a.path for a in spec.axes), combo,
                                         strict=True)).campaign_settings()
        except ValueError as err:
            for k, value in enumerate(combo):
                reasons.setdefault((k, spec.axes[k].values.index(value)), str(err))
            continue
        for k, value in enumerate(combo):
            reasons[(k, spec.axes[k].values.index(value))] = ""
    for (k, j), reason in reasons.items():
        if reason:
            axis = spec.axes[k]
            raise ValueError(f"axis {axis.path} = {axis.values[j]!r} is refused by every grid "
                             f"point holding it: {' '.join(reason.split())}")


def _base_study(study: Any, base_dir: Path) -> StudyConfig:
    if isinstance(study, dict):
        return StudyConfig.from_dict(study)
    if not isinstance(study, str):
        raise ConfigError("study", f'must be "default" or a study file path, got {study!r}')
    if study == "default":
        return StudyConfig()
    path = base_dir / study
    if not path.is_file():
        raise ConfigError("study", f"{study!r}: no study file {path} (a study path is taken "
                                   f"relative to the trade spec's folder, {base_dir})")
    try:
        return StudyConfig.from_toml(path)
    except ConfigError as err:
        raise err.within("study") if err.field else ConfigError("study", err.problem) from None


def _axis(raw: Any, where: str, study: StudyConfig) -> Axis:
    table = _table(raw, where)
    _check_keys(table, _AXIS_KEYS, where)
    path = table.get("path")
    if not isinstance(path, str):
        raise ConfigError(f"{where}.path", f"must be a dotted field path string, got {path!r}")
    if path == "run.seed":
        raise ConfigError(f"{where}.path", "cannot be run.seed: give seeds and seed_start")
    check_path(study, path, f"{where}.path")
    if ("values" in table) == ("range" in table):
        raise ConfigError(where, "must give exactly one of values = [...] or "
                                 "range = {start, stop, num, scale}")
    if "range" in table:
        if "scale" in table:
            raise ConfigError(f"{where}.scale", "goes inside range = {..., scale = ...}")
        return Axis(path, *_range_values(table["range"], f"{where}.range"))
    values = table["values"]
    if not isinstance(values, list) or not values:
        raise ConfigError(f"{where}.values", f"must be a non-empty list, got {values!r}")
    if not all(isinstance(v, bool | int | float | str) for v in values):
        raise ConfigError(f"{where}.values", "must be numbers, strings or booleans (a list-valued "
                                             "field such as band_hz is set in [overrides] or "
                                             f"by one study per value), got {values!r}")
    if len(set(map(repr, values))) != len(values):
        raise ConfigError(f"{where}.values", f"must not repeat a value, got {values!r}")
    scale = _choice(table.get("scale", "linear"), _SCALES, f"{where}.scale")
    if scale == "log" and not all(_positive(v) for v in values):
        raise ConfigError(f"{where}.values", f"must all be numbers > 0 on a log scale, "
                                             f"got {values}")
    return Axis(path, tuple(values), scale)


def _range_values(raw: Any, where: str) -> tuple[tuple[Any, ...], str]:
    table = _table(raw, where)
    _check_keys(table, _RANGE_KEYS, where)
    for key in ("start", "stop", "num"):
        if key not in table:
            raise ConfigError(f"{where}.{key}", "is missing (range = {start, stop, num, scale})")
    start, stop = (_number(table[k], f"{where}.{k}") for k in ("start", "stop"))
    num = _whole(table["num"], f"{where}.num", 1)
    scale = _choice(table.get("scale", "linear"), _SCALES, f"{where}.scale")
    if scale == "log":
        if not (_positive(start) and _positive(stop)):
            raise ConfigError(where, f"needs start and stop > 0 on a log scale, got "
                                     f"start = {start}, stop = {stop}")
        values = [float(v) for v in np.geomspace(start, stop, num)]
    else:
        values = [float(v) for v in np.linspace(start, stop, num)]
        if all(isinstance(table[k], int) for k in ("start", "stop")) and all(
                v.is_integer() for v in values):
            values = [int(v) for v in values]
    if len(set(values)) != len(values):
        raise ConfigError(where, f"gives repeated values {values}")
    return tuple(values), scale


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            flat.update(_flatten(value, path))
        else:
            flat[path] = value
    return flat


def _check_keys(table: dict[str, Any], known: Sequence[str], where: str) -> None:
    for key in table:
        if key not in known:
            close = difflib.get_close_matches(key, known, n=3, cutoff=0.5)
            hint = f"did you mean {', '.join(close)}?" if close else f"known: {', '.join(known)}"
            name = f"{where}.{key}" if where else key
            raise ConfigError(name, f"is not a trade spec key ({hint})")


def _table(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError(where, f"must be a table, got {value!r}")
    return value


def _whole(value: Any, where: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(where, f"must be a whole number >= {low}, got {value!r}")
    return value


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(where, f"must be a finite number, got {value!r}")
    return value


def _positive(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and value > 0


def _choice(value: Any, choices: Sequence[str], where: str) -> str:
    if value not in choices:
        raise ConfigError(where, f"must be one of {', '.join(choices)}, got {value!r}")
    return value
