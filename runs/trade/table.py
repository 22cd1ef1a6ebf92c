"""The trade table ``trade.csv``: its columns, the row of one campaign, streaming and reading.

One row per (grid point, seed), or per (grid point, draw, seed) with dispersions.  Columns, in
order: ``id``, ``point`` (grid index), ``sample`` (the draw, with dispersions only), ``seed``,
one column per axis and then per dispersion (named by its path, holding the value set or
drawn), the identified physical parameters beside drawn wing fields
(:mod:`runs.trade.identified`), ``status`` (``ok`` or ``failed``), ``reason`` (the one-line
error of a failed point), the campaign outcome (``iterations``, ``experiment_seconds``,
``max_weighted_uncertainty_db``, ``reached_threshold`` as yes/no, ``verdict``: the console's
``ACCEPT`` or ``CHECK``), actuator use on the excited x
wheel (``max_wheel_speed_rad_s``, ``wheel_speed_fraction`` of the speed limit,
``max_applied_torque_nm``, ``torque_fraction`` of the torque limit), with ``[control] synthesize``
the controller's figures (:data:`CONTROL`), then per truth mode
(``pole1``, ``zero1``, ... in order of the truth's modes of each kind) its truth and identified
frequency [Hz] and damping ratio and their errors in percent of the truth (identified: the
*physical* mode ``summary.json`` ``mode_errors`` pairs with it, so a cancelling, spurious or
out-of-band mode never fills these columns; none paired leaves them empty), and the timing
columns ``wall_seconds`` and ``cpu_seconds`` (CPU time of the worker process over the point; a
value well below the wall time means the cores were busy with other work).

The mode columns follow the base study's truth modes; a point whose plant has more modes of a
kind lists only that many, one with fewer leaves the rest empty.  Floats are written with
``repr`` so that a table read back gives the same bits.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from runs.store import atomic_write
from runs.trade.identified import identified_columns

__all__ = ["CONTROL", "FINISHED", "TIMING", "TradeTable", "cell", "mode_columns",
           "table_columns"]

FINISHED = ("ok", "failed")
"""Statuses of a finished point (its row is kept and the point not run again)."""

TIMING = ("wall_seconds", "cpu_seconds")
"""The columns that differ between two runs of the same trade."""

_OUTCOME = ("iterations", "experiment_seconds", "max_weighted_uncertainty_db",
            "reached_threshold", "verdict", "max_wheel_speed_rad_s", "wheel_speed_fraction",
            "max_applied_torque_nm", "torque_fraction")
CONTROL = ("certified", "crossover_hz", "gain_margin_db", "phase_margin_deg",
           "overshoot_percent", "settling_s", "slew_peak_torque_nm", "slew_torque_fraction",
           "slew_momentum_fraction")
"""The controller's columns of a trade that synthesises (``[control] synthesize = true``):
``certified`` (yes/no: the design on the identified model and the validation slew on the truth
met every requirement), the design's ``crossover_hz``, ``gain_margin_db`` and
``phase_margin_deg`` on the identified model, and the validation slew's ``overshoot_percent``,
``settling_s`` (2 %), peak torque command [N m] and its fractions of the wheel's torque limit
and of its momentum capacity (peak momentum change)."""
_MODE_FIELDS = ("truth_hz", "hz", "error_percent", "truth_damping", "damping",
                "damping_error_percent")


def mode_columns(kind: str, rank: int) -> list[str]:
    """The columns of the ``rank``-th (1-based) truth mode of a kind.

    Examples
    --------
    >>> mode_columns("pole", 1)[:3]
    ['pole1_truth_hz', 'pole1_hz', 'pole1_error_percent']
    """
    return [f"{kind}{rank}_{name}" for name in _MODE_FIELDS]


def table_columns(axis_paths: Sequence[str], mode_kinds: Sequence[str],
                  sampled: bool = False, control: bool = False) -> list[str]:
    """All columns of a trade table, given the axis paths and the truth modes' kinds in order
    (``control``: the trade synthesises controllers, :data:`CONTROL`).

    Examples
    --------
    >>> columns = table_columns(["spacecraft.wheels[0].torque_limit"], ["pole", "zero"])
    >>> columns[:6]
    ['id', 'point', 'seed', 'spacecraft.wheels[0].torque_limit', 'status', 'reason']
    >>> columns[-3:]
    ['zero1_damping_error_percent', 'wall_seconds', 'cpu_seconds']
    """
    modes: list[str] = []
    counts: dict[str, int] = {}
    for kind in mode_kinds:
        counts[kind] = counts.get(kind, 0) + 1
        modes += mode_columns(kind, counts[kind])
    sample = ["sample"] if sampled else []
    synthesis = list(CONTROL) if control else []
    return ["id", "point", *sample, "seed", *axis_paths, *identified_columns(axis_paths),
            "status", "reason", *_OUTCOME, *synthesis, *modes, *TIMING]


def cell(value: Any) -> str:
    """Format one value for the table: exact floats, yes/no booleans, empty for None.

    Examples
    --------
    >>> [cell(v) for v in (0.1, True, None, 3, "ok")]
    ['0.1', 'yes', '', '3', 'ok']
    """
    if value is None:
        return ""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return repr(value)
    return str(value)


class TradeTable:
    """``trade.csv`` of a trade folder: finished rows, streamed appends and the sorted rewrite.

    Parameters
    ----------
    path : Path
        The CSV file.
    columns : list of str
        Its header (see :func:`table_columns`).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> table = TradeTable(pathlib.Path(tempfile.mkdtemp()) / "t.csv", ["id", "status", "x"])
    >>> table.start([])
    >>> table.append({"id": "p1", "status": "ok", "x": 0.5})
    >>> table.finished()
    {'p1': {'id': 'p1', 'status': 'ok', 'x': '0.5'}}
    """

    def __init__(self, path: Path, columns: Sequence[str]):
        self.path = Path(path)
        self.columns = list(columns)

    def finished(self) -> dict[str, dict[str, str]]:
        """Rows of finished points by id; a torn last line or an unfinished status is skipped.

        Raises
        ------
        ValueError
            If the file's header is not this table's (it belongs to another trade).
        """
        if not self.path.exists():
            return {}
        with self.path.open(newline="", encoding="utf-8") as stream:
            reader = csv.reader(stream)
            header = next(reader, None)
            if header is None:
                return {}
            if header != self.columns:
                raise ValueError(f"{self.path} has other columns than this trade; "
                                 "choose another --out or delete it")
            rows = {}
            for values in reader:
                row = dict(zip(header, values, strict=False))
                if len(values) == len(header) and row["status"] in FINISHED:
                    rows[row["id"]] = row
        return rows

    def start(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Write the header and the given rows atomically (dropping anything else)."""
        atomic_write(self.path, self._text(rows).encode("utf-8"))

    def append(self, row: Mapping[str, Any]) -> None:
        """Append one row and flush it to disk."""
        with self.path.open("a", newline="", encoding="utf-8") as stream:
            stream.write(self._text([row], header=False))
            stream.flush()
            os.fsync(stream.fileno())

    def _text(self, rows: Iterable[Mapping[str, Any]], header: bool = True) -> str:
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, self.columns, extrasaction="ignore", lineterminator="\n")
        if header:
            writer.writeheader()
        for row in rows:
            writer.writerow({k: cell(v) for k, v in row.items()})
        return buffer.getvalue()
