"""The C port against the Python core: records field for field, the generated tables, a 20,000-tick
lockstep on the host, the sanitizer build and the Cortex-M4 build on the shipped vectors.

The long runs are firmware/c/run-equivalence (CI) and ``python -m firmware.c.equivalence`` (1,000,000
ticks)."""

from __future__ import annotations

import argparse
import hashlib
import json
import random
import shutil
from pathlib import Path

import pytest

from firmware.core import autopilot, io

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("make") is None,
                                reason="needs gcc and make")


@pytest.fixture(scope="module")
def core():  # type: ignore[no-untyped-def]
    from firmware.c import harness

    return harness.load()


def test_records_mirror_python_field_for_field(core) -> None:  # type: ignore[no-untyped-def]
    from firmware.c import equivalence as eq

    eq.check_layout(core)
    assert core.state.struct_size <= 256, f"state is {core.state.struct_size} bytes"  # issue 12 (was 264)
    assert core.inputs.names() == io.Inputs.__slots__


def test_default_config_is_the_design(core) -> None:  # type: ignore[no-untyped-def]
    from firmware.c import equivalence as eq

    cfg = eq.default_config()
    assert cfg.n_points == 4 and cfg.kp_m[0] != 0  # the paper bank, not the record's empty defaults
    assert core.config.to_values(core.config_default()) == eq.py_values(core.config, cfg)


def test_generated_header_is_current(tmp_path: Path) -> None:
    from firmware.c import harness
    from firmware.design import export_c

    parser = argparse.ArgumentParser()
    export_c.add_arguments(parser)
    assert export_c.run(parser.parse_args([str(tmp_path)])) == 0
    fresh = (tmp_path / "ap_tables.h").read_text()
    assert "#define AP_FINE_SHIFT 12" in fresh and "AP_CONFIG_DEFAULT_INIT" in fresh
    assert fresh == (harness.C_DIR / "gen" / "ap_tables.h").read_text(), \
        "firmware/c/gen/ap_tables.h is stale: run `autopilot export-c firmware/c/gen`"


def test_export_c_user_error_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from firmware.design import export_c

    assert export_c.main([str(tmp_path), "--bank", str(tmp_path / "missing.toml")]) == 2
    assert "error" in capsys.readouterr().out


def test_reset_matches_with_boot_alarms(core) -> None:  # type: ignore[no-untyped-def]
    from firmware.c import equivalence as eq

    ls = eq.Lockstep(core, eq.default_config(), io.ALARM_SETTINGS_CORRUPT)
    assert ls.result.mismatched_ticks == 0
    assert ls.c_st.unacked == io.ALARM_SETTINGS_CORRUPT


def test_lockstep_20000_ticks(core) -> None:  # type: ignore[no-untyped-def]
    from firmware.c import equivalence as eq

    res = eq.run_lockstep(core, eq.plan(20_000, seed=2026, segment=2500))
    assert res.ticks == 20_000
    assert res.mismatched_ticks == 0, "\n".join(str(m) for m in res.first)
    cov = res.coverage
    assert cov.modes == {io.MODE_STANDBY, io.MODE_AUTO, io.MODE_TURN, io.MODE_OVERRIDE, io.MODE_TRIAL,
                         io.MODE_NAV}
    heading_mode = io.ALARM_XTE - 1  # the bits below the NAV mode's (those: test_lockstep_nav)
    assert cov.alarms & heading_mode == heading_mode, f"alarm bits {cov.alarms:#x}"
    assert set(range(1, io.CMD_COUNT)) <= cov.commands
    assert cov.switches > 0 and cov.limit_exceeded > 0


def test_lockstep_nav(core) -> None:  # type: ignore[no-untyped-def]
    """NAV mode on a Nomoto ship with a plotter (equivalence.nav_sequences): every NAV alarm, bit-exact."""
    from firmware.c import equivalence as eq

    res = eq.run_lockstep(core, [eq.Segment("nav", 8000, 13, "default")])
    assert res.mismatched_ticks == 0, "\n".join(str(m) for m in res.first)
    nav = ((1 << io.ALARM_COUNT) - 1) & ~(io.ALARM_XTE - 1)
    assert res.coverage.alarms & nav == nav, f"alarm bits {res.coverage.alarms:#x}"
    assert io.MODE_NAV in res.coverage.modes


