"""``prhts params [NAME ...]``: every model parameter with its default value, unit, allowed
range and meaning, read from the parameter dataclasses (``prhts/parameters.py``, the one
source docs/model.md is generated from too), so that an installed wheel, which carries no
docs/, still answers "what can I ``--set``?"."""

from __future__ import annotations

import sys

from prhts.cli_parser import Parser
from prhts.parameters import parameter_fields, range_text, unknown_parameter, value_text

PARTS = {"GearTrainParams": "gear train", "TorqueConverterParams": "torque converter"}
COLUMNS = ("name", "value", "unit", "range", "meaning")


def parameter_rows(names: list[str] | None = None) -> list[tuple[str, str, str, str, str, str]]:
    """(part, name, value, unit, range, meaning) of every parameter, or of ``names`` in
    their order (ValueError naming the closest ones for a name that is none)."""
    rows = {
        f.name: (
            PARTS[cls.__name__],
            f.name,
            value_text(f.default, f.metadata["unit"]),
            f.metadata["unit"],
            range_text(f.metadata["check"]),
            f.metadata["description"],
        )
        for cls, f in parameter_fields()
    }
    if not names:
        return list(rows.values())
    for name in names:
        if name not in rows:
            raise ValueError(unknown_parameter(name))
    return [rows[name] for name in names]


def format_table(rows: list[tuple]) -> str:
    """The rows as an aligned text table under a header, one block per part."""
    widths = [max(len(h), *(len(r[i + 1]) for r in rows)) for i, h in enumerate(COLUMNS)]

    def line(cells) -> str:
        return "  " + "  ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)).rstrip()

    out, part = [], None
    for row in rows:
        if row[0] != part:
            part = row[0]
            out += [""] if out else []
            out += [f"{part}:", line(COLUMNS)]
        out.append(line(row[1:]))
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = Parser(
        description="The model parameters: default value, unit, allowed range and meaning "
        "(the names --set, --param and --params-file take)."
    )
    parser.add_argument("names", nargs="*", metavar="NAME", help="only these (default: all)")
    args = parser.parse_args(argv)
    try:
        rows = parameter_rows(args.names)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(format_table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
