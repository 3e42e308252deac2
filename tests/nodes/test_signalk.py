"""A real client no one here wrote (issue 19): Signal K server (npm `signalk-server`) with its course API
setting a destination and its NMEA 0183 output plugin (`@signalk/signalk-to-nmea0183`: APB, XTE, RMB)
feeding the autopilot's NMEA 0183 port over TCP.

The server runs from `.signalk/node_modules` (scripts/setup installs it there when npm is on PATH; skipped
with that reason otherwise) with a config folder of its own in tmp: no mDNS, no app store, no update checks
(`SIGNALK_DISABLE_SERVER_UPDATES`), its ports on free numbers; the machine's network is loopback only and
every connection here goes to 127.0.0.1. The vessel's position comes from this test as NMEA 0183 (GGA, RMC)
over a TCP provider; the course API's destination is set with an HTTP PUT; the cross-track error the server
computes (its course provider) reaches the autopilot node's NMEA 0183 port as APB / XTE / RMB, parsed
strictly (`bus.nmea0183`), with the sign and the size of the offset the test gave the vessel, and is read by
the autopilot's HAL (decoded when the HAL decodes track inputs, else counted as a sentence it does not use).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import socket
import subprocess
import threading
import time
import urllib.request
from pathlib import Path

import can
import pytest

from bus import nmea0183
from bus.transports.nmea_ports import open_line_port

ROOT = Path(__file__).resolve().parents[2]
SERVER = ROOT / ".signalk" / "node_modules" / "signalk-server" / "bin" / "signalk-server"
PLUGIN = ROOT / ".signalk" / "node_modules" / "@signalk" / "signalk-to-nmea0183"
NODE = shutil.which("node")
pytestmark = pytest.mark.skipif(
    not (NODE and SERVER.is_file() and PLUGIN.is_dir()),
    reason="Signal K server not installed (scripts/setup: npm install --prefix .signalk; needs npm)",
)

START = (38.0, 5.0)
DEST = (38.0, 5.1)
OFFSET_LAT = 0.0009  # about 100 m north of the eastbound track: to port of it, steer to starboard (R)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait(what: str, cond, deadline_s: float):  # type: ignore[no-untyped-def]
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        v = cond()
        if v:
            return v
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


class FixSource:
    """A TCP server that sends the vessel's GGA and RMC five times a second to whoever connects."""

    def __init__(self) -> None:
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(1)
        self.port = int(self.sock.getsockname()[1])
        self.lat, self.lon = START
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        self.sock.settimeout(0.5)
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            with conn:
                while not self.stop.is_set():
                    t = time.time()
                    lines = [nmea0183.gga(t, self.lat, self.lon),
                             nmea0183.rmc(t, self.lat, self.lon, 5.0, 1.5708, time.gmtime(t)[:3])]
                    try:
                        conn.sendall(("\r\n".join(lines) + "\r\n").encode())
                    except OSError:
                        break
                    self.stop.wait(0.2)

    def close(self) -> None:
        self.stop.set()
        self.sock.close()
        self.thread.join(5)


def _config(folder: Path, fix_port: int) -> None:
    (folder / "plugin-config-data").mkdir(parents=True)
    # the server finds its plugins (the NMEA 0183 output, the course provider) in the config's node_modules
    (folder / "node_modules").symlink_to(ROOT / ".signalk" / "node_modules", target_is_directory=True)
    (folder / "package.json").write_text(json.dumps({"name": "stand-signalk-config", "version": "0.0.0",
                                                     "private": True}))
    (folder / "settings.json").write_text(json.dumps({
        "mdns": False, "ssl": False, "interfaces": {"appstore": False},
        "pipedProviders": [{"id": "stand-gnss", "enabled": True, "pipeElements": [{
            "type": "providers/simple",
            "options": {"logging": False, "type": "NMEA0183",
                        "subOptions": {"type": "tcp", "host": "127.0.0.1", "port": fix_port}}}]}],
    }))
    # the routes store (the course API's activeRoute takes a route resource): the server's own provider
    (folder / "plugin-config-data" / "resources-provider.json").write_text(json.dumps({
        "enabled": True, "configuration": {"standard": {"routes": True, "waypoints": True, "regions": False,
                                                        "notes": False, "charts": False},
                                           "path": "./resources"}}))
    (folder / "plugin-config-data" / "sk-to-nmea0183.json").write_text(json.dumps({
        "enabled": True,
        "configuration": {"conversions": [{"sentence": "APB"}, {"sentence": "XTE"}, {"sentence": "RMB"}]}}))


def _http(method: str, url: str, body: dict | None = None) -> tuple[int, str]:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, method=method, headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status, r.read().decode()
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode()
    except OSError:
        return 0, ""


