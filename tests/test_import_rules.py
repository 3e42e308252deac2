"""The import rules of docs/architecture.md, including the imports hidden in strings.

import-linter (the contracts in pyproject.toml's [tool.importlinter], run by scripts/test and by
`test_import_linter_contracts` below) checks the import statements; it cannot see
`importlib.import_module("stand.drive")`, `__import__(...)` or a module path handed to a subprocess
(`python -m firmware.cli`). This test walks the AST of every module of a part and reports both: the
statements (so that the rules hold even where import-linter is not installed) and every string constant that
names a module of a forbidden part.
"""

from __future__ import annotations

import ast
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PARTS = ("bus", "events", "firmware", "plant_emulator", "stand")
# part (or sub-part) -> the parts it must not import (docs/architecture.md, "Import rules")
FORBIDDEN: dict[str, tuple[str, ...]] = {
    "bus": ("events", "firmware", "plant_emulator", "stand"),
    "events": ("firmware", "plant_emulator", "stand"),
    "plant_emulator": ("firmware", "stand"),
    "firmware": ("plant_emulator", "stand"),
}
_MODULE_PATH = re.compile(r"^(?:bus|events|firmware|plant_emulator|stand)(?:\.[A-Za-z_][A-Za-z0-9_]*)*$")


def _is_module(name: str) -> bool:
    """True when `name` is a module or package of the checkout (so that "stand" as a word is no hit)."""
    if "." not in name:
        return False
    rel = ROOT.joinpath(*name.split("."))
    return rel.with_suffix(".py").is_file() or (rel / "__init__.py").is_file()


def imported_names(path: Path, pkg: str | None = None) -> list[tuple[int, str, str]]:
    """(line, module, how) for every import of `path` (a module of package `pkg`, by default where it
    lies in the checkout): statements ("import") and strings ("string")."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    if pkg is None:
        pkg = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    out: list[tuple[int, str, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((node.lineno, a.name, "import") for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((node.lineno, mod, "import"))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            s = node.value.strip()
            if _MODULE_PATH.match(s) and _is_module(s):
                out.append((node.lineno, s, "string"))
    return out


def violations(part: str, forbidden: tuple[str, ...]) -> list[str]:
    bad = []
    for path in sorted((ROOT / part).rglob("*.py")):
        for line, mod, how in imported_names(path):
            top = mod.split(".")[0]
            if top in forbidden:
                bad.append(f"{path.relative_to(ROOT)}:{line}: {how} {mod}")
    return bad


@pytest.mark.parametrize("part", sorted(FORBIDDEN))
def test_part_imports_only_what_the_rules_allow(part: str) -> None:
    assert violations(part, FORBIDDEN[part]) == []


def test_the_checker_sees_statements_and_strings(tmp_path: Path) -> None:
    """The walk finds a plain import, a relative one and a module named in a string (import_module)."""
    probe = tmp_path / "probe.py"
    probe.write_text('import importlib\nfrom stand import drive\nfrom ..firmware.hal import wire\n'
                     'm = importlib.import_module("stand.drive")\nword = "stand"\n', encoding="utf-8")
    found = [(mod, how) for _, mod, how in imported_names(probe, "plant_emulator")]
    assert ("stand", "import") in found
    assert ("firmware.hal", "import") in found
    assert ("stand.drive", "string") in found
    assert ("stand", "string") not in found  # a word, not a module path



def test_import_linter_contracts() -> None:
    """The same rules as import-linter contracts: `lint-imports` keeps every one."""
    exe = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    assert exe is not None, "lint-imports is not installed (import-linter is a test dependency)"
    res = subprocess.run([exe], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "0 broken" in res.stdout and "KEPT" in res.stdout
