"""report.md of a run folder: what was run, the legs beside the paper, course changes, rudder use, the
controller switches, the alarms, and the plots."""

from __future__ import annotations

import csv
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from stand.route import PAPER_LEGS, bearing_to_math


def _v(x: Any, fmt: str = "{:.2f}", none: str = "–") -> str:
    if x is None:
        return none
    if isinstance(x, float) and x != x:
        return none
    try:
        return fmt.format(x)
    except (ValueError, TypeError):
        return str(x)


def hm(hours: float | None) -> str:
    if hours is None:
        return "–"
    total = int(round(hours * 60))
    return f"{total // 60} h {total % 60:02d} min"


def legs_table(metrics: Mapping[str, Any], paper: bool = True) -> list[str]:
    legs = metrics.get("legs", [])
    rows = [
        "| | " + " | ".join(f"{lg['from']} → {lg['to']}" for lg in legs) + " |",
        "|---|" + "---|" * len(legs),
    ]

    def row(name: str, vals: Sequence[str]) -> None:
        rows.append(f"| {name} | " + " | ".join(vals) + " |")

    by_name = {(p["from"], p["to"]): p for p in PAPER_LEGS}
    paper_legs = [by_name.get((lg["from"], lg["to"])) for lg in legs]
    match = paper and bool(legs) and all(p is not None for p in paper_legs)
    paper_rows = [p for p in paper_legs if p is not None]
    row("distance sailed [km]", [_v(lg.get("distance_km"), "{:.1f}") for lg in legs])
    if match:
        row("paper: distance [km]", [_v(p["distance_km"], "{:.0f}") for p in paper_rows])
    row("mean speed over ground [m/s]", [_v(lg.get("mean_speed_m_s")) for lg in legs])
    if match:
        row(
            "paper: mean speed (distance / time) [m/s]",
            [_v(float(p["distance_km"]) * 1000 / (float(p["time_h"]) * 3600)) for p in paper_rows],
        )
    row("time", [hm(lg.get("time_h")) + ("" if lg.get("arrived", True) else " (not arrived)") for lg in legs])
    if match:
        row("paper: time", [hm(float(p["time_h"])) for p in paper_rows])
    if "port_bearing_deg" in (legs[0] if legs else {}):
        row(
            "port-to-port initial bearing [deg true]",
            [_v(lg.get("port_bearing_deg"), "{:.1f}") for lg in legs],
        )
        row(
            "same, as the paper's angle (ccw from East) [deg]",
            [
                _v(bearing_to_math(lg["port_bearing_deg"]), "{:.1f}")
                if lg.get("port_bearing_deg") is not None
                else "–"
                for lg in legs
            ],
        )
        if match:
            row("paper: angle (ccw from East) [deg]", [_v(p["angle_deg"], "{:.1f}") for p in paper_rows])
        row("first course steered [deg true]", [_v(lg.get("initial_bearing_deg"), "{:.1f}") for lg in legs])
    row("heading error RMS, straight legs [deg]", [_v(lg.get("heading_rms_deg"), "{:.2f}") for lg in legs])
    row("heading error max, straight legs [deg]", [_v(lg.get("heading_max_deg"), "{:.2f}") for lg in legs])
    if "max_overshoot_deg" in (legs[0] if legs else {}):
        row(
            "largest overshoot at a course change [deg]",
            [_v(lg.get("max_overshoot_deg"), "{:.2f}") for lg in legs],
        )
    if "max_overshoot_lf_deg" in (legs[0] if legs else {}):
        row(
            "largest overshoot of the low-frequency heading (wave yaw left out) [deg]",
            [_v(lg.get("max_overshoot_lf_deg"), "{:.2f}") for lg in legs],
        )
    row("rudder: mean absolute angle [deg]", [_v(lg.get("rudder_mean_abs_deg"), "{:.2f}") for lg in legs])
    row("rudder: total travel [deg]", [_v(lg.get("rudder_travel_deg"), "{:.0f}") for lg in legs])
    row("controllers used", [", ".join(str(c) for c in lg.get("controllers_used", [])) or "–" for lg in legs])
    return rows


TIMELINE_CSV = "timeline.csv"
TIMELINE_ROWS = 120
_COURSE = re.compile(r"^navigator: course to (?P<wp>.+), heading (?P<h>[-0-9.]+) deg$")
_AGAIN = re.compile(r"^navigator: heading (?P<h>[-0-9.]+) deg \(again\)$")


def summarise_timeline(events: Sequence[Mapping[str, Any]]) -> list[tuple[str, str]]:
    """The timeline for the report: (time, text) rows, where the navigator's re-aims at one waypoint
    (``course to X, heading H``, every degree the current sets it off, and the presets sent again) make one
    row: ``t0-t1 | navigator: course to X, heading H0 -> H1 deg (n orders)``. Every other event is a row."""
    rows: list[tuple[str, str]] = []
    group: dict[str, Any] | None = None  # the open run of re-aims: its row index, waypoint, headings, times

    def close() -> None:
        nonlocal group
        if group is not None and group["n"] > 1:
            g = group
            rows[g["row"]] = (
                f"{g['t0']:.1f}-{g['t1']:.1f}",
                f"navigator: course to {g['wp']}, heading {g['h0']} -> {g['h1']} deg ({g['n']} orders)",
            )
        group = None

    for e in events:
        t, text = float(e["t_s"]), str(e["event"])
        m = _COURSE.match(text)
        again = _AGAIN.match(text)
        if m and group is not None and m["wp"] == group["wp"]:
            group.update(t1=t, h1=m["h"], n=group["n"] + 1)
            continue
        if again and group is not None:
            group.update(t1=t, h1=again["h"], n=group["n"] + 1)
            continue
        if m:
            close()
            group = {"row": len(rows), "wp": m["wp"], "t0": t, "t1": t, "h0": m["h"], "h1": m["h"], "n": 1}
        elif text.startswith("navigator: arrived") or not text.startswith("navigator:"):
            close()
        rows.append((f"{t:.1f}", text))
    close()
    return rows


