"""A Dask cluster of real processes on loopback: one `dask scheduler` and N `dask worker` processes, as a
user starts them on two machines (docs/campaign.md), for the tests and `bench/bench_campaign.py` (which
kill and restart workers during a campaign). No dashboards; every server on 127.0.0.1."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import IO


class ProcessCluster:
    def __init__(self, folder: Path, workers: int = 2, idle_timeout_s: int = 600) -> None:
        self.folder = folder
        folder.mkdir(parents=True, exist_ok=True)
        self.file = folder / "scheduler.json"
        self.file.unlink(missing_ok=True)
        self.workers: dict[str, subprocess.Popen[bytes]] = {}
        self._logs: list[IO[bytes]] = []
        self._n = 0
        self.scheduler = self._spawn(
            "scheduler",
            ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file",
             str(self.file), "--idle-timeout", f"{idle_timeout_s}s"],
        )
        self.address = self._wait_address()
        for _ in range(workers):
            self.start_worker()

    def _spawn(self, name: str, args: list[str]) -> subprocess.Popen[bytes]:
        log = (self.folder / f"{name}.log").open("ab")
        self._logs.append(log)
        env = dict(os.environ, DASK_DISTRIBUTED__WORKER__DAEMON="False",
                   DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION="inf",
                   DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES="6")
        return subprocess.Popen([sys.executable, "-m", "dask", *args], stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=env)

    def _wait_address(self, deadline_s: float = 120.0) -> str:
        end = time.monotonic() + deadline_s
        while time.monotonic() < end:
            if self.scheduler.poll() is not None:
                raise RuntimeError(f"dask scheduler exited ({self.scheduler.returncode}): see "
                                   f"{self.folder / 'scheduler.log'}")
            try:
                return str(json.loads(self.file.read_text())["address"])
            except (OSError, ValueError, KeyError):
                time.sleep(0.1)
        raise TimeoutError("the dask scheduler wrote no address")

    def start_worker(self) -> str:
        """Start one more worker (one thread, no nanny: killing the process kills the worker)."""
        name = f"w{self._n}"
        self._n += 1
        self.workers[name] = self._spawn(
            name,
            ["worker", "--scheduler-file", str(self.file), "--nthreads", "1", "--no-nanny", "--no-dashboard",
             "--host", "127.0.0.1", "--name", name, "--local-directory", str(self.folder / name),
             "--death-timeout", "60s"],
        )
        return name

    def kill_worker(self, name: str) -> None:
        p = self.workers.pop(name)
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=30)

    def close(self) -> None:
        for p in [*self.workers.values(), self.scheduler]:
            if p.poll() is None:
                p.terminate()
        for p in [*self.workers.values(), self.scheduler]:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)
        self.workers.clear()
        for log in self._logs:
            log.close()

    def __enter__(self) -> ProcessCluster:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
