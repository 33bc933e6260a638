"""The ``idsice`` command line.

Exit codes: 0 success, 2 invalid input (the message names the field), 1 any other failure.
"""

from __future__ import annotations

import argparse
import json
import sys

from idsice_core.errors import IdsiceError

EXIT_OK, EXIT_FAILURE, EXIT_INVALID = 0, 1, 2


def _format_value(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    return f"{value:.4g}"


def cmd_reproduce(args: argparse.Namespace) -> int:
    from idsice_core.reproduce import reproduction_rows

    rows = reproduction_rows()
    if args.json:
        print(json.dumps({"rows": [r.as_dict() for r in rows]}, indent=2))
        return EXIT_OK
    header = ("key", "quantity", "paper", "ours", "unit", "source")
    table = [header] + [(r.key, r.quantity, _format_value(r.paper), _format_value(r.ours), r.unit, r.source) for r in rows]
    widths = [max(len(str(row[i])) for row in table) for i in range(len(header))]
    for j, row in enumerate(table):
        print("  ".join(str(cell).ljust(widths[i]) for i, cell in enumerate(row)).rstrip())
        if j == 0:
            print("  ".join("-" * w for w in widths))
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="idsice", description="Mission design for the In-Drag Sail with Individually Controllable Elements.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("reproduce", help="print the paper-reproduction table")
    p.add_argument("--json", action="store_true", help='print {"rows": [...]} as JSON')
    p.set_defaults(func=cmd_reproduce)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except IdsiceError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INVALID
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
