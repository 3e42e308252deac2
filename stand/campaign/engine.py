"""The campaign on its engine, Dask distributed: each run a task, its row journaled as it comes back.

* The engine: a `LocalCluster` of worker processes on loopback (one thread each: a stand run is CPU-bound
  Python), or `--scheduler tcp://HOST:PORT` for a cluster of `dask scheduler` and `dask worker` processes.
  No dashboard. A worker killed mid-run has its tasks retried on another (the scheduler's
  `allowed-failures`); a run that failed inside (an exception) is a row with its error.
* The journal `journal.jsonl` (one JSON row per line, flushed and synced as each run comes back): re-running
  a campaign into the same folder skips the runs already in it; results.csv is rebuilt from it.
* Retries are counted from the scheduler's event log: each attempt of a run logs a start
  (`task.EVENT_TOPIC`), so a run started twice was retried.
"""

from __future__ import annotations

import json
import logging
import os
import tarfile
import time
import uuid
from collections.abc import Callable, Iterable
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bus.cli_common import UsageError
from stand.campaign.spec import Campaign, RunSpec
from stand.campaign.task import EVENT_TOPIC, TaskOptions, run_task, warm

JOURNAL = "journal.jsonl"
RUNS_DIR = "runs"
ALLOWED_FAILURES = 6  # a run whose workers die this many times is recorded failed (KilledWorker)
# the engine's settings (the local cluster's; a scheduler of your own: the same as DASK_* variables,
# docs/campaign.md): every task sent to the workers at once (no queuing on the scheduler, whose round trip
# per task costs 0.1-0.5 s on a loaded machine; work stealing balances), worker deaths allowed per run
SCHEDULER_CONFIG = {
    "distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
    "distributed.scheduler.worker-saturation": "inf",
    "distributed.worker.daemon": False,
}


@dataclass
class Outcome:
    rows: dict[str, dict[str, Any]]  # run id -> row (this campaign's runs only)
    ran: int = 0  # runs that came back in this invocation
    skipped: int = 0  # runs already in the journal
    failed: int = 0  # rows with status failed (all of the campaign's)
    retried: int = 0  # runs started more than once in this invocation
    starts: int = 0  # attempts started in this invocation (the scheduler's event log)
    duplicates: int = 0  # rows that came back for a run already done (must stay 0)
    wall_time_s: float = 0.0  # from the first submission to the last row
    engine_start_s: float = 0.0  # the engine up (cluster started or scheduler reached, workers warm)
    workers: int = 0
    scheduler: str = ""
    interrupted: bool = False
    extra: dict[str, Any] = field(default_factory=dict)


def read_journal(out: Path) -> dict[str, dict[str, Any]]:
    """The rows already done (a torn last line, from a campaign killed while writing, is ignored)."""
    rows: dict[str, dict[str, Any]] = {}
    path = out / JOURNAL
    if not path.exists():
        return rows
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            row = json.loads(line)
        except ValueError:
            continue
        if isinstance(row, dict) and "id" in row:
            rows[row["id"]] = row
    return rows


class Journal:
    def __init__(self, out: Path) -> None:
        self.f = (out / JOURNAL).open("a", encoding="utf-8")

    def write(self, row: dict[str, Any]) -> None:
        self.f.write(json.dumps(row, sort_keys=True, default=str) + "\n")
        self.f.flush()
        os.fsync(self.f.fileno())

    def close(self) -> None:
        self.f.close()


def open_engine(scheduler: str | None, workers: int | None, stack: ExitStack,
                wait_s: float = 60.0) -> tuple[Any, int, str]:
    """A Dask client: on `scheduler`, waiting for `workers` of its workers (default: one), or on a
    `LocalCluster` of `workers` processes (default: the machine's cores) on loopback."""
    import dask
    from distributed import Client, LocalCluster

    dask.config.set(SCHEDULER_CONFIG)
    if scheduler:
        try:
            client = stack.enter_context(Client(scheduler, timeout=f"{wait_s}s"))
        except (OSError, TimeoutError) as exc:
            raise UsageError(f"--scheduler {scheduler}: cannot reach the scheduler ({exc})") from None
        need = workers or 1
        try:
            client.wait_for_workers(need, timeout=wait_s)
        except TimeoutError:
            have = len(client.scheduler_info().get("workers", {}))
            raise UsageError(f"--scheduler {scheduler}: {have} worker(s), waited {wait_s:g} s for "
                             f"{need}") from None
        return client, len(client.scheduler_info().get("workers", {})), scheduler
    n = workers or os.cpu_count() or 1
    cluster = stack.enter_context(LocalCluster(
        n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None,
        silence_logs=logging.ERROR,
    ))
    client = stack.enter_context(Client(cluster))
    return client, n, str(cluster.scheduler_address)


