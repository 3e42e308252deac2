"""libFuzzer on the C node's receive path: the short run of CI (60 s; the long one is firmware/c/run-fuzz).

The target (firmware/c/app/fuzz/fuzz_rx.c) aborts when a value out of the HAL's range reaches the core,
and on any address or undefined-behaviour finding; the corpus is seeded from the golden vectors and a
stand log (firmware/c/fuzz.py)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from firmware.c import fuzz

pytestmark = pytest.mark.skipif(shutil.which("clang") is None, reason="clang (libFuzzer) not installed")


def test_seeds_are_target_inputs() -> None:
    s = fuzz.seeds()
    assert len(s) > 20
    for b in s:
        assert b[0] & 0xE0 == 0
        body = len(b) - 1 - (64 if b[0] & 4 else 0)
        assert body % 13 == 0


def test_short_fuzz_run_no_crash(tmp_path: Path) -> None:
    res = fuzz.run(60, tmp_path / "corpus")
    assert res["crashes"] == 0, res
    assert res["exit"] == 0, res
    assert isinstance(res["runs"], int) and res["runs"] > 1000


def test_out_of_range_heading_input_runs_clean(tmp_path: Path) -> None:
    """An input with a heading of 62832 (one past the HAL's range) and a tick: the HAL drops it, so the
    target's range check (which aborts on it) does not fire. (With the HAL's bound moved past 62831 the
    fuzzer finds the abort within a minute from these seeds.)"""
    import subprocess

    target = fuzz.build()
    bad = fuzz.encode_input(1, [(0x09F11216, bytes([1, 0x70, 0xF5, 0xFF, 0x7F, 0xFF, 0x7F, 0xFC])),
                                (0x0DF01012, bytes([1, 0xF0, 0x20, 0x4E, 0xE8, 0x03, 0x00, 0x00]))])
    f = tmp_path / "heading-62832"
    f.write_bytes(bad)
    r = subprocess.run([str(target), str(f)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]


def test_route_seeds_reach_the_route_and_run_clean(tmp_path: Path) -> None:
    """The corpus's route seeds (129285 with 129284 along it, hostile ones too) are decoded by the node
    (accepted.route, route.na / range / full, n2k.undecodable) and run clean in the target."""
    import subprocess

    from firmware.hal import c_node

    seeds = fuzz.route_seeds()
    seen: dict[str, int] = {}
    for s in seeds:
        frames, batch = [], []
        for k in range(1, len(s) - 12, 13):
            aid = int.from_bytes(s[k : k + 4], "little")
            batch.append((aid, s[k + 5 : k + 5 + (s[k + 4] & 0x0F)]))
            if s[k + 4] & 0x80:
                frames.append(batch)
                batch = []
        c = c_node.CNode(lockstep=True)
        try:
            c.boot()
            for b in frames:
                c.push(b)
                c.poll()
            for key, v in c.counters().items():
                seen[key] = seen.get(key, 0) + v
        finally:
            c.close()
    for key in ("accepted.route", "route.na", "route.range", "route.full", "n2k.undecodable", "accepted.nav"):
        assert seen.get(key, 0) > 0, key
    target = fuzz.build()
    for i, s in enumerate(seeds):
        f = tmp_path / f"route-{i}"
        f.write_bytes(s)
        r = subprocess.run([str(target), str(f)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr[-2000:]


def test_n0183_seeds_reach_the_parser_and_run_clean(tmp_path: Path) -> None:
    """The corpus's NMEA 0183 seeds (mode bit 4: heading and speed on the second UART) are read by the node
    (accepted headings and speeds, the drops of bad values and bad sentences) and run clean in the target."""
    import subprocess

    from firmware.hal import c_node

    seeds = fuzz.n0183_seeds()
    seen: dict[str, int] = {}
    for s in seeds:
        c = c_node.CNode(lockstep=bool(s[0] & 1), n0183=True)
        try:
            c.boot()
            batch: list[object] = []
            text = b""
            for k in range(1, len(s) - 12, 13):
                aid = int.from_bytes(s[k : k + 4], "little")
                data = s[k + 5 : k + 5 + (s[k + 4] & 0x0F)]
                if aid == fuzz.LINE_ID:
                    text += data
                    while b"\n" in text:
                        line, text = text.split(b"\n", 1)
                        batch.append((line + b"\n").decode("latin-1"))
                else:
                    batch.append((aid, data))
                if s[k + 4] & 0x80:
                    c.push(batch)  # type: ignore[arg-type]
                    c.poll()
                    batch = []
            for key, v in c.counters().items():
                seen[key] = seen.get(key, 0) + v
        finally:
            c.close()
    for key in ("accepted.heading", "accepted.rot", "accepted.stw", "heading.nan", "heading.range",
                "heading.empty", "n0183.checksum", "n0183.no_checksum", "n0183.talker", "n0183.unread"):
        assert seen.get(key, 0) > 0, key
    target = fuzz.build()
    for i, s in enumerate(seeds):
        f = tmp_path / f"n0183-{i}"
        f.write_bytes(s)
        r = subprocess.run([str(target), str(f)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr[-2000:]
