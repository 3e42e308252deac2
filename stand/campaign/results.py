"""A campaign's results: `results.csv` (a row per run: its parameters and metrics), `summary.json`, the box
plots a reviewer wants (overshoot, heading RMS and rudder travel per sea state and per law or per each
dimension of the campaign) and `report.md`."""

from __future__ import annotations

import csv
import json
import math
import statistics
from pathlib import Path
from typing import Any

from stand.campaign.spec import Campaign
from stand.campaign.task import METRICS

BOX_METRICS = (
    ("max_overshoot_deg", "largest overshoot [deg]"),
    ("heading_rms_deg", "heading RMS [deg]"),
    ("rudder_travel_deg_h", "rudder travel [deg/h]"),
)
GROUPS = ("sea_state", "law")  # always plotted when they vary; plus every dimension of the campaign
FIRST = ("index", "id", "scenario", "status", "error")
LAST = ("wall_time_s", "cpu_time_s", "task_s", "worker", "metrics_sha")


def columns(camp: Campaign, rows: list[dict[str, Any]]) -> list[str]:
    cols = list(FIRST)
    for k in [*camp.dimensions, "seed", "sea_state", "law", "bank", "switching", "current_m_s", "duration_s"]:
        if k not in cols:
            cols.append(k)
    for k in METRICS:
        if k not in cols:
            cols.append(k)
    cols += [k for k in LAST if k not in cols]
    extra = sorted({k for r in rows for k in r} - set(cols))
    return cols + extra


