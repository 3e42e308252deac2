"""Speed of the crossing: wall time, CPU time and real-time factor of `stand crossing`.

    .venv/bin/python bench/bench_crossing.py                       # the whole voyage, embedded default
    .venv/bin/python bench/bench_crossing.py --zenoh               # the same over Zenoh, two processes
    .venv/bin/python bench/bench_crossing.py --duration-scale 0.05 # a shortened voyage (same RTF, less time)
    .venv/bin/python bench/bench_crossing.py --profile 3000        # where the time of one tick goes
    .venv/bin/python bench/bench_crossing.py --combine L1 L2 L3 --plots DIR  # legs run apart (--leg N)

`--combine` joins the run folders of `stand crossing --leg 1/2/3` (run in parallel on a loaded machine) into
one voyage: the legs table beside the paper (Markdown) and the plots of the whole crossing.

Prints one line per figure. The whole voyage is the goal's measure (<= 120 s on the 2-core machine); the
real-time factor (simulated seconds per wall second) is the same for a shortened voyage, so `--duration-scale`
gives it in less time. CPU time is this process only (with --zenoh the autopilot is another process: its
CPU is read from /proc when it exits... not available, so the wall time is the figure there).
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--paper", action="store_true")
    ap.add_argument(
        "--zenoh", action="store_true", help="CAN and NMEA 0183 over Zenoh, autopilot in its own process"
    )
    ap.add_argument("--duration-scale", type=float, default=1.0)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--profile", type=int, metavar="TICKS", help="profile TICKS ticks instead of a crossing")
    ap.add_argument("--combine", type=Path, nargs="+", metavar="RUN", help="join leg run folders")
    ap.add_argument("--plots", type=Path, help="with --combine: write the voyage's plots here")
    args = ap.parse_args()
    if args.combine:
        combine(args.combine, args.plots)
        return 0
    if args.profile:
        profile(args.profile)
        return 0
    sc = S.load(S.resolve("crossing-paper" if args.paper else "crossing"))
    sc.duration_scale = args.duration_scale
    if args.zenoh:
        sc.can = "zenoh:tcp/127.0.0.1:7463"
        sc.nmea = "zenoh:tcp/127.0.0.1:7463"
    out = args.out or Path(tempfile.mkdtemp(prefix="bench-crossing-"))
    t0 = time.perf_counter()
    m = drive.run(sc, out, drive.RunSetup(progress=sys.stderr.isatty()))
    total = time.perf_counter() - t0
    transport = "zenoh, two processes" if args.zenoh else "embedded default (in-process bus, lockstep)"
    print(f"crossing ({'paper' if args.paper else 'container'}, scale {args.duration_scale:g}, {transport})")
    print(f"  sim time        {m['sim_time_s'] / 3600:.2f} h ({m['ticks']} ticks)")
    print(f"  loop wall time  {m['wall_time_s']:.1f} s (whole command {total:.1f} s incl. plots)")
    print(f"  loop cpu time   {m.get('cpu_time_s', float('nan')):.1f} s (this process)")
    print(
        f"  real-time factor x{m['sim_time_s'] / m['wall_time_s']:.0f} (wall), "
        f"x{m['sim_time_s'] / max(m.get('cpu_time_s') or 1e-9, 1e-9):.0f} (cpu)"
    )
    print(f"  run folder      {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
