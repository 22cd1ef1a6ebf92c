"""The ``satid`` command line: one sub-command per module, user mistakes as one line and exit 2."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from tomlconfig.echo import safe_text

__all__ = ["MESSAGE_LIMIT", "main"]

MESSAGE_LIMIT = 1000  # characters of an error line after "satid: error: "

# Sub-command name -> module providing HELP, add_arguments(parser) and execute(args) -> int.
COMMANDS = {
    "run": "runs.commands.run",
    "config": "runs.commands.config",
    "report": "runs.commands.report",
    "trade": "runs.commands.trade",
    "linearize": "runs.commands.linearize",
    "allan": "runs.commands.allan",
    "identify": "runs.commands.identify",
    "synthesize": "runs.commands.synthesize",
    "export": "runs.commands.export",
    "compare": "runs.commands.compare",
}


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser with every sub-command registered."""
    parser = argparse.ArgumentParser(
        prog="satid", description="Automated system identification of spacecraft attitude dynamics."
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        # argparse %-formats help strings (not descriptions): a literal % must be doubled.
        command = sub.add_parser(name, help=module.HELP.replace("%", "%%"),
                                 description=module.HELP)
        module.add_arguments(command)
        command.set_defaults(execute=module.execute)
    return parser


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
    try:
        args = build_parser().parse_args(argv)
        return int(args.execute(args) or 0)
    except (ValueError, OSError) as err:
        if os.environ.get("SATID_DEBUG"):
            raise
        print(f"satid: error: {safe_text(str(err), MESSAGE_LIMIT)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("satid: interrupted; rerun the same command to resume", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
