"""pytest plugin for `scripts/stress-lockstep`: the lockstep tests repeated inside the whole suite.

Loaded with ``-p tests.stress.lockstep_plugin`` (never by default: the file is not a test module). It
parametrises each targeted test ``STRESS_LOCKSTEP_REPEAT`` times (default 30), spreads the repetitions evenly
through the rest of the collected suite (each repetition runs after a share of the other tests, as the flake
did: inside the whole suite, after whatever ran before it), and writes a JSON summary to
``STRESS_LOCKSTEP_SUMMARY`` (passed and failed repetitions per test, the failures' first line).

``STRESS_LOCKSTEP_TESTS``: comma-separated node-id prefixes of the targeted tests (default:
`DEFAULT_TARGETS`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pytest

DEFAULT_TARGETS = (
    "tests/stand/test_stand_external_sync.py",
    "tests/nodes/test_nodes_two_process.py::test_two_processes_over_zenoh_lockstep",
)
_FIXTURE = "_stress_lockstep_rep"


def _targets() -> tuple[str, ...]:
    env = os.environ.get("STRESS_LOCKSTEP_TESTS", "")
    return tuple(t.strip() for t in env.split(",") if t.strip()) or DEFAULT_TARGETS


def _repeat() -> int:
    return max(1, int(os.environ.get("STRESS_LOCKSTEP_REPEAT", "30")))


def _targeted(nodeid: str) -> bool:
    base = nodeid.split("[", 1)[0]
    return any(base == t or base.startswith(t.rstrip("/") + ("::" if t.endswith(".py") else "/"))
               or base.startswith(t + "::") for t in _targets())


@pytest.fixture
def _stress_lockstep_rep(request: pytest.FixtureRequest) -> int:
    return int(request.param)


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    if _targeted(metafunc.definition.nodeid):
        metafunc.fixturenames.append(_FIXTURE)
        metafunc.parametrize(_FIXTURE, range(_repeat()), indirect=True, ids=lambda i: f"rep{i:02d}")


def _rep_of(item: pytest.Item) -> int | None:
    callspec = getattr(item, "callspec", None)
    if callspec is None or _FIXTURE not in callspec.params:
        return None
    return int(callspec.params[_FIXTURE])


def pytest_collection_modifyitems(session: pytest.Session, config: pytest.Config,
                                  items: list[pytest.Item]) -> None:
    reps: dict[int, list[pytest.Item]] = {}
    others: list[pytest.Item] = []
    for item in items:
        r = _rep_of(item)
        if r is None:
            others.append(item)
        else:
            reps.setdefault(r, []).append(item)
    if not reps:
        return
    n = len(reps)
    out: list[pytest.Item] = []
    # repetition r runs after (r + 1) / n of the other tests (the last one after all of them)
    cut = 0
    for r in sorted(reps):
        nxt = len(others) * (r + 1) // n
        out += others[cut:nxt]
        out += reps[r]
        cut = nxt
    out += others[cut:]
    items[:] = out


class _Record:
    def __init__(self) -> None:
        self.results: dict[str, dict[str, Any]] = {}

    def add(self, report: pytest.TestReport) -> None:
        base = report.nodeid.split("[", 1)[0]
        entry = self.results.setdefault(base, {"passed": 0, "failed": 0, "failures": []})
        if report.passed:
            entry["passed"] += 1
        else:
            entry["failed"] += 1
            text = str(report.longrepr).strip().splitlines() if report.longrepr else []
            last_e = [ln for ln in text if ln.startswith("E ")]
            entry["failures"].append({"test": report.nodeid,
                                      "error": (last_e[0] if last_e else (text[-1] if text else ""))[:300]})


_record = _Record()


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if "rep" not in report.nodeid.rsplit("[", 1)[-1] or not _targeted(report.nodeid):
        return
    # one result per repetition: the call, or the setup/teardown when that is what failed
    if report.when == "call" or (report.failed and report.when in ("setup", "teardown")):
        _record.add(report)


def pytest_terminal_summary(terminalreporter: Any) -> None:
    res = _record.results
    if not res:
        return
    passed = sum(e["passed"] for e in res.values())
    total = passed + sum(e["failed"] for e in res.values())
    terminalreporter.write_line(f"stress-lockstep: {passed} of {total} lockstep test runs passed")
    for test, e in sorted(res.items()):
        terminalreporter.write_line(f"  {test}: {e['passed']} of {e['passed'] + e['failed']}")
    path = os.environ.get("STRESS_LOCKSTEP_SUMMARY")
    if path:
        Path(path).write_text(json.dumps({"repeat": _repeat(), "passed": passed, "runs": total,
                                          "tests": res}, indent=1) + "\n")
