"""The `can.Message` of an extended data frame, built with its slots set directly: the nodes' frames sent
(`bus.n2k.node.tx_message`) and the Zenoh transport's frames received (`bus.transports.zenoh_bus`) are
made here, one per frame, so the constructor's keyword handling (most of its cost) is paid by neither.
Compiled with the frame path (`bus.native.BUS_MODULES`); tests/bus/test_claim_node.py and
test_transport_zenoh.py check the result against python-can's constructor slot for slot."""

from __future__ import annotations

import can

__all__ = ["extended_message"]

_MESSAGE_SLOTS = {"arbitration_id", "bitrate_switch", "channel", "data", "dlc", "error_state_indicator",
                  "is_error_frame", "is_extended_id", "is_fd", "is_remote_frame", "is_rx", "timestamp"}
#: this python-can's `Message` has exactly the slots `extended_message` sets (else: its constructor)
LIGHT = set(getattr(can.Message, "__slots__", ())) - {"__weakref__"} == _MESSAGE_SLOTS
_new_object = object.__new__


def extended_message(aid: int, data: bytes, channel: str | None, timestamp: float,
                     is_rx: bool) -> can.Message:
    """What ``can.Message(timestamp=timestamp, arbitration_id=aid, is_extended_id=True, dlc=len(data),
    data=data, channel=channel, is_rx=is_rx, check=False)`` makes."""
    if not LIGHT:  # pragma: no cover - another python-can's Message: its constructor
        return can.Message(timestamp=timestamp, arbitration_id=aid, is_extended_id=True, dlc=len(data),
                           data=data, channel=channel, is_rx=is_rx, check=False)
    m: can.Message = _new_object(can.Message)
    m.timestamp = timestamp
    m.arbitration_id = aid
    m.is_extended_id = True
    m.is_remote_frame = False
    m.is_error_frame = False
    m.channel = channel
    m.is_fd = False
    m.is_rx = is_rx
    m.bitrate_switch = False
    m.error_state_indicator = False
    m.data = bytearray(data)
    m.dlc = len(data)
    return m
