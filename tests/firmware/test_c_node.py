"""The whole autopilot node in C (firmware/c/app/) against the Python node (firmware/node.py): the same
frames in, every frame out equal byte for byte, the same counters, the same settings bytes.

`firmware.hal.c_node`: `CNode` (the C node on the host test board, app/host/host_board.c) and `PyNode`
(`AutopilotNode`, all-NMEA 2000 wiring, lockstep), fed the same batches."""

from __future__ import annotations

import random
import shutil
import struct
import zlib
from pathlib import Path

import pytest

from bus.devices.panel import PANEL_ADDRESS, PANEL_NAME
from bus.n2k import ids, pgns, proprietary
from bus.n2k.claim import make_name
from bus.n2k.fastpacket import split_frames
from firmware import settings as fs
from firmware.hal import c_node, c_tables

DATA = Path(__file__).parent / "data"
PANEL = PANEL_NAME.value
Frame = tuple[int, bytes]


def pair(**kw: object) -> tuple[c_node.CNode, c_node.PyNode]:
    return c_node.CNode(**kw), c_node.PyNode(**kw)  # type: ignore[arg-type]


def run(batches: list[list[Frame]], **kw: object) -> c_node.Comparison:
    c, py = pair(**kw)
    try:
        return c_node.compare(batches, c, py)
    finally:
        c.close()
        py.close()


def test_generated_tables_are_current() -> None:
    assert c_tables.OUT.read_text() == c_tables.render(), "run python -m firmware.hal.c_tables"


# ---- a recorded stand run ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> str:
    from bus.logfiles import read_log_text
    from stand import drive, scenario

    out = tmp_path_factory.mktemp("pil-app-run")
    drive.run(scenario.load(DATA / "pil-app.toml"), out, drive.RunSetup(progress=False, plots=False))
    return read_log_text(out / "candump.log")


def test_recorded_run_every_frame_equal(lib: Path, recorded: str) -> None:
    batches = c_node.candump_batches(recorded)
    r = run(batches, names=[PANEL])
    assert r.mismatches == []
    assert r.counter_mismatches() == []
    # the run did what it is for: ticks, orders in AUTO, the panel's commands accepted, a heading dropout
    assert r.ticks >= 2600 and r.orders == r.ticks
    cc = r.counters_c
    assert cc["accepted.command"] >= 4 and cc["node.settings_saves"] >= 1
    assert cc["accepted.heading"] < r.ticks - 150  # 20 s of gyro dropout
    assert cc["n2k.fp_delivered"] > 0 and cc["n2k.heartbeats_sent"] >= 4


