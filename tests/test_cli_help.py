"""``satid --help`` and every sub-command's ``--help`` print and exit 0 (a ``%`` in a HELP text
once made argparse fail on the top-level help)."""

from __future__ import annotations

import pytest

from runs import cli


def test_top_level_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.build_parser().parse_args(["--help"])
    assert stop.value.code == 0
    text = capsys.readouterr().out
    assert all(name in text for name in cli.COMMANDS)
    assert "95 % bands" in text  # the compare command's help, its percent sign intact


@pytest.mark.parametrize("name", sorted(cli.COMMANDS))
def test_every_command_help_prints(name, capsys):
    with pytest.raises(SystemExit) as stop:
        cli.build_parser().parse_args([name, "--help"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.startswith("usage: satid " + name)
