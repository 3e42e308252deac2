"""The compiled frame path (issue 17): the typed bus modules built with mypyc, optional, the pure path kept.

    .venv/bin/python -m bus.native_cli build     # compile MODULES in place (scripts/setup does it)
    .venv/bin/python -m bus.native_cli status    # which modules are loaded compiled (--json)
    .venv/bin/python -m bus.native_cli clean     # remove the compiled modules: the pure-Python path
    STAND_PURE_PYTHON=1 ...                      # run on the pure-Python source although a build is there

mypyc compiles the modules' own source (type hints and all) to C extensions that sit beside the `.py`
files (`bus/n2k/pgns.cpython-311-x86_64-linux-gnu.so`, with mypyc's runtime for the group in
`bus/_native__mypyc...so`); Python imports an extension before the source of the same name. Nothing else
changes: the same code runs compiled or not, so a machine without a C compiler (or without mypy) runs the
pure path; a build whose sources changed since (`bus/_native.json` holds their digests) is not used (the
pure path again, until the next build). `tests/bus/test_native.py` checks that the two give the same
results (every PGN of the table encoded and decoded, fast packets split and reassembled, identifiers,
System Time, bad input refused alike).

The choice of mypyc (issue 17 asked to measure mypyc, Cython, or C shared with the MCU port): the modules
are already typed and mypy-clean, so mypyc builds them as they are (no second source to keep equal, which
Cython's `.pyx` or a C codec would be); `bench/bench_codec.py` prints the compiled and the pure path side
by side.
"""

from __future__ import annotations

import hashlib
import importlib.abc
import importlib.machinery
import importlib.util
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parent.parent
PURE_ENV = "STAND_PURE_PYTHON"
GROUP = "bus._native"  # mypyc's shared runtime of the group: bus/_native__mypyc.*.so
STAMP = ROOT / "bus" / "_native.json"  # the build's sources (sha-256): a source changed since -> pure path

#: the bus modules of the frame path that are compiled (the hot ones of a stand tick, docs/stand.md)
BUS_MODULES: tuple[str, ...] = (
    "bus.can_message",
    "bus.n2k.ids",
    "bus.n2k.pgns",
    "bus.n2k.fastpacket",
    "bus.n2k.node",
    "bus.n2k.systime",
    "bus.observed",
    "bus.transports.nmea_ports.framing",
    "bus.nmea0183_text",
)


def _project_modules() -> tuple[str, ...]:
    """The rest of a stand tick's Python work that the same build compiles (issue 17 item 1): named by the
    project, not by `bus` (which imports no other part), in pyproject.toml's `[tool.steering-stand.native]
    modules`; without the file (an installed copy), the modules a build recorded in its stamp."""
    import json

    try:
        import tomllib

        with open(ROOT / "pyproject.toml", "rb") as fh:
            got = tomllib.load(fh)["tool"]["steering-stand"]["native"]["modules"]
        return tuple(str(m) for m in got)
    except (OSError, KeyError, TypeError, ValueError):
        pass
    try:
        return tuple(m for m in json.loads(STAMP.read_text()) if m not in BUS_MODULES)
    except (OSError, ValueError):
        return ()


#: every compiled module: the bus's and the project's
MODULES: tuple[str, ...] = BUS_MODULES + _project_modules()


def source(module: str) -> Path:
    return ROOT.joinpath(*module.split(".")).with_suffix(".py")


def extensions(module: str) -> list[Path]:
    """The compiled files of `module` on disk (none: the pure path)."""
    p = source(module)
    return sorted(p.parent.glob(p.stem + ".cpython-*.so")) + sorted(p.parent.glob(p.stem + ".*.pyd"))


def is_compiled(mod: ModuleType) -> bool:
    return not str(getattr(mod, "__file__", "") or "").endswith(".py")


def pure_requested() -> bool:
    return os.environ.get(PURE_ENV, "") not in ("", "0")


class _PureFinder(importlib.abc.MetaPathFinder):
    """Finds the `.py` source of the compiled modules (ahead of the path finder, which prefers the `.so`)."""

    def find_spec(self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
                  ) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MODULES:
            return None
        return importlib.util.spec_from_file_location(fullname, source(fullname))


def digests() -> dict[str, str]:
    return {m: hashlib.sha256(source(m).read_bytes()).hexdigest() for m in MODULES}


def stale() -> bool:
    """True if there is a build but a module's source changed since (or the module list did): the compiled
    modules would not be the source, so the pure path is used until `build` runs again."""
    import json

    try:
        built = json.loads(STAMP.read_text())
    except (OSError, ValueError):
        return True
    return bool(built != digests())


def select() -> None:
    """Called by `bus/__init__.py` when a build is there or the pure path is asked for."""
    if pure_requested() or stale():
        install_pure()


def install_pure() -> None:
    """Import the pure-Python source of `MODULES` from now on (before any of them is imported)."""
    if not any(isinstance(f, _PureFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _PureFinder())


def load_pure(module: str) -> ModuleType:
    """A second copy of `module` run from its `.py` source, as `<module>__pure` (side-by-side benches and
    the equality tests, in a process whose `module` is compiled)."""
    name = module + "__pure"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, source(module))
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def status() -> dict[str, object]:
    """Which modules are loaded compiled in this process (imports them)."""
    import importlib

    loaded = {m: is_compiled(importlib.import_module(m)) for m in MODULES}
    return {"pure_requested": pure_requested(), "built": all(extensions(m) for m in MODULES),
            "stale": STAMP.exists() and stale(), "compiled": loaded}


def clean() -> list[Path]:
    """Remove every compiled module under bus/ (also of modules no longer in `MODULES`) and those of
    `MODULES` elsewhere."""
    gone = sorted((ROOT / "bus").rglob("*.cpython-*.so")) + sorted((ROOT / "bus").rglob("*.pyd"))
    gone += [p for m in MODULES if not m.startswith("bus.") for p in extensions(m)]
    gone += [STAMP] if STAMP.exists() else []
    for p in gone:
        p.unlink()
    return gone


def build(opt_level: str = "3") -> list[Path]:
    """Compile `MODULES` with mypyc, in place. Raises on failure (no compiler, no mypy): the caller
    decides."""
    import json
    import shutil
    import tempfile

    from mypyc.build import mypycify  # mypy's compiler (the test extras install mypy)
    from setuptools import Distribution

    clean()
    paths = [str(source(m).relative_to(ROOT)) for m in MODULES]
    cwd = os.getcwd()
    os.chdir(ROOT)  # mypycify names the modules after their paths
    try:
        with tempfile.TemporaryDirectory(prefix="stand-native-") as tmp:
            exts = mypycify(paths, opt_level=opt_level, group_name=GROUP, target_dir=str(Path(tmp) / "c"))
            dist = Distribution({"name": "steering-stand-native", "ext_modules": exts})
            cmd = dist.get_command_obj("build_ext")
            cmd.inplace = True  # type: ignore[attr-defined]
            cmd.build_temp = str(Path(tmp) / "temp")  # type: ignore[attr-defined]
            cmd.build_lib = str(Path(tmp) / "lib")  # type: ignore[attr-defined]
            dist.run_command("build_ext")
            shutil.rmtree(Path(tmp) / "c", ignore_errors=True)
    finally:
        os.chdir(cwd)
    STAMP.write_text(json.dumps(digests(), indent=1) + "\n")
    return [p for m in MODULES for p in extensions(m)]