def test_a_difference_is_reported(core, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """The comparison can fail: a perturbed C state and a corrupted output file are both caught."""
    from firmware.c import equivalence as eq
    from firmware.c import harness

    ls = eq.Lockstep(core, eq.default_config())
    vals = next(eq.random_inputs(random.Random(1), 1))
    assert ls.step(vals)
    ls.c_st.switches += 1  # the switch counter survives every mode (the integrator is cleared in STANDBY)
    assert not ls.step(vals)
    assert any("switches" in m.fields for m in ls.result.first)

    vec = harness.C_DIR / "vectors" / "faults.apv"
    harness.make("host")
    out = tmp_path / "out.bin"
    eq.run_runner("host", vec, out)
    data = bytearray(out.read_bytes())
    data[-5] ^= 0x01  # a bit of the last tick's state
    out.write_bytes(bytes(data))
    res = eq.compare_output_file(core, vec, out)
    assert res.mismatched_ticks == 1 and res.first[0].tick == res.ticks


def _shipped() -> list[Path]:
    from firmware.c import harness

    return sorted((harness.C_DIR / "vectors").glob("*.apv"))


def test_shipped_vectors_manifest_matches_python_core(core) -> None:  # type: ignore[no-untyped-def]
    from firmware.c import harness, shipped

    manifest = json.loads((harness.C_DIR / "vectors" / "manifest.json").read_text())
    assert sorted(manifest) == [p.name for p in _shipped()]
    for p in _shipped():
        exp = shipped.expected_bytes(core, p)
        assert hashlib.sha256(exp).hexdigest() == manifest[p.name]["expected_sha256"], \
            f"{p.name}: the Python core changed; regenerate with python -m firmware.c.shipped write"


def test_sanitizer_build_on_shipped_vectors(core) -> None:  # type: ignore[no-untyped-def]
    from firmware.c import equivalence as eq
    from firmware.c import harness

    try:
        harness.make("san")
    except harness.BuildError as exc:  # a compiler without libasan/libubsan
        pytest.skip(str(exc).splitlines()[0])
    for p in _shipped():
        res, summary = eq.check_runner(core, "san", p)
        assert res.mismatched_ticks == 0, "\n".join(str(m) for m in res.first)
        assert summary["ticks"] == res.ticks > 0


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None or shutil.which("qemu-system-arm") is None,
                    reason="needs gcc-arm-none-eabi and qemu-system-arm (scripts/setup installs them)")
def test_cortex_m4_on_shipped_vectors(core) -> None:  # type: ignore[no-untyped-def]
    from firmware.c import equivalence as eq
    from firmware.c import harness

    harness.make("m4")
    for p in _shipped():
        res, summary = eq.check_runner(core, "cortex-m4", p)
        assert res.mismatched_ticks == 0, "\n".join(str(m) for m in res.first)
        assert summary["target"] == "cortex-m4"
        # issue 12's budget: <= 3000 instructions in any step (law-turn: the speed-following model and the
        # earth-frame weather helm brought the planned law's mean from about 1,420 to 2,070 per step)
        # issue 19's NAV mode (track.py: 12 CORDIC rounds, the wheel-over geometry) adds about 600 in its
        # steps: the proposed budget is 2,500 mean, 3,600 max (nav.apv: 2,418 / 3,600; heading mode as before)
        # mean; 2,611 with NAV + change 13 (lead merge); 2,806 on nav.apv after changes 14-18 (calmlaw's
        # damping filter and acceleration cap, crossfull's brake at falling speed, navturn's arc): issue 12's
        # 3,000 a step is met on the means, not on the max (README, issue 12)
        # corebudget (QADD/QSUB, the helpers without 64-bit variable shifts, no saturation where none can
        # occur): nav.apv 2,729 / 3,680 -> 1,637 / 2,400 mean / max, the other files below (README);
        # tracknav's consecutive NAV turns (the along-track current, the drift angle): max 2,640 (lead merge)
        # seaway's wave filter with weather = auto the default: crossing.apv 1,904 mean, nav.apv 3,000 max
        # (gates 1,800 / 2,700: over); seafit (State.ticks gone, -fno-reorder-blocks on three units):
        # nav.apv 1,975 mean / 2,920 max, crossing.apv 1,894 / 2,320: the gates what that reaches (a SysTick
        # step of 40 over the max), within issue 12's 3,000 a step
        assert 0 < summary["insns_per_step"] <= 2000, p.name
        assert summary["insns_per_step_max"] <= 2960, p.name


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None or shutil.which("qemu-system-arm") is None,
                    reason="needs gcc-arm-none-eabi and qemu-system-arm (scripts/setup installs them)")
