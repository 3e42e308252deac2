"""python-can interface ``zenoh``: a CAN bus carried over Eclipse Zenoh.

Registered through the entry point group ``can.interface`` (see pyproject.toml), so that every python-can
tool works on it::

    python -m can.logger -i zenoh -c vcan0 --bus-kwargs connect=tcp/127.0.0.1:7447

Each frame is published under the key ``<key_prefix>/<channel>`` (default ``stand/can/<channel>``), packed
in `bus.packed_frames`'s layout (its owner, where the table of fields is): a 6-byte big-endian header (the
SocketCAN ``can_id`` with its EFF / RTR / ERR bits, the data length, the FD / BRS / ESI flags), then the
data, so a classic 8-byte frame is 14 bytes. A sample carries one frame, or several packed back to back (a
burst sent between `hold()` and `flush()`: a lockstep tick's frames leave as one sample, which costs Zenoh
and both processes one hand-over instead of one per frame); the receiver delivers them one by one, in order,
with the sample's arrival time, so python-can's tools see the frames exactly as sent. A sample that does not
parse is dropped from the first frame that does not (counted in ``stats["rx_malformed"]``); the frames
before it are delivered.

Semantics follow SocketCAN: a bus does not receive its own frames unless ``receive_own_messages=True``
(then they come back with ``is_rx=False``); other `ZenohBus` objects, in this or another process, do.
Received frames are time-stamped on arrival (``time.time()``, as candump does). Filtering is python-can's
software filtering. Sending blocks rather than drops under congestion (as a CAN controller waits for the
bus); Zenoh delivery is reliable and in order per publisher.

Session layout (loopback, no multicast, no gossip): see `bus.transports.zenoh_config`. In short, with no
endpoints the first process becomes a router on ``tcp/127.0.0.1:7447`` and the later ones its clients;
``endpoint=E`` does the same on another endpoint; ``connect=ENDPOINT[,ENDPOINT]`` joins an existing
router, ``listen=ENDPOINT`` makes this one a router.
"""

from __future__ import annotations

import logging
import os
import queue
import threading
import time
from collections import deque
from typing import Any

import can
import zenoh
from can.typechecking import CanFilters

from bus.can_message import extended_message
from bus.packed_frames import (  # the sample's layout (module docstring): its owner
    CAN_EFF_FLAG,
    CAN_EFF_MASK,
    CAN_ERR_FLAG,
    CAN_KIND_MASK,
    CAN_RTR_FLAG,
    CAN_SFF_MASK,
    FLAG_BRS,
    FLAG_ESI,
    FLAG_FD,
    HEADER,
    HEADER_SIZE,
)
from bus.transports.zenoh_config import (
    LocalMembers,
    SharedSession,
    ZenohConfigError,
    ZenohLink,
    acquire_session,
    as_bool,
    check_key_chunk,
    check_key_prefix,
    check_session_mode,
    open_session,
    release_session,
)

log = logging.getLogger(__name__)
_CAN_LOG = logging.getLogger("can.bus")  # python-can's `BusABC.recv` logs each frame there (level 9)

DEFAULT_CHANNEL = "vcan0"
DEFAULT_KEY_PREFIX = "stand/can"
BATCH_ENV = "STAND_ZENOH_BATCH"  #: the default of ``batch=`` when set (0 or 1)

_HEADER = HEADER
_unpack_header = _HEADER.unpack_from
_FAST_MASK = CAN_KIND_MASK


_pack_header = _HEADER.pack


def pack_frame(msg: can.Message) -> bytes:
    """A `can.Message` as the compact sample payload described in the module docstring."""
    if msg.is_extended_id and not (msg.is_remote_frame or msg.is_error_frame or msg.is_fd
                                   or msg.bitrate_switch or msg.error_state_indicator):
        d = msg.data  # the common case (every NMEA 2000 frame): no flags
        return _pack_header((msg.arbitration_id & CAN_EFF_MASK) | CAN_EFF_FLAG, len(d), 0) + d
    can_id = msg.arbitration_id & (CAN_EFF_MASK if msg.is_extended_id else CAN_SFF_MASK)
    if msg.is_extended_id:
        can_id |= CAN_EFF_FLAG
    if msg.is_remote_frame:
        can_id |= CAN_RTR_FLAG
    if msg.is_error_frame:
        can_id |= CAN_ERR_FLAG
    flags = (FLAG_FD if msg.is_fd else 0) | (FLAG_BRS if msg.bitrate_switch else 0) | (
        FLAG_ESI if msg.error_state_indicator else 0)
    data = bytes(msg.data) if not msg.is_remote_frame else b""
    length = msg.dlc if msg.is_remote_frame else len(data)
    return _HEADER.pack(can_id, length, flags) + data


