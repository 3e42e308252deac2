"""Zenoh session configuration shared by the CAN interface (`zenoh_bus`) and the NMEA 0183 port.

Loopback by default, and never any multicast: multicast and gossip scouting are switched off, and the
processes find each other through explicit TCP endpoints.

How processes find each other (``mode="auto"``, the default):

* ``endpoint`` (default ``tcp/127.0.0.1:7447``, used when neither ``listen`` nor ``connect`` is given):
  the session tries to become a *router* listening on that endpoint; if it cannot (the address is taken
  because another stand process got there first, or it is not an address of this machine), it opens as a
  *client* connecting to it instead. So the first process listens and every later one connects, without any
  scouting. The router forwards between all its clients, so a third process (``python -m can.logger``,
  a console) sees the traffic of the two nodes.
* only ``connect`` given: a client of the router(s) at those endpoints (retried up to ``connect_timeout``
  seconds, so start order does not matter within that time).
* ``listen`` given (with or without ``connect``): a router on those endpoints (and linked to the routers
  it connects to: this is how several machines are joined, one router per machine).

``mode="peer" | "client" | "router"`` is passed to Zenoh as given. Note that with gossip scouting off a
*peer* does not relay between two other peers: with more than two processes use the router/client
layout above (the default).

A ``config`` JSON5 file is taken as the base (for example a LAN set-up that enables scouting); ``mode``,
``listen`` and ``connect`` given explicitly override its keys.
"""

from __future__ import annotations

import json
import re
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh

DEFAULT_PORT = 7447
DEFAULT_ENDPOINT = f"tcp/127.0.0.1:{DEFAULT_PORT}"
MODES = ("auto", "peer", "client", "router")

_ENDPOINT_RE = re.compile(r"^[a-z][a-z0-9-]*/\S+$")


class ZenohConfigError(ValueError):
    """A bad endpoint, mode or configuration file (a user's mistake)."""


@dataclass(frozen=True)
class ZenohLink:
    """How a session was opened: the resolved mode and endpoints."""

    mode: str
    listen: tuple[str, ...]
    connect: tuple[str, ...]

    def describe(self) -> str:
        parts = [self.mode]
        if self.listen:
            parts.append("listen=" + ",".join(self.listen))
        if self.connect:
            parts.append("connect=" + ",".join(self.connect))
        return " ".join(parts)


def parse_endpoints(value: str | Sequence[str] | None) -> tuple[str, ...]:
    """Endpoints from a comma-separated string or a sequence; ``tcp/HOST:PORT`` form checked."""
    if value is None:
        return ()
    items = value.split(",") if isinstance(value, str) else list(value)
    out: list[str] = []
    for item in items:
        if not isinstance(item, str):
            raise ZenohConfigError(f"zenoh endpoint must be a string, got {item!r}")
        item = item.strip()
        if not item:
            continue
        if not _ENDPOINT_RE.match(item):
            raise ZenohConfigError(f"bad zenoh endpoint {item!r} (expected e.g. tcp/127.0.0.1:7447)")
        out.append(item)
    return tuple(out)


def make_config(
    mode: str,
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    config_file: str | Path | None = None,
) -> zenoh.Config:
    """A `zenoh.Config`: loopback-safe defaults (no multicast, no gossip) unless a file is given."""
    if mode not in ("peer", "client", "router"):
        raise ZenohConfigError(f"bad zenoh mode {mode!r} (expected peer, client or router)")
    if config_file is not None:
        try:
            cfg = zenoh.Config.from_file(str(config_file))
        except Exception as exc:  # zenoh.ZError, OSError
            raise ZenohConfigError(f"cannot read zenoh config {config_file}: {exc}") from exc
        cfg.insert_json5("mode", json.dumps(mode))
        if listen:
            cfg.insert_json5("listen/endpoints", json.dumps(list(listen)))
        if connect:
            cfg.insert_json5("connect/endpoints", json.dumps(list(connect)))
        return cfg
    doc: dict[str, Any] = {
        "mode": mode,
        "listen": {"endpoints": list(listen)},
        "connect": {"endpoints": list(connect)},
        # No scouting at all, so no time set aside for it either (it costs 0.5 s per open by default).
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}, "delay": 0},
    }
    return zenoh.Config.from_json5(json.dumps(doc))


