"""Does the automated campaign hold on spacecraft it was not developed on?  Two populations.

Population A and B (``benchmarks/populations/stiffness_sigma_0.1.toml`` and ``..._0.3.toml``,
trade specs ``satid trade`` runs as they are) are 60 spacecraft each, drawn by the trade's
dispersions: each wing's hinge stiffness on its own, lognormal with sigma 0.1 (A) or 0.3 (B)
in the log; each wing's clamped damping ratio uniform in 0.3 % .. 5 %; panel mass 0.5 .. 3 kg
and span 0.4 .. 0.8 m; bus mass 12 .. 40 kg; gyro angle random walk 1 .. 4 times the
G364PDC0's; x-wheel torque limit 2 .. 7 mN m.  Every spacecraft runs one campaign with the
campaign's defaults, and again with the fixed ARMAX(8,8,8) of the paper
(``identification.order_selection = "fixed"``); where the defaults are that fixed ARMAX(8) the
two tables are one.  Each campaign is scored against its linear truth model
(:mod:`runs.trade.scoring`: the identifiable rule, the one-to-one pairing, spurious, false
accept and false stop are defined there) and the table printed per population and variant.

Everything runs on the trade machinery (:func:`runs.trade.run.run_trade`): local worker
processes by default, a Dask cluster with ``--scheduler``.  The trade folders go to a fresh
temporary folder, or to ``--out`` (rerunning into it resumes; after a code change give
another one).  Nothing outside the repository is read, and the draws and campaigns are
deterministic (the same table but for the timing columns).

    .venv/bin/python benchmarks/generalization.py                   # 2 x 60 spacecraft
    .venv/bin/python benchmarks/generalization.py --smoke           # 3 of each, quick
    .venv/bin/python benchmarks/generalization.py --samples 20 --fixed-only --workers 2
    .venv/bin/python benchmarks/generalization.py --auto-only --draws A57,B36 --workers 1
    .venv/bin/python benchmarks/generalization.py --populations A --draws 3,17

``--draws`` runs chosen draws only, each the same spacecraft and campaign as in the full run
(draw ``j`` keeps its values, seed and point id ``p0-dNN-s0``), into a folder of its own
(``A-defaults-draws``), and prints one line per draw besides the table.

Measured 2026-12-22, 2 workers on 2 cores, with the campaign decisions of 082d4ae (no later
commit changes a model, a design or a stop; 5161b74 adds a warning and rewords the log): A's
defaults on 89ba0a1; B's on a27d5c9 (draw 01 recorded on 89ba0a1, draws 00 and 02 resumed from
their run folders after a restart); both fixed ARMAX(8) tables on e133fc3.  B's run gives, draw
by draw, the ``model.json``, verdict, iterations and experiment time of an earlier table
assembled from reruns on 84fc93e and 082d4ae::

                                          A defaults  A fixed(8)  B defaults  B fixed(8)
    end ACCEPT                                 58          25          58           6
    ACCEPT, all within 1 %, no spurious        58          24          58           6
    false accepts / false stops               0 / 0       1 / 1       0 / 0       0 / 0
    spurious in-band mode                       0           8           0           5
    an identifiable mode not found              0           5           0          38
    experiment time median / 90 % / max [s]  732 / 2417  1560 / 1697  600 / 2050  1560 / 1808
                                               / 5600      / 4008      / 4655      / 4814
    CPU median / 90 % / max [s]              14 / 76     3.3 / 4.4    7.9 / 109   4.0 / 5.9
                                               / 519       / 12        / 370       / 19

Short of good with the defaults: A and B draws 50 and 51, CHECK at the iteration limit on
models that pass every binding check (A 50 -19.78 dB, A 51 -19.75, B 50 -19.92, B 51 -14.26;
B 51's zeros at 0.433 and 0.468 Hz around a pole at 0.464 Hz, its final BJ(18) every mode
within 0.27 %).  A rate never seen in N = 60 is below 1 - 0.05^(1/60) = 4.9 % (95 %).  A
fixed ARMAX(8) table of A run before 082d4ae had 23 good; draws 01, 04 and 54 now end sooner,
04 ACCEPT.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from runs.trade.paths import apply_values
from runs.trade.run import dask_executor, load_spec, run_trade
from runs.trade.scoring import Score, score
from runs.trade.spec import TradePoint, TradeSpec

POPULATIONS = {"A": "stiffness_sigma_0.1.toml", "B": "stiffness_sigma_0.3.toml"}
"""Population name -> its trade spec in benchmarks/populations/."""
FIXED = (("identification.order_selection", "fixed"), ("identification.structure", "armax"),
         ("identification.na", 8), ("identification.nb", 8), ("identification.nc", 8))
"""The fixed ARMAX(8,8,8) of the paper (today's default before the loop chose orders)."""
SMOKE_SAMPLES = 3


@dataclass(frozen=True)
class DrawnSpec(TradeSpec):
    """A population's trade spec that runs only the draws ``chosen`` (their indices).

    Everything else is the full spec's, so draw ``j`` has the values, seed and point id it
    has in the full run, and the folder's ``trade_spec.toml`` is the full spec's text (a
    ``satid trade`` of that spec into the folder finds these points finished).
    """

    chosen: tuple[int, ...] = ()

    def points(self) -> list[TradePoint]:
        """The chosen draws' campaigns, in table order."""
        return [p for p in super().points() if p.sample in self.chosen]


def population_spec(name: str, samples: int | None = None, fixed: bool = False,
                    draws: Sequence[int] | None = None) -> TradeSpec:
    """The trade spec of a population: its first ``samples`` draws (or only the ``draws``
    given, by index), defaults or fixed ARMAX(8).

    Draw ``j`` is the same whatever ``samples`` is (a smaller run is a prefix of the full one)
    and whichever ``draws`` are chosen.

    Examples
    --------
    >>> spec = population_spec("A", samples=2, fixed=True)
    >>> len(spec.points()), spec.study.identification.na, len(spec.dispersions)
    (2, 8, 9)
    >>> [p.id for p in population_spec("A", draws=[57, 3]).points()]
    ['p0-d03-s0', 'p0-d57-s0']
    """
    spec = load_spec(Path(__file__).parent / "populations" / POPULATIONS[name])
    if samples is not None:
        spec = replace(spec, samples=samples)
    if fixed:
        spec = replace(spec, study=apply_values(spec.study, FIXED))
    if draws is not None:
        spec = DrawnSpec(**{f: getattr(spec, f) for f in spec.__dataclass_fields__},
                         chosen=tuple(sorted(set(draws))))
    return spec


def parse_draws(text: str, populations: str) -> dict[str, tuple[int, ...]]:
    """The draws ``--draws`` names, per population: ``"A57,B36"`` (each with its population)
    or ``"3,17"`` (the same draws of every population in ``populations``).

    Raises ValueError naming ``--draws`` for a token that is neither, an unknown population or
    a draw outside ``0 .. samples - 1`` of that population's spec.

    Examples
    --------
    >>> parse_draws("A57,B36", "AB")
    {'A': (57,), 'B': (36,)}
    >>> parse_draws("3, 17", "A")
    {'A': (3, 17)}
    >>> parse_draws("A60", "AB")
    Traceback (most recent call last):
    ...
    ValueError: --draws: draw 60 of population A is not one of its draws 0 .. 59
    """
    chosen: dict[str, set[int]] = {}
    for token in (t.strip() for t in text.split(",") if t.strip()):
        match = re.fullmatch(r"([A-Za-z]?)(\d+)", token)
        if match is None:
            raise ValueError(f"--draws: {token!r} is not a draw (e.g. 57) or a population's "
                             "draw (e.g. A57)")
        named, index = match.group(1).upper(), int(match.group(2))
        for name in (named,) if named else populations:
            if name not in POPULATIONS:
                raise ValueError(f"--draws: no population {name!r} (one of "
                                 f"{', '.join(POPULATIONS)})")
            samples = population_spec(name).samples
            if index >= samples:
                raise ValueError(f"--draws: draw {index} of population {name} is not one of "
                                 f"its draws 0 .. {samples - 1}")
            chosen.setdefault(name, set()).add(index)
    if not chosen:
        raise ValueError("--draws: no draw given")
    return {name: tuple(sorted(chosen[name])) for name in POPULATIONS if name in chosen}


def scored_rows(out: Path, rows: Sequence[dict[str, str]]) -> list[tuple[dict, Score | None]]:
    """Each trade row with the score of its point's summary (None for a failed point)."""
    scored = []
    for row in rows:
        summary = out / "points" / row["id"] / "summary.json"
        result = score(json.loads(summary.read_text())) if row["status"] == "ok" else None
        scored.append((row, result))
    return scored


def _spread(values: Sequence[float]) -> str:
    if not values:
        return "-"
    median, p90 = np.percentile(values, [50, 90])
    return f"median {median:7.1f}   90 % {p90:7.1f}   max {max(values):7.1f}"


def _share(count: int, n: int) -> str:
    return f"{count:3d} / {n}  ({100.0 * count / n:5.1f} %)" if n else "-"


def table_lines(title: str, scored: Sequence[tuple[dict, Score | None]]) -> list[str]:
    """The printed table of one population and variant.

    Examples
    --------
    >>> good = Score(accept=True, reached=True, identifiable=4, off=(), spurious=())
    >>> row = {"experiment_seconds": "360.0", "cpu_seconds": "9.5", "wall_seconds": "10.0",
    ...        "stop_reason": "threshold"}
    >>> print("\\n".join(table_lines("A", [(row, good)])[:3]))
    A: N = 1 spacecraft (0 failed to run)
      end ACCEPT                                         1 / 1  (100.0 %)
      every identifiable in-band mode within 1 %         1 / 1  (100.0 %)
    """
    n = len(scored)
    ok = [(row, s) for row, s in scored if s is not None]
    bound = 100.0 * (1.0 - 0.05 ** (1.0 / n)) if n else math.nan
    count = {name: sum(getattr(s, name) for _, s in ok)
             for name in ("accept", "reached", "modes_ok", "good", "false_accept",
                          "false_stop")}
    spurious = sum(bool(s.spurious) for _, s in ok)
    worst = [s.worst_error_percent for _, s in ok if s.worst_error_percent is not None]
    finite = [w for w in worst if math.isfinite(w)]
    rows = [
        ("end ACCEPT", _share(count["accept"], n)),
        ("every identifiable in-band mode within 1 %", _share(count["modes_ok"], n)),
        ("ACCEPT, all of them within 1 %, no spurious", _share(count["good"], n)),
        ("reached (stopped on the threshold)", _share(count["reached"], n)),
        ("FALSE ACCEPTS (ACCEPT/reached, off or spurious)", _share(count["false_accept"], n)),
        ("FALSE STOPS (reached, a mode off)", _share(count["false_stop"], n)),
        ("with a spurious in-band mode", _share(spurious, n)),
        ("identifiable truth modes per spacecraft",
         _spread([float(s.identifiable) for _, s in ok])),
        ("worst identifiable mode error [%]", _spread(finite) + (
            f"  ({len(worst) - len(finite)} with one not found)" if len(finite) < len(worst)
            else "")),
        ("experiment time [s]", _spread([float(r["experiment_seconds"]) for r, _ in ok])),
        ("compute time, CPU [s]", _spread([float(r["cpu_seconds"]) for r, _ in scored])),
        ("compute time, wall [s]", _spread([float(r["wall_seconds"]) for r, _ in scored])),
    ]
    return [f"{title}: N = {n} spacecraft ({n - len(ok)} failed to run)",
            *(f"  {label:<48} {value}" for label, value in rows),
            f"  (none observed in N = {n}: 95 % upper bound on its rate 1 - 0.05^(1/N) = "
            f"{bound:.1f} %)"]


def draw_lines(scored: Sequence[tuple[dict, Score | None]]) -> list[str]:
    """One line per campaign: its point, end, whether it reached, iterations, experiment and
    CPU time, worst identifiable mode error and what is off.

    Examples
    --------
    >>> good = Score(accept=True, reached=True, identifiable=4, off=(), spurious=(),
    ...              worst_error_percent=0.21)
    >>> row = {"id": "p0-d57-s0", "verdict": "ACCEPT", "reached_threshold": "yes",
    ...        "iterations": "3", "experiment_seconds": "480.0", "cpu_seconds": "9.5"}
    >>> draw_lines([(row, good)])[0]
    '  p0-d57-s0  ACCEPT reached      3 it  480 s  cpu    9.5 s  worst 0.21 %  ok'
    """
    lines = []
    for row, s in scored:
        if s is None:
            lines.append(f"  {row['id']}  failed: {row.get('reason', '')}")
            continue
        worst = "-" if s.worst_error_percent is None else f"{s.worst_error_percent:.2f} %"
        misses = [f"off {m.kind} {m.truth_hz:.4g} Hz ("
                  + ("unpaired" if m.error_percent is None else f"{m.error_percent:+.2f} %")
                  + ")" for m in s.off]
        flags = ((["FALSE ACCEPT"] if s.false_accept else []) + misses
                 + [f"spurious {k} {f:.3g} Hz" for k, f, _ in s.spurious])
        stop = "reached" if row["reached_threshold"] == "yes" else "not reached"
        lines.append(f"  {row['id']}  {row['verdict']:<6} {stop:<11} "
                     f"{row['iterations']:>2} it {float(row['experiment_seconds']):4.0f} s  "
                     f"cpu {float(row['cpu_seconds']):6.1f} s  worst {worst}  "
                     f"{'; '.join(flags) or 'ok'}")
    return lines


def run_population(name: str, fixed: bool, samples: int | None, out: Path,
                   workers: int | None, scheduler: str | None,
                   draws: Sequence[int] | None = None) -> list[tuple[dict, Score | None]]:
    """Run (or resume) one population's trade into ``out`` and score every point."""
    spec = population_spec(name, samples, fixed, draws)
    if scheduler is None:
        result = run_trade(spec, out, workers=workers)
    else:
        with dask_executor(scheduler) as executor:
            result = run_trade(spec, out, executor=executor)
    return scored_rows(out.resolve(), result.rows)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--samples", type=int, default=None,
                      help="spacecraft per population (default: the specs' 60)")
    size.add_argument("--smoke", action="store_true",
                      help=f"{SMOKE_SAMPLES} spacecraft per population (a quick check)")
    size.add_argument("--draws", default=None,
                      help="only these draws, e.g. A57,B36 or 3,17 (of --populations)")
    parser.add_argument("--workers", type=int, default=None,
                        help="local worker processes (default: the cores)")
    parser.add_argument("--scheduler", default=None, help="Dask scheduler address")
    parser.add_argument("--populations", default="AB", help="which populations: A, B or AB")
    variant = parser.add_mutually_exclusive_group()
    variant.add_argument("--fixed-only", action="store_true",
                         help="only the fixed ARMAX(8,8,8)")
    variant.add_argument("--auto-only", action="store_true",
                         help="only the campaign's defaults")
    parser.add_argument("--out", type=Path, default=None,
                        help="folder for the trade folders (default: a fresh temporary one)")
    args = parser.parse_args(argv)
    samples = SMOKE_SAMPLES if args.smoke else args.samples
    chosen: dict[str, tuple[int, ...] | None] = dict.fromkeys(args.populations)
    if args.draws is not None:
        try:
            chosen = dict(parse_draws(args.draws, args.populations))
        except ValueError as err:
            parser.error(str(err))
    out = args.out if args.out is not None else Path(tempfile.mkdtemp(prefix="generalization-"))
    variants = [("campaign defaults", False), ("fixed ARMAX(8,8,8)", True)]
    if args.fixed_only:
        variants = variants[1:]
    if args.auto_only:
        variants = variants[:1]
    print(f"trade folders under {out}")
    for name, draws in chosen.items():
        specs = {fixed: population_spec(name, samples, fixed).to_toml() for _, fixed in variants}
        for label, fixed in variants:
            if not fixed and specs.get(True) == specs[False]:
                print(f"\npopulation {name}: the campaign defaults are the fixed ARMAX(8,8,8) "
                      "here: one table")
                continue
            folder = out / (f"{name}-{'fixed' if fixed else 'defaults'}"
                            f"{'' if draws is None else '-draws'}")
            scored = run_population(name, fixed, samples, folder, args.workers, args.scheduler,
                                    draws)
            sigma = POPULATIONS[name].removeprefix("stiffness_sigma_").removesuffix(".toml")
            print()
            if draws is not None:
                print("\n".join(draw_lines(scored)))
            print("\n".join(table_lines(f"population {name} (hinge stiffness sigma {sigma}), "
                                        f"{label}", scored)))


if __name__ == "__main__":
    main()
