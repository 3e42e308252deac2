"""ctypes access to the C port: building it, loading it, and its records as Python data.

The C records (configuration, state, inputs, outputs) are described by the descriptor tables that the C
build expands from the field lists in ``ap_core.h`` (``ap_record.h``); this module reads those tables
from the shared library, so the Python side never restates a layout. The wire form (vector and output
files of ``ap_run``) is the fields in order, each element little-endian in its own size, no padding.
"""

from __future__ import annotations

import ctypes
import os
import struct
import subprocess
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

C_DIR = Path(__file__).resolve().parent
BUILD = C_DIR / "build"
LIB_PATH = BUILD / "host" / "libapcore.so"
HOST_RUNNER = BUILD / "host" / "ap_run"
SAN_RUNNER = BUILD / "san" / "ap_run"
M4_RUNNER = BUILD / "m4" / "ap_run.elf"

RECORD_NAMES = ("config", "state", "inputs", "outputs")

VEC_MAGIC = b"APVEC01\n"
OUT_MAGIC = b"APOUT01\n"


class BuildError(RuntimeError):
    """make failed (the message holds its output)."""


def make(*targets: str) -> None:
    """Run ``make -C firmware/c TARGETS`` (quietly); raise BuildError with make's output on failure."""
    proc = subprocess.run(
        ["make", "-s", "-C", str(C_DIR), *targets], capture_output=True, text=True, check=False
    )
    if proc.returncode != 0:
        raise BuildError(f"make {' '.join(targets)} failed:\n{proc.stdout}{proc.stderr}")


class _Field(ctypes.Structure):
    _fields_ = [
        ("name", ctypes.c_char_p),
        ("offset", ctypes.c_uint16),
        ("size", ctypes.c_uint8),
        ("is_signed", ctypes.c_uint8),
        ("count", ctypes.c_uint16),
    ]


class _Record(ctypes.Structure):
    _fields_ = [
        ("name", ctypes.c_char_p),
        ("fields", ctypes.POINTER(_Field)),
        ("n_fields", ctypes.c_uint16),
        ("struct_size", ctypes.c_uint16),
        ("wire_size", ctypes.c_uint16),
    ]


_CTYPES = {
    (1, True): ctypes.c_int8,
    (1, False): ctypes.c_uint8,
    (2, True): ctypes.c_int16,
    (2, False): ctypes.c_uint16,
    (4, True): ctypes.c_int32,
    (4, False): ctypes.c_uint32,
    (8, True): ctypes.c_int64,
    (8, False): ctypes.c_uint64,
}
_STRUCT = {1: "b", 2: "h", 4: "i", 8: "q"}


@dataclass(frozen=True)
class Field:
    name: str
    offset: int
    size: int
    signed: bool
    count: int  # 1: a scalar; N: an array member

    @property
    def lo(self) -> int:
        return -(1 << (8 * self.size - 1)) if self.signed else 0

    @property
    def hi(self) -> int:
        return (1 << (8 * self.size - 1)) - 1 if self.signed else (1 << (8 * self.size)) - 1


@dataclass(frozen=True)
class Record:
    """One C record: its fields, the ctypes struct mirroring it, and its wire form."""

    name: str
    fields: tuple[Field, ...]
    struct_size: int
    wire_size: int
    ctype: type[ctypes.Structure]
    wire: struct.Struct

    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)

    def to_values(self, obj: ctypes.Structure) -> tuple[int, ...]:
        """The record's elements, flattened in wire order (array members expanded)."""
        vals: list[int] = []
        for f in self.fields:
            v = getattr(obj, f.name)
            if f.count == 1:
                vals.append(int(v))
            else:
                vals.extend(int(x) for x in v)
        return tuple(vals)

    def from_values(self, vals: Sequence[int]) -> ctypes.Structure:
        obj = self.ctype()
        i = 0
        for f in self.fields:
            if f.count == 1:
                setattr(obj, f.name, vals[i])
            else:
                arr = getattr(obj, f.name)
                for k in range(f.count):
                    arr[k] = vals[i + k]
            i += f.count
        return obj

    def pack(self, vals: Sequence[int]) -> bytes:
        return self.wire.pack(*vals)

    def unpack(self, data: bytes | memoryview) -> tuple[int, ...]:
        return self.wire.unpack(data)


def _record_from_c(desc: _Record) -> Record:
    fields = tuple(
        Field(
            name=desc.fields[i].name.decode(),
            offset=desc.fields[i].offset,
            size=desc.fields[i].size,
            signed=bool(desc.fields[i].is_signed),
            count=desc.fields[i].count,
        )
        for i in range(desc.n_fields)
    )
    ct_fields: list[tuple[str, object]] = []
    for f in fields:
        base = _CTYPES[(f.size, f.signed)]
        ct_fields.append((f.name, base if f.count == 1 else base * f.count))
    ctype = type(f"ap_{desc.name.decode()}_t", (ctypes.Structure,), {"_fields_": ct_fields})
    for f in fields:  # the natural C layout must be what ctypes computes
        if getattr(ctype, f.name).offset != f.offset:
            raise BuildError(f"{desc.name.decode()}.{f.name}: ctypes offset differs from C")
    if ctypes.sizeof(ctype) != desc.struct_size:
        raise BuildError(f"{desc.name.decode()}: ctypes size differs from C")
    fmt = "<" + "".join(
        (_STRUCT[f.size] if f.signed else _STRUCT[f.size].upper()) * f.count for f in fields
    )
    wire = struct.Struct(fmt)
    if wire.size != desc.wire_size:
        raise BuildError(f"{desc.name.decode()}: wire size differs from C")
    return Record(desc.name.decode(), fields, desc.struct_size, desc.wire_size, ctype, wire)


