"""The command line is built from its table: every command and option of the table is
in the parser, with its default, and the parser parses what the table says."""

from __future__ import annotations

import argparse
import io
from contextlib import redirect_stdout

import pytest

from sandbox.app.parser import COMMANDS, parser


@pytest.mark.parametrize("name", list(COMMANDS))
def test_each_commands_help_names_every_option_of_the_table(name: str) -> None:
    out = io.StringIO()
    with redirect_stdout(out), pytest.raises(SystemExit):
        parser().parse_args([name, "--help"])
    text = out.getvalue()
    for o in COMMANDS[name].options:
        shown = o.metavar if o.positional and o.metavar else o.name
        assert shown in text, (name, o.name)
    assert "%%" not in text  # descriptions are not %-formatted by argparse


def _minimal(name: str) -> list[str]:
    """The fewest arguments the command accepts: its required ones."""
    args = [name]
    for o in COMMANDS[name].options:
        if o.positional and o.nargs != "?":
            args.append("x")
        elif o.required:
            args += [o.name] if o.flag else [o.name, "1"]
    return args


@pytest.mark.parametrize("name", list(COMMANDS))
def test_the_parser_gives_each_option_the_tables_default(name: str) -> None:
    got = parser().parse_args(_minimal(name))
    assert isinstance(got, argparse.Namespace) and got.command == name
    for o in COMMANDS[name].options:
        if o.positional or o.required:
            continue
        dest = o.name.lstrip("-").replace("-", "_")
        assert getattr(got, dest) == (False if o.flag else o.default), (name, o.name)


def test_the_commands_are_the_ones_the_command_line_runs() -> None:
    from sandbox.app.commands import COMMANDS as RUNNERS

    assert list(RUNNERS) == list(COMMANDS)
