"""`stand campaign CAMPAIGN.toml|NAME --out DIR`: many stand runs on a distributed engine (Dask).

docs/campaign.md has the file format, the engine and the commands to run a campaign across machines.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Any

from bus.cli_common import UsageError, number, print_json, writable_dir
from stand.campaign import spec as C
from stand.campaign.task import FOLDER_MODES

SCHEDULER_RE = re.compile(r"(tcp|tls|inproc)://[A-Za-z0-9_.\-\[\]:]+:\d{1,5}")


def add_parser(subparsers) -> None:  # type: ignore[no-untyped-def]
    p = subparsers.add_parser(
        "campaign",
        help="many stand runs (base scenarios x a matrix of overrides) on a Dask engine",
        description="Run a campaign (a TOML file, or the name of a shipped one: "
        + ", ".join(s.stem for s in C.shipped())
        + "): every run a task on a Dask engine (a local cluster on loopback, or --scheduler), its row in "
        "DIR/results.csv; summary.json, plots/*.png and report.md beside it. Re-running into the same "
        "folder skips the runs already done.",
    )
    p.add_argument("campaign", help="campaign file or shipped campaign name")
    p.add_argument("--out", type=Path, required=True, help="the campaign folder (results, journal, runs/)")
    p.add_argument("--scheduler", metavar="ADDR",
                   help="a running Dask scheduler, tcp://HOST:PORT (default: a local cluster on 127.0.0.1)")
    p.add_argument("--workers", type=number(1, 256, integer=True), metavar="N",
                   help="local cluster: N worker processes (default: the cores); with --scheduler: wait for "
                        "N workers (default 1)")
    p.add_argument("--duration", type=number(0, 10 * 24 * 3600.0, lo_open=True, unit="s"), metavar="S",
                   help="every run's duration, s (overrides the campaign's and the scenarios'; events "
                        "after it are left out)")
    p.add_argument("--run-folders", choices=FOLDER_MODES, default="keep",
                   help="keep: each run folder stays on its worker's disk, under DIR/runs/<id> (default; "
                        "on a local cluster that is this machine) | gather: sent back into DIR/runs/ | "
                        "none: removed once its metrics are read")
    p.add_argument("--run-plots", action="store_true",
                   help="each run folder's plots/*.png too (default: the campaign's box plots only)")
    p.add_argument("--retry-failed", action="store_true", help="run again the runs that failed before")
    p.add_argument("--list", action="store_true", help="list the runs (id and parameters) and exit")
    p.add_argument("--json", action="store_true",
                   help='print {"runs", "failed", "retried", "wall_time_s", "workers", ...} (one JSON '
                        'object)')
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


class _Bar:
    """A rich progress bar over runs, on stderr."""

    def __init__(self, enabled: bool, name: str) -> None:
        self.p: Any = None
        self.name = name
        self.enabled = enabled

    def start(self, total: int, skipped: int) -> None:
        if not self.enabled:
            return
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        self.p = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                          TimeElapsedColumn(), TextColumn("{task.fields[info]}"),
                          console=Console(file=sys.stderr), refresh_per_second=4)
        self.p.start()
        self.task = self.p.add_task(self.name, total=total, completed=skipped,
                                    info=f"{skipped} already done" if skipped else "")

    def row(self, row: dict[str, Any], res: Any) -> None:
        if self.p is None:
            return
        failed = sum(1 for r in res.rows.values() if r.get("status") != "ok")
        self.p.update(self.task, advance=1, info=f"failed {failed}" if failed else "")

    def stop(self) -> None:
        if self.p is not None:
            self.p.stop()


def run(args: argparse.Namespace) -> int:
    from stand.campaign import results as RS
    from stand.campaign.engine import run_campaign

    if args.scheduler is not None and not SCHEDULER_RE.fullmatch(args.scheduler):
        raise UsageError(f"--scheduler {args.scheduler!r}: not a scheduler address (tcp://HOST:PORT)")
    camp = C.load(C.resolve(args.campaign), args.duration)
    if args.list:
        for r in camp.runs:
            params = ", ".join(f"{k}={v}" for k, v in r.params.items())
            print(f"{r.id}  {r.base}  {params}")
        print(f"{len(camp.runs)} runs")
        return 0
    out = writable_dir(args.out, "--out")
    bar = _Bar(not args.no_progress and sys.stderr.isatty(), camp.name)
    try:
        res = run_campaign(camp, out, scheduler=args.scheduler, workers=args.workers,
                           folders=args.run_folders, run_plots=args.run_plots, retry_failed=args.retry_failed,
                           on_row=bar.row, on_start=bar.start)
    finally:
        bar.stop()
    outcome = {
        "runs": len(camp.runs),
        "failed": res.failed,
        "retried": res.retried,
        "wall_time_s": round(res.wall_time_s, 3),
        "workers": res.workers,
        "ran": res.ran,
        "skipped": res.skipped,
        "starts": res.starts,
        "duplicates": res.duplicates,
        "engine_start_s": round(res.engine_start_s, 3),
        "scheduler": res.scheduler,
        "interrupted": res.interrupted,
        "out": str(out),
    }
    RS.write_all(out, camp, res.rows, outcome)
    if args.json:
        print_json(outcome)
    else:
        print(f"campaign folder: {out}  (report: {out / 'report.md'})")
        print(f"  {len(camp.runs)} runs: {res.ran} run now, {res.skipped} already done, {res.failed} failed, "
              f"{res.retried} retried; {res.wall_time_s:.1f} s on {res.workers} worker(s)")
    return 130 if res.interrupted else 0
