"""No test or benchmark reads a path outside the repository: what they need is shipped in it
(``tests/data/``) and found relative to the file that uses it.

A static scan of every string literal in ``tests/`` and ``benchmarks/``: an absolute path
(``/dir/...``, ``~/...``, ``C:\\...``) or a ``../`` escape is a path that works only on one
machine or one checkout layout.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCANNED = ("tests", "benchmarks")
OUTSIDE = re.compile(r"\A(/|~/|[A-Za-z]:[\\/]|(\.\.[\\/])+)[\w.-]+([\\/][\w.-]+)*[\\/]?\Z|\A\.\.\Z")
"""A literal that is a whole path, absolute or starting with ``..``: prose is not a path, nor
is a line of file content (it ends in a newline)."""


def outside_paths(source: str) -> list[str]:
    """The string literals of ``source`` that name a path outside a checkout.

    Examples
    --------
    >>> outside_paths("A = '/srv/data/x.csv'\\nB = Path(__file__).parent / 'data/x.csv'")
    ['/srv/data/x.csv']
    >>> outside_paths("C = '../../elsewhere/x.csv'; D = 'a/b'; E = '/'; F = 'see ../x and /y/z'")
    ['../../elsewhere/x.csv']
    >>> outside_paths("G = Path('..') / 'x'; H = 'C:/data/x.csv'; I = '~/x.csv'; J = '../..\\\\n'")
    ['C:/data/x.csv', '~/x.csv', '..']
    """
    return [node.value for node in ast.walk(ast.parse(source))
            if isinstance(node, ast.Constant) and isinstance(node.value, str)
            and OUTSIDE.search(node.value)]


def test_no_test_or_benchmark_names_a_path_outside_the_repository():
    found = [f"{path.relative_to(ROOT)}: {value!r}"
             for folder in SCANNED for path in sorted((ROOT / folder).rglob("*.py"))
             for value in outside_paths(path.read_text(encoding="utf-8"))]
    assert not found, "paths outside the repository:\n" + "\n".join(found)
