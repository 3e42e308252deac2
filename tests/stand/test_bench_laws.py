"""bench/bench_laws.py: the table of issue 12 from run folders (no runs here: --table-only)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench" / "bench_laws.py"


@pytest.fixture(scope="module")
def bl():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("bench_laws", BENCH)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


METRICS = {
    "course_changes": [
        {"overshoot_deg": 1.5, "within_1deg_s": 600.0, "as_ordered": True},
        {"overshoot_deg": 0.0, "within_1deg_s": None, "as_ordered": False},
    ],
    "alarms": [{"t_s": 5.0, "alarm": "off_heading", "state": "raised"},
               {"t_s": 9.0, "alarm": "off_heading", "state": "acknowledged"}],
    "heading_rms_deg": 0.25,
    "rudder_travel_deg": 300.0,
    "sim_time_s": 7200.0,
    "max_rudder_order_rate_deg_s": 2.5,
}


def test_figures_of_a_run(bl):  # type: ignore[no-untyped-def]
    f = bl.figures(METRICS)
    assert f["max_overshoot_deg"] == 1.5 and f["off_heading_alarms"] == 1
    assert f["rudder_travel_deg_h"] == pytest.approx(150.0)
    assert f["within_1deg_max_s"] == 600.0 and f["never_within_1deg"] == 1 and f["not_as_ordered"] == 1


def test_every_law_scenario_is_shipped(bl):  # type: ignore[no-untyped-def]
    names = bl.scenario_names()
    for n in ("law-turns-040", "law-turns-065", "law-turns-100", "law-turns-135", "law-presses",
              "law-speed-mid-turn", "law-gyro-frozen-mid-turn", "law-threshold-sea6", "law-calm-paper-gear",
              "law-calm-mss-gear", "law-sea4", "law-turn-slowing"):
        assert n in names
    laws, _ = bl.available_laws()
    assert "paper" in laws


def test_table_only(bl, tmp_path, capsys):  # type: ignore[no-untyped-def]
    folder = tmp_path / "law-presses" / "paper"
    folder.mkdir(parents=True)
    (folder / "metrics.json").write_text(json.dumps(METRICS))
    assert bl.main(["--out", str(tmp_path), "--only", "law-presses", "--laws", "paper", "--table-only"]) == 0
    out = capsys.readouterr().out
    # the low-frequency heading's overshoot: "–" in a run without wave-frequency yaw
    assert "| law-presses | paper | 2 | 1.50 | – | 1 | 0.250 | 150 | 2.5 | 10.0 | 1 | 1 | off_heading |" \
        in out
    lf = {**METRICS, "course_changes": [{**c, "overshoot_lf_deg": 0.4} for c in METRICS["course_changes"]]}
    (folder / "metrics.json").write_text(json.dumps(lf))
    assert bl.main(["--out", str(tmp_path), "--only", "law-presses", "--laws", "paper", "--table-only"]) == 0
    assert "| law-presses | paper | 2 | 1.50 | 0.40 | 1 |" in capsys.readouterr().out
    assert bl.main(["--only", "nope", "--table-only"]) == 2
