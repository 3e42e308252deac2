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

import json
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


@pytest.fixture
def signalk(tmp_path):  # type: ignore[no-untyped-def]
    fix = FixSource()
    http, n0183, tcp = _free_port(), _free_port(), _free_port()
    cfg = tmp_path / "signalk"
    _config(cfg, fix.port)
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
        yield {"base": base, "nmea": n0183, "fix": fix, "log": tmp_path / "signalk.log"}
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)
        log.close()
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