def _any_port(endpoints: Sequence[str]) -> bool:
    """An endpoint on port 0 (``tcp/127.0.0.1:0``): the system picks a free port when the session listens."""
    return any(e.rsplit(":", 1)[-1] == "0" for e in endpoints)


def _locators(session: zenoh.Session) -> tuple[str, ...]:
    """The endpoints a router session listens on, as bound (port 0 resolved), from Zenoh's admin space."""
    try:
        for reply in session.get(f"@/{session.info.zid()}/router", timeout=5.0):
            if reply.ok is not None:
                return tuple(json.loads(reply.ok.payload.to_string()).get("locators", ()))
    except (zenoh.ZError, ValueError):  # pragma: no cover - no admin space answer
        pass
    return ()


def _open(mode: str, listen: Sequence[str], connect: Sequence[str], config_file: str | Path | None,
          connect_timeout: float, adminspace: bool = False) -> zenoh.Session:
    cfg = make_config(mode, listen, connect, config_file)
    if adminspace:  # read-only, to learn the port the system picked (`_locators`)
        cfg.insert_json5("adminspace", json.dumps({"enabled": True, "permissions": {"read": True,
                                                                                    "write": False}}))
    deadline = time.monotonic() + max(0.0, connect_timeout)
    while True:
        try:
            return zenoh.open(cfg)
        except zenoh.ZError:
            # A client whose router is not up yet: retry until the deadline. Anything else fails at once.
            if mode != "client" or time.monotonic() >= deadline:
                raise
            time.sleep(0.1)
            cfg = make_config(mode, listen, connect, config_file)


def open_session(
    mode: str = "auto",
    listen: str | Sequence[str] | None = None,
    connect: str | Sequence[str] | None = None,
    config: str | Path | None = None,
    connect_timeout: float = 3.0,
    endpoint: str | None = None,
) -> tuple[zenoh.Session, ZenohLink]:
    """Open a Zenoh session as described in the module docstring; returns it and how it was opened.

    Raises `ZenohConfigError` for bad arguments and `ConnectionError` when no session could be opened
    (address in use for an explicit listen, or no router reachable within ``connect_timeout``).
    """
    if mode not in MODES:
        raise ZenohConfigError(f"bad zenoh mode {mode!r} (expected one of {', '.join(MODES)})")
    lis = parse_endpoints(listen)
    con = parse_endpoints(connect)
    auto = parse_endpoints(endpoint) or (DEFAULT_ENDPOINT,)
    if len(auto) != 1:
        raise ZenohConfigError(f"one zenoh endpoint expected, got {endpoint!r}")
    try:
        if mode == "auto":
            if lis:
                link = ZenohLink("router", lis, con)
            elif con:
                link = ZenohLink("client", (), con)
            elif _any_port(auto):
                link = ZenohLink("router", auto, ())  # a port the system picks: always free, so listen
            else:
                try:
                    session = zenoh.open(make_config("router", auto, (), config))
                    return session, ZenohLink("router", auto, ())
                except zenoh.ZError:
                    link = ZenohLink("client", (), auto)
        else:
            link = ZenohLink(mode, lis, con)
        if _any_port(link.listen):
            session = _open(link.mode, link.listen, link.connect, config, connect_timeout, adminspace=True)
            return session, ZenohLink(link.mode, _locators(session) or link.listen, link.connect)
        return _open(link.mode, link.listen, link.connect, config, connect_timeout), link
    except zenoh.ZError as exc:
        first = str(exc).split(" at /")[0]
        raise ConnectionError(f"zenoh session ({ZenohLink(mode, lis, con).describe()}) failed: {first}") \
            from exc


def as_bool(value: object) -> bool:
    """Booleans from python-can's ``--bus-kwargs`` (which may hand over strings)."""
    if isinstance(value, str):
        low = value.strip().lower()
        if low in ("1", "true", "yes", "on"):
            return True
        if low in ("0", "false", "no", "off", ""):
            return False
        raise ZenohConfigError(f"expected a boolean, got {value!r}")
    return bool(value)