@contextlib.contextmanager
def _server(tmp_path: Path, fix_port: int, n0183: int | None = None):  # type: ignore[no-untyped-def]
    """Signal K server with its GNSS from a TCP server on `fix_port` (its TCP provider connects to it) and
    its NMEA 0183 output on `n0183` (a free port if None): yields its base URL, the port and the log."""
    http, tcp = _free_port(), _free_port()
    n0183 = n0183 or _free_port()
    cfg = tmp_path / "signalk"
    _config(cfg, fix_port)
    env = {**os.environ, "PORT": str(http), "NMEA0183PORT": str(n0183), "TCPSTREAMPORT": str(tcp),
           "SIGNALK_DISABLE_SERVER_UPDATES": "1", "SKIP_ADMINUI_VERSION_CHECK": "1",
           "EXTERNALHOST": "127.0.0.1"}
    log = (tmp_path / "signalk.log").open("wb")
    proc = subprocess.Popen([NODE, str(SERVER), "-c", str(cfg)], env=env, stdout=log,
                            stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{http}"
    try:
        _wait("the Signal K server",
              lambda: _http("GET", f"{base}/signalk")[0] == 200 or proc.poll() is not None, 120)
        assert proc.poll() is None, (tmp_path / "signalk.log").read_text()[-2000:]
        yield {"base": base, "nmea": n0183, "log": tmp_path / "signalk.log"}
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)
        log.close()


@pytest.fixture
def signalk(tmp_path):  # type: ignore[no-untyped-def]
    fix = FixSource()
    try:
        with _server(tmp_path, fix.port) as sk:
            yield {**sk, "fix": fix}
    finally:
        fix.close()


def test_signalk_course_api_apb_xte_rmb_reach_the_autopilot(signalk):  # type: ignore[no-untyped-def]
    from firmware.hal.settings_file import SettingsFile
    from firmware.node import AutopilotNode, build_config

    base = signalk["base"]
    pos_url = f"{base}/signalk/v1/api/vessels/self/navigation/position"

    def position() -> bool:
        code, text = _http("GET", pos_url)
        return code == 200 and "latitude" in text

    _wait("the vessel's position in Signal K", position, 60)
    code, text = _http("PUT", f"{base}/signalk/v2/api/vessels/self/navigation/course/destination",
                       {"position": {"latitude": DEST[0], "longitude": DEST[1]}})
    assert code == 200, text
    # the destination was set from START: now put the vessel 100 m north of the track, a little along it
    fix = signalk["fix"]
    fix.lat, fix.lon = START[0] + OFFSET_LAT, START[1] + 0.01

    watch = open_line_port(f"tcp:127.0.0.1:{signalk['nmea']}")  # what the server sends, for this test
    ap_port = open_line_port(f"tcp:127.0.0.1:{signalk['nmea']}")  # the autopilot's NMEA 0183 port
    bus = can.Bus(interface="virtual", channel=f"signalk-{os.getpid()}", receive_own_messages=False)
    cfg = build_config("linearized", None, 0.1, SettingsFile.defaults())
    ap = AutopilotNode(bus, [ap_port], cfg, lockstep=False)
    got: dict[str, dict] = {}
    try:
        ap.start()

        def sentences() -> bool:
            ap.service(0.0)
            for line in watch.read_lines():
                try:
                    s = nmea0183.parse_line(line)
                except nmea0183.NmeaError:
                    continue
                si = nmea0183.to_si(s)
                if si["type"] in ("APB", "XTE", "RMB") and si.get("xte") is not None and abs(si["xte"]) > 50:
                    got[si["type"]] = si
            return len(got) == 3

        _wait("APB, XTE and RMB with the offset from Signal K", sentences, 90)
        for kind in ("APB", "XTE", "RMB"):
            si = got[kind]
            assert si["xte"] == pytest.approx(-100.0, abs=8.0), (kind, si)  # to port: negative, steer R
        assert got["RMB"]["dest_lat"] == pytest.approx(DEST[0], abs=1e-4)
        assert got["RMB"]["dest_lon"] == pytest.approx(DEST[1], abs=1e-4)
        assert got["APB"]["bearing_origin_dest"] == pytest.approx(1.5708, abs=0.03)

        # the same sentences reached the autopilot's HAL
        def at_hal() -> bool:
            ap.service(0.0)
            c = ap.latch.counters()
            seen = sum(v for k, v in c["unused_sentences"].items() if k in ("APB", "XTE", "RMB"))
            seen += sum(v for k, v in c["accepted"].items()
                        if any(s in k.lower() for s in ("apb", "xte", "rmb")))
            return seen >= 3

        _wait("the sentences at the autopilot's HAL", at_hal, 30)
        dropped = {k: v for k, v in ap.latch.counters()["dropped"].items() if k.startswith("n0183")}
        assert not dropped, dropped
    finally:
        watch.close()
        ap_port.close()
        bus.shutdown()


