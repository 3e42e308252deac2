"""The figures and the closed-loop table of docs/firmware.md (``autopilot figures docs/img``).

Plant: the design-time Nomoto ship of ``sim.py`` with the paper's steering machine (+-35 deg, 2.5 deg/s);
tests/firmware/test_closed_loop.py runs the same cases on plant_emulator's paper plant and checks they agree.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .config import Design
from .sim import CoreController, Sea, run_course_change, step_metrics

CHANGES = (10.0, 30.0, 90.0)


def _maker(d: Design) -> Callable[[], object]:
    return lambda: CoreController(d)


def closed_loop_table(d2: Design, d1: Design, duration: float = 1200.0,
                      progress: Callable[[int, int, str], None] | None = None) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    total = len(d2.bank.points) * len(CHANGES)
    for i, p in enumerate(d2.bank.points):
        for ch in CHANGES:
            if progress is not None:
                progress(len(rows), total, f"point {i + 1}, {ch:g} deg")
            row: dict[str, Any] = {"point": i + 1, "speed_ratio": p.speed_ratio, "change_deg": ch}
            for tag, d in (("2dof", d2), ("1dof", d1)):
                r = run_course_change(_maker(d), p.K, p.T, p.speed, ch, d.ts, duration)
                m = step_metrics(r, ch)
                for k, v in m.items():
                    row[f"{tag}_{k}"] = v if np.isfinite(v) else None
            rows.append(row)
    if progress is not None:
        progress(total, total, "done")
    return rows


def closed_loop_markdown(rows: list[dict[str, Any]]) -> str:
    def f(v: Any, fmt: str) -> str:
        return "n/a" if v is None else format(v, fmt)

    lines = ["| point (U/U_nom) | change | overshoot 2-DOF / 1-DOF (deg) "
             "| settling +-1 deg 2-DOF / 1-DOF (s) | max rudder 2-DOF / 1-DOF (deg) "
             "| rudder travel 2-DOF / 1-DOF (deg) |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['point']} ({r['speed_ratio']:g}) | {r['change_deg']:g} deg "
            f"| {f(r['2dof_overshoot_deg'], '.2f')} / {f(r['1dof_overshoot_deg'], '.2f')} "
            f"| {f(r['2dof_settling_s'], '.0f')} / {f(r['1dof_settling_s'], '.0f')} "
            f"| {f(r['2dof_max_rudder_deg'], '.1f')} / {f(r['1dof_max_rudder_deg'], '.1f')} "
            f"| {f(r['2dof_rudder_travel_deg'], '.1f')} / {f(r['1dof_rudder_travel_deg'], '.1f')} |")
    return "\n".join(lines) + "\n"


def nominal_responses(beta: float, t_end: float = 600.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linear nominal step responses: the paper's T(s) = F(s) = (3 beta s + 1)/(1 + beta s)^3 and, with the
    prefilter (1 + beta s)/(1 + 3 beta s), 1/(1 + beta s)^2."""
    from scipy import signal

    t = np.linspace(0.0, t_end, 3001)
    den = np.polymul(np.polymul([beta, 1.0], [beta, 1.0]), [beta, 1.0])
    _, y1 = signal.step(signal.lti([3 * beta, 1.0], den), T=t)
    _, y2 = signal.step(signal.lti([1.0], np.polymul([beta, 1.0], [beta, 1.0])), T=t)
    return t, y1, y2


def make_figures(design: Design, outdir: str | Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from firmware.settings import DEFAULTS
    from firmware.twin import Twin

    from .config import build_design

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    d1 = build_design(design.bank, DEFAULTS.with_changes(two_dof=0), design.ts)

    # 1. nominal linear responses
    t, y1, y2 = nominal_responses(design.bank.beta)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(t, y1, label="paper 1-DOF: F(s) = (3bs+1)/(1+bs)^3")
    ax.plot(t, y2, label="2-DOF, prefilter (1+bs)/(1+3bs): 1/(1+bs)^2")
    ax.axhline(1.0, color="k", lw=0.5)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("heading / step")
    ax.set_title(f"Nominal linear step responses, beta = {design.bank.beta:g} s "
                 f"(overshoot {100 * (y1.max() - 1):.0f} % vs {100 * max(0.0, y2.max() - 1):.1f} %)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(out / "firmware_nominal_step.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    # 2. course changes on the closed loop (fixed-point core, gear limits), 2-DOF vs 1-DOF
    n = len(design.bank.points)
    fig, axes = plt.subplots(2, n, figsize=(3.6 * n, 6), sharex=True, squeeze=False)
    for i, p in enumerate(design.bank.points):
        for ch in CHANGES:
            r2 = run_course_change(lambda: CoreController(design), p.K, p.T, p.speed, ch, design.ts, 1200.0)
            r1 = run_course_change(lambda: CoreController(d1), p.K, p.T, p.speed, ch, design.ts, 1200.0)
            line = axes[0][i].plot(r2.t, r2.heading, lw=1.2)[0]
            axes[0][i].plot(r1.t, r1.heading, "--", lw=0.9, color=line.get_color())
            axes[1][i].plot(r2.t, r2.rudder, lw=1.0, color=line.get_color())
            axes[1][i].plot(r1.t, r1.rudder, "--", lw=0.8, color=line.get_color())
        axes[0][i].set_title(f"point {i + 1}: U = {p.speed_ratio:g} U_nom")
        axes[1][i].set_xlabel("t (s)")
        axes[0][i].grid(alpha=0.3)
        axes[1][i].grid(alpha=0.3)
    axes[0][0].set_ylabel("heading change (deg)")
    axes[1][0].set_ylabel("rudder (deg)")
    fig.suptitle("Course changes 10/30/90 deg: 2-DOF setpoint path (solid) vs the paper's 1-DOF (dashed)")
    fig.tight_layout()
    paths.append(out / "firmware_course_changes.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    # 3. float twin vs fixed point, heading keeping in a moderate sea
    pi = design.bank.default_point()
    p = design.bank.points[pi]
    sea = Sea.moderate(seed=100 + pi)
    fx = run_course_change(lambda: CoreController(design), p.K, p.T, p.speed, 30.0, design.ts, 1500.0, sea)
    fl = run_course_change(lambda: Twin(design), p.K, p.T, p.speed, 30.0, design.ts, 1500.0, sea)
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    axes[0].plot(fl.t, fl.heading, label="float twin")
    axes[0].plot(fx.t, fx.heading, "--", label="fixed-point core")
    axes[0].set_ylabel("heading change (deg)")
    axes[0].legend()
    axes[1].plot(fl.t, fl.rudder_order, label="float twin", lw=0.8)
    axes[1].plot(fx.t, fx.rudder_order, "--", label="fixed-point core", lw=0.8)
    axes[1].set_ylabel("rudder order (deg)")
    axes[2].plot(fx.t, fx.rudder_order - fl.rudder_order, lw=0.6, label="rudder order")
    axes[2].plot(fx.t, fx.heading - fl.heading, lw=0.8, label="heading")
    axes[2].set_ylabel("fixed - float (deg)")
    axes[2].set_xlabel("t (s)")
    axes[2].legend()
    for a in axes:
        a.grid(alpha=0.3)
    fig.suptitle(f"Fixed point vs float twin, point {pi + 1}: 30 deg change, then heading keeping, "
                 "moderate sea")
    fig.tight_layout()
    paths.append(out / "firmware_twin.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths
