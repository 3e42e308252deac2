"""Issue 14 item 6: the HAL sends the core's alarm states as IEC 62288 / BAM alerts do. A fault raised and
gone with nobody acknowledging it shows its clear on the wire: 65300 `alarms` drops the bit while
`alarmsUnacked` keeps it (rectified-unacknowledged), and ALR says condition V, acknowledged V."""

from __future__ import annotations

from coresim import Driver

from bus.n2k import proprietary
from firmware.core import io
from firmware.hal import outputs


def _ext(out: io.Outputs) -> tuple[int, int]:
    d = proprietary.decode_status(outputs.status_ext_payload(out))  # the HAL's 65300, decoded
    assert d is not None
    return d["alarms"], d["alarmsUnacked"]


def test_a_fault_gone_unacknowledged_is_rectified_on_65300_and_alr() -> None:
    to = io.ALARM_TASK_OVERRUN
    bit = to.bit_length() - 1
    d = Driver()
    d.run(2)
    alr = outputs.AlarmTracker()
    sent = outputs.alr_sentence
    raised = d.tick(overrun=1)
    assert _ext(raised) == (to, to)  # active, unacknowledged
    assert alr.changes(1.0, raised.alarms, raised.alarms_unacked) == [sent(1.0, bit, True, False)]
    gone = d.tick()
    assert _ext(gone) == (0, to)  # rectified, unacknowledged (before: (to, to) until an acknowledge)
    assert alr.changes(2.0, gone.alarms, gone.alarms_unacked) == [sent(2.0, bit, False, False)]
    acked = d.tick(io.CMD_ACK)
    assert _ext(acked) == (0, 0)
    assert alr.changes(3.0, acked.alarms, acked.alarms_unacked) == [sent(3.0, bit, False, True)]