def test_cortex_m4_weather_auto_within_budget(core, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """Issue 12's <= 3,000 instructions in every step, with weather = auto too (the sea law's detector and
    helm observer, which run only then): the shipped vectors' inputs on their configurations with weather =
    8, bit-exact on the M4 (a11cb61: 2,485 mean / 4,400 max; corebudget 1,416 / 2,680)."""
    from firmware.c import equivalence as eq
    from firmware.c import harness

    harness.make("m4")
    for p in _shipped():
        vec = harness.read_vectors(p, core)
        cfg = eq.default_config() if vec.config is None else eq.config_from_values(core, vec.config)
        cfg.weather = io.WEATHER_AUTO
        q = tmp_path / p.name
        eq.write_segment_vectors(core, q, cfg, vec.inputs, vec.boot_alarms)
        res, summary = eq.check_runner(core, "cortex-m4", q)
        assert res.mismatched_ticks == 0, "\n".join(str(m) for m in res.first)
        assert 0 < summary["insns_per_step"] <= 2000, p.name
        assert summary["insns_per_step_max"] <= 3000, p.name


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="needs gcc-arm-none-eabi")
def test_cortex_m4_flash_within_budget() -> None:
    """Issue 12's 8 KiB of flash for the heading control (every unit of the core but NAV's ap_track.o and
    TRIAL's ap_trial.o, the configuration table included; `make size`), and the whole core (a11cb61: one
    unit of 10,628 B; corebudget 8,168 B and 10,438 B)."""
    import subprocess

    from firmware.c import harness

    out = subprocess.run(["make", "-s", "-C", str(harness.C_DIR), "size"], capture_output=True, text=True,
                         check=True).stdout
    units = {}
    for ln in out.splitlines():
        f = ln.split()
        if len(f) == 6 and f[0].isdigit() and f[5].startswith("build/m4/"):
            units[Path(f[5]).name] = int(f[0]) + int(f[1])
    assert {"ap_core.o", "ap_planned.o", "ap_pid.o", "ap_track.o", "ap_trial.o", "ap_config.o"} <= set(units)
    heading = sum(v for k, v in units.items() if k not in ("ap_track.o", "ap_trial.o"))
    assert heading <= 8192, units
    # the whole core (issue 19's NAV included): 10,438 B after corebudget; 10,896 B with tracknav's
    # consecutive NAV turns (ap_track.o +458 B; lead merge); identsea's two-level PRBS (ap_trial.o +18 B) and
    # navturns' lead at the speed and drift angle (ap_track.o +36 B): 10,910 B (lead merge): gate 10,920, no
    # more (the whole core has no issue budget of its own; the heading control's 8 KiB above is issue 12's)
    assert sum(units.values()) <= 10920, units


def test_python_core_is_what_the_port_follows() -> None:
    """The port follows firmware/core's step()/reset() signatures; a change there shows up here first."""
    import inspect

    assert list(inspect.signature(autopilot.step).parameters) == ["cfg", "st", "inp", "out"]
    assert list(inspect.signature(autopilot.reset).parameters) == ["cfg", "st", "boot_alarms"]


def test_runner_refuses_bad_files(core, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """ap_run exits 2 with one line on a file that is not a vector file or does not match the build."""
    import struct
    import subprocess

    from firmware.c import harness

    harness.make("host")
    size = core.inputs.wire_size
    bad = {
        "magic": b"NOTAVEC!" + bytes(16),
        "record size": harness.VEC_MAGIC + struct.pack("<IIII", 1, 0, size + 1, 0) + bytes(size + 1),
        "truncated": harness.VEC_MAGIC + struct.pack("<IIII", 5, 0, size, 0) + bytes(7),
    }
    for name, data in bad.items():
        p = tmp_path / f"{name.replace(' ', '_')}.apv"
        p.write_bytes(data)
        proc = subprocess.run([str(harness.HOST_RUNNER), str(p), str(tmp_path / "o.bin")],
                              capture_output=True, text=True, check=False)
        assert proc.returncode == 2, name
        assert proc.stdout.startswith("ap_run: ") and proc.stdout.count("\n") == 1, proc.stdout
    proc = subprocess.run([str(harness.HOST_RUNNER)], capture_output=True, text=True, check=False)
    assert proc.returncode == 2 and "usage" in proc.stdout


def test_portable_build_lockstep() -> None:
    """The -DAP_PORTABLE build (plain C99 arithmetic paths) is just as exact."""
    from firmware.c import equivalence as eq
    from firmware.c import harness

    harness.make("lib-portable")
    portable = harness.CCore(harness.LIB_PATH.with_name("libapcore_portable.so"))
    res = eq.run_lockstep(portable, eq.plan(6000, seed=99, segment=1500))
    assert res.ticks == 6000 and res.mismatched_ticks == 0, "\n".join(str(m) for m in res.first)


def test_lockstep_plain_switching(core) -> None:  # type: ignore[no-untyped-def]
    """Config.bumpless = 0 (the paper's plain switching, with hysteresis 0 and dwell 0): the C core equals
    the Python core through engaged controller switches."""
    from firmware.c import equivalence as eq

    segs = [eq.Segment("closed_loop", 3000, seed, "plain") for seed in (143, 115)]
    segs.append(eq.Segment("faults", 2000, 9, "plain"))
    res = eq.run_lockstep(core, segs)
    assert res.mismatched_ticks == 0, "\n".join(str(m) for m in res.first)
    assert res.coverage.plain_switches >= 5, res.coverage.summary()
    # the plan mixes plain-switching segments into every run (run-equivalence, the fuzz script)
    assert [s.config for s in eq.plan(40_000, seed=1)].count("plain") == 2


def test_shipped_plain_switching_vectors_carry_bumpless_0(core) -> None:  # type: ignore[no-untyped-def]
    from firmware.c import equivalence as eq
    from firmware.c import harness

    vec = harness.read_vectors(harness.C_DIR / "vectors" / "plain_switching.apv", core)
    assert vec.config is not None
    cfg = eq.config_from_values(core, vec.config)
    assert cfg.bumpless == 0 and cfg.hyst == 0 and cfg.dwell_ticks == 0
    manifest = json.loads((harness.C_DIR / "vectors" / "manifest.json").read_text())
    assert manifest["plain_switching.apv"]["engaged_switches_plain"] >= 3
