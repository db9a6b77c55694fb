"""Scenario files: the paper's numbers are kept exactly, and bad input is caught with a message
that names it."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from conftest import PAPER, ScenarioWriter, runs_toml

from cosim import scenario as sc


def test_paper_scenario_numbers_reach_the_plant_parameters_exactly() -> None:
    raw = tomllib.loads(PAPER.read_text())
    s = sc.load(PAPER)
    p = s.plant_parameters()
    q = raw["initial"]["arm1_q_deg"] + raw["initial"]["arm2_q_deg"] + raw["initial"]["rw_q_deg"]
    assert [p[f"q_start[{i + 1}]"] for i in range(15)] == list(np.deg2rad(q))
    assert [p[f"grasp2.r_start[{i + 1}]"] for i in range(3)] == raw["target"]["grasp_point_arm2"]
    assert p["target.mass"] == raw["target"]["mass"]
    assert s.period == raw["control"]["period"]
    runs = s.runs
    assert [ph.duration for ph in runs["coordinated"]] == [
        raw["path"]["phase1_duration"], raw["path"]["phase2_duration"]]
    assert runs["coordinated"][0].events_at_end == ["grasp"]
    assert runs["individual"][0].duration == raw["path"]["individual_duration"]


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("[control]", "[control]\nkq = 1.0"), "control.kq"),
        (("[target]", "[target]\ncolour = 'red'"), "target.colour"),
        (("period = 0.001", "period = 0.0"), "control.period must be positive"),
        (("phase1_duration = 12.0", "phase1_duration = -1.0"), "path.phase1_duration"),
        (("mass = 20.0", "mass = 'heavy'"), "target.mass must be a number"),
        (("size = [0.3, 0.6, 0.4]", "size = [0.3, 0.6]"), "target.size must be a list of 3"),
        (('robot = "dual_arm_space_robot.urdf"', 'robot = "missing.urdf"'), "does not exist"),
        (("kd = 20.0", "kd = 20.0\nsaturate = 1"), "control.saturate must be true or false"),
    ],
)
def test_bad_scenarios_are_rejected_with_the_key_named(write_scenario: ScenarioWriter,
                                                       edit: tuple[str, str],
                                                       message: str) -> None:
    text = PAPER.read_text()
    assert edit[0] in text
    f = write_scenario(text.replace(edit[0], edit[1], 1))
    with pytest.raises(sc.ScenarioError, match=message.replace("(", r"\(")):
        sc.load(f)


def test_custom_runs_and_their_errors(write_scenario: ScenarioWriter) -> None:
    base = PAPER.read_text()
    good = base + runs_toml(
        "short",
        {"name": "reach", "controller": "rac_controller", "duration": 0.5,
         "until": "hand1_at_goal", "events_at_end": ["grasp"], "parameters": {"kp": 50.0}},
        {"controller": "torque_optimal_controller", "duration": 0.5, "parameters": {"phase": 2}})
    s = sc.load(write_scenario(good))
    ph = s.runs["short"][0]
    assert (ph.name, ph.duration, ph.until, ph.parameters) == ("reach", 0.5, "hand1_at_goal",
                                                               {"kp": 50.0})
    assert s.runs["short"][1].name == "phase2"
    for bad, msg in [("duration = 0.5", "duration = 0"), ("until = \"hand1_at_goal\"",
                                                          "until = \"never\"")]:
        with pytest.raises(sc.ScenarioError):
            sc.load(write_scenario(good.replace(bad, msg)))
    with pytest.raises(sc.ScenarioError, match="unknown key"):
        sc.load(write_scenario(good.replace("name = \"reach\"", "nmae = \"reach\"")))
    with pytest.raises(sc.ScenarioError, match="tolerance"):
        sc.load(write_scenario(good.replace("duration = 0.5\nuntil", "tolerance = -1\n"
                                              "duration = 0.5\nuntil")))
    with pytest.raises(sc.ScenarioError, match="at most one"):
        sc.load(write_scenario(good.replace('["grasp"]', '["grasp", "release"]')))
    last = good.replace('parameters = { phase = 2 }', 'parameters = { phase = 2 }\n'
                        'events_at_end = ["release"]')
    with pytest.raises(sc.ScenarioError, match="never act"):
        sc.load(write_scenario(last))
    with pytest.raises(sc.ScenarioError, match="runs must be a table"):
        sc.load(write_scenario("runs = [1]\n" + base))


def test_overrides() -> None:
    s = sc.load(PAPER, ["control.kp=50", "path.phase1_duration=6.0",
                        "initial.base_position=[0.1, 0.0, 0.0]"])
    assert s.kp == 50.0
    assert s.runs["coordinated"][0].duration == 6.0
    assert s.plant_parameters()["base.r_start[1]"] == 0.1
    with pytest.raises(sc.ScenarioError, match="unknown key"):
        sc.load(PAPER, ["control.kpp=50"])
    with pytest.raises(sc.ScenarioError, match="must be positive"):
        sc.load(PAPER, ["control.period=-0.001"])


def test_the_optional_saturate_key(write_scenario: ScenarioWriter) -> None:
    """control.saturate may be left out (false: the plant applies every torque as given), and
    set by an override even then; it reaches the plant as the Boolean actuator.saturate."""
    text = PAPER.read_text()
    assert "saturate" not in tomllib.loads(text)["control"]  # the paper's file leaves it out
    without = write_scenario(text)
    assert sc.load(without).plant_parameters()["actuator.saturate"] is False
    on = sc.load(without, ["control.saturate=true"])
    assert on.get("control.saturate") is True
    assert on.plant_parameters()["actuator.saturate"] is True
    with pytest.raises(sc.ScenarioError, match="control.saturate must be true or false"):
        sc.load(without, ["control.saturate=yes"])
