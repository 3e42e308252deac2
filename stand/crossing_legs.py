"""`stand crossing --legs parallel`: the legs as separate voyages, side by side on the campaign engine.

The ship calls at each port, so each leg is its own voyage from its port (the scenario's `[route] leg`, as
`stand crossing --leg N`): a task each on the local workers of the campaign engine (`stand.campaign.engine`,
a Dask `LocalCluster` on loopback), each leg's run folder `leg1/`, `leg2/`, `leg3/` side by side in the
crossing's folder with its own logs, plots and report. The crossing's own files are then made from the legs
as today's (`--legs serial`: one run, the legs one after the other): `timeseries.csv` (the legs' in a row,
each leg's time after the previous one's end), `metrics.json` (the legs' rows as each leg measured them; the
voyage's figures from the joined time series and the legs' counters), the plots and `report.md` with the
legs beside the paper. The bus logs stay in the legs' folders.
"""

from __future__ import annotations

import dataclasses
import math
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from stand import drive
from stand import metrics as M
from stand import route as R
from stand.scenario import Scenario

LEGS_MODES = ("serial", "parallel")
DEFAULT_LEGS = "serial"
DEG = 180.0 / math.pi


def leg_scenarios(sc: Scenario) -> list[Scenario]:
    """The crossing's legs as scenarios of their own (each from its port), named as `stand crossing --leg N`
    names them (`crossing-leg2-x0.02`), so that a leg's run folder is the one that command writes."""
    n = len(R.legs(list(R.CROSSING)))
    scale = f"-x{sc.duration_scale:g}" if sc.duration_scale < 1.0 else ""
    base = sc.name[: -len(scale)] if scale and sc.name.endswith(scale) else sc.name
    return [dataclasses.replace(sc, leg=k, name=f"{base}-leg{k}{scale}", events=list(sc.events))
            for k in range(1, n + 1)]


def _shift(items: list[dict[str, Any]], dt: float, key: str = "t_s") -> list[dict[str, Any]]:
    return [{**x, key: round(float(x[key]) + dt, 3)} if key in x else dict(x) for x in items]


def run_parallel(sc: Scenario, out: Path, setup: drive.RunSetup,
                 workers: int | None = None) -> dict[str, Any]:
    """Run the legs as tasks on a local cluster, then write the crossing's folder from them."""
    from stand.campaign.engine import open_engine

    legs = leg_scenarios(sc)
    out.mkdir(parents=True, exist_ok=True)
    drive.clear_run_folder(out)
    wall0 = time.perf_counter()
    leg_setup = dataclasses.replace(setup, progress=False)
    with ExitStack() as stack:
        client, _, _ = open_engine(None, workers or min(len(legs), 3), stack)
        futures = [client.submit(drive.run, lg, out / f"leg{k}", leg_setup, key=f"crossing-leg{k}-{id(out)}",
                                 pure=False) for k, lg in enumerate(legs, start=1)]
        results = [f.result() for f in futures]
    wall = time.perf_counter() - wall0
    return merge(sc, out, [out / f"leg{k}" for k in range(1, len(legs) + 1)], results, wall, setup)


