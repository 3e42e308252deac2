"""Fixtures of the system tests: vcan0, can-utils, the shared golden vectors, run figures.

Tests marked `vcan` need a real vcan0. Without one they skip, except under `hil_tests/run-vcan`, which sets
HIL_REQUIRE_VCAN=1: there a missing vcan0 is a failure, never a silent skip.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from hil_tests.vcan import vcan_available

REPO_ROOT = Path(__file__).resolve().parents[1]


def require_vcan() -> bool:
    return os.environ.get("HIL_REQUIRE_VCAN", "0") == "1"


def pytest_runtest_setup(item: pytest.Item) -> None:
    if item.get_closest_marker("vcan") is None:
        return
    why = vcan_available()
    if why is None:
        return
    if require_vcan():
        pytest.fail(f"HIL_REQUIRE_VCAN=1 but {why}", pytrace=False)
    pytest.skip(f"{why}: run hil_tests/run-vcan (it brings its own vcan0 in a QEMU guest)")


def shared_dir() -> Path | None:
    """The team's shared folder: $HIL_SHARED, else ../shared beside the repository (as in CI)."""
    for cand in (os.environ.get("HIL_SHARED"), REPO_ROOT.parent / "shared", REPO_ROOT / "shared"):
        if cand and (Path(cand) / "vectors").is_dir():
            return Path(cand)
    return None


@pytest.fixture(scope="session")
def golden_dir() -> Path:
    shared = shared_dir()
    if shared is None or not (shared / "vectors" / "n2k_golden.candump.log").exists():
        pytest.skip("golden vectors not found (set HIL_SHARED, or put shared/ beside the repository)")
    return shared / "vectors"


def _tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        pytest.fail(f"{name} not found: apt-get install can-utils", pytrace=False)
    return path


@pytest.fixture(scope="session")
def can_utils() -> dict[str, str]:
    return {name: _tool(name) for name in ("candump", "canplayer", "cansend")}


class Figures:
    """Figures a test measured, appended as JSON lines to $HIL_RESULTS (run-vcan collects them)."""

    def __init__(self, path: str | None) -> None:
        self.path = Path(path) if path else None

    def record(self, test: str, **values: object) -> None:
        if self.path is None:
            return
        with open(self.path, "a") as fh:
            fh.write(json.dumps({"test": test, **values}, sort_keys=True) + "\n")


@pytest.fixture(scope="session")
def figures() -> Figures:
    return Figures(os.environ.get("HIL_RESULTS"))


SYNC_ID = 0x7FF  # an 11-bit identifier: never an NMEA 2000 frame, so it cannot be confused with the traffic


class Candump:
    """`candump -L <channel>` writing to a file, synchronised with the traffic by marker frames.

    candump gives no sign that its socket is bound; `start()` sends 11-bit marker frames until one shows up
    in the file, and `stop()` sends a final marker and waits for it, so that every frame sent in between is
    in the file before candump is stopped.
    """

    def __init__(self, candump: str, path: Path, channel: str = "vcan0") -> None:
        self.candump, self.path, self.channel = candump, path, channel
        self.proc: subprocess.Popen[bytes] | None = None
        self.markers = 0

    def _marker_seen(self, n: int) -> bool:
        tag = f"{SYNC_ID:03X}#{n:016X}"
        return self.path.exists() and tag in self.path.read_text(errors="replace")

    def _sync(self, timeout: float) -> None:
        import can

        self.markers += 1
        n = self.markers
        deadline = time.monotonic() + timeout
        with can.Bus(interface="socketcan", channel=self.channel) as bus:
            while True:
                bus.send(can.Message(arbitration_id=SYNC_ID, is_extended_id=False, data=n.to_bytes(8, "big")))
                end = time.monotonic() + 0.3
                while time.monotonic() < end:
                    if self._marker_seen(n):
                        return
                    time.sleep(0.02)
                if time.monotonic() > deadline:
                    raise AssertionError(f"candump did not record marker {n} within {timeout:.0f} s")

    def start(self, timeout: float = 30.0) -> Candump:
        out = open(self.path, "wb")
        self.proc = subprocess.Popen([self.candump, "-L", self.channel], stdout=out, stderr=subprocess.PIPE)
        out.close()
        self._sync(timeout)
        return self

    def stop(self, timeout: float = 30.0) -> None:
        assert self.proc is not None
        try:
            self._sync(timeout)
        finally:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)

    def lines(self) -> list[str]:
        """The recorded lines without the marker frames."""
        out = []
        for line in self.path.read_text().splitlines():
            parts = line.split()
            if len(parts) >= 3 and parts[2].startswith(f"{SYNC_ID:03X}#"):
                continue
            if line.strip():
                out.append(line)
        return out


@pytest.fixture
def artifacts(request: pytest.FixtureRequest, tmp_path: Path) -> Path:
    """A folder for a test's logs: under $HIL_ARTIFACTS (kept on the host tree by run-vcan), else tmp_path."""
    root = os.environ.get("HIL_ARTIFACTS")
    if not root:
        return tmp_path
    path = Path(root) / request.node.name
    path.mkdir(parents=True, exist_ok=True)
    return path


@pytest.fixture
def candump(can_utils: dict[str, str], artifacts: Path) -> Iterator[Candump]:
    rec = Candump(can_utils["candump"], artifacts / "candump.log")
    yield rec
    if rec.proc is not None and rec.proc.poll() is None:
        rec.proc.kill()
        rec.proc.wait(timeout=10)
