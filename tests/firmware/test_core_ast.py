"""The core is integer-only: walk the AST of every core module."""

from __future__ import annotations

import ast
from pathlib import Path

import firmware.core

CORE = Path(firmware.core.__file__).resolve().parent
MODULES = sorted(CORE.glob("*.py"))
ALLOWED_ABSOLUTE = {"__future__", "typing"}
BANNED_NAMES = {"float", "math", "time", "round", "divmod", "pow", "list", "dict", "set", "bytearray", "open",
                "print", "input", "eval", "exec", "complex"}


def _violations(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), str(path))
    bad: list[str] = []
    for node in ast.walk(tree):
        where = f"{path.name}:{getattr(node, 'lineno', 0)}"
        if isinstance(node, ast.Constant) and isinstance(node.value, (float, complex)):
            bad.append(f"{where}: float literal {node.value!r}")
        elif isinstance(node, (ast.BinOp, ast.AugAssign)) and isinstance(node.op, ast.Div):
            bad.append(f"{where}: true division '/'")
        elif isinstance(node, (ast.BinOp, ast.AugAssign)) and isinstance(node.op, (ast.FloorDiv, ast.Mod)):
            # floor division and modulo differ from C on negative operands: only fixed.div_trunc may use
            # them, on non-negative operands
            if path.name != "fixed.py":
                bad.append(f"{where}: '//' or '%' outside fixed.py")
        elif isinstance(node, (ast.BinOp, ast.AugAssign)) and isinstance(node.op, ast.Pow):
            bad.append(f"{where}: '**'")
        elif isinstance(node, ast.Name) and node.id in BANNED_NAMES:
            bad.append(f"{where}: name {node.id}")
        elif isinstance(node, ast.Attribute) and node.attr in ("append", "extend", "insert", "setdefault"):
            bad.append(f"{where}: growing container .{node.attr}")
        elif isinstance(node, (ast.List, ast.Dict, ast.Set, ast.ListComp, ast.DictComp, ast.SetComp,
                               ast.GeneratorExp, ast.Lambda, ast.Yield, ast.Try, ast.With, ast.Global)):
            bad.append(f"{where}: {type(node).__name__}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name not in ALLOWED_ABSOLUTE and not alias.name.startswith("firmware.core"):
                    bad.append(f"{where}: import {alias.name}")
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0 and node.module not in ALLOWED_ABSOLUTE and not (
                node.module or ""
            ).startswith("firmware.core"):
                bad.append(f"{where}: from {node.module} import")
    return bad


def test_core_modules_found() -> None:
    names = {p.name for p in MODULES}
    assert {"fixed.py", "io.py", "autopilot.py", "pid.py", "bank.py", "angle.py"} <= names


def test_core_is_integer_only() -> None:
    bad = [v for p in MODULES for v in _violations(p)]
    assert bad == []


def test_checker_catches_violations(tmp_path: Path) -> None:
    src = tmp_path / "bad.py"
    src.write_text("import math\nimport time\nx = 1.5\ny = 3 / 2\nz = float(2)\nw = 7 // 2\nq = [1]\n")
    bad = _violations(src)
    kinds = " ".join(bad)
    needles = ("import math", "import time", "float literal", "true division", "name float", "'//'", "List")
    for needle in needles:
        assert needle in kinds, needle


def test_records_are_slotted_ints() -> None:
    from firmware.core.io import Config, Inputs, Outputs, State

    for cls in (Inputs, Outputs, State, Config):
        obj = cls()
        assert not hasattr(obj, "__dict__")
        for name in cls.__slots__:
            v = getattr(obj, name)
            if isinstance(v, tuple):
                assert all(type(x) is int for x in v), name
            else:
                assert type(v) is int, (cls.__name__, name)


def test_state_fits_ram_budget() -> None:
    """The C struct of State (its field types in ap_core.h, C alignment) must fit issue 12's 256 bytes.
    264 B after changes 14, 17 and 18; corebudget put TRIAL's tcnt beside the int32s before wn (no padding
    before the int64s) and cand_ticks, freeze_ticks at their real widths (uint16, uint8): 256 B."""
    import re
    from pathlib import Path

    from firmware.core.io import State

    header = (Path(__file__).resolve().parents[2] / "firmware" / "c" / "ap_core.h").read_text()
    block = header.split("#define AP_STATE_FIELDS", 1)[1].split("/*", 1)[0]
    fields = re.findall(r"S\((u?int(8|16|32|64))_t, (\w+)\)", block)
    assert [f[2] for f in fields] == list(State.__slots__)
    size = align = 0
    for _, bits, _ in fields:
        n = int(bits) // 8
        size = (size + n - 1) // n * n + n
        align = max(align, n)
    size = (size + align - 1) // align * align
    # seaway (change 20, the sea law's wave filter) added fb3 (int32): 264 B; seafit (change 21) removed
    # State.ticks (written, never read) and put fb3 in the 4 B it left before wn: 256 B, issue 12's budget
    assert size <= 256, size
