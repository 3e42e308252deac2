"""Issue 12's budget of the C core on the Cortex-M4, this tree beside a baseline revision in one run: flash
per unit (``make size``, -Os), the C State, instructions per step mean / max per vector set (QEMU
mps2-an386, -icount shift=0, SysTick: the maximum has a 40-instruction resolution) on the shipped vectors
as shipped and re-run with weather = auto.

    .venv/bin/python bench/bench_c_budget.py [--baseline main] [--only nav.apv,...] [--json]

The baseline's firmware/c is exported with ``git archive`` into a temporary folder and built there; both
runners take the same vector files (the inputs and configuration records are the same on both sides; a
baseline whose records differ is refused). Outputs are not compared here: ``firmware/c/run-equivalence``
checks this tree bit for bit. Budget: <= 8 KiB flash (the heading-control units), <= 256 B state, <= 3,000
instructions in any step.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from firmware.c import equivalence as eq  # noqa: E402
from firmware.c import harness  # noqa: E402
from firmware.core import io  # noqa: E402

NOT_HEADING = ("ap_track.o", "ap_trial.o")  # NAV and TRIAL: not the heading-control law


def build(c_dir: Path) -> None:
    subprocess.run(["make", "-s", "-C", str(c_dir), "m4", "size"], check=True, capture_output=True, text=True)


def unit_sizes(c_dir: Path) -> dict[str, int]:
    """text + data of each core object (``make size``)."""
    out = subprocess.run(["make", "-s", "-C", str(c_dir), "size"], check=True, capture_output=True,
                         text=True).stdout
    sizes: dict[str, int] = {}
    for ln in out.splitlines():
        p = ln.split()
        if len(p) == 6 and p[0].isdigit() and p[5].startswith("build/m4/"):
            sizes[Path(p[5]).name] = int(p[0]) + int(p[1])
    return sizes


def run_m4(elf: Path, vectors: Path) -> dict:
    args = ",".join(f"arg={a}" for a in ("ap_run", str(vectors), "/dev/null", "1"))
    cmd = ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-monitor", "none", "-serial", "none",
           "-icount", "shift=0", "-semihosting-config", f"enable=on,target=native,{args}",
           "-kernel", str(elf)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900, check=False)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        raise SystemExit(f"{elf} on {vectors.name}: exit {proc.returncode}\n{proc.stdout[-1000:]}")
    res: dict = json.loads(lines[-1])
    return res


def auto_vectors(core: harness.CCore, vecs: list[Path], tmp: Path) -> list[Path]:
    """The vector files with weather = auto (8) in their configuration (the default one when none)."""
    out = []
    for p in vecs:
        vec = harness.read_vectors(p, core)
        cfg = eq.default_config() if vec.config is None else eq.config_from_values(core, vec.config)
        cfg.weather = io.WEATHER_AUTO
        q = tmp / f"auto-{p.name}"
        eq.write_segment_vectors(core, q, cfg, vec.inputs, vec.boot_alarms)
        out.append(q)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="main", help="git revision to compare with (default main)")
    ap.add_argument("--only", default="", help="comma-separated vector file names (default: all shipped)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    c_new = harness.C_DIR
    with tempfile.TemporaryDirectory(prefix="bench_c_budget_") as t:
        tmp = Path(t)
        arch = tmp / "base.tar"
        rc = subprocess.run(["git", "-C", str(ROOT), "archive", "-o", str(arch), args.baseline, "firmware/c"],
                            capture_output=True, text=True, check=False)
        if rc.returncode != 0:
            print(f"bench_c_budget: error: cannot export {args.baseline}: {rc.stderr.strip()}",
                  file=sys.stderr)
            return 2
        with tarfile.open(arch) as tf:
            tf.extractall(tmp / "base", filter="data")
        c_old = tmp / "base" / "firmware" / "c"
        subprocess.run(["rm", "-rf", str(c_old / "build")], check=True)
        build(c_old)
        build(c_new)
        harness.make("lib")
        core = harness.load(build=False)
        vecs = sorted((c_new / "vectors").glob("*.apv"))
        if args.only:
            want = set(args.only.split(","))
            vecs = [v for v in vecs if v.name in want]
        sets = {"shipped": vecs, "weather = auto": auto_vectors(core, vecs, tmp)}
        fig: dict = {"baseline": args.baseline, "flash": {}, "insns": {}}
        for side, c_dir in (("old", c_old), ("new", c_new)):
            fig["flash"][side] = unit_sizes(c_dir)
        for label, files in sets.items():
            rows = {}
            for p in files:
                name = p.name.removeprefix("auto-")
                row = {}
                for side, c_dir in (("old", c_old), ("new", c_new)):  # alternating, one file at a time
                    r = run_m4(c_dir / "build" / "m4" / "ap_run.elf", p)
                    row[side] = {"mean": float(r["insns_per_step"]), "max": int(r["insns_per_step_max"]),
                                 "max_tick": int(r.get("insns_max_tick", -1)), "ticks": int(r["ticks"]),
                                 "state_bytes": int(r["state_bytes"])}
                rows[name] = row
            fig["insns"][label] = rows
    if args.json:
        print(json.dumps(fig))
        return 0
    old_f, new_f = fig["flash"]["old"], fig["flash"]["new"]
    print(f"flash per unit, arm-none-eabi-gcc -Os (text + data), {args.baseline} beside this tree:")
    print("| unit | old | new |")
    print("|---|---|---|")
    for u in sorted(set(old_f) | set(new_f)):
        print(f"| {u} | {old_f.get(u, '-')} | {new_f.get(u, '-')} |")
    for side, f in (("old", old_f), ("new", new_f)):
        heading = sum(v for k, v in f.items() if k not in NOT_HEADING)
        fig.setdefault("heading_total", {})[side] = heading
        fig.setdefault("total", {})[side] = sum(f.values())
    print(f"| heading control (all but {', '.join(NOT_HEADING)}) | {fig['heading_total']['old']} | "
          f"{fig['heading_total']['new']} |")
    print(f"| whole core | {fig['total']['old']} | {fig['total']['new']} |")
    print()
    print("instructions per step on the Cortex-M4, mean / max (tick of the max), old -> new:")
    print("| vectors | set | ticks | old | new |")
    print("|---|---|---|---|---|")
    for label, rows in fig["insns"].items():
        for name, row in rows.items():
            o, n = row["old"], row["new"]
            print(f"| {name} | {label} | {n['ticks']} | {o['mean']:.0f} / {o['max']} ({o['max_tick']}) | "
                  f"{n['mean']:.0f} / {n['max']} ({n['max_tick']}) |")
        ticks = sum(r["new"]["ticks"] for r in rows.values())
        tot = {s: sum(r[s]["mean"] * r[s]["ticks"] for r in rows.values()) / ticks for s in ("old", "new")}
        mx = {s: max(r[s]["max"] for r in rows.values()) for s in ("old", "new")}
        print(f"| all | {label} | | {tot['old']:.0f} / {mx['old']} | {tot['new']:.0f} / {mx['new']} |")
    some = next(iter(next(iter(fig["insns"].values())).values()))
    print(f"\nC State: {some['old']['state_bytes']} B -> {some['new']['state_bytes']} B")
    return 0


if __name__ == "__main__":
    sys.exit(main())