def records_of(lib: ctypes.CDLL) -> dict[str, Record]:
    """The records of a library that holds the descriptor tables (``ap_record_get``: libapcore.so, and
    libapapp.so, the C node on the host board), by name (``RECORD_NAMES``)."""
    get = lib.ap_record_get
    get.restype = ctypes.POINTER(_Record)
    get.argtypes = [ctypes.c_int]
    return {name: _record_from_c(get(i).contents) for i, name in enumerate(RECORD_NAMES)}


class CCore:
    """The C core in the shared library: its records, ``config_default`` and ``reset`` on ctypes records
    (``equivalence.Lockstep`` calls ``lib.ap_step`` directly)."""

    def __init__(self, lib_path: Path = LIB_PATH) -> None:
        self.lib = ctypes.CDLL(str(lib_path))
        recs = records_of(self.lib)
        self.config: Record = recs["config"]
        self.state: Record = recs["state"]
        self.inputs: Record = recs["inputs"]
        self.outputs: Record = recs["outputs"]
        self.lib.ap_step.restype = None
        self.lib.ap_reset.restype = None
        self.lib.ap_reset.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint8]
        self.lib.ap_config_default.restype = None

    def config_default(self) -> ctypes.Structure:
        cfg = self.config.ctype()
        self.lib.ap_config_default(ctypes.byref(cfg))
        return cfg

    def reset(self, cfg: ctypes.Structure, boot_alarms: int = 0) -> ctypes.Structure:
        st = self.state.ctype()
        self.lib.ap_reset(ctypes.addressof(cfg), ctypes.addressof(st), boot_alarms)
        return st


def load(build: bool = True) -> CCore:
    """Build (unless told not to) and load the host shared library."""
    if build:
        make("lib")
    return CCore(LIB_PATH)


def write_vectors(path: Path, core: CCore, inputs: Iterable[Sequence[int]],
                  config: Sequence[int] | None = None, boot_alarms: int = 0) -> int:
    """Write a vector file (``ap_run``'s input); ``config=None`` means the built-in default. Returns ticks."""
    body = bytearray()
    n = 0
    for vals in inputs:
        body += core.inputs.pack(vals)
        n += 1
    cfg = b"" if config is None else core.config.pack(config)
    with open(path, "wb") as fh:
        fh.write(VEC_MAGIC + struct.pack("<IIII", n, len(cfg), core.inputs.wire_size, boot_alarms))
        fh.write(cfg)
        fh.write(body)
    return n


@dataclass(frozen=True)
class Vectors:
    config: tuple[int, ...] | None  # None: the C build's default (gen/ap_tables.h)
    boot_alarms: int
    inputs: list[tuple[int, ...]]


def read_vectors(path: Path, core: CCore) -> Vectors:
    """A vector file's configuration, boot alarms and inputs per tick."""
    data = Path(path).read_bytes()
    if data[:8] != VEC_MAGIC:
        raise ValueError(f"{path}: not a vector file")
    n, cfg_bytes, in_bytes, boot = struct.unpack_from("<IIII", data, 8)
    if in_bytes != core.inputs.wire_size or cfg_bytes not in (0, core.config.wire_size):
        raise ValueError(f"{path}: record sizes do not match this build of the C core")
    pos = 24
    cfg = core.config.unpack(data[pos:pos + cfg_bytes]) if cfg_bytes else None
    pos += cfg_bytes
    if len(data) != pos + n * in_bytes:
        raise ValueError(f"{path}: truncated or overlong")
    ins = [core.inputs.unpack(data[pos + k * in_bytes: pos + (k + 1) * in_bytes]) for k in range(n)]
    return Vectors(cfg, boot, ins)


Tick = tuple[tuple[int, ...], tuple[int, ...]]


def read_outputs(path: Path, core: CCore) -> tuple[tuple[int, ...], list[Tick]]:
    """(state after reset, [(outputs, state) per tick]) of an ``ap_run`` output file."""
    data = Path(path).read_bytes()
    if data[:8] != OUT_MAGIC:
        raise ValueError(f"{path}: not an ap_run output file")
    n, out_b, st_b, _ = struct.unpack_from("<IIII", data, 8)
    if out_b != core.outputs.wire_size or st_b != core.state.wire_size:
        raise ValueError(f"{path}: record sizes do not match this build of the C core")
    pos = 24
    init = core.state.unpack(data[pos:pos + st_b])
    pos += st_b
    if len(data) != pos + n * (out_b + st_b):
        raise ValueError(f"{path}: truncated")
    ticks = []
    for _ in range(n):
        o = core.outputs.unpack(data[pos:pos + out_b])
        pos += out_b
        s = core.state.unpack(data[pos:pos + st_b])
        pos += st_b
        ticks.append((o, s))
    return init, ticks


def qemu_command(vectors: Path, output: Path, repeat: int = 1) -> list[str]:
    """The QEMU command line that runs the Cortex-M4 runner on mps2-an386 with semihosting."""
    args = ",".join(f"arg={a}" for a in ("ap_run", str(vectors), str(output), str(repeat)))
    return [
        "qemu-system-arm", "-M", "mps2-an386", "-nographic", "-monitor", "none", "-serial", "none",
        "-icount", "shift=0", "-semihosting-config", f"enable=on,target=native,{args}",
        "-kernel", str(M4_RUNNER),
    ]


def runner_env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=0")
    env.setdefault("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1")
    return env