def faulty(batches: list[list[Frame]], seed: int) -> list[list[Frame]]:
    """The recorded traffic as a misbehaving bus delivers it: frames duplicated (at once or a tick later),
    swapped with their neighbour, lost, delayed into the next batch; fast packets among them."""
    r = random.Random(seed)
    out: list[list[Frame]] = []
    late: list[Frame] = []
    for b in batches:
        nb: list[Frame] = []
        carry, late = late, []
        for f in b:
            k = r.random()
            if k < 0.06:
                continue  # lost
            if k < 0.12:
                nb += [f, f]  # duplicated
            elif k < 0.15:
                late.append(f)  # delayed into the next tick
            elif k < 0.18:
                nb.append(f)
                late.append(f)  # duplicated a tick later (a System Time then arrives stale)
            else:
                nb.append(f)
        nb = carry[: len(carry) // 2] + nb + carry[len(carry) // 2 :]
        for i in range(len(nb) - 1):
            if r.random() < 0.08:
                nb[i], nb[i + 1] = nb[i + 1], nb[i]  # reordered
        if nb:
            out.append(nb)
    return out


@pytest.mark.parametrize("seed", [1, 2])
def test_recorded_run_through_a_faulty_bus_every_frame_equal(lib: Path, recorded: str, seed: int) -> None:
    """The recorded traffic duplicated, reordered, lost and delayed: the same frames and the same counters
    (stale SIDs, stale and superseded System Times, broken fast packets) from both nodes."""
    r = run(faulty(c_node.candump_batches(recorded), seed), names=[PANEL])
    assert r.mismatches == []
    assert r.counter_mismatches() == []
    c = r.counters_c
    for k in ("heading.stale", "rot.stale", "time.stale", "time.superseded", "n2k.fp_duplicate",
              "n2k.fp_missing"):
        assert c.get(k, 0) > 0, k


def test_recorded_run_commands_need_accept_from(lib: Path, recorded: str) -> None:
    """Without accept-from the panel's commands are ignored and counted (and nothing is steered)."""
    r = run(c_node.candump_batches(recorded)[:400])
    assert r.mismatches == [] and r.counter_mismatches() == []
    assert r.counters_c["ignored.n2k.127237"] >= 1 and r.counters_c.get("accepted.command", 0) == 0


def test_a_difference_is_reported(lib: Path, recorded: str) -> None:
    """The comparison can fail: a C node accepting the panel and a Python node not."""
    batches = c_node.candump_batches(recorded)[:300]
    c, py = c_node.CNode(names=[PANEL]), c_node.PyNode()
    try:
        r = c_node.compare(batches, c, py)
    finally:
        c.close()
        py.close()
    assert r.mismatches and r.counter_mismatches()


# ---- hostile frames ---------------------------------------------------------------------------------------

def fid(prio: int, pgn: int, src: int, dst: int = 255) -> int:
    return ids.compose(prio, pgn, src, dst)


def enc(pgn: int, **f: int) -> bytes:
    return pgns.encode_raw(pgn, f)


class Hostile:
    """A plant, a panel and strangers misbehaving in every way the HAL must survive."""

    def __init__(self, seed: int) -> None:
        self.r = random.Random(seed)
        self.t = 0
        self.sid = 0
        self.fp_seq = 0

    def sensor(self) -> list[Frame]:
        r = self.r
        out: list[Frame] = []
        sid = self.sid if r.random() > 0.1 else (self.sid - 1) % 253  # a repeated SID now and then
        h = r.choice([r.randrange(0, 62832), 0xFFFF, 0xFFFE, 62832, 65000, r.randrange(0, 62832)])
        ref = 0 if r.random() > 0.05 else 1
        src_h = r.choice([10, 10, 10, 11])
        p = enc(127250, sid=sid, heading=h, reference=ref)
        out.append((fid(2, 127250, src_h), p if r.random() > 0.05 else p[: r.randrange(0, 8)]))
        rate = r.choice([r.randrange(-40_000_000, 40_000_000), 0x7FFFFFFF, 0x7FFFFFFE, -2**31, 0])
        out.append((fid(2, 127251, 10), enc(127251, sid=sid, rate=rate)))
        if r.random() < 0.5:
            v = r.choice([r.randrange(0, 4000), 0xFFFF, 0xFFFE, 500, 3001])
            out.append((fid(2, 128259, 12), enc(128259, sid=sid, speedWaterReferenced=v)))
        pos = r.choice([r.randrange(-9000, 9000), 0x7FFF, 0x7FFE, -32768, 100])
        inst = 0 if r.random() > 0.05 else 1
        out.append((fid(2, 127245, 13), enc(127245, instance=inst, position=pos)))
        self.sid = (self.sid + 1) % 253
        return out

    def htc(self, src: int) -> list[Frame]:
        r = self.r
        f: dict[str, int] = {}
        if r.random() < 0.7:
            f["steeringMode"] = r.choice([0, 1, 2, 3, 4, 5, 7])
        if r.random() < 0.5:
            f["headingToSteerCourse"] = r.choice([r.randrange(0, 62832), 62832, 65533, 0xFFFF])
            f["commandedRudderDirection"] = r.randrange(0, 8)
        if r.random() < 0.3:
            f["rudderLimit"] = r.choice([r.randrange(0, 9000), 0xFFFD, 0xFFFE, 0xFFFF])
        if r.random() < 0.3:
            f["offHeadingLimit"] = r.choice([r.randrange(0, 40000), 0xFFFD])
        if r.random() < 0.3:
            f["rateOfTurnOrder"] = r.choice([r.randrange(-32768, 32768), 0x7FFF, 0x7FFE, 0x7FFD, 0])
        if r.random() < 0.3:
            f["radiusOfTurnOrder"] = r.choice([r.randrange(-32768, 32768), 49, 50, 30000, 0x7FFF])
        if r.random() < 0.3:
            f["turnMode"] = r.randrange(0, 8)
        payload = enc(127237, **f)
        frames = [(fid(2, 127237, src), fr) for fr in split_frames(payload, self.fp_seq)]
        self.fp_seq = (self.fp_seq + 1) & 7
        k = r.random()
        if k < 0.08:
            frames = frames[:-1]  # the last frame lost: times out
        elif k < 0.14:
            del frames[1]  # a gap
        elif k < 0.2:
            frames.insert(2, frames[1])  # a duplicate
        elif k < 0.25:
            frames[1], frames[2] = frames[2], frames[1]  # out of order
        elif k < 0.3:
            frames = frames[1:]  # orphans
        elif k < 0.33:
            frames = [(frames[0][0], frames[0][1][:1])] + frames[1:]  # a frame 0 without its length
        elif k < 0.36:
            frames[1] = (frames[1][0], frames[1][1][:5])  # a short frame in the middle
        return frames

    def command(self, src: int) -> list[Frame]:
        r = self.r
        code = r.choice([1, 2, 3, 4, 5, 9])
        # NAV's settings (4, 5: m) within their range, beyond it, 0, or anything
        arg = r.choice([r.randrange(-32768, 32768), r.randrange(0, 10050), 0, 10, 10000, 10001, 9])
        p = proprietary.encode_command(code, arg)
        if r.random() < 0.15:
            p = bytes([p[0] ^ 0x01]) + p[1:]  # another manufacturer
        if r.random() < 0.15:
            p = p[: r.randrange(0, 8)]
        return [(fid(3, 65301, src), p)]

    def network(self) -> list[Frame]:
        r = self.r
        k = r.random()
        if k < 0.2:
            return [(fid(6, 59904, r.choice([30, 12, 40]), r.choice([255, 20, 21, 99])),
                     r.choice([60928, 126996, 126464, 127250, 65300]).to_bytes(3, "little"))]
        if k < 0.25:
            return [(fid(6, 59904, 12, 20), b"\x00\xee")]  # a short request
        if k < 0.35:
            name = make_name("heading", r.randrange(1, 2000)).value
            return [(fid(6, 60928, r.choice([10, 11, 20, 21, 254, 40])), name.to_bytes(8, "little"))]
        if k < 0.4:
            return [(fid(6, 60928, 12), b"\x01\x02")]  # a short claim
        if k < 0.45:
            return [(fid(6, 59392, 12, 20), bytes(8))]
        if k < 0.6:  # garbage on single-frame PGNs of every kind
            pgn = r.choice([127250, 127251, 128259, 127245, 126992, 65301, 65300, 127488, 129025, 61184])
            dst = 255 if (pgn >> 8) & 0xFF >= 240 else r.choice([20, 255, 7])
            data = bytes(r.randrange(256) for _ in range(r.randrange(0, 9)))
            return [(fid(r.randrange(8), pgn, r.randrange(0, 254), dst), data)]
        if k < 0.65:  # a fast packet of another PGN (GNSS position), sometimes cut short
            payload = bytes(r.randrange(256) for _ in range(43))
            frames = [(fid(3, 129029, 13), f) for f in split_frames(payload, r.randrange(8))]
            return frames if r.random() < 0.7 else frames[: r.randrange(1, len(frames))]
        return []

    def time(self) -> list[Frame]:
        r = self.r
        k = r.random()
        self.t += 1000
        t = self.t
        if k < 0.04:
            t = self.t - 1000  # a stale copy
        elif k < 0.06:
            t = max(0, self.t - 15000)  # 1.5 s old
        out = [(fid(3, 126992, 12), enc(126992, sid=self.t // 1000 % 253, date=20000, time=t))]
        if k > 0.97:
            out.insert(0, (fid(3, 126992, 12), enc(126992, sid=0, date=20000, time=t - 500)))  # superseded
        elif k > 0.96:
            out.append((fid(3, 126992, 12), enc(126992, sid=0, date=0xFFFF, time=0xFFFFFFFF)))
        return out

    def batch(self) -> list[Frame]:
        r = self.r
        b = self.sensor()
        if r.random() < 0.15:
            b += self.htc(PANEL_ADDRESS if r.random() < 0.8 else 31)
        if r.random() < 0.08:
            b += self.command(PANEL_ADDRESS if r.random() < 0.8 else 31)
        b += self.network()
        r.shuffle(b) if r.random() < 0.1 else None
        return b + self.time()


def boot_batches() -> list[list[Frame]]:
    """The panel's claim, then System Time from 0: the claim completes after 0.25 s."""
    return [[(fid(6, 60928, PANEL_ADDRESS), PANEL.to_bytes(8, "little"))]]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_hostile_frames_same_frames_and_drop_counters(lib: Path, seed: int) -> None:
    h = Hostile(seed)
    batches = boot_batches() + [h.batch() for _ in range(1500)]
    r = run(batches, names=[PANEL])
    assert r.mismatches == []
    assert r.counter_mismatches() == []
    c = r.counters_c
    # every kind of drop happened (the test exercises what it claims to)
    for k in ("heading.na", "heading.error", "heading.range", "heading.stale", "heading.reference",
              "rot.na", "rot.error", "rot.range", "stw.range", "rudder.na", "rudder.range", "command.range",
              "time.stale", "n2k.fp_timeout", "n2k.fp_missing", "n2k.fp_duplicate", "n2k.decode_errors",
              "n2k.naks_sent", "n2k.not_for_us", "ignored.n2k.127237", "accepted.command"):
        assert c.get(k, 0) > 0, k
    assert c["node.msg_queue_full"] == 0 and c["n2k.fp_pool_full"] == 0 and c["node.names_full"] == 0


def test_address_contention_lost_then_won(lib: Path) -> None:
    """A lower NAME takes our address: the node claims the next free one; a higher NAME loses to us."""
    t = [0]

    def tick() -> list[Frame]:
        t[0] += 1000
        return [(fid(3, 126992, 12), enc(126992, sid=1, date=1, time=t[0]))]

    low = make_name("autopilot", 1).value  # lower than ours (unique 0x0A0001)
    high = make_name("gnss", 0x1FFFFF).value
    batches = [tick() for _ in range(5)]
    batches.append([(fid(6, 60928, 20), low.to_bytes(8, "little"))] + tick())
    batches += [tick() for _ in range(5)]
    batches.append([(fid(6, 60928, 21), high.to_bytes(8, "little"))] + tick())
    batches += [tick() for _ in range(5)]
    batches.append([(fid(6, 59904, 40, 21), (127250).to_bytes(3, "little"))] + tick())  # NAK'd
    c, py = pair()
    try:
        r = c_node.compare(batches, c, py)
        assert r.mismatches == [] and r.counter_mismatches() == []
        assert c.address == py.address == 21
        assert r.counters_c["n2k.contentions_lost"] == 1 and r.counters_c["n2k.contentions_won"] == 1
        assert r.counters_c["n2k.naks_sent"] == 1
    finally:
        c.close()
        py.close()


def test_product_info_and_pgn_list_answers(lib: Path) -> None:
    batches = [[(fid(3, 126992, 12), enc(126992, sid=1, date=1, time=k * 1000))] for k in range(1, 6)]
    batches.append([(fid(6, 59904, 40, 255), (126996).to_bytes(3, "little")),
                    (fid(6, 59904, 40, 20), (126464).to_bytes(3, "little"))])
    c, py = pair()
    try:
        r = c_node.compare(batches, c, py)
        assert r.mismatches == [] and r.counter_mismatches() == []
        assert r.counters_c["n2k.requests_answered"] == 2
    finally:
        c.close()
        py.close()


def test_real_time_task_equal(lib: Path) -> None:
    """Real time: the timer marks a tick due, the main loop runs it after draining the bus; the Python node
    on the same clock (service, then step) sends the same frames."""
    now = [0]
    c = c_node.CNode(lockstep=False, names=[PANEL])
    py = c_node.PyNode(lockstep=False, names=[PANEL], clock=lambda: now[0] / 1000.0)
    h = Hostile(7)
    try:
        c.set_millis(0)
        c.boot()
        py.boot()
        assert c.take_tx() == py.take_tx()
        assert c.lib.host_timer_period() == 100
        for k in range(400):
            now[0] = 100 * (k + 1)
            b = [f for f in h.batch() if (f[0] >> 8) & 0x3FFFF != 126992]
            if k == 5:
                b += [(fid(6, 60928, PANEL_ADDRESS), PANEL.to_bytes(8, "little"))]
            c.set_millis(now[0])
            c.push(b)
            c.tick()
            c.poll()
            py.push(b)
            py.node.service(0.0)
            py.node.step()
            assert c.take_tx() == py.take_tx(), k
        cc, cp = c.counters(), py.counters()
        assert {k: v for k, v in cc.items() if v and k in cp} == {k: v for k, v in cp.items() if v}
    finally:
        c.close()
        py.close()


# ---- the settings store -----------------------------------------------------------------------------------

def slot_bytes(s: fs.Settings, seq: int, version: int = fs.FORMAT_VERSION) -> bytes:
    return fs.encode_slot(s, seq, version)


def test_settings_byte_format_and_migration(lib: Path) -> None:
    """Stored settings in every format version boot both nodes to the same configuration (the status
    frames show the stored rudder limit, off-heading limit, radius and rate of turn)."""
    s = fs.DEFAULTS.with_changes(rudder_limit=2000, off_heading_limit=1000, rot=100000, turn_mode=1,
                                 radius=900, hysteresis=30, dwell=50, weather=3)
    batches = [[(fid(3, 126992, 12), enc(126992, sid=1, date=1, time=k * 1000))] for k in range(1, 5)]
    for version in sorted(fs.FIELDS_IN_VERSION):
        nv = slot_bytes(s, 7, version) + b"\xff" * fs.SLOT_SIZE
        r = run(batches, nv=nv)
        assert r.mismatches == [] and r.counter_mismatches() == [], version
        status = [p for aid, p in _frames(nv, 127237)]
        assert status and status[-1][9:11] == (2000).to_bytes(2, "little"), version


def _rudder_limit_batches() -> list[list[Frame]]:
    """The boot, then seven System Times; the panel's 127237 rudder limit 2500 at the 4th."""
    batches = boot_batches()
    for k in range(1, 8):
        b = [(fid(3, 126992, 12), enc(126992, sid=1, date=1, time=k * 1000))]
        if k == 4:
            b = [(fid(2, 127237, PANEL_ADDRESS), f)
                 for f in split_frames(enc(127237, rudderLimit=2500), 0)] + b
        batches.append(b)
    return batches


def test_settings_save_is_the_python_format(lib: Path) -> None:
    """A panel command changes the rudder limit: both nodes write the same slot bytes (A/B, CRC-32)."""
    nv = slot_bytes(fs.DEFAULTS, 5) + b"\xff" * fs.SLOT_SIZE
    batches = _rudder_limit_batches()
    c, py = pair(nv=nv, names=[PANEL])
    try:
        r = c_node.compare(batches, c, py)
        assert r.mismatches == [] and r.counter_mismatches() == []
        assert c.nv() == py.nv()
        got = fs.decode_slot(c.nv()[fs.SLOT_SIZE:])
        assert got is not None and got[0].rudder_limit == 2500 and got[1] == 6
    finally:
        c.close()
        py.close()


@pytest.mark.parametrize("version,stored,want", [
    # a version-4 slot (24 bytes of bank name, a 2-byte character across byte 20): the NAV settings take the
    # core's old boot values and the name is cut before that character
    (4, fs.DEFAULTS.with_changes(bank="a" * 19 + "\u00e9xy"), (50, 0, "a" * 19)),
    # a version-5 slot with the NAV settings (an XTE limit under the core's 10 m minimum: clamped at reset)
    (5, fs.DEFAULTS.with_changes(xte_limit=120, lookahead=900), (120, 900, "paper")),
    (5, fs.DEFAULTS.with_changes(xte_limit=3, lookahead=0, bank="linearized"), (10, 0, "linearized")),
])
def test_settings_nav_fields_and_migration_saved_as_python(lib: Path, version: int, stored: fs.Settings,
                                                           want: tuple[int, int, str]) -> None:
    """Settings format 5: the C node boots on the stored XTE limit and lookahead (its Config from them, the
    core's outputs from its reset) and a save writes them back with the same bytes as the Python node,
    version 5 (a version-4 store migrates)."""
    nv = slot_bytes(stored, 5, version) + b"\xff" * fs.SLOT_SIZE
    batches = _rudder_limit_batches()
    c, py = pair(nv=nv, names=[PANEL])
    try:
        r = c_node.compare(batches, c, py)
        assert r.mismatches == [] and r.counter_mismatches() == []
        assert c.nv() == py.nv()
        assert c.nv()[fs.SLOT_SIZE + 4: fs.SLOT_SIZE + 6] == b"\x05\x00"
        got = fs.decode_slot(c.nv()[fs.SLOT_SIZE:])
        assert got is not None and got[0].rudder_limit == 2500
        assert (got[0].xte_limit, got[0].lookahead, got[0].bank) == want
    finally:
        c.close()
        py.close()


@pytest.mark.parametrize("keep", [0, 1, 4, 10, 30, 58, 59, 62, 63, 64])
def test_settings_torn_write_survived(lib: Path, keep: int) -> None:
    """Power cut in the middle of the save (the slot written only up to `keep` bytes): at the next boot
    the C node loads what the Python store loads from the same bytes: the old copy, or the new one when
    the write got through."""
    old = fs.DEFAULTS.with_changes(rudder_limit=1500)
    nv = slot_bytes(old, 41) + b"\xff" * fs.SLOT_SIZE
    c = c_node.CNode(nv=nv, names=[PANEL])
    try:
        c.boot()
        c.tear_next_write(keep)
        b = [(fid(6, 60928, PANEL_ADDRESS), PANEL.to_bytes(8, "little"))]
        c.push(b)
        c.poll()
        for k in range(1, 8):
            f = [(fid(3, 126992, 12), enc(126992, sid=1, date=1, time=k * 1000))]
            if k == 4:
                order = split_frames(enc(127237, rudderLimit=2600), 0)
                f = [(fid(2, 127237, PANEL_ADDRESS), x) for x in order] + f
            c.push(f)
            c.poll()
        torn = c.nv()
    finally:
        c.close()
    assert torn[: fs.SLOT_SIZE] == nv[: fs.SLOT_SIZE], "the other slot is never touched"
    mem = fs.MemEeprom()
    mem.data[:] = torn
    want = fs.SettingsStore(mem).load()
    assert not want.corrupt
    assert want.settings.rudder_limit == (2600 if keep >= 63 else 1500)
    # the C node boots on the torn store: the same settings as the Python store (its status shows them)
    batches = [[(fid(3, 126992, 12), enc(126992, sid=1, date=1, time=k * 1000))] for k in range(1, 6)]
    r = run(batches, nv=torn)
    assert r.mismatches == [] and r.counter_mismatches() == []


def test_settings_corrupt_store_raises_the_alarm_in_both(lib: Path) -> None:
    bad = bytearray(slot_bytes(fs.DEFAULTS, 3) + slot_bytes(fs.DEFAULTS, 4))
    bad[20] ^= 0x40
    bad[fs.SLOT_SIZE + 20] ^= 0x01
    batches = [[(fid(3, 126992, 12), enc(126992, sid=1, date=1, time=k * 1000))] for k in range(1, 6)]
    r = run(batches, nv=bytes(bad))
    assert r.mismatches == []
    st = [p for aid, p in _frames(bytes(bad), 65300)]
    assert st and st[-1][4] & 0x20  # ALARM_SETTINGS_CORRUPT, unacknowledged, in the 65300


def _frames(nv: bytes, pgn: int) -> list[Frame]:
    """The C node's frames of one PGN (fast packets joined) over five ticks, booted on `nv`."""
    c = c_node.CNode(nv=nv)
    try:
        c.boot()
        out: list[Frame] = []
        for k in range(1, 6):
            c.push([(fid(3, 126992, 12), enc(126992, sid=1, date=1, time=k * 1000))])
            c.poll()
            sent = [f for f in c.take_tx() if (f[0] >> 8) & 0x3FFFF == pgn]
            if pgn in pgns.FAST_PACKET_PGNS and sent:
                n = sent[0][1][1]
                out.append((sent[0][0], (sent[0][1][2:] + b"".join(f[1][1:] for f in sent[1:]))[:n]))
            else:
                out += sent
        return out
    finally:
        c.close()


def test_crc_is_zlib_crc32(lib: Path) -> None:
    import ctypes

    c = c_node.CNode()
    try:
        f = c.lib.ap_crc32
        f.restype = ctypes.c_uint32
        f.argtypes = [ctypes.c_char_p, ctypes.c_uint32]
        for data in (b"", b"APST", bytes(range(256)), struct.pack("<I", 0xDEADBEEF) * 9):
            assert f(data, len(data)) == zlib.crc32(data) & 0xFFFFFFFF
    finally:
        c.close()


# ---- the same node on the Cortex-M4 (QEMU mps2-an386) -----------------------------------------------------

needs_m4 = pytest.mark.skipif(
    any(shutil.which(t) is None for t in ("arm-none-eabi-gcc", "qemu-system-arm")),
    reason="arm-none-eabi-gcc or qemu-system-arm missing")


@needs_m4
def test_cortex_m4_sends_the_host_frames(lib: Path, recorded: str) -> None:
    """The node cross-compiled for the M4 (the soft-double clock, 32-bit longs) sends exactly what the host
    build sends, on the recorded run and on a hostile stream, within the instruction budget per tick."""
    h = Hostile(5)
    for batches in (c_node.candump_batches(recorded), boot_batches() + [h.batch() for _ in range(800)]):
        m4 = c_node.m4_replay(batches, names=[PANEL])
        c = c_node.CNode(names=[PANEL])
        try:
            host = c_node.host_sent(batches, c)
        finally:
            c.close()
        assert m4.sent == host
        assert m4.stats["ticks"] > 700
        assert m4.stats["instr_per_tick_max"] <= 20_000, m4.stats


def test_real_time_overrun_raises_the_task_overrun_alarm(lib: Path) -> None:
    """Real time: the timer fires twice before the main loop ran the tick: the next tick carries
    Inputs.overrun and the core raises ALARM_TASK_OVERRUN (65300's alarm bits); one tick per period
    otherwise."""
    c = c_node.CNode(lockstep=False)
    try:
        c.set_millis(0)
        c.boot()
        seen = []
        for k in range(1, 12):
            c.set_millis(100 * k)
            c.tick()
            if k == 6:
                c.tick()  # the period ended again before the tick ran
            assert c.poll() == 1
            seen += [p for aid, p in c.take_tx() if (aid >> 8) & 0x3FFFF == 65300]
        assert not (seen[0][3] | seen[0][4]) & 0x10 and seen[-1][4] & 0x10  # unacknowledged
        assert c.counters()["node.ticks"] == 11
    finally:
        c.close()


# ---- the chart plotter's track (NAV mode, issue 19) ------------------------------------------------------

PLOTTER = 30


class Track(Hostile):
    """Hostile's sensors plus a chart plotter's 129283 / 129284 (hostile now and then: not available,
    error, out of range, terminated, not True, repeated SID, cut short) and the panel's NAV / standby."""

    def __init__(self, seed: int) -> None:
        super().__init__(seed)
        self.nav_sid = 0
        self.dist = 500_000  # 5 km to the destination, 0.01 m

    def plotter(self) -> list[Frame]:
        r = self.r
        sid = self.nav_sid if r.random() > 0.08 else (self.nav_sid - 1) % 253
        self.nav_sid = (self.nav_sid + 1) % 253
        x = r.choice([r.randrange(-20_000, 20_000)] * 6 + [0x7FFFFFFF, 0x7FFFFFFE, (1 << 24) + 1,
                                                           -(1 << 24) - 1, 1 << 24])
        term = 1 if r.random() < 0.05 else 0
        out: list[Frame] = []
        p = enc(129283, sid=sid, xteMode=0, navigationTerminated=term, xte=x)
        out.append((fid(3, 129283, PLOTTER), p if r.random() > 0.04 else p[: r.randrange(0, 8)]))
        self.dist = max(0, self.dist - r.randrange(0, 2000))
        dist = r.choice([self.dist] * 8 + [0xFFFFFFFF, 0xFFFFFFFE, 0xFFFFFFFC, (1 << 24) + 5])
        btk = r.choice([15_000] * 8 + [0xFFFF, 0xFFFE, 62832])
        bwp = r.choice([15_000 + r.randrange(-300, 300)] * 8 + [0xFFFF, 62831, 65000])
        f = dict(sid=sid, distanceToWaypoint=dist, courseBearingReference=0 if r.random() > 0.05 else 1,
                 perpendicularCrossed=r.choice([0, 0, 0, 1, 2, 3]),
                 arrivalCircleEntered=r.choice([0, 0, 1, 3]),
                 calculationType=0, bearingOriginToDestinationWaypoint=btk,
                 bearingPositionToDestinationWaypoint=bwp, originWaypointNumber=1,
                 destinationWaypointNumber=2, destinationLatitude=436_000_000,
                 destinationLongitude=91_000_000)
        payload = enc(129284, **f)
        frames = [(fid(3, 129284, PLOTTER), fr) for fr in split_frames(payload, self.fp_seq)]
        self.fp_seq = (self.fp_seq + 1) & 7
        k = r.random()
        if k < 0.04:
            frames = frames[:-1]  # the last frame lost
        elif k < 0.07:
            frames = [(frames[0][0], frames[0][1][:1])] + frames[1:]  # frame 0 without its length
        return out + frames

    def nav_command(self) -> list[Frame]:
        mode = self.r.choice([5, 5, 5, 4, 0])
        payload = enc(127237, steeringMode=mode)
        frames = [(fid(2, 127237, PANEL_ADDRESS), fr) for fr in split_frames(payload, self.fp_seq)]
        self.fp_seq = (self.fp_seq + 1) & 7
        return frames

    def batch(self) -> list[Frame]:
        b = self.sensor()
        if self.r.random() < 0.7:
            b += self.plotter()
        if self.r.random() < 0.02:
            b += self.nav_command()
        return b + self.time()


@pytest.mark.parametrize("seed", [1, 2])
def test_track_inputs_same_frames_and_drop_counters(lib: Path, seed: int) -> None:
    """129283 / 129284 decoded by the C node as by the Python HAL: byte-equal frames, equal counters."""
    t = Track(seed)
    first = t.nav_command()  # engage NAV early, so that the track steers most of the run
    batches = boot_batches() + [t.time() for _ in range(5)] + [first + t.time()]
    batches += [t.batch() for _ in range(1200)]
    r = run(batches, names=[PANEL])
    assert r.mismatches == []
    assert r.counter_mismatches() == []
    c = r.counters_c
    for k in ("accepted.xte", "accepted.nav", "xte.na", "xte.error", "xte.range", "xte.terminated",
              "xte.stale", "nav.na", "nav.error", "nav.reference", "nav.stale", "n2k.decode_errors"):
        assert c.get(k, 0) > 0, k
    assert c["node.msg_queue_full"] == 0 and c["n2k.fp_pool_full"] == 0
    # NAV's alarms (bits 8-13: course difference, position lost, ...) reach the wire in 65302, the same bytes
    assert r.pgns.get(65302, 0) > 0 and r.pgns.get(65300, 0) > r.pgns[65302], r.pgns


# ---- the chart plotter's route (129285 Route/WP Information): the next leg's bearing -----------------------

def _lau(text: bytes, control: int = 1) -> bytes:
    return bytes([len(text) + 2, control]) + text


def route_payload(start: int, wps: list[tuple[int, int, int]], *, nitems: int | None = None,
                  name: bytes = b"ROUTE", control: int = 1, tail: bytes = b"") -> bytes:
    """A 129285 payload built by hand (so that hostile values pass): header, the route's name, reserved,
    each waypoint (id, its name, latitude and longitude in 1e-7 deg)."""
    n = len(wps) if nitems is None else nitems
    out = bytearray(struct.pack("<HHHHB", start, n, 0, 1, 0xE0))
    out += _lau(name, control) + b"\xff"
    for wid, lat, lon in wps:
        out += struct.pack("<H", wid) + _lau(b"WP%03d" % (wid % 1000)) + struct.pack("<ii", lat, lon)
    return bytes(out + tail)[:223]


class RouteStream(Track):
    """Track's plotter and sensors, plus its route in 129285 (a new one now and then, longer than the table
    holds, with waypoints not available or out of range, payloads that do not decode, frames lost), and
    129284's destination moving along it (also to numbers the route does not hold)."""

    def __init__(self, seed: int) -> None:
        super().__init__(seed)
        self.n_wp = 6
        self.dest = 1
        self.base = (436_000_000, 91_000_000)

    def route(self) -> list[Frame]:
        r = self.r
        if r.random() < 0.3:  # a new route: another length, another place, legs of 100 m to 50 km
            self.n_wp = r.choice([3, 6, 12, 20, 40])
            self.base = (r.randrange(-850_000_000, 850_000_000), r.randrange(-1_800_000_000, 1_800_000_000))
        lat, lon = self.base
        wps = []
        for i in range(self.n_wp):
            wps.append((i, lat, lon))
            step = r.choice([1_000, 10_000, 100_000, 450_000])
            lat = max(-900_000_000, min(900_000_000, lat + r.randrange(-step, step)))
            lon = lon + r.randrange(-step, step)
            lon = lon - 3_600_000_000 if lon > 1_800_000_000 else (lon + 3_600_000_000 if lon < -1_800_000_000
                                                                 else lon)
        msgs: list[bytes] = []
        for k in range(0, len(wps), 10):  # as the plotter does: Start RPS# of each message's first waypoint
            chunk = wps[k : k + 10]
            h = r.random()
            if h < 0.06:
                chunk = chunk[:1] + [(0xFFFF, chunk[0][1], chunk[0][2])] + chunk[1:]  # id not available
            elif h < 0.12:
                chunk = chunk + [(chunk[-1][0] + 1, 0x7FFFFFFF, 0)]  # a position not available
            elif h < 0.2:
                chunk = chunk + [(chunk[-1][0] + 1, r.choice([900_000_001, -900_000_001, 0]),
                                  r.choice([1_800_000_001, -2_000_000_000]))]  # out of range
            elif h < 0.23:
                chunk = chunk + [(chunk[-1][0] + 1, 900_000_000, -1_800_000_000)]  # the edges: valid
            p = route_payload(k, chunk)
            u = r.random()
            if u < 0.04:
                p = route_payload(k, chunk, nitems=len(chunk) + 2)  # more items than it holds: undecodable
            elif u < 0.07:
                p = route_payload(k, chunk, control=2)  # a string with a bad control byte: undecodable
            elif u < 0.09:
                p = p[: r.randrange(0, 9)]  # shorter than the fixed part: a decode error of the node
            elif u < 0.11:
                p = route_payload(k, chunk, name=b"", tail=b"\x00\x01")  # an empty name, a tail ignored
            elif u < 0.13:
                p = route_payload(k, chunk, nitems=0xFFFF)  # nItems n/a: no waypoints
            elif u < 0.15:
                p = route_payload(k, chunk, name="Øresund".encode("utf-16-le"), control=0)
            msgs.append(p)
        out: list[Frame] = []
        for p in msgs:
            frames = [(fid(6, 129285, PLOTTER), fr) for fr in split_frames(p, self.fp_seq)]
            self.fp_seq = (self.fp_seq + 1) & 7
            if r.random() < 0.05 and len(frames) > 2:
                del frames[1]  # a frame lost: the message never completes
            out += frames
        return out

    def plotter(self) -> list[Frame]:
        r = self.r
        out = super().plotter()
        if r.random() < 0.05:
            self.dest = r.choice([r.randrange(0, self.n_wp + 2), 0xFFFFFFFF, 0xFFFE, 0xFFFD, 0x10000])
        elif r.random() < 0.1:
            self.dest = (self.dest + 1) % (self.n_wp + 1)
        # the destination's number (bytes 20..23 of 129284): rewritten in the payload of the frames sent
        frames = [f for f in out if (f[0] >> 8) & 0x3FFFF == 129284]
        if frames and len(frames[0][1]) >= 2 and frames[0][1][1] == 34 and len(frames) == 5:
            payload = bytearray(b"".join([frames[0][1][2:]] + [f[1][1:] for f in frames[1:]])[:34])
            payload[20:24] = self.dest.to_bytes(4, "little")
            seq = frames[0][1][0] >> 5
            new = [(frames[0][0], fr) for fr in split_frames(bytes(payload), seq)]
            out = [f for f in out if (f[0] >> 8) & 0x3FFFF != 129284] + new
        return out

    def batch(self) -> list[Frame]:
        b = super().batch()
        if self.r.random() < 0.06:
            b = self.route() + b
        return b


class _SeenPy(c_node.PyNode):
    """The Python node, remembering whether its core was ever given the next leg (Inputs.bnx_ok)."""

    bnx_seen = 0

    def poll(self) -> int:
        n = super().poll()
        self.bnx_seen |= self.node.latch.bnx_ok
        return n


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_route_129285_same_frames_and_counters(lib: Path, seed: int) -> None:
    """129285 decoded by the C node as by the Python HAL (the route table, its drops, the next leg's bearing
    into the core): byte-equal frames, equal counters (the C node before this had no route: its frames
    differed from the first 129284 after a 129285, and it had no route.* counters)."""
    t = RouteStream(seed)
    first = t.nav_command()
    batches = boot_batches() + [t.route() + t.time()] + [t.time() for _ in range(4)] + [first + t.time()]
    batches += [t.batch() for _ in range(1200)]
    c, py = c_node.CNode(names=[PANEL]), _SeenPy(names=[PANEL])
    try:
        r = c_node.compare(batches, c, py)
    finally:
        c.close()
        py.close()
    assert r.mismatches == []
    assert r.counter_mismatches() == []
    cc = r.counters_c
    for k in ("accepted.route", "route.na", "route.range", "route.full", "n2k.undecodable",
              "n2k.decode_errors", "accepted.nav"):
        assert cc.get(k, 0) > 0, k
    assert py.bnx_seen == 1  # the core was given the next leg
    assert cc["node.msg_queue_full"] == 0 and cc["n2k.fp_pool_full"] == 0


@pytest.fixture(scope="module")
def recorded_track(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from stand import drive, scenario

    out = tmp_path_factory.mktemp("track-app-run")
    drive.run(scenario.load(DATA / "track-app.toml"), out, drive.RunSetup(progress=False, plots=False))
    return out


def test_recorded_track_run_every_frame_equal(lib: Path, recorded_track: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    """A track-mode stand run (NAV, the plotter's 129283/129284/129285, two turns) replayed into both nodes:
    every frame equal, through `python -m firmware.hal.c_node CANDUMP` too; the route mattered (without
    its 129285 the Python node's frames differ: the wheel-over needs the next leg)."""
    from bus.logfiles import read_log_text

    log = recorded_track / "candump.log"
    batches = c_node.candump_batches(read_log_text(log))
    assert any((aid >> 8) & 0x3FFFF == 129285 for b in batches for aid, _ in b)
    c, py = c_node.CNode(names=[PANEL]), _SeenPy(names=[PANEL])
    try:
        r = c_node.compare(batches, c, py)
    finally:
        c.close()
        py.close()
    assert r.mismatches == [] and r.counter_mismatches() == []
    assert r.counters_c["accepted.route"] > 0 and py.bnx_seen == 1 and r.orders > 8000
    no_route = [[f for f in b if (f[0] >> 8) & 0x3FFFF != 129285] for b in batches]
    py_a, py_b = c_node.PyNode(names=[PANEL]), c_node.PyNode(names=[PANEL])
    try:
        assert c_node.host_sent(batches, py_a) != c_node.host_sent(no_route, py_b)  # type: ignore[arg-type]
    finally:
        py_a.close()
        py_b.close()
    assert c_node.main([str(log), "--accept-name", f"0x{PANEL:016X}"]) == 0
    assert capsys.readouterr().out.strip().endswith("0 mismatches")


@needs_m4
def test_cortex_m4_route_bearing_sends_the_host_frames(lib: Path) -> None:
    """The route and its bearing on the M4 (newlib, 32-bit longs, Thumb-2 64-bit products) as on the host:
    the same frames after every batch of a hostile route stream; a tick (with a 129284 and its bearing)
    within the instruction budget. The route's bursts (up to 4 fast packets of 32 frames) come in polls of
    their own, as between two ticks on a bus: their cost is the frames' (reported, not bounded here)."""
    t = RouteStream(4)
    batches = boot_batches() + [t.route(), t.time()] + [t.time() for _ in range(4)]
    batches.append(t.nav_command() + t.time())
    for _ in range(600):
        b = t.batch()
        burst = [f for f in b if (f[0] >> 8) & 0x3FFFF == 129285]
        rest = [f for f in b if (f[0] >> 8) & 0x3FFFF != 129285]
        batches += ([burst] if burst else []) + [rest]
    m4 = c_node.m4_replay(batches, names=[PANEL])
    c = c_node.CNode(names=[PANEL])
    try:
        host = c_node.host_sent(batches, c)
        assert c.counters()["accepted.route"] > 0
    finally:
        c.close()
    assert m4.sent == host
    assert m4.stats["instr_per_tick_max"] <= 20_000, m4.stats
    print("m4 route stream:", m4.stats)