def merge(sc: Scenario, out: Path, folders: list[Path], legs_metrics: list[dict[str, Any]], wall: float,
          setup: drive.RunSetup) -> dict[str, Any]:
    """The crossing's folder from its legs' (timeseries, metrics, plots, report)."""
    from stand.scenario import dumps

    rec = M.Recorder(every_s=sc.record_every_s)
    legs_out: list[dict[str, Any]] = []
    offset = 0.0
    offsets: list[float] = []
    first = legs_metrics[0]
    for folder, m in zip(folders, legs_metrics, strict=True):
        offsets.append(offset)
        cols = M.read_csv(folder / "timeseries.csv")
        cols["t"] = [t + offset for t in cols["t"]]
        if rec.lf is None:
            rec.lf = M.LF_COLUMN in cols  # the legs share one sea: all have the column or none
        if rec.lf and M.LF_COLUMN not in cols:
            cols[M.LF_COLUMN] = list(cols["heading_deg"])
        rec.rows.extend(zip(*(cols[c] for c in rec.column_names()), strict=True))
        rec.ticks += int(m.get("ticks", 0))
        rec.max_rudder = max(rec.max_rudder, (m.get("max_rudder_deg") or 0.0) / DEG)
        rec.max_rudder_order = max(rec.max_rudder_order, (m.get("max_rudder_order_deg") or 0.0) / DEG)
        rec.max_rate = max(rec.max_rate, (m.get("max_rudder_rate_deg_s") or 0.0) / DEG)
        rec.max_order_rate = max(rec.max_order_rate, (m.get("max_rudder_order_rate_deg_s") or 0.0) / DEG)
        rec.travel += (m.get("rudder_travel_deg") or 0.0) / DEG
        rec.abs_sum += (m.get("rudder_mean_abs_deg") or 0.0) / DEG * int(m.get("ticks", 0))
        rec.controllers.update(m.get("controllers_used", []))
        rec.switches += int(m.get("switches", 0))
        rec.alarms += _shift(m.get("alarms", []), offset)
        rec.events += _shift(m.get("events", []), offset)
        rec.orders += _shift(m.get("orders", []), offset)
        for lg in m.get("legs", []):
            legs_out.append({**lg, "run_folder": folder.name})
        offset += float(m.get("sim_time_s", 0.0))
    kept = ("plant", "bank", "beta", "switching", "switching_rule", "core", "core_build", "core_notice",
            "law", "weather",
            "autopilot_rudder_limit_deg", "gear_max_deg", "wiring", "can", "nmea", "clock", "seed",
            "sea_state", "current_m_s", "u_nom_m_s", "rudder_limit_deg")
    extra: dict[str, Any] = {k: first[k] for k in kept if k in first}
    extra.update(
        scenario=sc.name,
        cpu_time_s=round(sum(float(m.get("cpu_time_s", 0.0)) for m in legs_metrics), 3),
        interrupted=any(m.get("interrupted") for m in legs_metrics),
        events=rec.events[:2000],
        legs_mode="parallel",
        leg_folders=[f.name for f in folders],
        leg_wall_time_s=[m.get("wall_time_s") for m in legs_metrics],
        stand_stats=[m.get("stand_stats") for m in legs_metrics],
    )
    metrics = M.compute(rec, None, offset, wall, extra)
    metrics["legs"] = legs_out
    (out / "scenario.toml").write_text(dumps(sc), encoding="utf-8")
    wps = drive.route_of(sc)
    notes = [*setup.notes, "The legs were sailed side by side (`--legs parallel`), each from its port: their "
             "run folders (bus logs, plots, report) are " + ", ".join(f"`{f.name}/`" for f in folders) +
             "; each leg's time here follows the previous leg's end."]
    if any(m.get("mode") == "track" for m in legs_metrics):
        notes.append(_merge_track(out, metrics, folders, legs_metrics, offsets))
    drive.write_outputs(out, rec, metrics, sc, wps, drive.u_nom_of(sc), drive.rudder_limit_of(sc),
                        dataclasses.replace(setup, notes=notes))
    return metrics


def _merge_track(out: Path, metrics: dict[str, Any], folders: list[Path], legs_metrics: list[dict[str, Any]],
                 offsets: list[float]) -> str:
    """Track mode (`--mode track`): the crossing's `track` section as the serial crossing has it (the worst
    leg's figures, every turn of the route, `nav_mode` when every leg steered in NAV), the plotters' counters
    summed, `track.csv` the legs' in a row (each leg's time after the previous one's end); the cross-track
    plots stay in the legs' folders. Returns the report's note."""
    import csv

    from stand import track as T

    turns = [{**t, "run_folder": folder.name}
             for folder, m in zip(folders, legs_metrics, strict=True)
             for t in (m.get("track") or {}).get("turns", [])]
    track = T.summary(metrics["legs"], turns)
    track["nav_mode"] = all(bool((m.get("track") or {}).get("nav_mode")) for m in legs_metrics)
    metrics["mode"] = "track"
    metrics["track"] = track
    plotter: dict[str, Any] = {}
    for m in legs_metrics:
        for k, v in (m.get("plotter") or {}).items():
            if isinstance(v, int) and not isinstance(v, bool) and k in plotter:
                plotter[k] += v
            else:
                plotter.setdefault(k, v)
    metrics["plotter"] = plotter
    with (out / T.TRACK_FILE).open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(("t_s", "leg", "segment", "xte_m", "along_m"))
        for folder, dt in zip(folders, offsets, strict=True):
            path = folder / T.TRACK_FILE
            if not path.is_file():
                continue
            with path.open(newline="", encoding="utf-8") as src:
                rows = csv.reader(src)
                next(rows, None)
                for row in rows:
                    w.writerow([f"{float(row[0]) + dt:.3f}", *row[1:]])
    return ("Track mode, legs side by side: the crossing's `track` figures are the worst leg's and every "
            "turn's (`run_folder` says whose); `track.csv` is the legs' in a row; the cross-track plots are "
            "in " + ", ".join(f"`{f.name}/plots/`" for f in folders) + ".")
