"""Fuzz: hostile CSV records through ``satid identify`` (exit 0, or exit 2 with one safe line
naming the file or the option).  See tests/fuzz_profile.py for the long profile."""

from __future__ import annotations

import io
import json
import tempfile
import warnings
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from identification import Experiment, write_csv
from tests.fuzz_profile import FUZZ, one_safe_line, run_cli

_RNG = np.random.default_rng(3)
_U = _RNG.standard_normal(300)
_Y = np.convolve(_U, [0.0, 0.5, 0.25])[:300] + 0.01 * _RNG.standard_normal(300)

CELLS = st.one_of(st.sampled_from(["1e-300", "1e308", "-1e308", "nan", "inf", "", "x", "0x1p3",
                                   "2.20", "1e-320", "9" * 400, " 1.0 "]),
                  st.floats(allow_nan=True).map(repr), st.text(max_size=8))
HEADERS = st.sampled_from([
    "# dt = nan s", "# dt = 0 s", "# dt = -1 s", "# dt = 1e-300 s", "# dt = 1e300 s",
    "# dt = 0.05", '# metadata = {"units": 5}', '# metadata = {"units": {"u": 5}}',
    "# metadata = " + "[" * 5000 + "]" * 5000, "# metadata = " + '{"a":' * 3000 + "1" +
    "}" * 3000, "# metadata = [1, 2]", "# metadata = nan", "# name = a\x1bb",
    "# units: t [s], u [N m], y [rad]"])


@st.composite
def records(draw) -> tuple[str, list[str]]:
    scale = draw(st.sampled_from([1.0, 1e-300, 1e300, 0.0]))
    buffer = io.StringIO()
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "d.csv"
        write_csv(Experiment(_U * scale if draw(st.booleans()) else _U, _Y * scale, dt=0.05),
                  path)
        lines = path.read_text().splitlines()
    for _ in range(draw(st.integers(0, 3))):
        lines.insert(draw(st.integers(0, 4)), draw(HEADERS))
    for _ in range(draw(st.integers(0, 3))):
        row = draw(st.integers(5, len(lines) - 1))
        cells = lines[row].split(",")
        cells[draw(st.integers(0, len(cells) - 1))] = draw(CELLS)
        lines[row] = ",".join(cells)
    if draw(st.booleans()):
        lines = lines[:draw(st.integers(1, len(lines)))]
    buffer.write("\n".join(lines) + "\n")
    band = draw(st.one_of(st.none(), st.tuples(st.sampled_from(["0", "1", "-1", "1e300", "nan",
                                                                "0.5", "3"]),
                                                st.sampled_from(["1", "0", "5", "nan", "9"]))))
    options = ["--band", *band] if band else []
    return buffer.getvalue(), options


@FUZZ
@given(records())
def test_any_record_is_identified_or_refused_in_one_line_naming_the_file(case):
    text, options = case
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "d.csv"
        path.write_text(text, encoding="utf-8")
        code, _, err = run_cli(["identify", str(path), "--orders", "1", "2", "0", "1",
                                "--no-report", "--out", str(Path(folder) / "run"), *options])
        if code == 0:
            return
        assert code == 2
        line = one_safe_line(err)
        assert str(path) in line or "--band" in line or "--dt" in line, line
        if "--band" not in line and "--dt" not in line:
            assert not (Path(folder) / "run").exists(), line  # validated before writing


def _nested(depth: int, leaf: str) -> str:
    return '{"a": ' * depth + leaf + "}" * depth


JSON_LEAVES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10, 10**20), st.floats(allow_nan=False),
              st.text(max_size=6)),
    lambda children: st.one_of(st.lists(children, max_size=3),
                               st.dictionaries(st.sampled_from(["u", "y", "t", "a"]), children,
                                               max_size=3)),
    max_leaves=12)
METADATA_KEYS = st.sampled_from(["units", "wheel_zero_crossings", "excitation_sha256", "name",
                                 "open_loop", "seed", "other"])


@st.composite
def metadata_lines(draw) -> str:
    """A '# metadata' line: a JSON object of any value types under the keys the tools read,
    or a value of another type, or nesting from a few levels to far past the parser's limit."""
    kind = draw(st.sampled_from(["object", "value", "deep"]))
    if kind == "deep":
        depth = draw(st.sampled_from([2, 31, 32, 33, 200, 999, 1001, 5000]))
        return "# metadata = " + draw(st.sampled_from([
            _nested(depth, "1"), "[" * depth + "]" * depth,
            '{"units": ' + _nested(depth, '"rad"') + "}"]))
    if kind == "value":
        return "# metadata = " + json.dumps(draw(JSON_LEAVES))
    return "# metadata = " + json.dumps(draw(st.dictionaries(METADATA_KEYS, JSON_LEAVES,
                                                               max_size=3)))


TIMES = st.sampled_from(["nan", "inf", "-inf", "1e308", "-1e308", "1e-320", "0", "-0.05", "x"])


@FUZZ
@given(metadata_lines(), st.lists(st.tuples(st.integers(0, 299), TIMES), max_size=2))
def test_metadata_of_any_type_and_depth_and_any_time_column_end_in_one_line(meta, times):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "d.csv"
        write_csv(Experiment(_U, _Y, dt=0.05), path)
        lines = path.read_text().splitlines()
        lines[3] = meta  # write_csv's own '# metadata' line
        for row, value in times:
            cells = lines[5 + row].split(",")
            lines[5 + row] = ",".join([value, *cells[1:]])
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            code, _, err = run_cli(["identify", str(path), "--orders", "1", "2", "0", "1",
                                    "--no-report", "--out", str(Path(folder) / "run")])
        assert not caught, [str(w.message) for w in caught]  # no warning lines either
        if code == 0:
            assert (Path(folder) / "run" / "summary.json").is_file()
            return
        assert code == 2
        assert str(path) in one_safe_line(err)
        assert not (Path(folder) / "run").exists()  # validated before writing
