"""Design reports: gains per point (Table 1 layout), discretisation check, quantisation errors, formats.

Used by ``autopilot gains`` and ``autopilot design`` and by docs/firmware.md.
"""

from __future__ import annotations

import math
from typing import Any

from .banks import PAPER_TABLE1
from .config import Design
from .discretise import check_against_continuous
from .quantise import FORMATS, quant_error

COEFFS = (
    ("kp", "kp", "Kp"),
    ("ki", "ki", "Ki*Ts/2"),
    ("kd", "kd", "Kd"),
    ("da", "a", "a = (2g-Ts)/(2g+Ts)"),
    ("db", "b", "b = 2/(2g+Ts)"),
    ("pf", "alpha", "alpha = 1-exp(-Ts/3beta)"),
    ("pz", "pz", "prefilter zero c"),
    ("cap", "cap", "turn cap per rudder unit"),
)


def gains_dict(design: Design) -> dict[str, Any]:
    """The ``autopilot gains --json`` object. Floats in the paper's sign for the paper bank (K < 0), else
    starboard-positive; the fixed-point integers are always the core's (starboard-positive)."""
    flip = -1.0 if design.bank.paper_sign else 1.0
    cfg = design.config
    pts = []
    for i, (p, g) in enumerate(zip(design.bank.points, design.gains, strict=True)):
        fixed: dict[str, int] = {}
        for name, _, _ in COEFFS:
            fixed[name + "_m"] = int(getattr(cfg, name + "_m")[i])
            fixed[name + "_s"] = int(getattr(cfg, name + "_s")[i])
        pts.append({
            "speed_ratio": p.speed_ratio,
            "speed": p.speed,
            "K": flip * p.K,
            "T": p.T,
            "beta": g.beta,
            "Kp": flip * g.Kp,
            "Ki": flip * g.Ki,
            "Kd": flip * g.Kd,
            "gamma": g.gamma,
            "fixed": fixed,
        })
    return {
        "bank": design.bank.name,
        "u_nom": design.bank.u_nom,
        "sign": "paper" if design.bank.paper_sign else "starboard-positive",
        "fixed_sign": "starboard-positive",
        "ts": design.ts,
        "thresholds_cms": list(cfg.thr[: cfg.n_points - 1]),
        "hysteresis_cms": cfg.hyst,
        "dwell_ticks": cfg.dwell_ticks,
        "points": pts,
    }


def table1_comparison(design: Design) -> list[dict[str, float]]:
    """Our gains beside Table 1's printed values (paper sign), with relative differences (paper bank only)."""
    rows = []
    for i, g in enumerate(design.gains):
        row: dict[str, float] = {"point": i + 1}
        for name in ("Kp", "Ki", "Kd", "gamma"):
            ours = -getattr(g, name) if name != "gamma" else g.gamma
            printed = PAPER_TABLE1[name][i]
            row[name] = ours
            row[name + "_paper"] = printed
            row[name + "_rel"] = abs(ours - printed) / abs(printed)
        rows.append(row)
    return rows


def discretisation_rows(design: Design, ts_list: tuple[float, ...] = (0.02, 0.1, 0.5, 1.0)) -> list[dict]:
    rows = []
    for ts in ts_list:
        for i, g in enumerate(design.gains):
            r = check_against_continuous(g, ts)
            rows.append({"point": i + 1, **r})
    return rows


def quantisation_rows(design: Design) -> list[dict[str, Any]]:
    rows = []
    for i, d in enumerate(design.discrete):
        for name, attr, label in COEFFS:
            v = getattr(d, attr)
            m, s, err, rel = quant_error(v)
            rows.append({"point": i + 1, "coef": name, "what": label, "value": v, "m": m, "s": s,
                         "abs_err": err, "rel_err": rel})
    return rows


def design_dict(design: Design) -> dict[str, Any]:
    out: dict[str, Any] = {
        "bank": design.bank.name,
        "ts": design.ts,
        "beta": design.bank.beta,
        "formats": [{"quantity": q, "storage": t, "scale": s, "range": r} for q, t, s, r in FORMATS],
        "discretisation": discretisation_rows(design),
        "quantisation": quantisation_rows(design),
    }
    if design.bank.paper_sign:
        out["table1"] = table1_comparison(design)
    return out


def _fmt(v: float) -> str:
    if v == 0 or (1e-3 <= abs(v) < 1e5):
        return f"{v:.6g}"
    return f"{v:.4e}"


def markdown_tables(design: Design) -> str:
    """The tables of docs/firmware.md (Table 1, discretisation, quantisation, formats)."""
    lines: list[str] = []
    if design.bank.paper_sign:
        lines += ["| point | Kp (ours / paper) | Ki (ours / paper) | Kd (ours / paper) "
                  "| gamma (ours / paper) |", "|---|---|---|---|---|"]
        for r in table1_comparison(design):
            cells = [f"{r[n]:.5g} / {r[n + '_paper']:g} ({100 * r[n + '_rel']:.2f} %)"
                     for n in ("Kp", "Ki", "Kd", "gamma")]
            lines.append(f"| {int(r['point'])} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["| Ts (s) | point | max magnitude error (dB) | max phase error (deg) | up to (rad/s) |",
              "|---|---|---|---|---|"]
    for r in discretisation_rows(design):
        lines.append(f"| {r['ts']:g} | {r['point']} | {r['max_mag_err_db']:.4f} "
                     f"| {r['max_phase_err_deg']:.4f} | {r['w_max']:.4g} |")
    lines += ["", "| quantity | storage | scale | range |", "|---|---|---|---|"]
    for q, t, s, rng in FORMATS:
        lines.append(f"| {q} | {t} | {s} | {rng} |")
    lines += ["", f"Coefficients at Ts = {design.ts:g} s (bank `{design.bank.name}`, "
              f"beta = {design.bank.beta:g} s):",
              "", "| point | coefficient | value | mantissa m | shift s | m / 2^s - value | relative |",
              "|---|---|---|---|---|---|---|"]
    for r in quantisation_rows(design):
        lines.append(f"| {r['point']} | {r['what']} | {_fmt(r['value'])} | {r['m']} | {r['s']} | "
                     f"{r['abs_err']:.3e} | {r['rel_err']:.2e} |")
    return "\n".join(lines) + "\n"


def gains_text(design: Design) -> str:
    g = gains_dict(design)
    head = (f"bank {g['bank']}  U_nom {g['u_nom']:g} m/s  Ts {g['ts']:g} s  sign {g['sign']}"
            f"  thresholds {[t / 100 for t in g['thresholds_cms']]} m/s")
    rows = [head, f"{'U/Unom':>7} {'K':>9} {'T':>8} {'beta':>5} {'Kp':>9} {'Ki':>9} {'Kd':>9} {'gamma':>7}"]
    for p in g["points"]:
        rows.append(f"{p['speed_ratio']:>7.3g} {p['K']:>9.4f} {p['T']:>8.4f} {p['beta']:>5g} {p['Kp']:>9.4f} "
                    f"{p['Ki']:>9.5f} {p['Kd']:>9.4f} {p['gamma']:>7.2f}")
    return "\n".join(rows)


def finite(x: float) -> float | None:
    return x if math.isfinite(x) else None
