"""`stand campaign` on a real Dask cluster: a `dask scheduler` and two `dask worker` processes on loopback,
started here. The campaign completes, a worker killed mid-run is survived (its run retried on the other),
the results equal the same runs made one by one (lockstep is deterministic), a re-run skips what is done,
a run that fails is a row with its error. Short runs (a duration override); waits have deadlines, no sleeps
stand in for a condition."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import pytest

from stand import cli, drive
from stand.campaign import engine as E
from stand.campaign import results as RS
from stand.campaign import spec as C
from stand.campaign.procs import ProcessCluster
from stand.campaign.task import EVENT_TOPIC, metrics_digest

CAMPAIGN = """name = "t"
scenarios = ["steps-1", "fault-gyro-dropout"]
duration_s = {duration}

[matrix]
seed = [1, 2]
"""


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    with ProcessCluster(tmp_path_factory.mktemp("dask"), workers=2) as c:
        from distributed import Client

        with Client(c.address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
        yield c


def one_by_one(camp: C.Campaign, root: Path) -> dict[str, str]:
    """The same runs in this process, one after the other: their metrics' digests."""
    out = {}
    for r in camp.runs:
        m = drive.run(r.scenario, root / r.id, drive.RunSetup(progress=False, plots=False))
        out[r.id] = metrics_digest(m)
    return out


def test_a_worker_killed_mid_campaign_and_results_equal_one_by_one(cluster, tmp_path):
    f = tmp_path / "t.toml"
    f.write_text(CAMPAIGN.format(duration=300))
    camp = C.load(f)
    out = tmp_path / "camp"
    seen: list[str] = []
    done: set[str] = set()
    result: dict[str, object] = {}

    def go() -> None:
        try:
            result["res"] = E.run_campaign(camp, out, scheduler=cluster.address, workers=2,
                                           on_row=lambda row, res: done.add(row["id"]))
        except BaseException as exc:  # noqa: BLE001 - shown by the assertion below
            result["exc"] = exc

    t = threading.Thread(target=go, daemon=True)
    t.start()
    # kill the worker w0 while a run is on it: wait (deadline) for a start on w0 that has not come back
    from distributed import Client

    killed = None
    deadline = time.monotonic() + 300
    with Client(cluster.address, timeout="60s") as watcher:
        w0 = next(a for a, w in watcher.scheduler_info()["workers"].items() if w["name"] == "w0")
        while killed is None and time.monotonic() < deadline and t.is_alive():
            for _, msg in watcher.get_events(EVENT_TOPIC):
                if msg.get("worker") == w0 and msg["id"] not in done:
                    cluster.kill_worker("w0")
                    killed = msg["id"]
                    seen.append(killed)
                    break
            else:
                time.sleep(0.05)
    assert killed is not None, "no run was seen on w0"
    t.join(timeout=600)
    assert not t.is_alive() and "exc" not in result, result
    res = result["res"]
    assert isinstance(res, E.Outcome)
    assert res.ran == len(camp.runs) == 4 and res.failed == 0 and res.duplicates == 0
    assert res.retried >= 1 and res.starts >= 5  # the killed run started again on the other worker
    rows = E.read_journal(out)
    assert sorted(rows) == sorted(r.id for r in camp.runs)
    assert rows[killed]["status"] == "ok"
    # the results equal the same runs made one by one
    assert {k: v["metrics_sha"] for k, v in rows.items()} == one_by_one(camp, tmp_path / "single")
    assert (out / "runs" / killed / "metrics.json").exists()  # keep: the run folders on the worker's disk

    # a re-run skips the runs already done, and writes the same table
    cluster.start_worker()  # back to two workers
    res2 = E.run_campaign(camp, out, scheduler=cluster.address)
    assert res2.ran == 0 and res2.skipped == 4


def test_cli_json_gather_and_a_failing_run(cluster, tmp_path, capsys, monkeypatch):
    f = tmp_path / "t.toml"
    # the second base scenario fails on every worker (its bank file is gone when the run starts)
    bank = tmp_path / "bank.toml"
    bank.write_text((Path(C.__file__).parents[1] / "banks" / "fixed-unom.toml").read_text())
    f.write_text('name = "t"\nscenarios = ["steps-1"]\nduration_s = 30\n[matrix]\nseed = [1, 2]\n'
                 f'bank = ["linearized", "{bank}"]\n')
    camp = C.load(f)
    bank.unlink()
    assert len(camp.runs) == 4
    out = tmp_path / "camp"
    rc = cli.main(["campaign", str(f), "--out", str(out), "--scheduler", cluster.address, "--json",
                   "--run-folders", "gather", "--no-progress"])
    # the file no longer loads (its bank is gone): one line, exit 2
    assert rc == 2
    capsys.readouterr()
    bank.write_text((Path(C.__file__).parents[1] / "banks" / "fixed-unom.toml").read_text())
    monkeypatch.setattr(C, "load", lambda *a, **k: camp)  # the campaign as loaded before the bank went
    bank.unlink()
    rc = cli.main(["campaign", str(f), "--out", str(out), "--scheduler", cluster.address, "--workers", "2",
                   "--json", "--run-folders", "gather", "--no-progress"])
    assert rc == 0
    js = json.loads(capsys.readouterr().out)
    assert {"runs", "failed", "retried", "wall_time_s", "workers"} <= set(js)
    assert js["runs"] == 4 and js["failed"] == 2 and js["workers"] == 2
    rows = RS.read_csv(out / "results.csv")
    assert [r["index"] for r in rows] == ["0", "1", "2", "3"]  # the campaign's order
    failed = [r for r in rows if r["status"] == "failed"]
    assert len(failed) == 2 and all("bank" in r["error"] for r in failed)
    ok = [r for r in rows if r["status"] == "ok"]
    assert all((out / "runs" / r["id"] / "metrics.json").exists() for r in ok)  # gathered back
    summ = json.loads((out / "summary.json").read_text())
    assert len(summ["failed_runs"]) == 2 and "## Failed runs" in (out / "report.md").read_text()
