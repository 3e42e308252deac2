"""Speed of the crossing, today's path and the new one side by side in one run: wall time, CPU time and
real-time factor of `stand crossing` (each a child process; the two alternate, `--repeat` times).

    .venv/bin/python bench/bench_crossing.py                    # the quick crossing (--duration-scale 0.02)
    .venv/bin/python bench/bench_crossing.py --duration-scale 0.05 --repeat 3
    .venv/bin/python bench/bench_crossing.py --full             # the whole default voyage (~102.8 h), both
    .venv/bin/python bench/bench_crossing.py --with-python      # also the new code on the Python core
    .venv/bin/python bench/bench_crossing.py --with-c-node --with-parallel --baseline main --repeat 2
                                                                # the C node serial and legs side by side
    .venv/bin/python bench/bench_crossing.py --with-old-c-node --with-c-node --baseline main --repeat 2
                                                                # the C node, the baseline's beside this one
    .venv/bin/python bench/bench_crossing.py --baseline REV     # today's path = another revision
    .venv/bin/python bench/bench_crossing.py --single [--zenoh] # one crossing in this process, as before
    .venv/bin/python bench/bench_crossing.py --profile 3000     # where the time of one tick goes
    .venv/bin/python bench/bench_crossing.py --combine L1 L2 L3 --plots DIR  # legs run apart (--leg N)

Today's path: the tree of `--baseline` (default `side_by_side.BASELINE`, main when issue 17's work began:
the Python core in the stand, start-up and plots as they were), run by this virtualenv's Python. The new
path: this checkout, its defaults (the C core in-process when it builds). Both write the same run folder
(the same ticks, the same metrics) unless the behaviour changed since the baseline (a control-law change):
the bench says so when the two runs' tick counts or heading RMS differ.

Prints, per path, the whole command's wall and CPU (the child's rusage: start-up, loop, plots) and the loop's
own (metrics.json `wall_time_s`, `cpu_time_s`), the real-time factor, and new / today ratios; with a
shortened voyage also the whole voyage extrapolated by simulated time (the loop scales with it; the fixed
overhead does not).

`--combine` joins the run folders of `stand crossing --leg 1/2/3` (run in parallel on a loaded machine) into
one voyage: the legs table beside the paper (Markdown) and the plots of the whole crossing.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import math
import pstats
import sys
import tempfile
import time
from pathlib import Path

import side_by_side as sbs

from stand import drive
from stand import scenario as S


def profile(ticks: int) -> None:
    from stand.rig import Stand, StandConfig

    with tempfile.TemporaryDirectory() as d:
        s = Stand(StandConfig(plant="container", run_dir=d, speed=7.0, heading=1.5, lat=38.0, lon=5.0))
        s.panel.engage()
        for _ in range(10):
            s.tick()
        s.panel.set_heading(1.7)
        # CPU per tick without the profiler: the best of five chunks (the machine is shared: the least
        # disturbed chunk is the closest to the code's own cost)
        chunk = max(1, ticks // 5)
        plain = math.inf
        for _ in range(5):
            c0 = time.process_time()
            for _ in range(chunk):
                s.tick()
                s.snapshot()
            plain = min(plain, (time.process_time() - c0) / chunk)
        pr = cProfile.Profile()
        pr.enable()
        for _ in range(ticks):
            s.tick()
            s.snapshot()
        pr.disable()
        s.close()
    print(
        f"cpu per tick (no profiler): {plain * 1e3:.3f} ms -> {1 / plain:.0f} ticks/s, "
        f"x{0.1 / plain:.0f} real time at Ts = 0.1 s"
    )
    print(f"whole container crossing (~3.7 M ticks) at that rate: {3.7e6 * plain:.0f} s cpu")
    out = io.StringIO()
    st = pstats.Stats(pr, stream=out).sort_stats("tottime")
    st.print_stats(20)
    print(out.getvalue())
    # time by package (tottime): where does a tick go?
    by: dict[str, float] = {}
    for (fn, _, _), (_, _, tt, _, _) in st.stats.items():  # type: ignore[attr-defined]
        key = "other"
        for part in (
            "bus/n2k",
            "bus/transports",
            "bus/nmea0183",
            "firmware/hal",
            "firmware/core",
            "firmware/node",
            "plant_emulator",
            "stand/",
            "site-packages/can",
            "numpy",
        ):
            if part in fn:
                key = part
                break
        by[key] = by.get(key, 0.0) + tt
    total = sum(by.values())
    for k, v in sorted(by.items(), key=lambda kv: -kv[1]):
        print(f"  {k:20s} {100 * v / total:5.1f} %")


def combine(folders: list[Path], plots_dir: Path | None) -> None:
    import json

    from stand import plots
    from stand import route as R
    from stand.metrics import read_csv
    from stand.report import legs_table

    legs, cols_all, t_off = [], None, 0.0
    sim = wall = cpu = 0.0
    for f in folders:
        m = json.loads((f / "metrics.json").read_text())
        legs += m["legs"]
        sim += m["sim_time_s"]
        wall += m["wall_time_s"]
        cpu += m.get("cpu_time_s") or 0.0
        cols = read_csv(f / "timeseries.csv")
        cols["t"] = [t + t_off for t in cols["t"]]
        t_off = cols["t"][-1] if cols["t"] else t_off
        if cols_all is None:
            cols_all = cols
        else:
            for k in cols_all:
                cols_all[k] += cols[k]
    print("\n".join(legs_table({"legs": legs}, True)))
    print(
        f"\nsim {sim / 3600:.2f} h, loop wall {wall:.0f} s (sum over legs), cpu {cpu:.0f} s, "
        f"x{sim / wall:.0f} real time per process (wall), x{sim / max(cpu, 1e-9):.0f} (cpu)"
    )
    if plots_dir is not None and cols_all is not None:
        u_nom = json.loads((folders[0] / "metrics.json").read_text()).get("u_nom_m_s")
        lim = json.loads((folders[0] / "metrics.json").read_text()).get("rudder_limit_deg")
        made = plots.plot_all(
            cols_all, plots_dir, waypoints=list(R.CROSSING), rudder_limit_deg=lim, u_nom=u_nom
        )
        print("plots:", ", ".join(str(p) for p in made))


FULL_SIM_H = 102.8  # the default crossing's simulated time (README)
#: the legs' shares of the whole voyage by their route length (366, 384, 444 NM: `stand.route.CROSSING`)
LEG_SHARE = (0.307, 0.322, 0.372)
CORES = 2  # the machine the README's goal names


def side_by_side(args: argparse.Namespace) -> int:
    scale = 1.0 if args.full else args.duration_scale
    crossing = ["crossing", "--duration-scale", f"{scale:g}"] + (["--paper"] if args.paper else [])
    ways = [sbs.Way("today", sbs.checkout(args.baseline)), sbs.Way("new")]
    if args.with_python:
        ways.append(sbs.Way("new-python", None, ["--core", "python"]))
    if args.with_old_c_node:  # the baseline's C node (its in-process bus, plant node and taps)
        ways.append(sbs.Way("today-c-node", ways[0].tree, ["--autopilot", "c"]))
    if args.with_c_node:  # the C node as the autopilot (issue 17), in process on the same (default) wiring
        ways.append(sbs.Way("new-c-node", None, ["--autopilot", "c"]))
    if args.with_parallel:  # the legs side by side (--legs parallel), the C node as the autopilot
        ways.append(sbs.Way("new-c-par", None, ["--autopilot", "c", "--legs", "parallel"]))
    if args.with_old_parallel:  # the baseline's --legs parallel (its engine), its default autopilot
        ways.append(sbs.Way("today-par", ways[0].tree, ["--legs", "parallel"]))
    work = Path(tempfile.mkdtemp(prefix="bench-crossing-"))
    print(f"crossing ({'paper' if args.paper else 'container'}, scale {scale:g}), today = {args.baseline}, "
          f"{args.repeat} alternating run(s) each, load {sbs.load_average()}")
    got = sbs.alternate(ways, crossing, args.repeat, work)
    ref = got["today"][0].metrics
    print(f"  sim {ref['sim_time_s'] / 3600:.2f} h ({ref['ticks']} ticks)")
    rows = {}
    for w in ways:
        ss = got[w.label]
        r = rows[w.label] = {
            "wall": sbs.med([x.wall for x in ss]), "cpu": sbs.med([x.cpu for x in ss]),
            "loop_wall": sbs.med([x.loop_wall for x in ss]), "loop_cpu": sbs.med([x.loop_cpu for x in ss]),
        }
        m = ss[0].metrics
        same = m["ticks"] == ref["ticks"] and m.get("heading_rms_deg") == ref.get("heading_rms_deg")
        differ = "" if same else " | results differ from the baseline (its behaviour changed since)"
        rtf = m["sim_time_s"] / max(r["loop_wall"], 1e-9)
        print(f"  {w.label:10s} command {r['wall']:7.1f} s wall, {r['cpu']:7.1f} s CPU | loop "
              f"{r['loop_wall']:7.1f} s wall, {r['loop_cpu']:7.1f} s CPU, x{rtf:.0f} real time | core "
              f"{m.get('core_build') or m.get('core')}{differ}")
    t = rows["today"]
    for label, r in rows.items():
        if label == "today":
            continue
        print(f"  {label} / today: command wall {r['wall'] / t['wall']:.2f}, CPU {r['cpu'] / t['cpu']:.2f}; "
              f"loop wall {r['loop_wall'] / t['loop_wall']:.2f}, CPU {r['loop_cpu'] / t['loop_cpu']:.2f} "
              f"(speed-up x{t['wall'] / r['wall']:.2f} command, "
              f"x{t['loop_cpu'] / r['loop_cpu']:.2f} loop CPU)")
    if scale < 1.0:
        k = FULL_SIM_H * 3600.0 / ref["sim_time_s"]
        print(f"  the whole voyage ({FULL_SIM_H} h) extrapolated by simulated time (loop x{k:.0f}, plus the "
              "fixed overhead once):")
        for label, r in rows.items():
            fixed = r["wall"] - r["loop_wall"]
            m = got[label][0].metrics
            kk = FULL_SIM_H * 3600.0 / m["sim_time_s"]  # each way's own simulated time (legs apart: longer)
            cpu = r["loop_cpu"] * kk
            if m.get("legs_mode") == "parallel":
                # quiet machine, 2 cores: the legs' CPU over the cores, but never less than the longest
                # leg's own (its share of the voyage by distance, `LEG_SHARE`); the command's CPU beyond the
                # loop (start-up, plots, the merge) once
                quiet = max(cpu / CORES, cpu * max(LEG_SHARE)) + (r["cpu"] - r["loop_cpu"])
                note = f"legs side by side: ~{quiet:,.0f} s wall on a quiet {CORES}-core machine"
            else:
                quiet = cpu + (r["cpu"] - r["loop_cpu"])
                note = f"serial: ~{quiet:,.0f} s wall on a quiet machine (its CPU)"
            print(f"    {label:10s} ~{r['loop_wall'] * kk + fixed:,.0f} s wall here, ~{cpu:,.0f} s "
                  f"loop CPU (fixed overhead {fixed:.1f} s wall); {note}")
    print(f"  run folders under {work}")
    return 0


def single(args: argparse.Namespace) -> int:

    sc = S.load(S.resolve("crossing-paper" if args.paper else "crossing"))
    sc.duration_scale = 1.0 if args.full else args.duration_scale
    if args.zenoh:
        sc.can = "zenoh:tcp/127.0.0.1:7463"
        sc.nmea = "zenoh:tcp/127.0.0.1:7463"
    out = args.out or Path(tempfile.mkdtemp(prefix="bench-crossing-"))
    t0 = time.perf_counter()
    m = drive.run(sc, out, drive.RunSetup(progress=sys.stderr.isatty()))
    total = time.perf_counter() - t0
    transport = "zenoh, two processes" if args.zenoh else "embedded default (in-process bus, lockstep)"
    print(f"crossing ({'paper' if args.paper else 'container'}, scale {sc.duration_scale:g}, {transport}, "
          f"core {m.get('core_build')})")
    print(f"  sim time        {m['sim_time_s'] / 3600:.2f} h ({m['ticks']} ticks)")
    print(f"  loop wall time  {m['wall_time_s']:.1f} s (whole command {total:.1f} s incl. plots)")
    print(f"  loop cpu time   {m.get('cpu_time_s', float('nan')):.1f} s (this process)")
    print(
        f"  real-time factor x{m['sim_time_s'] / m['wall_time_s']:.0f} (wall), "
        f"x{m['sim_time_s'] / max(m.get('cpu_time_s') or 1e-9, 1e-9):.0f} (cpu)"
    )
    print(f"  run folder      {out}")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--paper", action="store_true")
    ap.add_argument("--duration-scale", type=float, default=0.02,
                    help="shorten the voyage to F of its legs (default 0.02: the quick crossing)")
    ap.add_argument("--full", action="store_true", help="the whole voyage (scale 1): ~23 min today")
    ap.add_argument("--repeat", type=int, default=1, help="alternating runs of each path (medians shown)")
    ap.add_argument("--baseline", default=sbs.BASELINE,
                    help=f"today's path: a revision (default {sbs.BASELINE})")
    ap.add_argument("--with-python", action="store_true", help="also the new code with --core python")
    ap.add_argument("--with-c-node", action="store_true",
                    help="also the new code with --autopilot c (the C node in process, the default wiring)")
    ap.add_argument("--with-old-c-node", action="store_true",
                    help="also the baseline with --autopilot c (its C node in process)")
    ap.add_argument("--with-parallel", action="store_true",
                    help="also the new code with --autopilot c --legs parallel (the legs side by side)")
    ap.add_argument("--with-old-parallel", action="store_true",
                    help="also the baseline with --legs parallel (its engine)")
    ap.add_argument("--single", action="store_true", help="one crossing of this checkout in this process")
    ap.add_argument(
        "--zenoh", action="store_true",
        help="with --single: CAN and NMEA 0183 over Zenoh, the autopilot in its own process"
    )
    ap.add_argument("--out", type=Path, help="with --single: the run folder")
    ap.add_argument("--profile", type=int, metavar="TICKS", help="profile TICKS ticks instead of a crossing")
    ap.add_argument("--combine", type=Path, nargs="+", metavar="RUN", help="join leg run folders")
    ap.add_argument("--plots", type=Path, help="with --combine: write the voyage's plots here")
    args = ap.parse_args()
    if not (0.0 < args.duration_scale <= 1.0) or args.repeat < 1:
        ap.error("--duration-scale in (0, 1], --repeat >= 1")
    if args.combine:
        combine(args.combine, args.plots)
        return 0
    if args.profile:
        profile(args.profile)
        return 0
    if args.single or args.zenoh:
        return single(args)
    return side_by_side(args)


if __name__ == "__main__":
    raise SystemExit(main())
