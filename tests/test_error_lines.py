"""Every user mistake in a study file is one safe line on stderr and exit 2 (issue 17).

Each case reproduces a reported defect: a traceback (exit 1) or a message that named nothing,
printed raw control characters, or echoed a 100 kB value whole.
"""

from __future__ import annotations

import pytest

from runs.cli import MESSAGE_LIMIT, main


def _config(tmp_path, text: str | bytes, capsys) -> tuple[int, str]:
    path = tmp_path / "study.toml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    code = main(["config", str(path)])
    return code, capsys.readouterr().err


@pytest.mark.parametrize(("text", "expected"), [
    ("[run]\nseed = " + "[" * 500 + "]" * 500 + "\n", "nests arrays or tables too deeply"),
    ("[run]\nseed = " + "9" * 5000 + "\n", "holds a value TOML reading refuses"),
    (b"[run]\nseed = 1 # \xff\xfe\n", "is not UTF-8 text"),
])
def test_unreadable_study_files_name_the_file(tmp_path, capsys, text, expected):
    code, err = _config(tmp_path, text, capsys)
    assert code == 2
    assert err.count("\n") == 1 and str(tmp_path / "study.toml") in err and expected in err


def test_a_key_with_control_characters_is_escaped(tmp_path, capsys):
    code, err = _config(tmp_path, '[run]\n"se\\ned\\u001b[31m" = 1\n', capsys)
    assert code == 2
    assert err == "satid: error: run.se\\ned\\x1b[31m is not a known setting (did you mean seed?)\n"


def test_a_huge_bad_value_is_cut_with_its_length(tmp_path, capsys):
    code, err = _config(tmp_path, '[run]\nplant = "' + "x" * 100_000 + '"\n', capsys)
    assert code == 2
    assert err.startswith("satid: error: run.plant must be one of 'spacecraft', 'testbed', "
                          "got 'xxx")
    assert err.endswith("... (100002 characters)\n") and len(err) < 200


def test_a_huge_integer_value_is_described_not_printed(tmp_path, capsys):
    code, err = _config(tmp_path, "[identification]\nna = 1" + "0" * 4000 + "\n", capsys)
    assert code == 2
    assert err.startswith("satid: error: identification.na = about 10^4000 asks for about "
                          "10^4000 model parameters, which would need about 10^8001 bytes")


def test_every_error_line_is_bounded(tmp_path, capsys):
    code, err = _config(tmp_path, '["' + "k\n" * 5000 + '"]\nx = 1\n', capsys)
    assert code == 2
    assert err.count("\n") == 1 and len(err) <= len("satid: error: ") + MESSAGE_LIMIT + 40


def test_a_huge_integer_for_a_float_field_is_refused(tmp_path, capsys):
    code, err = _config(tmp_path, "[spacecraft.bus]\nmass = 1" + "0" * 400 + "\n", capsys)
    assert code == 2
    assert err == ("satid: error: spacecraft.bus.mass must be a finite number, got an integer "
                   "of 401 digits\n")


@pytest.mark.parametrize(("line", "field", "need"), [
    ("white_noise_duration = 1e9", "identification.white_noise_duration = 1e+09 asks for "
     "2e+10 samples at dt = 0.05 s", "5.12 TB"),
    ("max_experiment_duration = 1e300", "identification.max_experiment_duration = 1e+300 asks "
     "for about 10^301 samples", "about 10^303 bytes"),
    ("grid_points = 10000000", "identification.grid_points = 1e+07 asks for 1e+07 frequency "
     "points", "20.5 GB"),
])
def test_sizes_the_config_drives_are_bounded_naming_field_and_memory(tmp_path, capsys, line,
                                                                     field, need):
    code, err = _config(tmp_path, f"[identification]\n{line}\n", capsys)
    assert code == 2
    assert err.startswith(f"satid: error: {field}") and f"would need {need} of memory" in err


def _identify(tmp_path, capsys, lines_before: list[str], scale: float = 1.0,
              options: tuple[str, ...] = ()) -> tuple[int, str]:
    import numpy as np

    from identification import Experiment, write_csv
    rng = np.random.default_rng(0)
    u = rng.standard_normal(300)
    y = np.convolve(u, [0.0, 0.5, 0.25])[:300] + 0.01 * rng.standard_normal(300)
    path = tmp_path / "d.csv"
    write_csv(Experiment(u, y * scale, dt=0.05), path)
    text = path.read_text().splitlines()
    path.write_text("\n".join(lines_before + text[1:] if lines_before else text) + "\n")
    code = main(["identify", str(path), "--orders", "1", "2", "0", "1", "--no-report",
                 "--out", str(tmp_path / "run"), *options])
    return code, capsys.readouterr().err


@pytest.mark.parametrize(("before", "scale", "options", "expected"), [
    ([], 1.0, ("--band", "0", "1"), "--band must be LO HI in Hz with 0 < LO < HI, got [0.0, 1.0]"),
    ([], 1e-300, (), "column y varies by only"),
    (["# dt = nan s"], 1.0, (), "'# dt = nan s' must be a finite number of seconds > 0"),
])
def test_identify_refuses_bad_records_before_writing_anything(tmp_path, capsys, before, scale,
                                                              options, expected):
    code, err = _identify(tmp_path, capsys, before, scale, options)
    assert code == 2 and expected in err and err.count("\n") == 1, err
    assert not (tmp_path / "run").exists()


def test_a_gyro_word_too_small_for_its_range_names_rate_lsb(tmp_path, capsys):
    code, err = _config(tmp_path, "[gyro]\nrate_lsb = 1e-12\n", capsys)
    assert code == 2
    assert err.startswith("satid: error: gyro.rate_lsb = 1e-12 deg/s makes the delta-angle word")


def test_a_plant_whose_truth_model_is_not_finite_is_refused_before_running(tmp_path, capsys):
    path = tmp_path / "study.toml"
    path.write_text("[identification]\nmax_iterations = 1\n[spacecraft.bus]\nmass = 1e12\n")
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--no-report"]) == 2
    err = capsys.readouterr().err
    assert "satid: error: spacecraft: the linearised model of this plant is not finite" in err
    assert "spacecraft.bus.mass" in err and err.count("satid: error") == 1
    assert not (tmp_path / "run" / "experiments").exists()


def test_a_short_record_is_blamed_on_the_file_not_on_a_band_never_given(tmp_path, capsys):
    import numpy as np

    from identification import Experiment, write_csv
    path = tmp_path / "short.csv"
    write_csv(Experiment(np.arange(20.0) % 3, np.arange(20.0) % 5, dt=0.05), path)
    assert main(["identify", str(path), "--no-report", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err == (f"satid: error: {path}: the record has 20 samples; identification needs at "
                   "least 32\n")
    assert not (tmp_path / "run").exists()
