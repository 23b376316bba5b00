"""The reproduction report from the command line: ``anticipate report [--check]``
(:mod:`anticipate.report`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from anticipate.cli.common import UserError


def cmd_report(args: argparse.Namespace) -> int:
    from anticipate import report

    try:
        if args.check:
            found = report.check(args.root, args.claims)
            for line in found:
                print(line)
            if found:
                raise UserError(f"{len(found)} generated region{'s' * (len(found) != 1)} or "
                                f"table{'s' * (len(found) != 1)} out of date (above)")
            print("every generated region equals its regeneration from the committed tables")
            return 0
        for page in report.write(args.root, args.claims):
            print(page)
    except report.ReportError as e:
        raise UserError(str(e)) from None
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add report to the subcommands ``sub`` of the ``anticipate`` parser."""
    p = sub.add_parser("report", help="write every generated table of the docs (the claim "
                                      "table, the results pages, the headline) from the "
                                      "committed results")
    p.add_argument("--check", action="store_true",
                   help="change nothing; exit 2 when a generated region or a committed "
                        "summary differs from its regeneration")
    p.add_argument("--root", type=Path, default=Path("."),
                   help="the repository's root, which holds README.md and docs/ "
                        "(default: the current folder)")
    p.add_argument("--claims", type=Path, help="a claims file instead of the shipped one")
    p.set_defaults(func=cmd_report)
