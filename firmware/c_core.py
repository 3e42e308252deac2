"""The C firmware core in-process: ``CCoreStep(cfg, boot_alarms).step(cfg, st, inp, out)`` (``--core c``).

The same call as ``firmware.core.autopilot.step`` (and ``firmware.twin_core.TwinCore.step``), stepping the C
port (``firmware/c/ap_core.c``, built as ``firmware/c/build/host/libapcore.so`` by ``make lib``, on demand)
through ctypes. The C port is bit-exact with the Python core (``firmware/c/run-equivalence``), so a stand run
on it writes the same run folder as one on the Python core, only faster: it is the software-in-the-loop of
the production code.

The records are the library's own (``firmware.c.harness``: their layouts are read from the library's
descriptor tables, never restated here), allocated once: the node adopts them as its ``Inputs``,
``Outputs`` and ``State`` (``CCoreStep.records``, ``AutopilotNode(records=...)``), so the HAL's
``InputLatch.fill`` writes the C inputs directly and the HAL reads the C outputs directly: a tick is one
ctypes call with pre-bound addresses, no copy. Called with other records (a Python ``Inputs``), the step
copies the inputs in and the outputs out, field by field.

Which core a name means (``resolve``): ``c`` the C build (an error if it cannot build), ``python`` the
Python integer core (``firmware/core``, the reference), ``twin`` the float twin, ``fixed`` (the default, and
the old name of the integer core) the C build when it builds, else the Python core with a notice.
"""

from __future__ import annotations

import ctypes
import fcntl
from dataclasses import dataclass
from typing import Any

from firmware.core import io as cio

#: the names `--core` takes (autopilot run, stand run, stand crossing, a scenario's [autopilot] core)
CORES = ("fixed", "c", "python", "twin")
CORE_HELP = ("autopilot core: c (the integer core compiled from firmware/c, in-process through ctypes) | "
             "python (the integer core in Python, firmware/core: the reference) | twin (the float twin) | "
             "fixed (default: c when it builds, else python with a notice)")

_loaded: Any = None  # the loaded firmware.c.harness.CCore (one per process)
_load_error: str | None = None


class CoreUnavailable(RuntimeError):
    """The C core could not be built or loaded (the message is one line)."""


def _one_line(text: str) -> str:
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    for ln in lines:  # the compiler's first error says the most
        if "error" in ln.lower() and not ln.startswith("make"):
            return ln[:200]
    return (lines[0] if lines else text)[:200]


def load_core() -> Any:
    """The C core's shared library, built on demand (``make -C firmware/c lib``, under a file lock so that
    processes starting together do not build over each other) and loaded once per process. Its records are
    checked field for field against the Python core's (``equivalence.check_layout``: the same names in the
    same order; the types come from the library's descriptors). Raises ``CoreUnavailable``."""
    global _loaded, _load_error
    if _loaded is not None:
        return _loaded
    if _load_error is not None:
        raise CoreUnavailable(_load_error)
    from firmware.c import harness
    from firmware.c.equivalence import check_layout

    try:
        harness.BUILD.mkdir(parents=True, exist_ok=True)
        with open(harness.BUILD / ".lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            harness.make("lib")
            core = harness.CCore(harness.LIB_PATH)
        check_layout(core)
    except harness.BuildError as exc:
        _load_error = f"the C core did not build ({_one_line(str(exc))})"
    except (OSError, AssertionError) as exc:
        _load_error = f"the C core did not load ({_one_line(str(exc))})"
    if _load_error is not None:
        raise CoreUnavailable(_load_error)
    _loaded = core
    return core


@dataclass(frozen=True)
class Resolved:
    """What a core name means on this machine now: the build that steps (``c``, ``python`` or ``twin``),
    and a one-line notice when the default fell back to the Python core."""

    build: str
    notice: str | None = None


def resolve(core: str) -> Resolved:
    """``c`` (raises ``CoreUnavailable``), ``python``, ``twin``, or ``fixed``: ``c`` if it builds, else
    ``python`` with the reason as a notice."""
    if core in ("python", "twin"):
        return Resolved(core)
    if core == "c":
        load_core()
        return Resolved("c")
    if core != "fixed":
        raise ValueError(f"core {core!r}: one of {', '.join(CORES)}")
    try:
        load_core()
    except CoreUnavailable as exc:
        return Resolved("python", f"{exc}: the Python core ran instead (bit-exact, slower)")
    return Resolved("c")


def _copy_into(rec: Any, dst: Any, src: Any) -> None:
    for f in rec.fields:
        setattr(dst, f.name, getattr(src, f.name))


class CCoreStep:
    """The C core's records and its step. ``records`` = (Inputs, Outputs, State) as ctypes structures for
    the node to adopt; ``step(cfg, st, inp, out)`` the step call (``cfg`` must be the one given here, or one
    equal to it: a different object is converted again; ``st`` is ignored unless it is the C state: the C
    state is the record in ``records``)."""

    def __init__(self, cfg: cio.Config, boot_alarms: int = 0) -> None:
        from firmware.c.equivalence import out_of_type, py_values

        core = load_core()
        self.core = core
        vals = py_values(core.config, cfg)
        bad = out_of_type(core.config, vals)
        if bad:
            raise CoreUnavailable(f"the configuration does not fit the C record: {', '.join(bad[:3])}")
        self._cfg = cfg
        self.c_cfg = core.config.from_values(vals)
        self.c_st = core.reset(self.c_cfg, boot_alarms)
        # the power-on values of the Python records (all zero today; taken from them, not assumed)
        self.c_inp = core.inputs.from_values(py_values(core.inputs, cio.Inputs()))
        self.c_out = core.outputs.from_values(py_values(core.outputs, cio.Outputs()))
        self.records = (self.c_inp, self.c_out, self.c_st)
        fn = core.lib.ap_step
        fn.argtypes = [ctypes.c_void_p] * 4
        fn.restype = None
        self._call = fn
        self._args = tuple(ctypes.addressof(x) for x in (self.c_cfg, self.c_st, self.c_inp, self.c_out))

    def step(self, cfg: cio.Config, st: Any, inp: Any, out: Any) -> None:
        """One control tick of the C core, the same call as ``firmware.core.autopilot.step``."""
        if cfg is not self._cfg:
            self.__init_cfg(cfg)
        if inp is not self.c_inp:
            _copy_into(self.core.inputs, self.c_inp, inp)
        self._call(*self._args)
        if out is not self.c_out:
            _copy_into(self.core.outputs, out, self.c_out)

    def __init_cfg(self, cfg: cio.Config) -> None:
        from firmware.c.equivalence import py_values

        ctypes.memmove(ctypes.addressof(self.c_cfg),
                       ctypes.addressof(self.core.config.from_values(py_values(self.core.config, cfg))),
                       ctypes.sizeof(self.c_cfg))
        self._cfg = cfg
