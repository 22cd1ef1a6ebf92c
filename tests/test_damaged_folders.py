"""Damaged run folders give one line naming the file on resume and on ``satid report``.

Each damage used to end in a traceback (KeyError, TypeError, IndexError, RecursionError).
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from runs.cli import main
from runs.study import folder_study

TINY = ("[identification]\nna = 2\nnb = 2\nnc = 0\nband_hz = [0.5, 5.0]\n"
        "white_noise_duration = 10.0\nmax_iterations = 1\n")


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    root = tmp_path_factory.mktemp("damaged")
    (root / "tiny.toml").write_text(TINY)
    assert main(["run", str(root / "tiny.toml"), "--out", str(root / "run"), "--no-report"]) == 0
    return root


def _npz(folder, change):
    path = folder / "experiments" / "01.npz"
    with np.load(path) as archive:
        arrays = {k: np.array(archive[k]) for k in archive.files}
    change(arrays)
    np.savez(path, **arrays)


def _meta(change):
    def edit(arrays):
        arrays["metadata"] = np.array(json.dumps(change(json.loads(str(arrays["metadata"])))))
    return edit


def _json(folder, name, change):
    path = folder / name
    path.write_text(json.dumps(change(json.loads(path.read_text()))))


DAMAGES = {
    "npz metadata without name": (
        lambda f: _npz(f, _meta(lambda m: {k: v for k, v in m.items() if k != "name"})),
        "01.npz is not a usable experiment file (its metadata needs a 'name' string)"),
    "list metadata": (lambda f: _npz(f, _meta(lambda m: [1, 2])),
                      "01.npz is not a usable experiment file (its metadata must be a JSON"),
    "two-element dt": (lambda f: _npz(f, lambda a: a.__setitem__("dt", np.array([0.05, 0.05]))),
                       "01.npz is not a usable experiment file (dt must be one number"),
    "truth.json without im": (
        lambda f: _json(f, "truth.json", lambda d: {k: v for k, v in d.items() if k != "im"}),
        "truth.json: 'im' must be a list of numbers"),
    "band_hz = [1.0]": (lambda f: _json(f, "summary.json", lambda d: {**d, "band_hz": [1.0]}),
                        "summary.json: 'band_hz' must be two numbers 0 < low < high"),
    "study.toml band_hz = [1.0], no summary": (
        lambda f: ((f / "summary.json").unlink(), (f / "study.toml").write_text(
            (f / "study.toml").read_text().replace("band_hz = [0.5, 5.0]", "band_hz = [1.0]"))),
        "study.toml: identification.band_hz must have 2 entries, got 1"),
    "study.toml with an unknown key": (
        lambda f: (f / "study.toml").write_text((f / "study.toml").read_text() + "bogus = 1\n"),
        "study.toml: "),
    "deeply nested summary": (
        lambda f: (f / "summary.json").write_text("[" * 100_000 + "]" * 100_000),
        "summary.json nests JSON too deeply"),
}


@pytest.mark.parametrize("kind", list(DAMAGES))
def test_damaged_run_folder_is_one_line_naming_the_file(finished, tmp_path, capsys, kind):
    damage, expected = DAMAGES[kind]
    folder = tmp_path / "run"
    shutil.copytree(finished / "run", folder)
    damage(folder)
    assert main(["report", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err and str(folder) in err, err
    if "npz" in kind or "dt" in kind:  # resuming replays the experiments: refused the same way
        assert main(["run", str(finished / "tiny.toml"), "--out", str(folder),
                     "--no-report"]) == 2
        assert expected in capsys.readouterr().err


def test_an_identify_folder_with_a_bad_band_in_study_toml_is_refused_naming_it(tmp_path, capsys):
    rng = np.random.default_rng(4)
    u = rng.standard_normal(400)
    y = np.concatenate([[0.0], 0.5 * u[:-1]]) + 0.01 * rng.standard_normal(400)
    data = tmp_path / "data.csv"
    rows = "".join(f"{a!r},{b!r}\n" for a, b in zip(u.tolist(), y.tolist(), strict=True))
    data.write_text("# dt = 0.05 s\nu,y\n" + rows)
    out = tmp_path / "ident"
    assert main(["identify", str(data), "--out", str(out), "--orders", "1", "1", "0", "1",
                 "--band", "0.5", "5", "--no-report"]) == 0
    study = out / "study.toml"
    assert folder_study(study.read_text(), study) is None  # a valid identify folder passes
    study.write_text(study.read_text().replace("band_hz = [0.5, 5.0]", "band_hz = [1.0]"))
    (out / "summary.json").unlink(missing_ok=True)
    assert main(["report", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{study}: identification.band_hz must be" in err, err
