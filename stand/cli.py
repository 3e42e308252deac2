"""`stand`: the steering stand's console script (dispatcher only; each subcommand lives in its module)."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

from bus.cli_common import dispatch, make_parser

# the module of each subcommand (its add_parser(subparsers) adds it), imported when the parser is built:
# all of them for `stand --help` and the like, only the one named on the command line otherwise (the
# console's textual and the others are not a `stand run`'s start-up)
SUBCOMMANDS = {
    "crossing": "stand.crossing",
    "run": "stand.scenario_cmd",
    "trials": "stand.trials",
    "compare": "stand.compare",
    "console": "stand.console",
    "campaign": "stand.campaign.cli",
    "sniff": "bus.sniff",
    "record": "bus.record",
}


def build_parser(argv: Sequence[str] | None = ()):  # type: ignore[no-untyped-def]
    """The parser; with `argv` whose first word is a subcommand, only that subcommand's (`None`: the
    process's arguments; the default `()`: every subcommand)."""
    words = list(sys.argv[1:] if argv is None else argv)
    only = words[0] if words and words[0] in SUBCOMMANDS else None
    parser, subparsers = make_parser("stand", "Software-in-the-loop steering stand for ship autopilots.")
    for name, module in SUBCOMMANDS.items():
        if only is None or name == only:
            importlib.import_module(module).add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    return dispatch(build_parser(sys.argv[1:] if argv is None else argv), argv)


if __name__ == "__main__":
    raise SystemExit(main())
