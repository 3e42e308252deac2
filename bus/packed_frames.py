"""The packed frame layout: CAN frames back to back as bytes, each a header and its data (all big-endian)::

    offset  size  field
    0       4     can_id: bits 0..28 identifier, bit 31 extended (EFF), bit 30 remote (RTR),
                  bit 29 error frame (ERR) -- the SocketCAN ``can_id`` layout
    4       1     data length in bytes (0..8, or 0..64 for CAN FD)
    5       1     flags: bit 0 CAN FD, bit 1 bit-rate switch (BRS), bit 2 error-state indicator (ESI)
    6       n     data

The one owner of that layout: a Zenoh sample's payload (`bus.transports.zenoh_bus`, which packs and parses
whole `can.Message`s), the plant node's own reading of a sample (`plant_emulator.node`), and the C host
board's packed queue in and out (`firmware.c_app`: `host_push_packed` / `host_take_packed`). No imports
beyond the standard library, so a reader does not load Zenoh to know the layout."""

from __future__ import annotations

import struct

CAN_EFF_FLAG = 0x80000000
CAN_RTR_FLAG = 0x40000000
CAN_ERR_FLAG = 0x20000000
CAN_EFF_MASK = 0x1FFFFFFF
CAN_SFF_MASK = 0x000007FF
#: the can_id bits that say what kind of frame it is (EFF, RTR, ERR): a plain extended data frame has EFF only
CAN_KIND_MASK = CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG

FLAG_FD = 0x01
FLAG_BRS = 0x02
FLAG_ESI = 0x04

#: a frame's header: can_id, length, flags
HEADER = struct.Struct(">IBB")
HEADER_SIZE = HEADER.size  # 6
