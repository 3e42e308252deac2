"""Campaign files (stand/campaign/spec.py): validation with file, line and key; expansion; stable run ids;
the shipped campaigns; `stand campaign --list` and its user errors."""

from __future__ import annotations

import json

import pytest

from stand import cli
from stand.campaign import spec as C

GOOD = """name = "t"
scenarios = ["steps-1", "zigzag"]
duration = "00:01:00"

[matrix]
seed = [1, 2]
autopilot = [{ name = "paper", law = "paper" }, { law = "planned", bank = "fixed-unom" }]

[[faults.drop]]
t = 30
action = "fault"
fault = "dropout"
sensor = "gyro"
duration_s = 10
"""


def test_expansion_ids_and_overrides():
    camp = C.loads(GOOD, "t.toml")
    assert len(camp.runs) == 2 * 2 * 2
    assert camp.dimensions == ["seed", "autopilot"]
    r = camp.runs[1]
    assert r.base == "steps-1" and r.params == {"seed": 1, "autopilot": "law=planned,bank=fixed-unom"}
    assert r.scenario.law == "planned" and r.scenario.bank.endswith("fixed-unom.toml")
    assert r.scenario.seed == 1 and r.scenario.duration_s == 60.0
    assert all(e.t <= 60 for e in r.scenario.events)  # the events after the duration are left out
    assert len({x.id for x in camp.runs}) == 8
    # ids are what makes the run, not its place: the matrix in another order gives the same ids
    other = GOOD.replace("seed = [1, 2]", "seed = [2, 1]")
    assert {x.id for x in C.loads(other, "t.toml").runs} == {x.id for x in camp.runs}
    # another duration, other runs
    assert not {x.id for x in C.loads(GOOD, "t.toml", 120.0).runs} & {x.id for x in camp.runs}


def test_faults_and_random_draws():
    text = GOOD.replace("[matrix]\nseed = [1, 2]\n", "[matrix]\nfault = [\"none\", \"drop\"]\n") + (
        "\n[random]\nruns = 3\nseed_draws = 5\nsea_state = {min = 0, max = 7}\n"
        "current_kn = {min = 0.0, max = 2.0}\n")
    camp = C.loads(text, "t.toml")
    assert len(camp.runs) == 2 * 2 * 2 * 3
    with_fault = [r for r in camp.runs if r.params["fault"] == "drop"]
    assert all(any(e.action == "fault" and e.t == 30 for e in r.scenario.events) for r in with_fault)
    assert all(0 <= r.scenario.sea_state <= 7 for r in camp.runs)
    # the draws are seeded: the same file, the same runs
    assert [r.id for r in C.loads(text, "t.toml").runs] == [r.id for r in camp.runs]


@pytest.mark.parametrize("text, where", [
    ('scenarios = ["steps-1"]\n[matrix]\nsea_state = [0, 12]\n', "t.toml:3: matrix.sea_state: must be an "
                                                                 "integer sea state 0..9 (got 12)"),
    ('scenarios = ["steps-1"]\n[matrix]\ntide = [1]\n', "t.toml:3: matrix.tide: unknown key"),
    ('scenarios = ["steps-1"]\n\n[matrix]\nlaw = ["fuzzy"]\n', "t.toml:4: matrix.law: must be one of"),
    ('scenarios = ["nosuch"]\n', "t.toml:1: scenarios: entry 0: nosuch: no such scenario file"),
    ('name = "x"\n', "t.toml:1: scenarios: missing (required)"),
    ('scenarios = ["steps-1"]\nduration = "soon"\n', "t.toml:2: duration: not a time"),
    ('scenarios = ["steps-1"]\n[matrix]\nbank = ["nosuch"]\n', "t.toml:3: matrix.bank: unknown bank"),
    ('scenarios = ["steps-1"]\n[matrix]\nfault = ["drop"]\n', "t.toml:3: matrix.fault: no fault set 'drop'"),
    ('scenarios = ["steps-1"]\n[matrix]\nseed = [1, 1]\n', "t.toml:3: matrix.seed: the same entry twice"),
    ('scenarios = ["steps-1"]\n[[faults.x]]\nt = 1\naction = "fly"\n', "t.toml:4: faults.x[0].action:"),
    ('scenarios = ["steps-1"]\n[random]\nruns = 0\n', "t.toml:3: random.runs: must be an integer"),
    ('scenarios = ["steps-1"]\n[random]\nruns = 2\nsea_state = {min = 5, max = 2}\n',
     "t.toml:4: random.sea_state: max < min"),
    ('scenarios = ["steps-1"]\nrepeat = 3\n', "t.toml:2: repeat: unknown key"),
    ('scenarios = [\n', "t.toml:"),
])
def test_errors_name_file_line_and_key(text, where):
    with pytest.raises(C.CampaignError) as e:
        C.loads(text, "t.toml")
    assert str(e.value).startswith(where), str(e.value)


