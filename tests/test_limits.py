"""The URDF's effort and velocity limits in the results (issue 9): the summary gives per run and
phase the largest |tau_i| / effort_i and |qd_i| / velocity_i, a run beyond them logs one
warning, and ``--saturate`` makes the plant clip each torque to its limit.

A robot whose arm joints have tight limits (0.2 N m, 0.1 rad/s; the paper's individual run
needs up to 0.34 N m and 0.16 rad/s) is packed into the plant and the controller."""

from __future__ import annotations

import json
import logging
import math
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import PAPER, ScenarioWriter

from cosim import limits, master, scenario
from cosim.cli import main
from cosim.fmu import load_fmu
from cosim.paths import SCENARIOS, fmu_dir
from cosim.summary import summarize

EFFORT, VELOCITY = 0.2, 0.1
ARGS = ["--run", "individual", "--no-progress", "--no-viewer", "--no-validate"]


def _repacked(fmu: Path, urdf: str, out: Path) -> Path:
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item, urdf if item.filename == "resources/robot.urdf" else data)
    return out


@pytest.fixture(scope="module")
def tight(write_scenario: ScenarioWriter, tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    """The options of a run of the tight robot: its scenario, plant and controller."""
    urdf = (SCENARIOS / "dual_arm_space_robot.urdf").read_text()
    tight = urdf.replace('effort="100" velocity="2"', f'effort="{EFFORT}" velocity="{VELOCITY}"')
    assert tight.count(f'effort="{EFFORT}"') == 12
    scn = write_scenario(PAPER.read_text().replace("dual_arm_space_robot.urdf", "tight.urdf"))
    (scn.parent / "tight.urdf").write_text(tight)
    d = tmp_path_factory.mktemp("tight")
    plant = _repacked(fmu_dir() / "space_robot_plant.fmu", tight, d / "tight_plant.fmu")
    ctrl = _repacked(fmu_dir() / "rac_controller.fmu", tight, d / "rac_controller.fmu")
    return ["--scenario", str(scn), "--plant", str(plant), "--controller", str(ctrl)]


def _run(options: list[str], out: Path, caplog: pytest.LogCaptureFixture,
         logger: str = "cosim.summary") -> list[str]:
    """``cosim run`` in process; the warnings about the limits it logged to ``logger`` (the
    master's summary; the controllers' go to cosim.fmu)."""
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        assert main(["run", "--out", str(out), *ARGS, *options]) == 0
    return [r.getMessage() for r in caplog.records if r.name == logger and (
        "URDF effort limit" in r.getMessage() or "URDF velocity limit" in r.getMessage())]


def test_the_plants_limits_are_those_of_its_urdf() -> None:
    """The arm joints' 100 N m and 2 rad/s by column; the reaction wheels have none."""
    plant = load_fmu(fmu_dir() / "space_robot_plant.fmu")
    try:
        got = limits.of_plant(plant)
    finally:
        plant.cleanup()
    assert got["effort"] == {f"tau[{i}]": (j, 100.0, "N.m") for i, j in _arm_joints()}
    assert got["velocity"] == {f"qd[{i}]": (j, 2.0, "rad/s") for i, j in _arm_joints()}


def _arm_joints() -> list[tuple[int, str]]:
    return [(6 * (a - 1) + k, f"arm{a}_joint{k}") for a in (1, 2) for k in range(1, 7)]


def test_a_run_beyond_the_limits_says_so_in_the_summary_and_once_in_the_log(
        tight: list[str], tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    warnings = _run(tight, tmp_path / "results", caplog)
    summary = pd.read_csv(tmp_path / "results" / "summary.csv")
    df = pd.read_csv(tmp_path / "results" / "individual.csv")
    arms = [f"tau[{i}]" for i in range(1, 13)]
    peak = df[arms].abs().max().max() / EFFORT
    assert (summary["max_effort_ratio"] > 1.5).all()
    # the CSV has every tenth step: its largest torque is at most the summary's (which the
    # file gives to 6 digits), near it
    ratio = summary["max_effort_ratio"].iloc[0]
    assert peak * (1 - 1e-5) <= ratio == pytest.approx(peak, rel=1e-2)
    assert (summary["max_velocity_ratio"] > 1.2).all()
    assert len(warnings) == 1, warnings
    line = warnings[0]
    assert line.startswith("run 'individual': the torque of arm")
    assert f"URDF effort limit ({summary['max_effort_ratio'].iloc[0] * EFFORT:.4g} N.m > " \
           f"{EFFORT:g} N.m at t=" in line
    assert "the joint rate of arm" in line and f"> {VELOCITY:g} rad/s at t=" in line
    # the controller warned once per kind, when it first happened (its FMU log message)
    said = [r.getMessage() for r in caplog.records if r.name == "cosim.fmu"]
    assert len(said) == 2 and all(m.startswith("controller1: t=") for m in said), said
    assert "exceeds its URDF effort limit" in said[0] and "velocity limit" in said[1]
    assert "summary.md" in {p.name for p in (tmp_path / "results").iterdir()}
    assert "max_effort_ratio" in (tmp_path / "results" / "summary.md").read_text()


def test_saturate_clips_each_torque_the_plant_applies_to_its_limit(
        tight: list[str], tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    """With --saturate the controller still asks for more (the summary's ratio > 1), and the
    plant applies at most the limit: its power is that of the clipped torques, and
    actuator.saturated counts the torques it clipped."""
    out = tmp_path / "results"
    _run([*tight, "--saturate"], out, caplog)
    df = pd.read_csv(out / "individual.csv").iloc[:-1]  # the final row has no torque
    tau = df[[f"tau[{i}]" for i in range(1, 16)]].to_numpy()
    qd = df[[f"qd[{i}]" for i in range(1, 16)]].to_numpy()
    bound = np.r_[np.full(12, EFFORT), np.full(3, np.inf)]  # the wheels have no limit
    applied = np.clip(tau, -bound, bound)
    clipped = (np.abs(tau) > bound).sum(axis=1)
    assert clipped.max() > 0
    assert np.array_equal(df["actuator.saturated"].to_numpy(), clipped)
    scale = np.abs(applied * qd).sum(axis=1).max()
    np.testing.assert_allclose(df["power"], (applied * qd).sum(axis=1), rtol=0,
                               atol=1e-10 * scale)
    given = (tau * qd).sum(axis=1)
    assert np.abs(df["power"] - given)[clipped > 0].max() > 1e-3 * scale
    assert pd.read_csv(out / "summary.csv")["max_effort_ratio"].iloc[0] > 1
    m = json.loads((out / "manifest.json").read_text())
    assert m["command"]["saturate"] is True and m["scenario"]["values"]["control"]["saturate"]


def test_the_paper_runs_stay_well_inside_the_limits_and_saturate_changes_nothing() -> None:
    """Nothing saturates in the reference runs: --saturate gives the same table, bit for bit,
    and no count; the ratios are small but known."""
    base = scenario.load(PAPER, ["path.individual_duration=3.0"])
    on = scenario.load(PAPER, ["path.individual_duration=3.0", "control.saturate=true"])
    a = master.run(base, "individual", progress=False, validate=False)
    b = master.run(on, "individual", progress=False, validate=False)
    assert np.array_equal(a.table.to_numpy(float), b.table.to_numpy(float), equal_nan=True)
    assert (b.table["actuator.saturated"].iloc[:-1] == 0).all()
    s = summarize(a).iloc[0]
    assert 0 < s["max_effort_ratio"] < 0.05 and 0 < s["max_velocity_ratio"] < 0.5


def test_a_robot_without_limits_gives_no_ratio() -> None:
    """No limit anywhere: the ratio is unknown (NaN), not 0."""
    res = master.run(scenario.load(PAPER, ["path.individual_duration=0.05"]), "individual",
                     progress=False, validate=False)
    res.meta["limits"] = {"effort": {}, "velocity": {}}
    s = summarize(res)
    assert s["max_effort_ratio"].isna().all() and s["max_velocity_ratio"].isna().all()
    assert math.isnan(limits.Peak().ratio)
