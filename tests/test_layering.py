"""The import rules between satid's top-level packages, read from every module's imports.

``identification`` and ``tomlconfig`` import no other satid package; ``gyro`` and
``spacecraft`` import neither each other nor ``identification``, ``acs`` or ``runs`` (they may
use ``tomlconfig``); ``acs`` (flight software) imports no ``spacecraft``, ``gyro`` or ``runs``;
only ``runs`` may import everything.  Imports inside functions and under ``TYPE_CHECKING``
count too, so a lazy import cannot slip past.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("tomlconfig", "spacecraft", "gyro", "identification", "acs", "runs")

# Package -> the satid packages it must never import.
FORBIDDEN = {
    "tomlconfig": {"spacecraft", "gyro", "identification", "acs", "runs"},
    "identification": {"tomlconfig", "spacecraft", "gyro", "acs", "runs"},
    "gyro": {"spacecraft", "identification", "acs", "runs"},
    "spacecraft": {"gyro", "identification", "acs", "runs"},
    "acs": {"spacecraft", "gyro", "runs"},
    "runs": set(),
}


def imported_packages(source: str) -> set[str]:
    """Top-level names of every absolute import in ``source`` (relative ones stay inside).

    Examples
    --------
    >>> sorted(imported_packages("import gyro.noise\\nfrom spacecraft import x\\nfrom . import y"))
    ['gyro', 'spacecraft']
    """
    names: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def violations(root: Path) -> list[str]:
    """One line per module under ``root`` that imports a package its own package must not.

    Examples
    --------
    >>> violations(ROOT)
    []
    """
    found = []
    for package, forbidden in FORBIDDEN.items():
        for module in sorted((root / package).rglob("*.py")):
            bad = imported_packages(module.read_text(encoding="utf-8")) & forbidden
            found.extend(f"{module.relative_to(root)} imports {name}" for name in sorted(bad))
    return found


def test_every_package_exists_and_has_modules():
    for package in PACKAGES:
        assert (ROOT / package / "__init__.py").is_file(), package
    assert set(FORBIDDEN) == set(PACKAGES)


def test_the_tree_keeps_the_import_rules():
    assert violations(ROOT) == []


@pytest.mark.parametrize(("package", "line"), [
    ("identification", "from acs import AttitudeHold"),
    ("identification", "import tomlconfig"),
    ("gyro", "from spacecraft.config import SpacecraftConfig"),
    ("spacecraft", "import gyro"),
    ("acs", "from runs.study import StudyConfig"),
    ("acs", "def f():\n    import spacecraft\n"),
    ("tomlconfig", "from identification import Experiment"),
])
def test_a_broken_rule_is_reported(tmp_path, package, line):
    for name in PACKAGES:
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text("")
    (tmp_path / package / "sub").mkdir()
    (tmp_path / package / "sub" / "bad.py").write_text(line + "\n")
    found = violations(tmp_path)
    assert len(found) == 1
    assert found[0].startswith(f"{package}/sub/bad.py imports ")


@pytest.mark.parametrize("line", [
    "from identification import ArmaxModel",   # acs may use identified models
    "from . import attitude_hold",             # relative imports stay inside the package
    "import numpy",
])
def test_allowed_imports_are_not_reported(tmp_path, line):
    for name in PACKAGES:
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text("")
    (tmp_path / "acs" / "ok.py").write_text(line + "\n")
    assert violations(tmp_path) == []
