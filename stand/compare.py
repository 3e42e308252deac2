"""`stand compare RUN_A RUN_B`: two run folders side by side (metrics table and overlaid plots).

Writes `compare.md` and `compare_*.png` into `--out` (default: RUN_B/compare-<name of A>) and prints the
Markdown table (or, with --json, one JSON object with both metrics and their differences).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from bus.cli_common import UsageError, print_json, writable_dir
from bus.logfiles import log_path, open_log
from bus.n2k import ids
from bus.n2k.pgns import PGNS, S16_NA
from stand.metrics import read_csv

ROWS = (
    ("sim_time_s", "simulated time [h]", 1 / 3600, "{:.2f}"),
    ("wall_time_s", "wall time [s]", 1, "{:.1f}"),
    ("real_time_factor", "real-time factor", 1, "{:.0f}"),
    ("heading_rms_deg", "heading error RMS, straight legs [deg]", 1, "{:.3f}"),
    ("heading_max_deg", "heading error max, straight legs [deg]", 1, "{:.2f}"),
    ("max_overshoot_deg", "largest overshoot at a course change [deg]", 1, "{:.2f}"),
    ("max_overshoot_lf_deg", "largest overshoot of the low-frequency heading (wave yaw left out) [deg]", 1,
     "{:.2f}"),
    ("mean_overshoot_deg", "mean overshoot at a course change [deg]", 1, "{:.2f}"),
    ("max_rudder_deg", "max rudder angle [deg]", 1, "{:.2f}"),
    ("max_rudder_rate_deg_s", "max rudder rate [deg/s]", 1, "{:.2f}"),
    ("max_rudder_order_rate_deg_s", "max rudder order rate, tick to tick [deg/s]", 1, "{:.2f}"),
    ("rudder_mean_abs_deg", "mean absolute rudder angle [deg]", 1, "{:.3f}"),
    ("rudder_travel_deg", "total rudder travel [deg]", 1, "{:.0f}"),
    ("rudder_travel_deg_h", "rudder travel per hour [deg/h]", 1, "{:.0f}"),
    ("within_1deg_max_s", "slowest course change to within 1 deg for good [s]", 1, "{:.0f}"),
    ("changes_never_within_1deg", "course changes never within 1 deg", 1, "{:.0f}"),
    ("changes_not_as_ordered", "course changes not in the ordered direction", 1, "{:.0f}"),
    ("switches", "controller switches", 1, "{:.0f}"),
    ("n_alarms", "alarms raised", 1, "{:.0f}"),
    ("off_heading_alarms", "off-heading alarms raised", 1, "{:.0f}"),
)

# rows shown only when a run has the figure (a sea with wave-frequency yaw: stand.metrics.LF_COLUMN)
OPTIONAL_ROWS = frozenset({"max_overshoot_lf_deg"})

SETUP_NAMES = {"switching_rule": "switching", "autopilot_rudder_limit_deg": "autopilot rudder limit [deg]"}

# time-series differences, B - A, on the samples both runs recorded at the same time
TRACE_DIFFS = (
    ("heading_deg", "heading", True),
    ("error_deg", "heading error", False),
    ("rudder_order_deg", "rudder order", False),
    ("rudder_angle_deg", "rudder angle", False),
)


def add_parser(subparsers) -> None:  # type: ignore[no-untyped-def]
    p = subparsers.add_parser(
        "compare",
        help="two run folders side by side (metrics and plots)",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument("run_a", type=Path, help="run folder A (with metrics.json and timeseries.csv)")
    p.add_argument("run_b", type=Path, help="run folder B")
    p.add_argument("--label-a", help="name of A in the table and plots (default: its folder name)")
    p.add_argument("--label-b", help="name of B")
    p.add_argument("--out", type=Path, help="where compare.md and the PNGs go (default RUN_B/compare-<A>)")
    p.add_argument(
        "--orders",
        action="store_true",
        help="also compare every rudder order on the bus (127245 from the autopilot in both candump.log "
        "or candump.log.gz files: max and RMS of B - A per control period)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.set_defaults(func=run)


def load_run(folder: Path) -> dict[str, Any]:
    mp = folder / "metrics.json"
    if not folder.is_dir():
        raise UsageError(f"{folder}: not a run folder")
    if not mp.exists():
        raise UsageError(f"{folder}: no metrics.json (not a finished run folder)")
    try:
        m = json.loads(mp.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise UsageError(f"{mp}: cannot read ({exc})") from None
    if not isinstance(m, dict):
        raise UsageError(f"{mp}: not a metrics object")
    changes = [c.get("overshoot_deg", 0.0) for c in m.get("course_changes", [])]
    m.setdefault("mean_overshoot_deg", sum(changes) / len(changes) if changes else None)
    m.setdefault("max_overshoot_deg", max(changes) if changes else None)
    m["n_alarms"] = sum(1 for a in m.get("alarms", []) if a.get("state", "raised") == "raised")
    # run folders made before these figures existed (stand.metrics.compute writes them now)
    raised = [a for a in m.get("alarms", []) if a.get("state", "raised") == "raised"]
    m.setdefault("off_heading_alarms", sum(1 for a in raised if a.get("alarm") == "off_heading"))
    sim = m.get("sim_time_s") or 0.0
    if "rudder_travel_deg_h" not in m and isinstance(m.get("rudder_travel_deg"), int | float) and sim > 0:
        m["rudder_travel_deg_h"] = m["rudder_travel_deg"] * 3600.0 / sim
    return m


def _fmt(v: Any, fmt: str, scale: float) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    try:
        return fmt.format(float(v) * scale)
    except (TypeError, ValueError):
        return str(v)


def table(a: dict[str, Any], b: dict[str, Any], la: str, lb: str) -> list[str]:
    rows = [f"| | {la} | {lb} | B − A |", "|---|---|---|---|"]
    for key, name, scale, fmt in ROWS:
        va, vb = a.get(key), b.get(key)
        if key in OPTIONAL_ROWS and va is None and vb is None:
            continue
        d = "–"
        if isinstance(va, int | float) and isinstance(vb, int | float):
            d = fmt.format((vb - va) * scale)
            if not d.startswith("-"):
                d = "+" + d
        rows.append(f"| {name} | {_fmt(va, fmt, scale)} | {_fmt(vb, fmt, scale)} | {d} |")
    rows.append(
        f"| controllers used | {', '.join(map(str, a.get('controllers_used', [])))} | "
        f"{', '.join(map(str, b.get('controllers_used', [])))} | |"
    )
    for key in ("plant", "bank", "beta", "switching_rule", "law", "weather", "core",
                "autopilot_rudder_limit_deg", "sea_state"):
        if a.get(key) is not None or b.get(key) is not None:
            name = SETUP_NAMES.get(key, key)
            rows.append(f"| {name} | {_setup(key, a.get(key, '–'))} | {_setup(key, b.get(key, '–'))} | |")
    la_legs, lb_legs = a.get("legs", []), b.get("legs", [])
    if la_legs and len(la_legs) == len(lb_legs) and len(la_legs) > 1:
        for i, (x, y) in enumerate(zip(la_legs, lb_legs, strict=True)):
            for key, name in (("heading_rms_deg", "heading RMS"), ("time_h", "time [h]")):
                rows.append(
                    f"| leg {i + 1} {x.get('from')} → {x.get('to')}: {name} | "
                    f"{_fmt(x.get(key), '{:.3f}', 1)} |"
                    f" {_fmt(y.get(key), '{:.3f}', 1)} | |"
                )
    return rows


def _setup(key: str, v: Any) -> Any:
    """A shipped bank by its name (stand/banks/NAME.toml), not its path."""
    if key == "bank" and isinstance(v, str) and v.endswith(".toml"):
        from stand.scenario import banks_dir

        if Path(v).parent == banks_dir():
            return Path(v).stem
    return v


def trace_diffs(ta: dict[str, list[Any]], tb: dict[str, list[Any]]) -> dict[str, Any]:
    """Max and RMS of B - A per signal (heading wrapped to ±180°), over the rows recorded at the same
    simulated time in both runs (the time series' rows, `[record] every_s`)."""
    tb_index = {round(t, 3): i for i, t in enumerate(tb["t"]) if t == t}
    pairs = [(i, tb_index[round(t, 3)]) for i, t in enumerate(ta["t"]) if t == t and round(t, 3) in tb_index]
    out: dict[str, Any] = {"samples": len(pairs)}
    for col, _, wrap in TRACE_DIFFS:
        d: list[float] = []
        at: list[float] = []
        for i, j in pairs:
            x, y = ta[col][i], tb[col][j]
            if x == x and y == y:
                v = y - x
                d.append((v + 180.0) % 360.0 - 180.0 if wrap else v)
                at.append(ta["t"][i])
        if d:
            k = max(range(len(d)), key=lambda n: round(abs(d[n]), 9))  # the first of equal maxima
            out[col] = {
                "max_abs": round(abs(d[k]), 6),
                "rms": round(math.sqrt(sum(v * v for v in d) / len(d)), 6),
                "t_max_s": at[k],
            }
        else:
            out[col] = None
    ca, cb = ta.get("controller", []), tb.get("controller", [])
    out["controller_differs"] = sum(
        1 for i, j in pairs if ca[i] == ca[i] and cb[j] == cb[j] and ca[i] != cb[j]
    )
    return out


def trace_table(d: dict[str, Any]) -> list[str]:
    rows = [
        f"| B − A, {d['samples']} common samples | max abs | RMS | at [h] |",
        "|---|---|---|---|",
    ]
    for col, name, _ in TRACE_DIFFS:
        v = d.get(col)
        if v:
            rows.append(
                f"| {name} [deg] | {v['max_abs']:.4f} | {v['rms']:.4f} | "
                f"{(v['t_max_s'] or 0.0) / 3600:.3f} |"
            )
    rows.append(f"| samples with another active controller | {d['controller_differs']} | | |")
    return rows


_ORDER = PGNS[127245].field("angleOrder")  # int16, 0.0001 rad
_ORDER_AT = _ORDER.offset // 8  # its first byte (2)


def bus_orders(candump: Path) -> dict[float, float]:
    """Rudder orders (deg) by simulated time (s) from a run's candump.log: PGN 127245 frames whose angle
    order is set (the autopilot's; the gear's rudder feedback leaves it n/a).
    The last one of a tick counts."""
    from plant_emulator.node import EPOCH0  # the candump's timestamps: EPOCH0 + simulated time

    out: dict[float, float] = {}
    with open_log(candump) as fh:  # candump.log or candump.log.gz
        for line in fh:
            # (1780272000.100000) vcan0 09F10D14#00F80000FF7FFFFF
            hash_at = line.find("#")
            if hash_at < 9 or line[hash_at - 6 : hash_at - 2] != "F10D":
                continue
            aid = int(line[hash_at - 8 : hash_at], 16)
            if ids.pgn_of(aid) != 127245:
                continue
            data = bytes.fromhex(line[hash_at + 1 :].strip())
            if len(data) < _ORDER_AT + 2:
                continue
            raw = int.from_bytes(data[_ORDER_AT : _ORDER_AT + 2], "little", signed=True)
            if raw == S16_NA:
                continue
            t = float(line[1 : line.index(")")])
            out[round(t - EPOCH0, 3)] = math.degrees(raw * _ORDER.resolution)
    return out


def order_diffs(run_a: Path, run_b: Path) -> dict[str, Any]:
    oa, ob = bus_orders(run_a / "candump.log"), bus_orders(run_b / "candump.log")
    common = sorted(set(oa) & set(ob))
    d = [ob[t] - oa[t] for t in common]
    if not d:
        return {"orders": 0}
    k = max(range(len(d)), key=lambda n: round(abs(d[n]), 9))  # the first of equal maxima
    return {
        "orders": len(d),
        "max_abs_deg": round(abs(d[k]), 6),
        "rms_deg": round(math.sqrt(sum(v * v for v in d) / len(d)), 6),
        "t_max_s": common[k],
        "differing": sum(1 for v in d if v != 0.0),
        "only_a": len(oa) - len(common),
        "only_b": len(ob) - len(common),
    }


def plots(ta: dict[str, list[Any]], tb: dict[str, list[Any]], la: str, lb: str, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    def x(t: list[float]) -> np.ndarray:
        return np.asarray(t, dtype=float) / 3600.0

    made = []
    spec = (
        ("error", "error_deg", "heading error [deg]"),
        ("rudder", "rudder_angle_deg", "rudder angle [deg]"),
        ("controller", "controller", "active controller"),
        ("speed", "stw_m_s", "speed through water [m/s]"),
    )
    for name, col, ylabel in spec:
        fig, ax = plt.subplots(figsize=(9, 3.2), dpi=110)
        for cols, label, style in ((ta, la, "-"), (tb, lb, "--")):
            y = np.asarray(cols[col], dtype=float)
            if col == "controller":
                y[y < 1] = np.nan
                ax.step(x(cols["t"]), y, where="post", ls=style, lw=1.0, label=label)
            else:
                ax.plot(x(cols["t"]), y, ls=style, lw=0.8, label=label)
        ax.set_xlabel("time [h]")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f"{ylabel}: {la} vs {lb}", fontsize=10)
        fig.tight_layout()
        p = out / f"compare_{name}.png"
        fig.savefig(p)
        plt.close(fig)
        made.append(p)
    if not all(v != v for v in ta["lat"]):
        fig, ax = plt.subplots(figsize=(6, 6), dpi=110)
        lats = []
        for cols, label, style in ((ta, la, "-"), (tb, lb, "--")):
            ax.plot(cols["lon"], cols["lat"], ls=style, lw=1.0, label=label)
            lats += [v for v in cols["lat"] if v == v]
        # equal scales: a km east as long as a km north (a degree of longitude is cos(lat) of one of latitude)
        ax.set_aspect(1.0 / math.cos(math.radians((min(lats) + max(lats)) / 2.0)), adjustable="datalim")
        ax.set_xlabel("longitude [deg E]")
        ax.set_ylabel("latitude [deg N]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f"track: {la} vs {lb}", fontsize=10)
        fig.tight_layout()
        p = out / "compare_track.png"
        fig.savefig(p)
        plt.close(fig)
        made.append(p)
    return made


def compare(
    run_a: Path,
    run_b: Path,
    out: Path | None = None,
    label_a: str | None = None,
    label_b: str | None = None,
    orders: bool = False,
) -> dict[str, Any]:
    a, b = load_run(run_a), load_run(run_b)
    la = label_a or run_a.resolve().name
    lb = label_b or run_b.resolve().name
    out = out or (run_b / f"compare-{run_a.resolve().name}")
    out.mkdir(parents=True, exist_ok=True)
    rows = table(a, b, la, lb)
    pngs: list[Path] = []
    traces: dict[str, Any] | None = None
    if (run_a / "timeseries.csv").exists() and (run_b / "timeseries.csv").exists():
        ta, tb = read_csv(run_a / "timeseries.csv"), read_csv(run_b / "timeseries.csv")
        traces = trace_diffs(ta, tb)
        pngs = plots(ta, tb, la, lb, out)
    extra = ["", *trace_table(traces)] if traces and traces["samples"] else []
    od: dict[str, Any] | None = None
    if orders:
        for f in (run_a, run_b):
            if not log_path(f / "candump.log").exists():
                raise UsageError(f"{f}: no candump.log (--orders compares the rudder orders on the bus)")
        od = order_diffs(run_a, run_b)
        if od["orders"]:
            extra += [
                "",
                f"| rudder orders on the bus (127245), B − A | {od['orders']} control periods |",
                "|---|---|",
                f"| max abs [deg] | {od['max_abs_deg']:.4f} (at {od['t_max_s'] / 3600:.3f} h) |",
                f"| RMS [deg] | {od['rms_deg']:.5f} |",
                f"| periods with a different order | {od['differing']} |",
            ]
    md = [f"# {la} vs {lb}", "", *rows, *extra, ""] + [f"![{p.stem}]({p.name})\n" for p in pngs]
    (out / "compare.md").write_text("\n".join(md), encoding="utf-8")
    diff = {
        key: (b[key] - a[key])
        for key, *_ in ROWS
        if isinstance(a.get(key), int | float) and isinstance(b.get(key), int | float)
    }
    return {
        "a": {"label": la, "folder": str(run_a), "metrics": a},
        "b": {"label": lb, "folder": str(run_b), "metrics": b},
        "diff": diff,
        "traces": traces,
        "orders": od,
        "table": rows + extra,
        "out": str(out),
        "plots": [str(p) for p in pngs],
    }


def run(args: argparse.Namespace) -> int:
    if args.out is not None:
        writable_dir(args.out, "--out")
    res = compare(args.run_a, args.run_b, args.out, args.label_a, args.label_b, orders=args.orders)
    if args.json:
        print_json(res)
    else:
        print("\n".join(res["table"]))
        print(f"\nwritten: {Path(res['out']) / 'compare.md'}")
    return 0
