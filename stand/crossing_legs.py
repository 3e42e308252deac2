"""`stand crossing --legs parallel`: the legs as separate voyages, side by side in processes of their own.

The ship calls at each port, so each leg is its own voyage from its port (the scenario's `[route] leg`, as
`stand crossing --leg N`): a process each, forked from this one once it has imported and warmed what a leg
runs (`warm`: the stand, the plant's compiled kernels, the C core or the C node, the plots), so that a leg
starts at once, with nothing but its own voyage to run (issue 17; where `fork` is not available, the local
workers of the campaign engine, `stand.campaign.engine`, a Dask `LocalCluster` on loopback, as before: each
worker imports the stand again). Each leg's run folder `leg1/`, `leg2/`, `leg3/` is side by side in the
crossing's folder with its own logs, plots and report. The crossing's own files are then made from the legs
as today's (`--legs serial`: one run, the legs one after the other): `timeseries.csv` (the legs' in a row,
each leg's time after the previous one's end), `metrics.json` (the legs' rows as each leg measured them; the
voyage's figures from the joined time series and the legs' counters), the plots and `report.md` with the
legs beside the paper. The bus logs stay in the legs' folders.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import multiprocessing
import os
import signal
import time
import traceback
from collections.abc import Callable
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


#: how the legs run side by side: `fork` (processes forked after `warm`, where the OS has fork) | `dask`
#: (the campaign engine's local workers, each importing the stand anew); `STAND_LEGS_ENGINE` picks one
ENGINES = ("fork", "dask")


def engine_choice() -> str:
    """`STAND_LEGS_ENGINE` if set (fork | dask), else fork where the OS has it, else dask."""
    got = os.environ.get("STAND_LEGS_ENGINE", "")
    if got in ENGINES:
        return got
    return "fork" if "fork" in multiprocessing.get_all_start_methods() else "dask"


def warm(sc: Scenario) -> None:
    """Import and load once, before the legs are forked, what each leg would otherwise load for itself: a
    stand of the scenario's plant and autopilot ticked a few times (the stand, the bus, the plant's numba
    kernels from their cache, the C core's or the C node's library built and loaded), the plots and the
    report (matplotlib). Nothing of it is left running (no thread, no open bus or port): the fork copies
    a quiet process."""
    from stand import plots, report, rig  # noqa: F401  (matplotlib's import, once)
    from stand.rig import Stand, StandConfig

    kw: dict[str, Any] = {"plant": sc.plant, "core": sc.core, "autopilot": sc.autopilot, "wiring": sc.wiring,
                          "sea": sc.sea_state}
    if sc.autopilot == "pil":  # the MCU is a process of its own: nothing of it to warm here
        kw["autopilot"] = "node"
    try:
        s = Stand(StandConfig(**kw))
    except Exception:  # the leg itself will say what is wrong, in its own words
        return
    try:
        for _ in range(5):
            s.tick()
    finally:
        s.close()
        # a leg's stand is then the first of its process, as in `stand crossing --leg N` (its in-process
        # ports are named by the process and that number: the leg's folder stays that command's)
        rig._ids = itertools.count(1)


def _leg_child(conn: Any, fn: Callable[..., Any], args: tuple[Any, ...]) -> None:
    """A forked leg: run it, send back ("ok", metrics) or ("error", the exception or its text)."""
    try:
        res = fn(*args)
        conn.send(("ok", res))
    except BaseException as exc:  # the parent raises it (a leg's KeyboardInterrupt is in its metrics)
        try:
            conn.send(("error", exc))
        except Exception:  # not picklable: its text
            text = "".join(traceback.format_exception_only(type(exc), exc)).strip()
            conn.send(("error", RuntimeError(text)))
    finally:
        conn.close()


def run_forked(calls: list[tuple[Callable[..., Any], tuple[Any, ...]]]) -> list[Any]:
    """Each call in a process of its own forked from this one, all at once; their results in order (the first
    leg's exception raised once all have ended). Ctrl-C / SIGTERM here is passed on to the legs, which write
    their run folders up to there (`drive.run`) and return."""
    ctx = multiprocessing.get_context("fork")
    procs, conns = [], []
    for fn, args in calls:
        recv_end, send_end = ctx.Pipe(duplex=False)
        p = ctx.Process(target=_leg_child, args=(send_end, fn, args), daemon=False)
        p.start()
        send_end.close()
        procs.append(p)
        conns.append(recv_end)
    results: list[Any] = [None] * len(calls)
    waiting = set(range(len(calls)))
    while waiting:
        try:
            for k in sorted(waiting):
                c = conns[k]
                if c.poll(0.2):
                    try:
                        results[k] = c.recv()
                    except EOFError:  # the leg's process died without an answer
                        results[k] = ("error", RuntimeError(f"leg {k + 1}: its process ended without a "
                                                            f"result (exit {procs[k].exitcode})"))
                    waiting.discard(k)
                elif not procs[k].is_alive() and not c.poll(0):
                    results[k] = ("error", RuntimeError(f"leg {k + 1}: its process ended without a result "
                                                        f"(exit {procs[k].exitcode})"))
                    waiting.discard(k)
        except KeyboardInterrupt:
            for k in waiting:
                pid = procs[k].pid
                if pid is not None and procs[k].is_alive():
                    os.kill(pid, signal.SIGTERM)  # drive.install_sigterm: a KeyboardInterrupt there
    for p in procs:
        p.join()
    for c in conns:
        c.close()
    for status, value in results:
        if status != "ok":
            raise value
    return [value for _, value in results]


def run_parallel(sc: Scenario, out: Path, setup: drive.RunSetup,
                 workers: int | None = None) -> dict[str, Any]:
    """Run the legs side by side (forked processes, or tasks on a local cluster: `engine_choice`), then
    write the crossing's folder from them."""
    legs = leg_scenarios(sc)
    out.mkdir(parents=True, exist_ok=True)
    drive.clear_run_folder(out)
    wall0 = time.perf_counter()
    leg_setup = dataclasses.replace(setup, progress=False)
    engine = engine_choice()
    if engine == "fork":
        warm(sc)
        results = run_forked([(drive.run, (lg, out / f"leg{k}", leg_setup))
                              for k, lg in enumerate(legs, start=1)])
    else:
        from stand.campaign.engine import open_engine

        with ExitStack() as stack:
            client, _, _ = open_engine(None, workers or min(len(legs), 3), stack)
            futures = [client.submit(drive.run, lg, out / f"leg{k}", leg_setup,
                                     key=f"crossing-leg{k}-{id(out)}", pure=False)
                       for k, lg in enumerate(legs, start=1)]
            results = [f.result() for f in futures]
    wall = time.perf_counter() - wall0
    return merge(sc, out, [out / f"leg{k}" for k in range(1, len(legs) + 1)], results, wall, setup,
                 engine=engine)


def merge(sc: Scenario, out: Path, folders: list[Path], legs_metrics: list[dict[str, Any]], wall: float,
          setup: drive.RunSetup, engine: str = "dask") -> dict[str, Any]:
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
        legs_engine=engine,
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
