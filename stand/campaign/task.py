"""One campaign run as a task on the engine (it runs in a Dask worker, or in this process).

`run_task` drives the scenario through the stand (`stand.drive.run`: the same run as `stand run`, lockstep,
so the same metrics wherever it runs) and returns one row of results.csv: the run's parameters and metrics.
A run that fails is a row too (`status = "failed"` and its error): the campaign goes on. The run folder
stays on the worker's disk (`keep`), comes back to the campaign folder in the result (`gather`, a tar.gz),
or is removed once the metrics are read (`none`).
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import shutil
import socket
import tarfile
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

EVENT_TOPIC = "stand-campaign"  # the scheduler's event log: one "start" per attempt of a run (retries)
FOLDER_MODES = ("keep", "gather", "none")
# the metrics results.csv has of each run (metrics.json has them all)
METRICS = (
    "max_overshoot_deg", "max_overshoot_lf_deg", "heading_rms_deg", "heading_max_deg", "max_rudder_deg",
    "rudder_mean_abs_deg",
    "rudder_travel_deg", "rudder_travel_deg_h", "max_rudder_order_rate_deg_s", "switches",
    "off_heading_alarms", "alarms_raised", "changes_not_as_ordered", "within_1deg_max_s", "sim_time_s",
    "ticks",
)  # fmt: skip
# the metrics that depend on the machine, not on the run (left out of metrics_sha)
TIMING = ("wall_time_s", "cpu_time_s", "real_time_factor")


@dataclass(frozen=True)
class TaskOptions:
    folders: str = "keep"  # FOLDER_MODES
    root: str = ""  # keep: the runs' folder on the worker's disk (absolute)
    run_plots: bool = False  # each run folder's plots/*.png (the campaign's box plots are made anyway)
    token: str = ""  # this invocation of the campaign (its start events)


# the in-process ports' names carry the process and a counter (stand_stats.autopilot.accept_from)
_PORT_NAME = re.compile(r"stand-\d+-\d+-")


def metrics_digest(metrics: dict[str, Any]) -> str:
    """A digest of metrics.json without its timing and process-local names: equal for equal runs, on any
    worker."""
    kept = {k: v for k, v in metrics.items() if k not in TIMING}
    text = _PORT_NAME.sub("stand-N-", json.dumps(kept, sort_keys=True, default=float))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def row_of(metrics: dict[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {}
    for k in METRICS:
        if k == "alarms_raised":
            row[k] = sum(1 for a in metrics.get("alarms", []) if a.get("state") == "raised")
        else:
            row[k] = metrics.get(k)
    row["wall_time_s"] = metrics.get("wall_time_s")
    row["cpu_time_s"] = metrics.get("cpu_time_s")
    row["metrics_sha"] = metrics_digest(metrics)
    return row


def _log_start(run_id: str, token: str) -> str:
    """Tell the scheduler an attempt of this run started (a retry shows as a second start); the worker's
    name, or this host's when not in a worker."""
    try:
        from distributed import get_worker

        w = get_worker()
        w.log_event(EVENT_TOPIC, {"id": run_id, "token": token, "worker": w.address, "pid": os.getpid()})
        return str(w.address)
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def run_task(run_id: str, scenario: Any, opts: TaskOptions) -> dict[str, Any]:
    """Run one campaign run; return its row (parameters are added by the client)."""
    from stand import drive

    t0 = time.perf_counter()
    worker = _log_start(run_id, opts.token)
    tmp: str | None = None
    if opts.folders == "keep":
        folder = Path(opts.root) / run_id
    else:
        tmp = tempfile.mkdtemp(prefix=f"campaign-{run_id}-")
        folder = Path(tmp) / run_id
    row: dict[str, Any] = {"status": "ok", "error": ""}
    try:
        metrics = drive.run(scenario, folder, drive.RunSetup(progress=False, plots=opts.run_plots))
        row.update(row_of(metrics))
        if metrics.get("interrupted"):
            row.update(status="failed", error="interrupted")
    except Exception as exc:  # a run that fails is recorded with its error; the campaign goes on
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}".replace("\n", " ")[:500])
    try:
        if opts.folders == "gather":
            buf = io.BytesIO()
            with tarfile.open(fileobj=buf, mode="w:gz") as tar:
                tar.add(folder, arcname=run_id)
            row["_folder_tar"] = buf.getvalue()
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    row["worker"] = worker
    row["task_s"] = round(time.perf_counter() - t0, 3)
    return row


WARM_SCENARIO = """name = "warm-up"
duration_s = 1
[initial]
lat = 38.0
lon = 5.0
heading_deg = 90
speed_m_s = 7.0
[[event]]
t = 0
action = "engage"
heading_deg = 90
"""


def warm() -> str:
    """A one-second run in a scratch folder: the imports, the compiled kernels and the tables a run needs
    are then ready, and a worker's first run costs what the others do."""
    from stand import drive
    from stand.scenario import loads

    tmp = tempfile.mkdtemp(prefix="campaign-warm-")
    try:
        drive.run(loads(WARM_SCENARIO), Path(tmp) / "warm", drive.RunSetup(progress=False, plots=False))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return str(os.getpid())