def unpack_frame(payload: bytes, channel: str | None = None, timestamp: float | None = None) -> can.Message:
    """The inverse of `pack_frame`; raises ValueError on a malformed payload."""
    if len(payload) < HEADER_SIZE:
        raise ValueError(f"zenoh CAN sample too short ({len(payload)} bytes)")
    can_id, length, flags = _unpack_header(payload)
    data = payload[HEADER_SIZE:]
    if not flags and can_id & _FAST_MASK == CAN_EFF_FLAG and length == len(data) <= 8:
        # the common case (an extended data frame, no flags): the same Message, built with fewer checks
        return can.Message(timestamp=time.time() if timestamp is None else timestamp,
                           arbitration_id=can_id & CAN_EFF_MASK, is_extended_id=True, dlc=length, data=data,
                           channel=channel, is_rx=True, check=False)
    is_fd = bool(flags & FLAG_FD)
    is_remote = bool(can_id & CAN_RTR_FLAG)
    if flags & ~(FLAG_FD | FLAG_BRS | FLAG_ESI):
        raise ValueError(f"zenoh CAN sample: unknown flags 0x{flags:02x}")
    if is_remote:
        if data or length > 8:
            raise ValueError("zenoh CAN sample: bad remote frame")
    elif length != len(data) or length > (64 if is_fd else 8):
        raise ValueError(f"zenoh CAN sample: length {length} does not match {len(data)} data bytes")
    extended = bool(can_id & CAN_EFF_FLAG)
    return can.Message(
        timestamp=time.time() if timestamp is None else timestamp,
        arbitration_id=can_id & (CAN_EFF_MASK if extended else CAN_SFF_MASK),
        is_extended_id=extended,
        is_remote_frame=is_remote,
        is_error_frame=bool(can_id & CAN_ERR_FLAG),
        is_fd=is_fd,
        bitrate_switch=bool(flags & FLAG_BRS),
        error_state_indicator=bool(flags & FLAG_ESI),
        dlc=length,
        data=None if is_remote else data,
        channel=channel,
        is_rx=True,
        check=False,
    )


def _rx_message(t: float, aid: int, data: bytes, channel: str | None) -> can.Message:
    """A received extended data frame: what ``can.Message(timestamp=t, arbitration_id=aid,
    is_extended_id=True, dlc=len(data), data=data, channel=channel, is_rx=True, check=False)`` makes, every
    slot set directly (the constructor's keyword handling is most of its cost; one per frame received)."""
    return extended_message(aid, data, channel, t, True)


def unpack_frames(payload: bytes, channel: str | None = None, timestamp: float | None = None
                  ) -> tuple[list[can.Message], bool]:
    """Every frame of a sample (one, or several back to back), in order; True if the sample had a part that
    does not parse (the frames before it are returned, the rest is dropped)."""
    n = len(payload)
    if n < HEADER_SIZE:
        return [], True
    t = time.time() if timestamp is None else timestamp
    out: list[can.Message] = []
    off = 0
    while off < n:
        if n - off < HEADER_SIZE:
            return out, True
        can_id, length, flags = _unpack_header(payload, off)
        end = off + HEADER_SIZE + length
        if not flags and can_id & _FAST_MASK == CAN_EFF_FLAG and length <= 8 and end <= n:
            out.append(_rx_message(t, can_id & CAN_EFF_MASK, payload[off + HEADER_SIZE:end], channel))
            off = end
            continue
        if can_id & CAN_RTR_FLAG and not flags & FLAG_FD:
            end = off + HEADER_SIZE  # a remote frame carries no data bytes, only its DLC
        if end > n:
            return out, True
        try:
            out.append(unpack_frame(payload[off:end], channel, t))
        except ValueError:
            return out, True
        off = end
    return out, False