def check_key_chunk(name: str, what: str) -> str:
    """A single Zenoh key chunk (a CAN channel or NMEA port name): no '/', wildcards or empty chunk."""
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
        raise ZenohConfigError(f"bad {what} {name!r} (letters, digits, '_', '-', '.' only)")
    return name


def check_key_prefix(prefix: str) -> str:
    """A key-expression prefix such as ``stand/can`` (chunks as in `check_key_chunk`)."""
    if not isinstance(prefix, str) or not prefix:
        raise ZenohConfigError(f"bad zenoh key prefix {prefix!r}")
    for chunk in prefix.split("/"):
        check_key_chunk(chunk, "zenoh key prefix chunk")
    return prefix


# ---- one session per process ------------------------------------------------------------------------------
#
# Zenoh keeps the order of the samples of one session on one link (per priority), but not across sessions:
# two handles of one process on sessions of their own reach another process over two paths (a client's
# sample goes through the router, the router's own goes straight out), so a frame sent on one handle can
# arrive after a frame sent later on the other. In a lockstep stand that was the bridge panel's command
# arriving after the plant's System Time 126992 of the tick it was meant for (docs/transports.md,
# "One session per process"; bench/bench_zenoh_order.py counts it). So the handles of a process that ask
# for the same session (the same mode, endpoints and file) share one, and with it one order on the wire.
# Zenoh does not hand a session's samples to its own other subscribers (``Locality.REMOTE``), so the
# handles of a shared session give each other their samples in-process (`LocalMembers`), at the moment of
# the put, as a second session would have received them.

SESSION_MODES = ("shared", "own")


class LocalMembers:
    """The handles on one key of a shared session in this process: each gets the others' samples.

    Members are callables ``deliver(arrival_time, payload_bytes)``; the tuple is replaced (never changed
    in place) under the session's lock, so a sender reads it without locking."""

    def __init__(self) -> None:
        self.members: tuple[Any, ...] = ()


class SharedSession:
    """A Zenoh session shared by every handle of this process that opens it with the same arguments."""

    def __init__(self, key: tuple[Any, ...], session: zenoh.Session, link: ZenohLink) -> None:
        self.key = key
        self.session = session
        self.link = link
        self.refs = 0
        self.keys: dict[str, LocalMembers] = {}

    def join(self, key: str, deliver: Any) -> LocalMembers:
        with _POOL_LOCK:
            group = self.keys.setdefault(key, LocalMembers())
            group.members = group.members + (deliver,)
            return group

    def leave(self, key: str, deliver: Any) -> None:
        with _POOL_LOCK:
            group = self.keys.get(key)
            if group is not None:
                group.members = tuple(m for m in group.members if m != deliver)


_POOL: dict[tuple[Any, ...], SharedSession] = {}
_POOL_LOCK = threading.RLock()


def acquire_session(
    mode: str = "auto",
    listen: str | Sequence[str] | None = None,
    connect: str | Sequence[str] | None = None,
    config: str | Path | None = None,
    connect_timeout: float = 3.0,
    endpoint: str | None = None,
) -> SharedSession:
    """The process's session for these arguments (opened with `open_session` by the first caller); give it
    back with `release_session`. The same errors as `open_session`."""
    if mode not in MODES:
        raise ZenohConfigError(f"bad zenoh mode {mode!r} (expected one of {', '.join(MODES)})")
    key = (mode, parse_endpoints(listen), parse_endpoints(connect), str(config) if config else None,
           parse_endpoints(endpoint) or (DEFAULT_ENDPOINT,))
    with _POOL_LOCK:
        shared = _POOL.get(key)
        if shared is None:
            session, link = open_session(mode, listen, connect, config, connect_timeout, endpoint)
            shared = _POOL[key] = SharedSession(key, session, link)
        shared.refs += 1
        return shared


def release_session(shared: SharedSession) -> None:
    """One user fewer; the last one closes the session."""
    with _POOL_LOCK:
        shared.refs -= 1
        if shared.refs > 0:
            return
        if _POOL.get(shared.key) is shared:
            del _POOL[shared.key]
    try:
        shared.session.close()
    except Exception:  # pragma: no cover - already closed
        pass


def check_session_mode(value: object) -> str:
    if value not in SESSION_MODES:
        raise ZenohConfigError(f"bad zenoh session {value!r} (expected shared or own)")
    return str(value)