def ordered(camp: Campaign, rows: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """The campaign's rows in its order (not the order they came back in; `index` its place in the file as
    it is now, should a re-run list the runs in another order)."""
    return [{**rows[r.id], "index": r.index} for r in camp.runs if r.id in rows]


def write_csv(path: Path, camp: Campaign, rows: list[dict[str, Any]]) -> None:
    cols = columns(camp, rows)
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _num(v: Any) -> float | None:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def group_dims(camp: Campaign, rows: list[dict[str, Any]]) -> list[str]:
    """The dimensions whose values vary over the campaign's runs (the plots' groupings)."""
    dims = []
    for k in [*GROUPS, *camp.dimensions, "scenario"]:
        if k in dims or k == "seed":
            continue
        if len({str(r.get(k)) for r in rows}) > 1:
            dims.append(k)
    return dims


def _sort_key(v: str) -> tuple[int, float, str]:
    x = _num(v)
    return (0, x, "") if x is not None else (1, 0.0, v)


def groups(rows: list[dict[str, Any]], dim: str, metric: str) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for r in rows:
        if r.get("status") != "ok":
            continue
        x = _num(r.get(metric))
        if x is not None:
            out.setdefault(str(r.get(dim)), []).append(x)
    return dict(sorted(out.items(), key=lambda kv: _sort_key(kv[0])))


def summary(camp: Campaign, rows: list[dict[str, Any]], outcome: dict[str, Any]) -> dict[str, Any]:
    ok = [r for r in rows if r.get("status") == "ok"]
    by: dict[str, Any] = {}
    for dim in group_dims(camp, rows):
        by[dim] = {}
        for metric, _ in BOX_METRICS:
            g = groups(rows, dim, metric)
            by[dim][metric] = {
                k: {"n": len(v), "median": round(statistics.median(v), 4),
                    "mean": round(statistics.fmean(v), 4), "max": round(max(v), 4)}
                for k, v in g.items()
            }
    return {
        "campaign": camp.name,
        "source": camp.source,
        "runs": len(camp.runs),
        "done": len(rows),
        "ok": len(ok),
        **outcome,
        "failed_runs": [{"id": r["id"], "error": r.get("error", "")}
                        for r in rows if r.get("status") != "ok"],
        "by": by,
    }


def plot(out: Path, camp: Campaign, rows: list[dict[str, Any]]) -> list[Path]:
    """One figure per grouping: a box plot of each metric of BOX_METRICS per value."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = out / "plots"
    folder.mkdir(parents=True, exist_ok=True)
    made = []
    for dim in group_dims(camp, rows):
        fig, axes = plt.subplots(1, len(BOX_METRICS), figsize=(4.2 * len(BOX_METRICS), 3.8), squeeze=False)
        empty = True
        for ax, (metric, label) in zip(axes[0], BOX_METRICS, strict=True):
            g = groups(rows, dim, metric)
            if g:
                empty = False
                ax.boxplot(list(g.values()), tick_labels=list(g.keys()))
                ax.tick_params(axis="x", labelrotation=30 if max(len(k) for k in g) > 4 else 0)
            ax.set_title(label, fontsize=10)
            ax.set_xlabel(dim.replace("_", " "))
            ax.grid(True, axis="y", alpha=0.3)
        n_ok = sum(1 for r in rows if r.get("status") == "ok")
        fig.suptitle(f"{camp.name}: per {dim.replace('_', ' ')} ({n_ok} runs)")
        fig.tight_layout()
        p = folder / f"by-{dim}.png"
        if not empty:
            fig.savefig(p, dpi=90)
            made.append(p)
        plt.close(fig)
    return made


def write_report(out: Path, camp: Campaign, rows: list[dict[str, Any]], summ: dict[str, Any],
                 plots: list[Path]) -> Path:
    lines = [f"# Campaign: {camp.name}", ""]
    if camp.description:
        lines += [camp.description, ""]
    lines += [
        "| | |", "|---|---|",
        f"| campaign file | `{camp.source}` |",
        f"| runs | {summ['runs']} ({summ['ok']} ok, {len(summ['failed_runs'])} failed, "
        f"{summ.get('skipped', 0)} already done before this invocation) |",
        f"| dimensions | {', '.join(camp.dimensions) or 'none'} |",
        f"| engine | {summ.get('scheduler') or '-'}, {summ.get('workers', 0)} worker(s) |",
        f"| wall time (this invocation) | {summ.get('wall_time_s', 0):.1f} s (engine start "
        f"{summ.get('engine_start_s', 0):.1f} s) |",
        f"| retried | {summ.get('retried', 0)} run(s) started again after a worker was lost |",
        "", "Results: `results.csv` (a row per run), `summary.json`; run folders under `runs/<id>/`.", "",
    ]
    for dim, metrics in summ["by"].items():
        lines += [f"## Per {dim.replace('_', ' ')}", ""]
        keys = list(next(iter(metrics.values())).keys()) if metrics else []
        head = "| metric (median / max) | " + " | ".join(keys) + " |"
        lines += [head, "|---|" + "---|" * len(keys)]
        for metric, label in BOX_METRICS:
            g = metrics.get(metric, {})
            cells = [f"{g[k]['median']:g} / {g[k]['max']:g}" if k in g else "-" for k in keys]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        p = out / "plots" / f"by-{dim}.png"
        if p in plots:
            lines += ["", f"![per {dim}](plots/{p.name})"]
        lines.append("")
    if summ["failed_runs"]:
        lines += ["## Failed runs", "", "| run | error |", "|---|---|"]
        lines += [f"| {f['id']} | {f['error']} |" for f in summ["failed_runs"]]
        lines.append("")
    path = out / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def write_all(out: Path, camp: Campaign, rows_by_id: dict[str, dict[str, Any]], outcome: dict[str, Any],
              with_plots: bool = True) -> dict[str, Any]:
    rows = ordered(camp, rows_by_id)
    write_csv(out / "results.csv", camp, rows)
    summ = summary(camp, rows, outcome)
    (out / "summary.json").write_text(json.dumps(summ, indent=2, default=str) + "\n", encoding="utf-8")
    plots = plot(out, camp, rows) if with_plots else []
    write_report(out, camp, rows, summ, plots)
    return summ