def write_timeline_csv(path: Path, events: Sequence[Mapping[str, Any]]) -> Path:
    """Every event of the run (the timeline as applied): t_s, event."""
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["t_s", "event"])
        for e in events:
            w.writerow([e["t_s"], e["event"]])
    return path


def write_report(
    folder: Path,
    metrics: Mapping[str, Any],
    *,
    title: str,
    setup: Mapping[str, Any],
    plots: Sequence[Path],
    notes: Sequence[str] = (),
    events: Sequence[Mapping[str, Any]] = (),
    paper: bool = True,
) -> Path:
    lines = [f"# {title}", ""]
    lines += ["## Set-up", "", "| | |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in setup.items()]
    lines += ["", "## Summary", ""]
    lines += [
        f"- simulated time {metrics.get('sim_time_s', 0) / 3600:.2f} h in "
        f"{metrics.get('wall_time_s', 0):.1f} s "
        f"of wall time (real-time factor {_v(metrics.get('real_time_factor'), '{:.0f}')}), "
        f"{metrics.get('ticks', 0)} control periods",
        f"- heading error on straight legs: RMS {_v(metrics.get('heading_rms_deg'))} deg, "
        f"max {_v(metrics.get('heading_max_deg'))} deg",
        f"- course changes: {len(metrics.get('course_changes', []))}, largest overshoot "
        f"{_v(metrics.get('max_overshoot_deg'))} deg"
        + (f" (of the heading's low-frequency part, the wave yaw left out: "
           f"{_v(metrics.get('max_overshoot_lf_deg'))} deg)" if "max_overshoot_lf_deg" in metrics else ""),
        f"- rudder: max angle {_v(metrics.get('max_rudder_deg'))} deg, max rate "
        f"{_v(metrics.get('max_rudder_rate_deg_s'))} deg/s, mean abs. angle "
        f"{_v(metrics.get('rudder_mean_abs_deg'))} deg, total travel "
        f"{_v(metrics.get('rudder_travel_deg'), '{:.0f}')} deg",
        f"- controllers used: {', '.join(str(c) for c in metrics.get('controllers_used', [])) or 'none'}; "
        f"switches: {metrics.get('switches', 0)}",
        f"- alarms raised: {sum(1 for a in metrics.get('alarms', []) if a.get('state') == 'raised')}",
    ]
    lines += notes and ["", *[f"- {n}" for n in notes]] or []
    lines += ["", "## Legs" + (" beside the paper" if paper else ""), ""]
    lines += legs_table(metrics, paper)
    lines += ["", "## Plots", ""]
    for p in plots:
        lines += [f"![{p.stem}](plots/{p.name})", ""]
    changes = metrics.get("course_changes", [])
    lines += ["## Course changes", ""]
    if changes:
        # the low-frequency heading's overshoot beside the raw one, in a sea with wave-frequency yaw
        lf = "overshoot_lf_deg" in changes[0]
        lines += [
            "| t [h] | from [deg] | to [deg] | change [deg] | overshoot [deg] | "
            + ("overshoot, low-frequency heading [deg] | " if lf else "")
            + "settled after [s] | within 1° after [s] | turned [deg] |",
            "|---|---|---|---|---|---|---|---|" + ("---|" if lf else ""),
        ]
        for c in changes:
            turned = _v(c.get("turned_deg"), "{:+.1f}")
            if c.get("as_ordered") is False:
                turned += " (not the ordered way)"
            lines.append(
                f"| {c['t_s'] / 3600:.3f} | {c['from_deg']:.1f} | {c['to_deg']:.1f} | "
                f"{c['change_deg']:+.1f} | {c['overshoot_deg']:.2f} | "
                + (f"{_v(c.get('overshoot_lf_deg'), '{:.2f}')} | " if lf else "")
                + f"{_v(c.get('settle_s'), '{:.0f}')} | {_v(c.get('within_1deg_s'), '{:.0f}')} | {turned} |"
            )
    else:
        lines.append("none")
    lines += ["", "## Alarms", ""]
    alarms = metrics.get("alarms", [])
    if alarms:
        lines += ["| t [s] | alarm | |", "|---|---|---|"]
        lines += [f"| {a['t_s']:.1f} | {a['alarm']} | {a.get('state', '')} |" for a in alarms[:200]]
        if len(alarms) > 200:
            lines.append(f"| … | {len(alarms) - 200} more | |")
    else:
        lines.append("none")
    if events:
        summary = summarise_timeline(events)
        lines += [
            "",
            "## Timeline (applied)",
            "",
            (
                f"{len(events)} events in {len(summary)} rows: the navigator's re-aims at one waypoint "
                f"make one row each; every event is in [{TIMELINE_CSV}]({TIMELINE_CSV})."
                if len(summary) < len(events)
                else f"{len(events)} events (also in [{TIMELINE_CSV}]({TIMELINE_CSV}))."
            ),
            "",
            "| t [s] | event |",
            "|---|---|",
        ]
        lines += [f"| {t} | {text} |" for t, text in summary[:TIMELINE_ROWS]]
        if len(summary) > TIMELINE_ROWS:
            lines.append(f"| … | {len(summary) - TIMELINE_ROWS} more (see {TIMELINE_CSV}) |")
        write_timeline_csv(folder / TIMELINE_CSV, events)
    path = folder / "report.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