# --- the closed loop: Signal K steers the stand's ship onto its route ---------------------------------------

ROUTE_A = (38.0, 5.0)  # the route's first point (the leg's origin) ...
ROUTE_B = (38.0, 5.2)  # ... and its second, 17.5 km east
OFF_M = 300.0  # the ship starts this far north of the leg, abeam A, heading east: to port, steer R
SPEED_UP = 4.0  # ship time runs at most this much faster than the wall clock ...
STALE_S = 2.5  # ... and waits (the server runs in real time) when the track is this old in ship time
READ_S = 0.5  # ... but ticks on this long after the server sent something, for the autopilot to read it
CONVERGE_S = 480.0  # ship time after track control is engaged by which |XTE| < 30 m
HOLD_S = 120.0  # ... and stays under it for this long


class _Pacer:
    """Lockstep ticks of the stand against a server that runs in real time: no faster than SPEED_UP x the
    wall clock, and held while the latest track sentence the autopilot's HAL took is STALE_S of ship time
    old (the core's position-lost timeout is 5 s) and the server has sent nothing newer: what the core steps
    on is never older than that however slow the machine. The pacer sees what the server sent on a
    connection of its own (the autopilot's port is read only by the autopilot, in its ticks: a tick is let
    through when the server has sent something the autopilot has not read yet). Deadlines in wall time; the
    only waits are the pacing's."""

    def __init__(self, stand, nmea_port: int) -> None:  # type: ignore[no-untyped-def]
        self.stand = stand
        self.watch = open_line_port(f"tcp:127.0.0.1:{nmea_port}")
        self.wall0 = time.monotonic()
        self.ship0 = stand.sim_time
        self.sent_t = -math.inf  # ship time when the server's latest track sentence came (the pacer's view)
        self.nav_n = 0
        self.nav_t: float | None = None  # ship time of the latest track sentence the autopilot's HAL took
        self.gap_s = 0.0  # the largest ship time between two of them while holding
        self.held_s = 0.0  # wall time held for the server

    def accepted(self) -> int:
        return int(self.stand.autopilot.latch.accepted["nav"])

    def _look(self, hold: bool) -> None:
        if any(line[3:6] in ("APB", "RMB", "XTE") for line in self.watch.read_lines()):
            self.sent_t = self.stand.sim_time
        n = self.accepted()
        if n != self.nav_n:
            if hold and self.nav_t is not None:
                self.gap_s = max(self.gap_s, self.stand.sim_time - self.nav_t)
            self.nav_n, self.nav_t = n, self.stand.sim_time

    def run(self, ship_s: float, wall_s: float, until=None, hold: bool = True):  # type: ignore[no-untyped-def]
        end = self.stand.sim_time + ship_s
        deadline = time.monotonic() + wall_s
        while self.stand.sim_time < end:
            if until is not None and until():
                return True
            self._look(hold)
            now = time.monotonic()
            if now > deadline:
                raise AssertionError(f"wall deadline {wall_s:g} s at ship time {self.stand.sim_time:.1f} s")
            # held while the autopilot's track is STALE_S old, unless the server sent something it has not
            # read yet (READ_S of ship time to read it: its connection may be a moment behind the pacer's)
            unread = self.sent_t > self.nav_t if self.nav_t is not None else False
            if hold and self.nav_t is not None and self.stand.sim_time - self.nav_t > STALE_S \
                    and not (unread and self.stand.sim_time - self.sent_t <= READ_S):
                time.sleep(0.005)  # held: the server's next sentence is due (a hold is not made up later)
                self.held_s += time.monotonic() - now
                self.wall0 += time.monotonic() - now
                continue
            ahead = (self.stand.sim_time - self.ship0) / SPEED_UP - (now - self.wall0)
            if ahead > 0:
                time.sleep(min(ahead, 0.02))
                continue
            self.stand.tick()
        return until is None or bool(until())

    def close(self) -> None:
        self.watch.close()


