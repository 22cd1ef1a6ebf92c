"""Fuzz: hostile study files through ``satid config`` (the promise: exit 0, or exit 2 with one
safe line naming the file or the field).  See tests/fuzz_profile.py for the long profile."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st

from runs.study import StudyConfig
from tests.fuzz_profile import FUZZ, one_safe_line, run_cli
from tomlconfig import dumps_toml, to_dict

DEFAULT = to_dict(StudyConfig())


def _paths(table: dict, prefix: tuple = ()) -> list[tuple]:
    found = []
    for key, value in table.items():
        if isinstance(value, dict):
            found.extend(_paths(value, (*prefix, key)))
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            for index, entry in enumerate(value):
                found.extend(_paths(entry, (*prefix, key, index)))
        else:
            found.append((*prefix, key))
    return found


PATHS = _paths(DEFAULT)
HOSTILE_TEXT = st.text(alphabet=st.sampled_from(["a", "\n", "\x1b", "[", "\u2028", "é", "\x00",
                                                 '"', "\\", " "]), max_size=30)
SCALARS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, 1e9, 1e7, -1.0, 5e-324]),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([10**400, 10**4000]),
    st.booleans(),
    HOSTILE_TEXT,
    st.text(min_size=2000, max_size=3000),
)
VALUES = st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=4), max_leaves=8)


def _set(document: dict, path: tuple, value) -> None:
    node = document
    for step in path[:-1]:
        node = node[step]
    node[path[-1]] = value


@st.composite
def studies(draw) -> tuple[str, list[str]]:
    document = to_dict(StudyConfig())
    names = []
    for path in draw(st.lists(st.sampled_from(PATHS), min_size=1, max_size=4, unique=True)):
        _set(document, path, draw(VALUES))
        names.append(str(path[-1]))
    if draw(st.booleans()):
        key = draw(HOSTILE_TEXT.filter(bool))
        document[draw(st.sampled_from(["run", "gyro", "identification"]))][key] = draw(SCALARS)
        names.append("is not a known setting")
    depth = draw(st.integers(0, 3))
    if depth == 3:  # nested arrays far deeper than any study needs
        nested: list = []
        for _ in range(400):
            nested = [nested]
        document["run"]["seed"] = nested
    return dumps_toml(document), names


@FUZZ
@given(studies())
def test_any_study_file_is_accepted_or_refused_in_one_line_naming_a_field(case):
    text, names = case
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "study.toml"
        path.write_text(text, encoding="utf-8")
        code, out, err = run_cli(["config", str(path)])
    if code == 0:
        StudyConfig.from_toml_text(out)  # what config printed reads back
        return
    assert code == 2
    line = one_safe_line(err)
    tables = ("spacecraft", "testbed", "gyro", "identification", "run")
    assert (str(path) in line or any(f"{t}." in line or f"{t}[" in line for t in tables)
            or any(name in line for name in names)), line


def test_the_long_profile_is_documented():
    assert math.isfinite(FUZZ.max_examples) and FUZZ.max_examples >= 40
