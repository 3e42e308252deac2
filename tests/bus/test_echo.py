"""bus.echo.EchoWatch: frames sent on one handle, ticked off when another handle sees them come back."""

from __future__ import annotations

import can

from bus.echo import EchoWatch


def _m(aid: int, data: bytes) -> can.Message:
    return can.Message(arbitration_id=aid, data=data)


def test_pending_until_every_copy_has_come_back():
    w = EchoWatch()
    assert not w and len(w) == 0
    w.sent(_m(0x09F10D23, b"\x01"))
    w.sent(_m(0x09F10D23, b"\x01"))  # the same frame twice: must come back twice
    w.sent(_m(0x09F10D23, b"\x02"))
    assert w and len(w) == 3
    w.seen(_m(0x09F10D23, b"\x03"))  # another frame: no effect
    w.seen(_m(0x09F10D24, b"\x01"))  # other identifier, same data: no effect
    assert len(w) == 3
    w.seen(_m(0x09F10D23, b"\x01"))
    w.seen(_m(0x09F10D23, b"\x02"))
    assert len(w) == 1 and w
    w.seen(_m(0x09F10D23, b"\x01"))
    assert not w and len(w) == 0
    w.seen(_m(0x09F10D23, b"\x01"))  # a third copy seen: nothing pending goes negative
    assert len(w) == 0


def test_clear_gives_up_waiting():
    w = EchoWatch()
    w.sent(_m(1, b""))
    w.clear()
    assert not w