def test_shipped_campaigns():
    counts = {p.stem: len(C.load(p).runs) for p in C.shipped()}
    assert counts["smoke"] >= 8
    assert counts["seaways"] == 5 * 8 * 5  # the manoeuvre scenarios x sea states 0-7 x 5 seeds
    laws = C.load(C.resolve("laws"))
    assert {r.params["autopilot"] for r in laws.runs} == {"paper", "planned", "fixed PID"}
    fixed = [r for r in laws.runs if r.params["autopilot"] == "fixed PID"]
    assert all(r.scenario.law == "paper" and r.scenario.bank.endswith("fixed-unom.toml") for r in fixed)


def test_cli_list_and_user_errors(tmp_path, capsys):
    assert cli.main(["campaign", "smoke", "--out", str(tmp_path / "c"), "--list"]) == 0
    out = capsys.readouterr().out
    assert out.strip().endswith(f"{len(C.load(C.resolve('smoke')).runs)} runs")
    bad = tmp_path / "bad.toml"
    bad.write_text('scenarios = ["steps-1"]\n[matrix]\nseed = [-1]\n')
    assert cli.main(["campaign", str(bad), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{bad}:3: matrix.seed" in err[0]
    assert cli.main(["campaign", "smoke", "--out", str(tmp_path / "c"), "--scheduler", "localhost"]) == 2
    assert "not a scheduler address" in capsys.readouterr().err
    assert cli.main(["campaign", "nosuch", "--out", str(tmp_path / "c")]) == 2
    assert "shipped: laws, seaways, smoke" in capsys.readouterr().err
    assert json.loads  # --json is covered by tests/stand/test_campaign_engine.py


def test_results_follow_the_campaign_order_of_now():
    from stand.campaign import results as RS

    camp = C.loads(GOOD, "t.toml")
    rows = {r.id: {"id": r.id, "index": r.index, "status": "ok"} for r in camp.runs}  # as journaled
    other = C.loads(GOOD.replace('["steps-1", "zigzag"]', '["zigzag", "steps-1"]'), "t.toml")
    got = RS.ordered(other, rows)
    assert [r["id"] for r in got] == [r.id for r in other.runs]
    assert [r["index"] for r in got] == list(range(len(other.runs)))


def test_results_rows_carry_the_low_frequency_overshoot_beside_the_raw_one() -> None:
    """A campaign over seaways judges course changes on the low-frequency heading too (seaturn's metric):
    results.csv has it beside the raw overshoot, empty where the run has no wave yaw."""
    from stand.campaign.task import METRICS, row_of

    assert METRICS.index("max_overshoot_lf_deg") == METRICS.index("max_overshoot_deg") + 1
    row = row_of({"max_overshoot_deg": 2.61, "max_overshoot_lf_deg": 2.32, "alarms": []})
    assert row["max_overshoot_deg"] == 2.61 and row["max_overshoot_lf_deg"] == 2.32
    assert row_of({"max_overshoot_deg": 0.3, "alarms": []})["max_overshoot_lf_deg"] is None
