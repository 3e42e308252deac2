"""The PIL image's flash (issue 16 item 2): the board images carry no counter names (1.4 KB of strings:
the board prints the values in the order of AP_APP_COUNTERS, firmware/pil.py names them from
firmware/c/app/ap_app.h), and the names it gives are the host build's, in order, with and without the
NMEA 0183 port's counters."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from firmware import pil
from firmware.hal import c_node


def test_counter_names_from_the_header_are_the_host_builds(lib: Path) -> None:
    c = c_node.CNode()
    try:
        host = list(c.counters())  # the host library (AP_N0183=1): every counter, named by the C node
    finally:
        c.close()
    assert pil.app_counter_names(len(host)) == host
    port = {"heading.empty", "heading.nan", "heading.status", "rot.empty", "rot.nan", "rot.status",
            "stw.empty", "stw.nan"} | {n for n in host if n.startswith("n0183.")}
    assert pil.app_counter_names(len(host) - len(port)) == [n for n in host if n not in port]
    with pytest.raises(ValueError):
        pil.app_counter_names(len(host) + 1)


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None or shutil.which("make") is None,
                    reason="needs gcc-arm-none-eabi and make")
def test_the_images_carry_no_counter_names() -> None:
    subprocess.run(["make", "-s", "-C", str(pil.C_DIR), "pil", "stm32f4"], check=True, capture_output=True)
    for elf in (pil.IMAGE, pil.C_DIR / "build" / "stm32f4" / "autopilot.elf"):
        data = elf.read_bytes()
        assert b"n2k.fp_pool_full" not in data and b"accepted.route" not in data, elf
