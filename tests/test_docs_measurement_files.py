"""docs/measurement-files.md shows what `tmpopt check-data` prints for each example export
in problems/data/exports: every command on the page is run here, and its output must be
the page's, to the character."""

from __future__ import annotations

import os
import re
import shlex

import pytest

from tmpopt.cli import main

from .conftest import ROOT

PAGE = ROOT / "docs" / "measurement-files.md"
EXAMPLES = ROOT / "problems" / "data" / "exports"


def _commands():
    text = PAGE.read_text(encoding="utf-8")
    for block in re.findall(r"```console\n(.*?)```", text, flags=re.S):
        command, _, output = block.partition("\n")
        assert command.startswith("$ tmpopt ")
        yield command[2:], output.rstrip("\n")


COMMANDS = list(_commands())


def test_the_page_shows_every_example_file():
    shown = " ".join(command for command, _ in COMMANDS)
    for path in EXAMPLES.iterdir():
        assert path.name in shown, path.name


@pytest.mark.parametrize(("command", "output"), COMMANDS, ids=[c for c, _ in COMMANDS])
def test_the_page_shows_what_check_data_prints(command, output, capsys, monkeypatch):
    monkeypatch.chdir(EXAMPLES)
    monkeypatch.setitem(os.environ, "COLUMNS", "100")
    capsys.readouterr()
    code = main(shlex.split(command)[1:])
    captured = capsys.readouterr()
    printed = (captured.out + captured.err).rstrip("\n")
    assert printed == output
    assert code == (2 if output.startswith("tmpopt: error:") else 0)
