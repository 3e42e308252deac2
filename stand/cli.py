"""`stand`: the steering stand's console script (dispatcher only; each subcommand lives in its module)."""

from __future__ import annotations

import importlib
from collections.abc import Sequence

from bus.cli_common import dispatch, make_parser

# the module of each subcommand (its add_parser(subparsers) adds it), imported when the parser is built
SUBCOMMANDS = [
    "stand.crossing",
    "stand.scenario_cmd",
    "stand.compare",
    "stand.console",
    "stand.campaign.cli",
    "bus.sniff",
    "bus.record",
]


def build_parser():  # type: ignore[no-untyped-def]
    parser, subparsers = make_parser("stand", "Software-in-the-loop steering stand for ship autopilots.")
    for name in SUBCOMMANDS:
        importlib.import_module(name).add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    return dispatch(build_parser(), argv)


if __name__ == "__main__":
    raise SystemExit(main())
