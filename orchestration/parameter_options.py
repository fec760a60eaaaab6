"""Model parameters on the command line: ``--set NAME=VALUE`` and ``--params-file``, the same
way in every command that takes them."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from prhts import GearTrainParams, TorqueConverterParams

from .errors import CoSimulationError

# the parameters that are counts (tooth numbers, planets, harmonics), from the dataclasses
INTEGER_PARAMETERS = {
    f.name
    for cls in (GearTrainParams, TorqueConverterParams)
    for f in dataclasses.fields(cls)
    if isinstance(f.default, int) and not isinstance(f.default, bool)
}


def default_values() -> dict:
    """Every parameter's default by name (docs/model.md); a name in both parts is the gear
    train's, as ``SystemParams.replace`` looks it up."""
    out = {}
    for part in (TorqueConverterParams(), GearTrainParams()):
        out.update({f.name: getattr(part, f.name) for f in dataclasses.fields(part)})
    return out


def effective_changes(changes: dict, under: dict | None = None) -> dict:
    """``changes`` without the settings that change nothing: those equal to the value they
    replace (``under``'s, else the default), e.g. ``--set zeta=0.035``, zeta's default."""
    under = under or {}
    defaults = default_values()
    return {k: v for k, v in changes.items() if k not in defaults or v != under.get(k, defaults[k])}


def add_parameter_options(parser: argparse.ArgumentParser, what: str = "parameters") -> None:
    """``--set NAME=VALUE`` (repeatable) and ``--params-file FILE`` (--set wins)."""
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help=f"{what}, by the names prhts params lists, e.g. Omega=1.2 (repeatable)",
    )
    parser.add_argument("--params-file", metavar="FILE", help=f"JSON object of {what} (--set wins)")


def parse_set(items, flag: str = "--set") -> dict:
    """NAME=VALUE items as parameter changes (integers where the parameter is one)."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep:
            raise CoSimulationError(f"{flag} {item!r}: expected NAME=VALUE")
        try:
            number = float(value)
        except ValueError:
            raise CoSimulationError(f"{flag} {name}: {value!r} is not a number") from None
        out[name] = int(number) if name in INTEGER_PARAMETERS and number.is_integer() else number
    return out


def load_params_file(path: str) -> dict:
    """The NAME: VALUE object of a ``--params-file``."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise CoSimulationError(f"--params-file {path}: {err}") from None
    if not isinstance(data, dict):
        raise CoSimulationError(f"--params-file {path}: expected a JSON object of NAME: VALUE")
    return data


def parameter_changes(items, params_file: str | None = None, flag: str = "--set") -> dict:
    """Parameter changes from a ``--params-file`` JSON object, overridden by ``--set`` items."""
    changes = load_params_file(params_file) if params_file else {}
    changes.update(parse_set(items, flag))
    return changes
