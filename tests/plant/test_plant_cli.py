import json
import math
import subprocess
import sys

import pytest

from plant_emulator.cli import main


def run(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def test_linearize_json(capsys):
    code, out, _ = run(["linearize", "--speeds", "3.5,7.0", "--json"], capsys)
    assert code == 0
    doc = json.loads(out)
    assert [p["speed"] for p in doc["points"]] == [3.5, 7.0]
    for p in doc["points"]:
        assert {"speed", "rpm", "K", "T", "T1", "T2", "T3"} <= set(p)
        assert p["K"] > 0


def test_linearize_bank_toml(capsys):
    import tomllib

    code, out, _ = run(["linearize", "--bank-toml"], capsys)
    assert code == 0
    doc = tomllib.loads(out)
    assert [p["speed_ratio"] for p in doc["points"]] == [0.5, 0.8, 1.2, 1.5]
    assert [p["speed"] for p in doc["points"]] == [3.5, 5.6, 8.4, 10.5]


def test_steady_json(capsys):
    code, out, _ = run(["steady", "--rpm", "70", "--json"], capsys)
    doc = json.loads(out)
    assert code == 0 and doc["rpm"] == 70 and 7.0 < doc["speed"] < 7.6


def test_maneuver_zigzag_and_turn_json(capsys):
    code, out, _ = run(
        ["maneuver", "zigzag", "--angle", "10", "--rpm", "70", "--steering", "mss", "--json"], capsys
    )
    doc = json.loads(out)
    assert code == 0
    assert {"overshoot1_deg", "overshoot2_deg", "imo_limit1_deg", "imo_limit2_deg", "pass"} <= set(doc)
    code, out, _ = run(
        ["maneuver", "turn", "--rudder", "35", "--rpm", "80", "--steering", "mss", "--json"], capsys
    )
    doc = json.loads(out)
    assert code == 0
    assert {
        "advance_m",
        "tactical_diameter_m",
        "advance_L",
        "tactical_diameter_L",
        "steady_radius_m",
        "final_speed",
        "pass",
    } <= set(doc)
    assert doc["advance_L"] == pytest.approx(doc["advance_m"] / 175.0)


def test_human_output_has_a_pass_fail_line(capsys):
    code, out, _ = run(["maneuver", "zigzag"], capsys)
    assert code == 0 and "IMO MSC.137(76): PASS" in out


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["steady", "--rpm", "nan"], "'nan'"),
        (["steady", "--rpm", "inf"], "'inf'"),
        (["steady", "--rpm", "seventy"], "'seventy'"),
        (["steady", "--rpm", "500"], "500"),
        (["linearize", "--speeds", "17"], "17.0 m/s"),
        (["linearize", "--speeds", "3.5,abc"], "'abc'"),
        (["linearize", "--speeds", "3.5,-1"], "'-1'"),
        (["maneuver", "zigzag", "--h", "0"], "h must be > 0"),
        (["maneuver", "turn", "--h", "-0.1"], "h must be > 0"),
        (["maneuver", "turn", "--h", "nan"], "'nan'"),
        (["maneuver", "zigzag", "--angle", "20", "--steering", "mss"], "limit of 10"),
        (["maneuver", "zigzag", "--rpm", "0"], "rpm"),
        (["steady", "--rpm", "70", "--frobnicate"], "--frobnicate"),
        (["maneuver", "turn", "--rpm", "160", "--steering", "paper"], "capsized"),
    ],
)
def test_user_errors_exit_2_with_one_line(argv, needle, capsys):
    code, out, err = run(argv, capsys)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in err


def test_console_script_in_a_subprocess():
    proc = subprocess.run(
        [sys.executable, "-m", "plant_emulator.cli", "steady", "--rpm", "nan", "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and proc.stdout == "" and len(proc.stderr.strip().splitlines()) == 1
    proc = subprocess.run(
        [sys.executable, "-m", "plant_emulator.cli", "steady", "--speed", "7", "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0
    doc = json.loads(proc.stdout)
    assert math.isclose(doc["speed"], 7.0) and 60 < doc["rpm"] < 70


def test_run_hands_over_to_the_node(capsys):
    code, out, _ = run(["run", "--help"], capsys)
    assert code == 0 and "usage: ship-plant run" in out
