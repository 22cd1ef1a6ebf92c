"""``satid allan`` (runs.commands.allan): table, figure and one-line user errors."""

import argparse

import pytest

from runs.commands import allan as allan_command
from tomlconfig import ConfigError


def _parse(*argv):
    parser = argparse.ArgumentParser()
    allan_command.add_arguments(parser)
    return parser.parse_args(list(argv))


def test_allan_command_prints_coefficients_next_to_the_preset_and_writes_a_png(tmp_path, capsys):
    out = tmp_path / "allan.png"
    assert allan_command.execute(_parse("--hours", "0.25", "--seed", "3", "--out", str(out))) == 0
    text = capsys.readouterr().out
    rows = {line.split()[0]: line.split() for line in text.splitlines() if line}
    assert rows["arw"][2] == "0.09" and rows["bias_instability"][2] == "2.2"
    assert float(rows["arw"][3]) == pytest.approx(0.09, rel=0.1)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_full_path_option_runs_the_2khz_model(tmp_path, capsys):
    out = tmp_path / "full.png"
    args = _parse("--hours", "0.02", "--rate", "200", "--full", "--out", str(out))
    assert allan_command.execute(args) == 0
    assert "arw" in capsys.readouterr().out and out.exists()


@pytest.mark.parametrize(("argv", "flag"), [
    (["--preset", "G999"], "--preset"), (["--rate", "30"], "--rate")])
def test_bad_options_raise_config_errors_naming_the_flag(argv, flag, tmp_path):
    # the flag the user typed, not the config field behind it (was output_rate for --rate)
    with pytest.raises(ConfigError) as caught:
        allan_command.execute(_parse(*argv, "--out", str(tmp_path / "x.png")))
    assert caught.value.field == flag and str(caught.value).startswith(f"{flag} must be one of")


def test_too_short_or_negative_records_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="--hours"):
        allan_command.execute(_parse("--hours", "-1", "--out", str(tmp_path / "x.png")))
    with pytest.raises(ValueError, match="too short"):
        allan_command.execute(_parse("--hours", "0.0001", "--out", str(tmp_path / "x.png")))
