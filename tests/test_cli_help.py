"""Every command's --help shows each default exactly once (and every option that has one
says it), the `prhts` subcommands and the studies run as ``python -m`` alike."""

import argparse
import importlib

import pytest

from orchestration.cli import COMMANDS
from prhts.cli_parser import Parser

MODULES = sorted(
    {module for module, _ in COMMANDS.values()}
    | {"orchestration.studies.reference_order", "orchestration.interop.host_steps"}
)


class _Caught(BaseException):
    """Stops a main() at its parse_args (no command catches a BaseException of its own)."""


def _parser_of(module_name: str, monkeypatch) -> argparse.ArgumentParser:
    """The parser a command's main() builds, caught when it starts to parse."""
    caught = []

    def catch(self, *args, **kwargs):
        caught.append(self)
        raise _Caught

    monkeypatch.setattr(Parser, "parse_args", catch)
    with pytest.raises(_Caught):
        importlib.import_module(module_name).main([])
    return caught[0]


@pytest.mark.parametrize("module_name", MODULES)
def test_every_default_is_shown_once(module_name, monkeypatch):
    parser = _parser_of(module_name, monkeypatch)
    formatter = parser._get_formatter()
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        shown = formatter._expand_help(action) if action.help else ""
        unset = action.default in (None, False, argparse.SUPPRESS) or action.default == []
        want = "at most once" if unset else "exactly once"
        count = shown.lower().count("default")
        assert count <= 1 if unset else count == 1, (
            f"{module_name} {action.option_strings or action.dest}: the default should be "
            f"shown {want}: {shown!r} (default {action.default!r})"
        )
