"""Every option of every subcommand has help text, and its default is shown."""

from __future__ import annotations

import argparse

from hrli.cli import build_parser


def _commands(
    parser: argparse.ArgumentParser, prefix: str = "hrli"
) -> list[tuple[str, argparse.ArgumentParser]]:
    out = [(prefix, parser)]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, command in action.choices.items():
                out += _commands(command, f"{prefix} {name}")
    return out


COMMANDS = _commands(build_parser())


def test_every_option_has_help_and_shows_its_default() -> None:
    missing = []
    for name, parser in COMMANDS:
        text = parser.format_help()
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction | argparse._VersionAction):
                continue
            if isinstance(action, argparse._SubParsersAction):
                continue
            flag = action.option_strings[-1] if action.option_strings else action.dest
            if not action.help:
                missing.append(f"{name} {flag}: no help")
            elif action.option_strings and action.default not in (None, False, [],
                                                                   argparse.SUPPRESS):
                help_text = parser._get_formatter()._get_help_string(action)  # type: ignore[attr-defined]
                if "default" not in help_text:
                    missing.append(f"{name} {flag}: default {action.default!r} not shown")
        assert "usage:" in text
    assert missing == []


def test_commands_that_act_have_a_description() -> None:
    for name in ("simulate", "replay", "experiment", "verify", "compile", "solve", "examples"):
        parser = dict(COMMANDS)[f"hrli {name}"]
        assert parser.description, name


def test_verify_help_names_all_four_guarantees() -> None:
    text = dict(COMMANDS)["hrli verify"].format_help()
    for mark in ("(i)", "(ii)", "(iii)", "(iv)"):
        assert mark in text
