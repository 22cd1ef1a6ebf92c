"""Hypothesis settings shared by the fuzz suite (tests/test_fuzz_*.py).

CI runs a bounded number of examples per test (the whole suite stays well under 40 s).  For a
longer campaign by hand::

    SATID_FUZZ=long PYTHONPATH=$PWD python -m pytest tests/test_fuzz_*.py -q

``SATID_FUZZ=long`` runs 2000 examples per test (about 50 times the CI count).
"""

from __future__ import annotations

import contextlib
import io
import os
from collections.abc import Sequence

from hypothesis import HealthCheck, settings

__all__ = ["FUZZ", "one_safe_line", "run_cli"]

_EXAMPLES = {"ci": 40, "long": 2000}
FUZZ = settings(max_examples=_EXAMPLES[os.environ.get("SATID_FUZZ", "ci")], deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture],
                derandomize=os.environ.get("SATID_FUZZ", "ci") == "ci")


def one_safe_line(err: str) -> str:
    """The single ``satid: error:`` line of ``err``; fails unless it is exactly one safe line."""
    assert err.endswith("\n") and err.count("\n") == 1, repr(err[:300])
    line = err[:-1]
    assert line.startswith("satid: error: "), repr(line[:300])
    assert "\x1b" not in line and "\r" not in line and len(line) < 1200
    return line


def run_cli(args: Sequence[str]) -> tuple[int, str, str]:
    """``runs.cli.main(args)`` in this process: (exit code, stdout, stderr)."""
    from runs.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = main(list(args))
    return code, out.getvalue(), err.getvalue()
