"""Fuzz: hostile hardware replies (cut, edited, re-sealed or not) never become data unless
they are whole and usable; every refusal is a ValueError naming the file in one line."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from gyro import GyroConfig
from identification import Excitation
from runs.experimenters.hardware import (
    FileExperimenter,
    SensorLimits,
    read_profile,
    seal_line,
    write_measurement,
)
from tests.fuzz_profile import FUZZ

_U = np.random.default_rng(5).standard_normal(120)
_ANGLE = np.cumsum(1e-4 * np.random.default_rng(6).standard_normal(120))
CELLS = st.one_of(st.sampled_from(["1e-300", "1e308", "nan", "inf", "", "x", "2.20", "0"]),
                  st.floats(allow_nan=True).map(repr), st.text(max_size=6))


@st.composite
def replies(draw) -> tuple[str, bool]:
    """A reply's text, and whether it was sealed again after being changed."""
    with tempfile.TemporaryDirectory() as folder:
        rig = FileExperimenter(Path(folder) / "o", Path(folder) / "i")
        excitation = Excitation(_U, 0.05, "white", (0.5, 5.0), {"iteration": 1})
        profile = read_profile(rig.write_profile(excitation))
        scale = draw(st.sampled_from([1.0, 0.0, 1e-300, 1e300]))
        write_measurement(Path(folder) / "m.csv", profile, _ANGLE * scale, np.zeros(120))
        lines = (Path(folder) / "m.csv").read_text().splitlines()
    for _ in range(draw(st.integers(0, 3))):
        row = draw(st.integers(4, len(lines) - 2))
        cells = lines[row].split(",")
        cells[draw(st.integers(0, len(cells) - 1))] = draw(CELLS)
        lines[row] = ",".join(cells)
    resealed = draw(st.booleans())
    if resealed:  # a rig that seals whatever it wrote
        lines[-1] = seal_line(lines[4:-1])
    text = "\n".join(lines) + "\n"
    if draw(st.booleans()):
        text = text[:draw(st.integers(0, len(text)))]
    return text, resealed


@FUZZ
@given(replies())
def test_a_reply_is_used_only_when_whole_and_usable(case):
    text, _ = case
    with tempfile.TemporaryDirectory() as folder:
        rig = FileExperimenter(Path(folder) / "o", Path(folder) / "i",
                               sensor=SensorLimits.of(GyroConfig()))
        excitation = Excitation(_U, 0.05, "white", (0.5, 5.0), {"iteration": 1})
        path = Path(folder) / "measurement_01.csv"
        path.write_text(text, encoding="utf-8")
        try:
            y, wheel, _ = rig.read_measurement(path, excitation)
        except ValueError as err:
            message = str(err)
            assert str(path) in message and "\n" not in message, message
            return
    assert len(y) == 120 and np.all(np.isfinite(y)) and np.all(np.isfinite(wheel))
    assert np.ptp(y) > 0
