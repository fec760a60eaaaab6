"""The command-line parser the commands share: one-line errors, each default once in --help.

In the bottom layer so that every layer may use it: the ``prhts`` subcommands of
orchestration/ and ``python -m fmu.build`` alike (orchestration/cliutil.py has the rest of
what the orchestration's commands share).
"""

import argparse
import sys


class DefaultsOnce(argparse.ArgumentDefaultsHelpFormatter):
    """Every default in --help exactly once: not added where the help already says it,
    nor for flags and options whose default is "not given" (None)."""

    def _get_help_string(self, action):
        text = action.help or ""
        unset = action.default is None or action.default is False or action.default == []
        # (by identity: a default of 0 equals False, and is shown)
        if "default" in text or unset or action.default is argparse.SUPPRESS:
            return text
        return super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose bad-argument message is one line (``error: ...``, exit 2)
    and whose help shows every default once."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", DefaultsOnce)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        print(f"error: {self.prog}: {message}", file=sys.stderr)
        raise SystemExit(2)
