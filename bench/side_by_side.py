"""Today's path and the new one side by side, in one run: the stand's commands as child processes of this
checkout and of a baseline revision (`git archive REV` into a cache folder, run by this virtualenv's Python
with the baseline first on `PYTHONPATH`), their wall and CPU time (the child's rusage), and the run's
`metrics.json`. Used by `bench_crossing.py` and `bench_startup.py`.

The baseline revision: `BASELINE` (main when issue 17's work began), or `--baseline REV`.
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
BASELINE = "ff2417b"  #: main at the start of issue 17's work (the Python core, start-up as it was)


def checkout(rev: str) -> Path:
    """The tree of `rev` in a cache folder (made once per revision)."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short=12", rev], capture_output=True,
                         text=True, check=True).stdout.strip()
    dest = Path(tempfile.gettempdir()) / f"steering-stand-{sha}"
    if not (dest / "stand" / "cli.py").exists():
        dest.mkdir(parents=True, exist_ok=True)
        arc = subprocess.run(["git", "-C", str(ROOT), "archive", sha], capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(dest)], input=arc, check=True)
    native_build(dest)
    return dest


def native_build(tree: Path) -> None:
    """The revision's compiled frame path (`bus.native`, mypyc), as `scripts/setup` builds it in a checkout:
    without it a baseline after the frame path was compiled would run its pure-Python path (not what a
    user of that revision runs). Built once per cached tree; a revision without `bus.native` has none."""
    if not (tree / "bus" / "native_cli.py").exists():
        return
    env = dict(os.environ, PYTHONPATH=str(tree))
    env.pop("STAND_PURE_PYTHON", None)
    proc = subprocess.run([sys.executable, "-m", "bus.native_cli", "build", "--if-needed"], cwd=str(tree),
                          env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        print(f"note: {tree.name}: its compiled frame path did not build (its pure path runs): "
              f"{proc.stderr.strip()[-200:]}", file=sys.stderr)


@dataclass
class Way:
    """One way of running the stand: a tree (None: this checkout) and extra options."""

    label: str
    tree: Path | None = None
    extra: list[str] = field(default_factory=list)


@dataclass
class Sample:
    wall: float  # the whole command, s
    cpu: float  # the child's user + system CPU, s
    metrics: dict[str, Any]

    @property
    def loop_wall(self) -> float:
        return float(self.metrics.get("wall_time_s") or 0.0)

    @property
    def loop_cpu(self) -> float:
        return float(self.metrics.get("cpu_time_s") or 0.0)


def run_stand(path: Way, args: list[str], out: Path) -> Sample:
    """`stand ARGS --out OUT --json --no-progress` on `path`; its wall and CPU time and metrics.json."""
    env = dict(os.environ)
    if path.tree is not None:
        env["PYTHONPATH"] = str(path.tree) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    cmd = [sys.executable, "-m", "stand.cli", *args, *path.extra, "--out", str(out), "--json",
           "--no-progress"]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=str(path.tree or ROOT))
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"{path.label}: {' '.join(cmd)}: exit {proc.returncode}: "
                           f"{proc.stderr.strip()[-400:]}")
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return Sample(wall, cpu, json.loads(proc.stdout))


def warm_up(paths: list[Way], work: Path) -> None:
    """A tiny crossing on each path first: the plant's numba kernels compiled into each tree's cache (a
    fresh baseline tree would otherwise pay their compilation, tens of seconds, in its first measured run;
    a user pays it once, at the first run after installing)."""
    for p in paths:
        run_stand(p, ["crossing", "--duration-scale", "0.0005"], work / f"warm-{p.label}")


def alternate(paths: list[Way], args: list[str], repeat: int, work: Path) -> dict[str, list[Sample]]:
    """Each path `repeat` times, alternating (old, new, old, new, ...: the machine's drift is shared), after
    a warm-up run of each (`warm_up`)."""
    warm_up(paths, work)
    got: dict[str, list[Sample]] = {p.label: [] for p in paths}
    for k in range(repeat):
        for p in paths:
            got[p.label].append(run_stand(p, args, work / f"{p.label}-{k}"))
    return got


def med(xs: list[float]) -> float:
    return statistics.median(xs) if xs else float("nan")


def load_average() -> str:
    try:
        return " / ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        return "n/a"
