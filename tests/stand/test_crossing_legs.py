"""`stand crossing --legs parallel` (issue 17): each leg its own voyage from its port, side by side in
processes forked once the stand is warm (or on the campaign engine's local workers); each leg's run folder is
the one `stand crossing --leg N` writes, and the crossing's folder (time series, metrics, plots, report) is
made from the three."""

from __future__ import annotations

import gzip
import json
import os
import re

import pytest

from stand import cli, crossing_legs
from stand import metrics as M
from stand.campaign.task import metrics_digest

SCALE = "0.005"


def test_legs_side_by_side_equal_each_leg_alone(tmp_path, capsys):
    out = tmp_path / "x"
    rc = cli.main(["crossing", "--duration-scale", SCALE, "--legs", "parallel", "--out", str(out), "--json",
                   "--no-progress"])
    assert rc == 0
    m = json.loads(capsys.readouterr().out)
    assert m["legs_mode"] == "parallel" and m["leg_folders"] == ["leg1", "leg2", "leg3"]
    assert m["legs_engine"] == "fork"  # forked once warm: no Dask worker importing the stand again
    assert [lg["from"] for lg in m["legs"]] == ["Oran", "Barcelona", "La Spezia"]
    assert [lg["run_folder"] for lg in m["legs"]] == ["leg1", "leg2", "leg3"]
    legs = [json.loads((out / f"leg{k}" / "metrics.json").read_text()) for k in (1, 2, 3)]
    assert m["sim_time_s"] == sum(lg["sim_time_s"] for lg in legs)
    assert m["ticks"] == sum(lg["ticks"] for lg in legs)
    assert m["switches"] == sum(lg["switches"] for lg in legs)
    assert m["legs"][1]["heading_rms_deg"] == legs[1]["legs"][0]["heading_rms_deg"]
    # the crossing's own files, made from the legs: one time series in a row, plots, the report
    cols = M.read_csv(out / "timeseries.csv")
    assert all(b > a for a, b in zip(cols["t"], cols["t"][1:], strict=False))
    assert {p.name for p in (out / "plots").glob("*.png")} >= {"yaw.png", "rudder.png", "track.png"}
    report = (out / "report.md").read_text()
    assert "`leg1/`" in report and "La Spezia" in report
    assert (out / "leg2" / "candump.log.gz").exists() and not (out / "candump.log.gz").exists()
    # leg 2 equals `stand crossing --leg 2`: the same voyage from Barcelona, run alone
    alone = tmp_path / "leg2"
    assert cli.main(["crossing", "--duration-scale", SCALE, "--leg", "2", "--out", str(alone), "--json",
                     "--no-progress"]) == 0
    assert metrics_digest(json.loads(capsys.readouterr().out)) == metrics_digest(legs[1])
    # and its bus logs byte for byte (the in-process ports named as in a process of its own)
    for log in ("candump.log.gz", "nmea0183.log.gz"):
        a, b = (re.sub(rb"stand-\d+-", b"stand-PID-", gzip.decompress((d / log).read_bytes()))
                for d in (out / "leg2", alone))
        assert a == b, log


def test_legs_parallel_refuses_real_transports(tmp_path, capsys):
    rc = cli.main(["crossing", "--quick", "--legs", "parallel", "--can", "zenoh",
                   "--out", str(tmp_path / "x")])
    assert rc == 2
    assert "--legs parallel" in capsys.readouterr().err


def test_legs_side_by_side_in_track_mode_keep_the_track_section(tmp_path, capsys):
    """`--mode track --legs parallel`: the crossing's metrics have the `track` section the serial crossing
    has (the worst leg's figures, every turn with its leg's folder, NAV shown), the plotters' counters and
    `track.csv` the legs' in a row."""
    out = tmp_path / "t"
    rc = cli.main(["crossing", "--duration-scale", SCALE, "--mode", "track", "--legs", "parallel",
                   "--out", str(out), "--json", "--no-progress"])
    assert rc == 0
    m = json.loads(capsys.readouterr().out)
    legs = [json.loads((out / f"leg{k}" / "metrics.json").read_text()) for k in (1, 2, 3)]
    assert all(lg["mode"] == "track" and "track" in lg for lg in legs)
    assert m["mode"] == "track" and "track" in m, sorted(m)
    tr = m["track"]
    assert tr["xte_max_m"] == max(lg["track"]["xte_max_m"] for lg in legs)
    assert tr["nav_mode"] == all(lg["track"]["nav_mode"] for lg in legs)
    assert [t["run_folder"] for t in tr["turns"]] == [f"leg{k}" for k, lg in enumerate(legs, start=1)
                                                     for _ in lg["track"]["turns"]]
    assert m["plotter"]["via"] == legs[0]["plotter"]["via"]
    assert all(lg["xte_max_m"] is not None for lg in m["legs"])
    t = [float(line.split(",")[0]) for line in (out / "track.csv").read_text().splitlines()[1:]]
    assert len(t) == sum(len((out / f"leg{k}" / "track.csv").read_text().splitlines()) - 1 for k in (1, 2, 3))
    assert all(b >= a for a, b in zip(t, t[1:], strict=False))
    assert "cross-track plots are in" in (out / "report.md").read_text()


def _leg_fails(k: int) -> int:
    if k == 2:
        raise ValueError("leg 2 ran aground")
    return os.getpid()


def test_forked_legs_return_in_order_and_raise_a_legs_error() -> None:
    """The legs' processes: each result in its leg's place, each from a process of its own; a leg's error
    raised in the parent once every leg has ended."""
    pids = crossing_legs.run_forked([(os.getpid, ()), (os.getpid, ())])
    assert len(set(pids)) == 2 and os.getpid() not in pids
    with pytest.raises(ValueError, match="aground"):
        crossing_legs.run_forked([(_leg_fails, (k,)) for k in (1, 2, 3)])
