"""``zenoh[:ENDPOINT]``: an NMEA 0183 port with one Zenoh sample per line."""

from __future__ import annotations

import queue
import time
from typing import Any

from bus.transports.nmea_ports.base import (
    DEFAULT_MAX_LINE,
    DEFAULT_ZENOH_NAME,
    DEFAULT_ZENOH_PREFIX,
    LineAssembler,
    NmeaPort,
)


class ZenohPort(NmeaPort):
    """``zenoh[:ENDPOINT]``: one sample per line (with its CR LF) on ``<prefix>/<name>``; own lines are
    not received back. Session options as `bus.transports.zenoh_config.open_session`; ``session="shared"``
    (default) shares the process's session for these options with the other ports and the CAN buses
    (`ZenohBus`), so that lines and frames leave in the order they were sent; ``"own"`` opens one for
    this port alone."""

    kind = "zenoh"

    def __init__(self, name: str = DEFAULT_ZENOH_NAME, *, endpoint: str | None = None, mode: str = "auto",
                 listen: str | list[str] | None = None, connect: str | list[str] | None = None,
                 config: str | None = None, key_prefix: str = DEFAULT_ZENOH_PREFIX,
                 connect_timeout: float = 3.0, max_line: int = DEFAULT_MAX_LINE, session: str = "shared"
                 ) -> None:
        super().__init__(max_line)
        import zenoh

        from bus.transports.zenoh_config import (
            LocalMembers,
            SharedSession,
            acquire_session,
            check_key_chunk,
            check_key_prefix,
            check_session_mode,
            open_session,
        )

        self.name = check_key_chunk(name, "NMEA port name")
        self.key = f"{check_key_prefix(key_prefix)}/{self.name}"
        self.session_mode = check_session_mode(session)
        self._shared: SharedSession | None = None
        self._group: LocalMembers | None = None
        if self.session_mode == "shared":
            self._shared = acquire_session(mode, listen, connect, config, connect_timeout, endpoint)
            self._session, self.link = self._shared.session, self._shared.link
        else:
            self._session, self.link = open_session(mode, listen, connect, config, connect_timeout, endpoint)
        self._queue: queue.Queue[bytes] = queue.Queue()
        try:
            self._pub = self._session.declare_publisher(
                self.key, congestion_control=zenoh.CongestionControl.BLOCK,
                allowed_destination=zenoh.Locality.REMOTE)
            self._sub = self._session.declare_subscriber(
                self.key, lambda s: self._queue.put(s.payload.to_bytes()),
                allowed_origin=zenoh.Locality.REMOTE)
        except Exception as exc:  # zenoh.ZError
            self._release()
            raise ConnectionError(f"zenoh declaration on {self.key} failed: {exc}") from exc
        if self._shared is not None:
            self._group = self._shared.join(self.key, self._deliver_local)

    def _deliver_local(self, t: float, data: bytes) -> None:
        """A line sent by another port of the shared session (this process)."""
        self._queue.put(data)

    def _release(self) -> None:
        from bus.transports.zenoh_config import release_session

        if self._shared is not None:
            self._shared.leave(self.key, self._deliver_local)
            release_session(self._shared)
            return
        try:
            self._session.close()
        except Exception:  # pragma: no cover
            pass

    def describe(self) -> str:
        return f"zenoh:{self.key} ({self.link.describe()})"

    def peer_spec(self) -> str:
        eps = self.link.listen or self.link.connect
        return f"zenoh:{eps[0]}" if eps else "zenoh"

    def wait_for_receivers(self, timeout: float = 2.0) -> bool:
        """Wait until another port subscribes to this key (see `ZenohBus.wait_for_receivers`)."""
        deadline = time.monotonic() + timeout
        while True:
            group = self._group
            if group is not None and len(group.members) > 1:
                return True
            status: Any = self._pub.matching_status
            if bool(getattr(status, "matching", status)):
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.005)

    def _send(self, data: bytes) -> bool:
        try:
            self._pub.put(data)
        except Exception as exc:  # zenoh.ZError
            self._error("send", exc)
            return False
        group = self._group
        if group is not None and len(group.members) > 1:
            me = self._deliver_local
            for deliver in group.members:
                if deliver != me:
                    deliver(0.0, data)
        return True

    def _feed(self, data: bytes) -> list[str]:
        return LineAssembler(self.stats, self.max_line).feed(data, end_of_record=True)

    def _drain(self) -> list[str]:
        lines: list[str] = []
        while True:
            try:
                data = self._queue.get_nowait()
            except queue.Empty:
                return lines
            lines += self._feed(data)

    def _wait(self, timeout: float) -> None:
        try:
            data = self._queue.get(timeout=timeout)
        except queue.Empty:
            return
        # Put it back in front of anything that arrived since: order is kept because only this thread
        # takes from the queue.
        with self._queue.mutex:
            self._queue.queue.appendleft(data)

    def _close(self) -> None:
        if self._shared is not None:
            self._shared.leave(self.key, self._deliver_local)
        for entity in (self._sub, self._pub):
            try:
                entity.undeclare()
            except Exception:  # pragma: no cover
                pass
        self._release()