def test_signalk_steers_the_ship_onto_its_route(tmp_path):  # type: ignore[no-untyped-def]
    """The stand's ship, its GNSS (the plant's RMC/GGA) fed to Signal K's TCP provider; a route of two points
    given to Signal K's course API (`resources/routes`, then `course/activeRoute` at point 1: the leg A -> B);
    the server's APB, XTE and RMB (its course provider and `signalk-to-nmea0183`) on the autopilot's NMEA 0183
    port; the autopilot engaged and put in track control from the panel (127237 Steering Mode 5). The ship
    starts 300 m to port of the leg: it converges onto it (|XTE| < 30 m, judged from the ship's true position
    against the geodesic, not from what the server says) and heads for B."""
    from bus.devices.plotter import inverse, track_fix
    from stand.rig import Stand, StandConfig

    gnss_port, nav_port = _free_port(), _free_port()
    lat0 = ROUTE_A[0] + OFF_M / 111_000.0
    cfg = StandConfig(plant="container", lat=lat0, lon=ROUTE_A[1], heading=math.pi / 2, seed=3,
                      gnss_port=f"tcp-server:127.0.0.1:{gnss_port}", nav_port=f"tcp:127.0.0.1:{nav_port}",
                      run_dir=tmp_path / "run")
    stand = Stand(cfg)
    try:
        with _server(tmp_path, gnss_port, nav_port) as sk:
            base = sk["base"]
            pace = _Pacer(stand, nav_port)
            stand.panel.engage()  # heading mode first: the ship holds 090 while Signal K learns where it is

            def position() -> bool:
                code, text = _http("GET", f"{base}/signalk/v1/api/vessels/self/navigation/position")
                return code == 200 and "latitude" in text

            assert pace.run(600.0, 120.0, until=position, hold=False), "no vessel position in Signal K"
            route = {"name": "stand leg", "description": "A -> B",
                     "feature": {"type": "Feature", "properties": {},
                                 "geometry": {"type": "LineString",
                                              "coordinates": [[ROUTE_A[1], ROUTE_A[0]],
                                                              [ROUTE_B[1], ROUTE_B[0]]]}}}
            code, text = _http("POST", f"{base}/signalk/v2/api/resources/routes", route)
            assert code in (200, 201), (code, text, sk["log"].read_text()[-2000:])
            rid = json.loads(text)["id"]
            code, text = _http("PUT", f"{base}/signalk/v2/api/vessels/self/navigation/course/activeRoute",
                               {"href": f"/resources/routes/{rid}", "pointIndex": 1})
            assert code == 200, text
            assert pace.run(600.0, 120.0, until=lambda: pace.accepted() >= 3, hold=False), \
                "no track sentences from Signal K at the autopilot's HAL"
            fix = track_fix(*ROUTE_A, *ROUTE_B, stand.plant.state.lat, stand.plant.state.lon)
            assert fix.xte == pytest.approx(-OFF_M, abs=20.0)  # still where it started: 300 m to port
            hal_xte = stand.autopilot.latch.xte * 0.01
            assert hal_xte == pytest.approx(fix.xte, abs=20.0)  # what Signal K says agrees

            stand.panel.track()
            assert pace.run(60.0, 120.0, until=lambda: stand.snapshot()["mode"] == 5), \
                f"track control not shown: {stand.snapshot()}"
            t_nav = stand.sim_time
            rows: list[tuple[float, float]] = []

            def converged() -> bool:
                s = stand.plant.state
                rows.append((stand.sim_time, track_fix(*ROUTE_A, *ROUTE_B, s.lat, s.lon).xte))
                inside = [t for t, x in rows if abs(x) >= 30.0]
                last_out = inside[-1] if inside else t_nav
                return stand.sim_time - last_out >= HOLD_S

            ok = pace.run(CONVERGE_S + HOLD_S, 900.0, until=converged)
            snap = stand.snapshot()
            out = stand.autopilot.out
            t_in = max((t for t, x in rows if abs(x) >= 30.0), default=t_nav) - t_nav
            summary = (f"ship {stand.sim_time - t_nav:.0f} s in NAV, |XTE| < 30 m from {t_in:.0f} s, last "
                       f"{rows[-1][1]:.1f} m, max over the last {HOLD_S:g} s "
                       f"{max(abs(x) for t, x in rows if t >= rows[-1][0] - HOLD_S):.1f} m; "
                       f"held {pace.held_s:.1f} s wall for the server, the longest gap between track "
                       f"sentences at the HAL {pace.gap_s:.1f} s of ship time; mode {snap['mode']}, "
                       f"alarms 0x{out.alarms:x} unacked 0x{out.alarms_unacked:x}")
            print(summary)
            assert ok and t_in <= CONVERGE_S, summary
            from firmware.core.io import ALARM_POSITION_LOST

            assert snap["mode"] == 5, summary  # still in track control: never lost the position
            assert not stand.autopilot.out.alarms_unacked & ALARM_POSITION_LOST, summary
            s = stand.plant.state
            _, to_b = inverse(s.lat, s.lon, *ROUTE_B)
            off = (s.heading - to_b + math.pi) % (2 * math.pi) - math.pi
            assert abs(off) < math.radians(10.0), (math.degrees(s.heading), math.degrees(to_b))
            # the sentences it steered on came from Signal K, all parsed: nothing dropped at the HAL
            c = stand.autopilot.latch.counters()
            assert c["accepted"]["xte"] > 50 and c["accepted"]["nav"] > 50, c["accepted"]
            dropped = {k: v for k, v in c["dropped"].items() if k.startswith(("xte", "nav"))}
            assert not dropped, dropped
            pace.close()
    finally:
        stand.close()
