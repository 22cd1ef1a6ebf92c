"""The ``satid`` command line: one sub-command per module, user mistakes as one line and exit 2."""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from collections.abc import Collection, Sequence
from typing import NoReturn

from runs.provenance import package_version, set_command

__all__ = ["COMMANDS", "MESSAGE_LIMIT", "build_parser", "entry", "main"]

MESSAGE_LIMIT = 1000  # characters of an error line after "satid: error: "

# Sub-command name -> (module providing add_arguments(parser) and execute(args) -> int, help).
# Only the module of the command being run is imported: `satid --help` and `--version` import
# none (start-up in tens of milliseconds; benchmarks/startup.py).
COMMANDS = {
    "run": ("runs.commands.run", "run the automated identification campaign of a study "
                                 "(default: the built-in 12U study)"),
    "config": ("runs.commands.config", "print the resolved study (the built-in default, or a "
                                       "study file with defaults filled in)"),
    "report": ("runs.commands.report", "rebuild the figures and report.html of a run folder, "
                                       "or trade_report.html of a trade folder"),
    "trade": ("runs.commands.trade", "run a trade study: one campaign per grid point and seed, "
                                     "on local processes or a Dask cluster; writes trade.csv "
                                     "and trade_report.html"),
    "linearize": ("runs.commands.linearize", "print the flexible modes of the linearized and "
                                             "analytic plant models"),
    "allan": ("runs.commands.allan", "simulate a static gyro record and print and plot its "
                                     "Allan deviation coefficients"),
    "identify": ("runs.commands.identify", "identify a model (ARMAX, BJ, OE, ARX) from a "
                                           "measured data file and write its report"),
    "synthesize": ("runs.commands.synthesize", "synthesise and validate an attitude controller "
                                               "from a run folder's identified model"),
    "export": ("runs.commands.export", "export a run folder's final model as JSON, MATLAB .mat "
                                       "or CSV"),
    "compare": ("runs.commands.compare", "compare run folders: overlaid Bode with 95 % bands, "
                                         "uncertainty, outcome and modes tables in "
                                         "DIR/compare.html"),
}


def build_parser(commands: Collection[str] | None = None) -> argparse.ArgumentParser:
    """Return the argument parser; the arguments of ``commands`` (default: all) registered.

    Every sub-command is listed (with its help line); only those in ``commands`` have their
    module imported and their arguments registered.

    Examples
    --------
    >>> parser = build_parser(["config"])
    >>> parser.parse_args(["config"]).command
    'config'
    """
    parser = argparse.ArgumentParser(
        prog="satid", description="Automated system identification of spacecraft attitude dynamics."
    )
    parser.add_argument("--version", action=_Version, nargs=0,
                        help="print the version and exit")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module_name, text) in COMMANDS.items():
        # argparse %-formats help strings (not descriptions): a literal % must be doubled.
        command = sub.add_parser(name, help=text.replace("%", "%%"), description=text)
        if commands is None or name in commands:
            module = importlib.import_module(module_name)
            module.add_arguments(command)
            command.set_defaults(execute=module.execute)
    return parser


class _Version(argparse.Action):
    """``--version``: looks the version up only when asked (importlib.metadata is slow)."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print(f"satid {package_version('satid') or 'unknown'}")
        parser.exit()


def _command(argv: Sequence[str]) -> list[str]:
    """The sub-command ``argv`` names (its first word that is not an option), if any."""
    return [word for word in argv if not word.startswith("-")][:1]


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``satid`` with ``argv`` (default: the process arguments) and return the exit code.

    A user mistake (a bad config value, a missing or malformed file) prints one
    line ``satid: error: ...`` on stderr and returns 2; set ``SATID_DEBUG=1`` to
    see the traceback instead.  The line is made safe whatever the input held: control
    characters (newlines, ANSI escapes) are printed as escapes and it is cut to
    ``MESSAGE_LIMIT`` characters (:func:`tomlconfig.echo.safe_text`).

    Examples
    --------
    >>> main(["config"])  # doctest: +ELLIPSIS
    [spacecraft]
    control_period = 0.05
    ...
    0

    A study file that is not there: ``satid: error: cannot read config file ...`` goes to
    stderr (which a doctest does not see) and the exit code is 2:

    >>> import tempfile
    >>> from pathlib import Path
    >>> main(["run", str(Path(tempfile.mkdtemp()) / "missing.toml")])
    2
    """
    words = list(sys.argv[1:] if argv is None else argv)
    set_command(["satid", *words])
    try:
        args = build_parser(_command(words)).parse_args(words)
        return int(args.execute(args) or 0)
    except (ValueError, OSError) as err:
        if os.environ.get("SATID_DEBUG"):
            raise
        from tomlconfig.echo import safe_text

        print(f"satid: error: {safe_text(str(err), MESSAGE_LIMIT)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("satid: interrupted; rerun the same command to resume", file=sys.stderr)
        return 130


def entry() -> NoReturn:
    """The ``satid`` program: :func:`main`, then end the process at once with its status.

    When the command has returned its files are complete and its last line is printed; the
    interpreter's teardown (up to a second with Exudyn and Matplotlib loaded) is skipped, so
    the shell gets its prompt back at once, and a Ctrl-C after that line cannot end the
    process with a signal status: the status is ``main``'s (0, 2, or 130 when interrupted).
    """
    try:
        code = main()
    except KeyboardInterrupt:  # between the command's end and the line below
        code = 130
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the work is done: finish with its status
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more can be said
            code = code or 1
    os._exit(code)


if __name__ == "__main__":
    entry()