def run_campaign(
    camp: Campaign,
    out: Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    folders: str = "keep",
    run_plots: bool = False,
    retry_failed: bool = False,
    on_row: Callable[[dict[str, Any], Outcome], None] | None = None,
    on_start: Callable[[int, int], None] | None = None,
) -> Outcome:
    """Run the campaign's runs not yet in the journal of `out` on the engine; return what happened."""
    out.mkdir(parents=True, exist_ok=True)
    done = read_journal(out)
    wanted = {r.id for r in camp.runs}
    rows = {k: v for k, v in done.items() if k in wanted}
    todo: list[RunSpec] = [
        r for r in camp.runs if r.id not in rows or (retry_failed and rows[r.id].get("status") != "ok")
    ]
    res = Outcome(rows=rows, skipped=len(camp.runs) - len(todo))
    if on_start:
        on_start(len(camp.runs), res.skipped)
    token = uuid.uuid4().hex
    runs_root = (out / RUNS_DIR).resolve()
    opts = TaskOptions(folders=folders, root=str(runs_root), run_plots=run_plots, token=token)
    if todo:
        t_engine = time.perf_counter()
        with ExitStack() as stack:
            client, n, address = open_engine(scheduler, workers, stack)
            res.workers, res.scheduler = n, address
            client.run(warm, on_error="ignore")  # a worker lost while warming up is no failure
            res.engine_start_s = time.perf_counter() - t_engine
            journal = Journal(out)
            stack.callback(journal.close)
            t0 = time.perf_counter()
            try:
                _submit_and_collect(client, camp, todo, opts, journal, res, out, on_row)
            except KeyboardInterrupt:
                res.interrupted = True
            res.wall_time_s = time.perf_counter() - t0
            _count_retries(client, token, res)
    res.failed = sum(1 for r in res.rows.values() if r.get("status") != "ok")
    return res


def _submit_and_collect(client: Any, camp: Campaign, todo: Iterable[RunSpec], opts: TaskOptions,
                        journal: Journal, res: Outcome, out: Path,
                        on_row: Callable[[dict[str, Any], Outcome], None] | None) -> None:
    from distributed import as_completed

    specs = {}
    futures = []
    for spec in todo:
        # one key per run and invocation: the scheduler holds each run once, whoever asks
        fut = client.submit(run_task, spec.id, spec.scenario, opts, key=f"stand-run-{spec.id}-{opts.token}",
                            pure=False)
        specs[fut.key] = spec
        futures.append(fut)
    came_back: set[str] = set()
    for fut in as_completed(futures):
        spec = specs[fut.key]
        if fut.status == "finished":
            row = fut.result()
        else:  # the task never returned: its workers died ALLOWED_FAILURES times (KilledWorker), ...
            exc = fut.exception()
            row = {"status": "failed", "error": f"{type(exc).__name__}: {exc}".replace("\n", " ")[:500]}
        fut.release()
        tar = row.pop("_folder_tar", None)
        if tar is not None:
            with tarfile.open(fileobj=__import__("io").BytesIO(tar), mode="r:gz") as t:
                t.extractall(out / RUNS_DIR, filter="data")
        full = {**spec.columns(), **row, "index": spec.index}
        if spec.id in came_back:
            res.duplicates += 1
            continue
        came_back.add(spec.id)
        journal.write(full)
        res.rows[spec.id] = full
        res.ran += 1
        if on_row:
            on_row(full, res)


def _count_retries(client: Any, token: str, res: Outcome) -> None:
    """Attempts per run from the scheduler's event log (this invocation's token only)."""
    try:
        events = client.get_events(EVENT_TOPIC)
    except Exception:  # an old scheduler without the event log: no count
        return
    starts: dict[str, int] = {}
    for _, msg in events:
        if isinstance(msg, dict) and msg.get("token") == token:
            starts[msg["id"]] = starts.get(msg["id"], 0) + 1
    res.starts = sum(starts.values())
    res.retried = sum(1 for v in starts.values() if v > 1)
