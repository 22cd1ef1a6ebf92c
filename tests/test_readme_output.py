"""The README's "What `make run` prints" block is what `satid run` prints for the default study.

The default campaign is run once here (seconds) and its printed table compared with the
README's block line by line, except the lines that differ from run to run or machine to
machine: ``wall time`` (seconds) and the ``run folder`` line (the folder is a temporary one).
Neither side is hard-coded: as the tool's numbers change, the README must follow.
"""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

from runs.cli import main

_README = Path(__file__).resolve().parents[1] / "README.md"
_UNSTABLE = ("wall time ", "run folder: ")


def readme_block() -> list[str]:
    """The lines of the fenced block under the README's "What `make run` prints" heading."""
    text = _README.read_text(encoding="utf-8")
    match = re.search(r"^## What `make run` prints\n+```\n(.*?)^```", text, re.S | re.M)
    assert match, "README.md has no fenced block under '## What `make run` prints'"
    return match.group(1).splitlines()


def _stable(lines: list[str]) -> list[str]:
    return [line.rstrip() for line in lines if not line.startswith(_UNSTABLE)]


def test_the_readme_block_is_what_the_default_run_prints(tmp_path):
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(io.StringIO()):
        assert main(["run", "--out", str(tmp_path / "default"), "--no-report"]) == 0
    real = printed.getvalue().splitlines()
    block = readme_block()
    assert _stable(block) == _stable(real)
    # the lines left out are there, in the same places
    assert [line.split()[0] for line in block if line.startswith(_UNSTABLE)] == \
        [line.split()[0] for line in real if line.startswith(_UNSTABLE)]
