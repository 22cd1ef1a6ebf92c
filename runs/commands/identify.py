"""``satid identify DATA.csv [--dt S] [--structure S] [--orders N... | auto] [--out DIR]``.

The command's arguments and its output; the work is :func:`runs.measured.identify_file`,
imported when the command runs, so ``satid identify --help`` loads no numerics.

Examples
--------
>>> parser = argparse.ArgumentParser()
>>> add_arguments(parser)
>>> parser.parse_args(["d.csv", "--structure", "bj"]).structure
'bj'
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["DEFAULT_ORDERS", "DETRENDS", "STRUCTURES", "add_arguments", "execute"]

DETRENDS = ("none", "constant", "linear")
"""What ``--detrend`` removes from u and y."""

STRUCTURES = ("armax", "bj", "oe", "arx")
"""``--structure`` choices: :data:`identification.structures.STRUCTURES` (a test keeps them
equal; importing that package here would cost the command's ``--help`` its start-up time)."""

DEFAULT_ORDERS = {"na": 8, "nb": 8, "nc": 8, "nd": 8, "nf": 8, "nk": 1}
"""Every structure's orders when ``--orders`` is not given."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the arguments of ``satid identify``.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> args = parser.parse_args(["d.csv", "--orders", "auto", "--no-report"])
    >>> args.data, args.orders, args.detrend, args.no_report, args.structure
    (PosixPath('d.csv'), ['auto'], 'constant', True, 'armax')
    """
    parser.add_argument("data", type=Path, help="CSV data file with u and y columns")
    parser.add_argument("--dt", type=float, help="sample period [s] (when the file gives none)")
    parser.add_argument("--structure", choices=STRUCTURES, default="armax",
                        help="model structure (default armax)")
    parser.add_argument("--noise-integrator", action="store_true",
                        help="fixed integrator in the noise model (integrated outputs)")
    parser.add_argument("--orders", nargs="+", default=None, metavar="N",
                        help="the structure's orders (armax NA NB NC NK, arx NA NB NK, oe NB NF "
                             "NK, bj NB NC ND NF NK), or 'auto' (the gated structure search, "
                             "NK = 1); default 8s, NK 1")
    parser.add_argument("--band", nargs=2, type=float, metavar=("LO", "HI"),
                        help="band of interest [Hz] (default: where the input has power and the "
                             "coherence is >= 0.5, within 10 / duration and 0.8 Nyquist)")
    parser.add_argument("--threshold-db", type=float, default=-20.0,
                        help="uncertainty threshold drawn in the report [dB]")
    parser.add_argument("--detrend", choices=DETRENDS, default="constant",
                        help="remove the mean (default) or a line from u and y, or nothing")
    parser.add_argument("--out", type=Path, help="run folder (default: out/identify-<file>)")
    parser.add_argument("--no-report", action="store_true", help="skip figures and report.html")
    parser.add_argument("--fresh", action="store_true",
                        help="replace the run folder when it holds another identification "
                             "(built beside it once the data are validated, then swapped in)")
    parser.add_argument("--units", nargs=2, metavar=("U_UNIT", "Y_UNIT"),
                        help="units of u and y for the report's axes, e.g. --units 'N m' rad "
                             "(default: the CSV's '# units' line, else none)")


def execute(args: argparse.Namespace) -> int:
    """Identify, print the model's modes and where the report is, return 0.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from identification import Experiment, write_csv
    >>> folder = Path(tempfile.mkdtemp())
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(400)
    >>> y = np.convolve(u, [0.0, 0.5, 0.25])[:400] + 0.01 * rng.standard_normal(400)
    >>> write_csv(Experiment(u, y, dt=0.1), folder / "d.csv")
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> execute(parser.parse_args([str(folder / "d.csv"), "--orders", "0", "3", "0", "0",
    ...                            "--out", str(folder / "run"), "--no-report"]))
    ... # doctest: +ELLIPSIS
    ARMAX na=0 nb=3 nc=0 nk=0, dt = 0.1 s, 400 samples; max weighted uncertainty ... dB at ... Hz
    residual tests            PASS  (whiteness p = ..., autocorrelation PASS, independence PASS)
    simulation fit            ... %  (all data)
    verdict                   ACCEPT: residual tests pass, fit ... %
    mode    ident. Hz     ± sd  ident. ζ     ± sd
    run folder: .../run
    0
    """
    from identification.structures import ORDER_NAMES
    from runs.console import mode_table, verdict_lines
    from runs.measured import bic_table, identify_file, parse_orders

    out = args.out if args.out is not None else Path("out") / f"identify-{args.data.stem}"
    orders = (None if args.orders == ["auto"] else
              {k: v for k, v in DEFAULT_ORDERS.items() if k in ORDER_NAMES[args.structure]}
              if args.orders is None else parse_orders(args.orders, args.structure))
    record, summary = identify_file(
        args.data, out, dt=args.dt, orders=orders,
        band_hz=tuple(args.band) if args.band else None, threshold_db=args.threshold_db,
        detrend=args.detrend, report=not args.no_report, structure=args.structure,
        noise_integrator=args.noise_integrator,
        unit_names=tuple(args.units) if args.units else None, fresh=args.fresh)
    model = record.model
    print(f"{model.label}, dt = {model.dt:g} s, {len(record.experiment)} samples; max "
          f"weighted uncertainty {record.max_weighted_db:.1f} dB at "
          f"{record.worst_frequency_hz:.3g} Hz")
    print("\n".join([*verdict_lines(summary, threshold=False), *mode_table(summary["modes"])]))
    if "order_selection" in summary:
        print("\n".join(bic_table(summary["order_selection"],
                                   summary.get("order_selection_reason", ""))))
    tail = "" if args.no_report else f"  (report: {out / 'report.html'})"
    print(f"run folder: {out}{tail}")
    return 0