class ZenohBus(can.BusABC):
    """A CAN bus over Zenoh (python-can interface ``zenoh``).

    :param channel: the bus name, one key chunk (``vcan0``, ``n2k``, ...); default ``vcan0``.
    :param mode: ``auto`` (default), ``peer``, ``client`` or ``router`` (see `bus.transports.zenoh_config`).
    :param endpoint: in ``auto`` mode without listen/connect: listen here as a router if possible, else
        connect to it as a client (default ``tcp/127.0.0.1:7447``).
    :param listen: endpoint(s) to listen on, comma-separated (``tcp/127.0.0.1:7447``).
    :param connect: endpoint(s) to connect to, comma-separated.
    :param config: a Zenoh JSON5 configuration file used as the base instead of the loopback defaults.
    :param key_prefix: key-expression prefix, default ``stand/can``.
    :param receive_own_messages: also receive the frames this bus sends (default False).
    :param rx_queue_size: bound of the receive queue, in samples (0 = unbounded); when full, new ones are
        dropped and counted in ``stats["rx_overflow"]``.
    :param connect_timeout: seconds to keep retrying to reach a router in client mode.
    :param express: True sends each frame by itself, from the caller's thread. The default False hands
        frames to Zenoh's transmit queue, which sends at once when the link is idle and batches a burst:
        on this machine a put costs about 5 us instead of 20-50 us, and two-process round trips and
        lockstep ticks came out better too (bench/bench_zenoh.py measures both).
    :param batch: True (default) sends the frames held between `hold()` and `flush()` as one sample; False
        one sample per frame (for a Zenoh subscriber of your own that reads a single frame per sample).
        Receiving takes both. The default comes from the environment variable ``STAND_ZENOH_BATCH``
        (``0`` / ``1``) when it is set, so that a whole stand (its processes inherit it) can be switched.
    :param session: ``shared`` (default): every handle of this process opened with the same session
        arguments (mode, endpoints, file), CAN buses and NMEA ports alike, shares one Zenoh session, so
        that what they send reaches other processes in the order it was sent; they get each other's frames
        in-process, at the moment of sending. ``own``: a session of its own (the layout before; frames of
        two handles can then arrive reordered at another process: docs/transports.md).
    """

    def __init__(
        self,
        channel: Any = DEFAULT_CHANNEL,
        can_filters: CanFilters | None = None,
        *,
        mode: str = "auto",
        endpoint: str | None = None,
        listen: str | list[str] | None = None,
        connect: str | list[str] | None = None,
        config: str | None = None,
        key_prefix: str = DEFAULT_KEY_PREFIX,
        receive_own_messages: bool | str = False,
        rx_queue_size: int = 0,
        connect_timeout: float = 3.0,
        express: bool | str = False,
        batch: bool | str | None = None,
        session: str = "shared",
        **kwargs: Any,
    ) -> None:
        if channel is None or channel == "":
            channel = DEFAULT_CHANNEL
        try:
            self._channel = check_key_chunk(str(channel), "zenoh CAN channel")
            self._key = f"{check_key_prefix(key_prefix)}/{self._channel}"
            self.receive_own_messages = as_bool(receive_own_messages)
            self.express = as_bool(express)
            self.batch = as_bool(os.environ.get(BATCH_ENV, "1") if batch is None else batch)
            self.session_mode = check_session_mode(session)
            shared: SharedSession | None = None
            if self.session_mode == "shared":
                shared = acquire_session(mode, listen, connect, config, float(connect_timeout), endpoint)
                zs, link = shared.session, shared.link
            else:
                zs, link = open_session(mode, listen, connect, config, float(connect_timeout), endpoint)
        except (ZenohConfigError, ConnectionError) as exc:
            raise can.CanInitializationError(str(exc)) from exc
        self._shared = shared
        self._group: LocalMembers | None = None  # the other handles on this key of the shared session
        self._session: zenoh.Session | None = zs
        self.link: ZenohLink = link
        # received samples wait here as (arrival time, payload bytes): a C-level queue (no Python-level lock
        # or condition, cheap to wake from the Zenoh thread); they are parsed by the reading thread
        self._rx: queue.SimpleQueue[tuple[float, Any]] = queue.SimpleQueue()
        self._rx_max = max(0, int(rx_queue_size))
        self._lock = threading.Lock()
        self._held: list[bytes] | None = None
        self._pending: deque[can.Message] = deque()  # the rest of a multi-frame sample (reading thread only)
        self.stats: dict[str, int] = {"tx": 0, "tx_samples": 0, "rx": 0, "rx_malformed": 0, "rx_overflow": 0,
                                      "rx_packed": 0}
        self.channel_info = f"Zenoh CAN channel {self._channel!r} on key {self._key} ({link.describe()})"
        try:
            self._publisher = zs.declare_publisher(
                self._key,
                express=self.express,
                congestion_control=zenoh.CongestionControl.BLOCK,
                allowed_destination=zenoh.Locality.REMOTE,
            )
            self._subscriber = zs.declare_subscriber(
                self._key, self._on_sample, allowed_origin=zenoh.Locality.REMOTE
            )
            self._put = self._publisher.put
        except zenoh.ZError as exc:
            self._close_session()
            raise can.CanInitializationError(f"zenoh declaration on {self._key} failed: {exc}") from exc
        try:
            super().__init__(channel=self._channel, can_filters=can_filters, **kwargs)
        except Exception:
            self._close_session()
            raise
        if shared is not None:
            self._group = shared.join(self._key, self._deliver_local)

    def _close_session(self) -> None:
        session, self._session = self._session, None
        if self._shared is not None:
            self._shared.leave(self._key, self._deliver_local)
            release_session(self._shared)
        elif session is not None:
            try:
                session.close()
            except Exception as exc:  # pragma: no cover
                log.debug("zenoh session close: %s", exc)

    # -- receive ---------------------------------------------------------------------------------------
    def _on_sample(self, sample: zenoh.Sample) -> None:
        """Runs on a Zenoh thread: stamp and hand over (the reading thread parses); as short as can be, so
        that the thread holds the GIL as briefly as possible."""
        if self._rx_max and self._rx.qsize() >= self._rx_max:
            with self._lock:
                self.stats["rx_overflow"] += 1
            return
        self._rx.put((time.time(), sample.payload.to_bytes()))  # no Zenoh object outlives the callback

    def _deliver_local(self, t: float, payload: bytes) -> None:
        """A sample sent by another handle of the shared session (this process), as Zenoh would bring it
        from another session."""
        if self._rx_max and self._rx.qsize() >= self._rx_max:
            with self._lock:
                self.stats["rx_overflow"] += 1
            return
        self._rx.put((t, payload))

    def _to_siblings(self, payload: bytes) -> None:
        group = self._group
        if group is not None and len(group.members) > 1:
            t = time.time()
            me = self._deliver_local
            for deliver in group.members:
                if deliver != me:
                    deliver(t, payload)

    def _enqueue(self, msg: can.Message) -> None:
        """A frame of our own (``receive_own_messages``), already a Message."""
        if self._rx_max and self._rx.qsize() >= self._rx_max:
            with self._lock:
                self.stats["rx_overflow"] += 1
            return
        self._rx.put((msg.timestamp, msg))

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if self._is_shutdown:
            raise can.CanOperationError("the zenoh bus is shut down")
        pending = self._pending
        if pending:
            return pending.popleft(), False
        try:
            if timeout is None:
                t, payload = self._rx.get()
            elif timeout <= 0:
                t, payload = self._rx.get_nowait()
            else:
                t, payload = self._rx.get(True, timeout)
        except queue.Empty:
            return None, False
        stats = self.stats
        if isinstance(payload, can.Message):
            stats["rx"] += 1
            return payload, False
        msgs, bad = unpack_frames(payload, self._channel, t)  # one frame or a burst: the same cost for one
        if bad:
            stats["rx_malformed"] += 1
        if not msgs:
            return None, False  # BusABC.recv reads on until its timeout
        stats["rx"] += len(msgs)
        if len(msgs) > 1:
            self._pending.extend(msgs[1:])
        return msgs[0], False

    def recv_packed(self, timeout: float | None = 0.0) -> bytes | None:
        """The next received sample as it came: its frames back to back in the layout of the module
        docstring, without a `can.Message` per frame (for a reader that parses frames itself, such as the C
        node's host board: `autopilot run --firmware c`). None when nothing came within `timeout` s (None:
        wait). Frames already taken apart by `recv` (the rest of a sample) and own frames come back packed.
        It bypasses python-can's software filters (use `recv` on a filtered bus) and does not validate:
        the reader drops what does not parse. Counted in ``stats["rx_packed"]`` (samples)."""
        if self._is_shutdown:
            raise can.CanOperationError("the zenoh bus is shut down")
        pending = self._pending
        if pending:
            out = b"".join(pack_frame(m) for m in pending)
            pending.clear()
            return out
        try:
            if timeout is None:
                _t, payload = self._rx.get()
            elif timeout <= 0:
                _t, payload = self._rx.get_nowait()
            else:
                _t, payload = self._rx.get(True, timeout)
        except queue.Empty:
            return None
        self.stats["rx_packed"] += 1
        if isinstance(payload, can.Message):
            return pack_frame(payload)
        return bytes(payload)

    def recv_sample(self, timeout: float | None = 0.0) -> tuple[float, bytes] | None:
        """The next received sample as (arrival time, its frames back to back in the module docstring's
        layout), for a reader that takes frames apart itself and makes a `can.Message` only of the frames it
        keeps (the plant node's lockstep dispatch: `PlantNode.dispatch`). `recv_packed` with the arrival
        time a `recv` would have stamped on each frame; the same rules (no software filters, no validation,
        `stats["rx_packed"]`)."""
        if self._is_shutdown:
            raise can.CanOperationError("the zenoh bus is shut down")
        pending = self._pending
        if pending:
            t0 = pending[0].timestamp
            out = b"".join(pack_frame(m) for m in pending)
            pending.clear()
            return t0, out
        rx = self._rx
        try:
            if timeout is None:
                t, payload = rx.get()
            elif timeout <= 0:
                if rx.empty():  # the lockstep reader asks often when nothing is there: no exception then
                    return None
                t, payload = rx.get_nowait()
            else:
                t, payload = rx.get(True, timeout)
        except queue.Empty:
            return None
        self.stats["rx_packed"] += 1
        if isinstance(payload, can.Message):
            return t, pack_frame(payload)
        return t, bytes(payload)

    @property
    def rx_channel(self) -> str:
        """The channel name received frames carry (`can.Message.channel`)."""
        return self._channel

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """python-can's `BusABC.recv` without its generic loop when no filter is set (the nodes' case): the
        rest of a burst straight from `_pending`, else `_recv_internal` until a frame or the timeout. The
        same frames, in the same order, with the same timeout; with filters, `BusABC.recv` itself."""
        if self._filters is not None:
            return super().recv(timeout)
        pending = self._pending
        if pending and not self._is_shutdown:
            msg = pending.popleft()
        else:
            start = time.time()
            left = timeout
            while True:
                got, _ = self._recv_internal(left)
                if got is not None:
                    msg = got
                    break
                if timeout is not None:
                    left = timeout - (time.time() - start)
                    if left <= 0:
                        return None
        if _CAN_LOG.isEnabledFor(self.RECV_LOGGING_LEVEL):
            _CAN_LOG.log(self.RECV_LOGGING_LEVEL, "Received: %s", msg)
        return msg

    # -- send ------------------------------------------------------------------------------------------
    def send_packed(self, payload: bytes, frames: int) -> None:
        """Send `frames` frames already packed back to back (the module docstring's layout) as one sample
        (or into the frames held by `hold()`); the counterpart of `recv_packed`. With ``batch=False`` the
        frames still leave as one sample (the caller packed them so)."""
        if self._is_shutdown:
            raise can.CanOperationError("the zenoh bus is shut down")
        if not payload:
            return
        self._send_payload(payload, frames)
        if self.receive_own_messages:
            own, _bad = unpack_frames(payload, self._channel)
            for m in own:
                m.is_rx = False
                self._enqueue(m)

    def send_frame(self, arbitration_id: int, data: bytes) -> bool:
        """Send an extended data frame (29-bit `arbitration_id`, at most 8 `data` bytes) given as its parts,
        without a `can.Message`: the same sample bytes as `send` of that frame, held by `hold()` like it.
        False (nothing sent) when this bus also receives its own frames (they come back as Messages): the
        caller sends a `can.Message` instead. The nodes' frames take this path when nothing observes them
        (`bus.observed.ObservedBus.send_frame`, `bus.n2k.node.N2kNode`)."""
        if self._is_shutdown:
            raise can.CanOperationError("the zenoh bus is shut down")
        if self.receive_own_messages:
            return False
        self._send_payload(_pack_header((arbitration_id & CAN_EFF_MASK) | CAN_EFF_FLAG, len(data), 0) + data,
                           1)
        return True

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self._is_shutdown:
            raise can.CanOperationError("the zenoh bus is shut down")
        payload = pack_frame(msg)
        self._send_payload(payload, 1)
        if self.receive_own_messages:
            own = unpack_frame(payload, self._channel)
            own.is_rx = False
            self._enqueue(own)

    def _send_payload(self, payload: bytes, frames: int) -> None:
        """`frames` packed frames as one sample (or into the frames held by `hold()`), counted."""
        if self._held is not None:
            self._held.append(payload)
            return
        try:
            self._put(payload)
        except zenoh.ZError as exc:
            raise can.CanOperationError(f"zenoh put on {self._key} failed: {exc}") from exc
        group = self._group
        if group is not None and len(group.members) > 1:
            self._to_siblings(payload)
        self.stats["tx"] += frames
        self.stats["tx_samples"] += 1

    def hold(self) -> None:
        """Hold the frames sent from now on until `flush()`, which sends them as one sample (a tick's burst:
        one put, one wake-up of the receiving thread instead of one per frame; candump and python-can's
        tools on the receiving side still get every frame, in order). Nothing is held until this is
        called."""
        if self._held is None:
            self._held = []

    def flush(self) -> None:
        """Send the held frames, in order, as one sample (`batch`; else one each), and stop holding."""
        held, self._held = self._held, None
        if not held:
            return
        put = self._put
        group = self._group
        siblings = group is not None and len(group.members) > 1
        try:
            if self.batch:
                sample = held[0] if len(held) == 1 else b"".join(held)
                put(sample)
                if siblings:
                    self._to_siblings(sample)
            else:
                for payload in held:
                    put(payload)
                    if siblings:
                        self._to_siblings(payload)
        except zenoh.ZError as exc:
            raise can.CanOperationError(f"zenoh put on {self._key} failed: {exc}") from exc
        self.stats["tx"] += len(held)
        self.stats["tx_samples"] += 1 if self.batch else len(held)

    def wait_for_receivers(self, timeout: float = 2.0) -> bool:
        """Wait until some other bus subscribes to this channel (Zenoh matching status, or another handle
        of the shared session in this process); True if one does.

        Useful before the first frame of a run: frames sent while nobody listens are gone, as on CAN.
        """
        self._check_if_open()
        deadline = time.monotonic() + timeout
        while True:
            group = self._group
            if group is not None and len(group.members) > 1:
                return True
            try:
                status: Any = self._publisher.matching_status
                if bool(getattr(status, "matching", status)):
                    return True
            except zenoh.ZError:  # pragma: no cover
                return False
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.005)

    # -- life cycle ------------------------------------------------------------------------------------
    def _check_if_open(self) -> None:
        if self._is_shutdown:
            raise can.CanOperationError("the zenoh bus is shut down")

    def shutdown(self) -> None:
        if self._is_shutdown:
            return
        super().shutdown()
        if self._session is None:
            return
        if self._shared is not None:
            self._shared.leave(self._key, self._deliver_local)
        for entity in (self._subscriber, self._publisher):
            try:
                entity.undeclare()
            except Exception:  # pragma: no cover - already gone with the session
                pass
        self._close_session()

    @staticmethod
    def _detect_available_configs() -> list[can.typechecking.AutoDetectedConfig]:
        """The default loopback channel (Zenoh has no registry of channels to list without a session)."""
        return [{"interface": "zenoh", "channel": DEFAULT_CHANNEL}]
