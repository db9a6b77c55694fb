"""SSP 1.0 export and run: the archive validates against the SSP schemas fmpy ships and fmpy
reads it; its parameters are the ones the master sets; `cosim run FILE.ssp` reproduces the
scenario's individual run bit for bit; phase 2 of a run starts from the state of the scenario
run; bad archives give a one-line error and change no result."""

from __future__ import annotations

import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
import pandas as pd
import pytest
from conftest import PAPER, ScenarioWriter, short_coordinated_run
from fmpy import read_model_description
from fmpy.ssp.ssd import read_ssd
from lxml import etree

from cosim import master, scenario
from cosim.checks import DRY_PASS
from cosim.cli import main
from cosim.fmu import FmuInstance
from cosim.paths import fmu_dir
from cosim.ssp_run import run_ssp

SCHEMAS = Path(fmpy.__file__).parent / "ssp" / "schema"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "cosim": "urn:space-robot-cosim:ssp"}
SSD = "SystemStructure.ssd"
Calls = list[tuple[str, float, dict[str, Any]]]


def _recorded_run(scn: scenario.Scenario, name: str) -> tuple[master.RunResult, Calls]:
    """A master run, with (FMU file stem, start time, parameters) of every initialisation (of
    the run, not of the checks' dry pass before it)."""
    calls: Calls = []
    original = FmuInstance.initialize

    def initialize(self: FmuInstance, start_time: float = 0.0,
                   parameters: dict[str, Any] | None = None) -> None:
        if not self.slave.instanceName.endswith(DRY_PASS):
            calls.append((self.fmu.path.stem, start_time, dict(parameters or {})))
        original(self, start_time, parameters)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(FmuInstance, "initialize", initialize)
        return master.run(scn, name, progress=False), calls


def _export(out: Path, *args: str) -> Path:
    assert main(["export-ssp", *args, "--out", str(out)]) == 0
    return out


def _ssv(ssp: Path, member: str) -> list[tuple[str, str, str]]:
    """(name, type, value text) of a parameter set in the archive."""
    with zipfile.ZipFile(ssp) as zf:
        root = etree.fromstring(zf.read(member))
    return [(p.get("name"), etree.QName(p[0]).localname, p[0].get("value"))
            for p in root.findall("ssv:Parameters/ssv:Parameter", NS)]


def _as_float(rows: list[tuple[str, str, str]]) -> dict[str, float | bool]:
    """The numbers as floats and the switches as bools (strings left out)."""
    return {n: float(v) if t != "Boolean" else v == "true" for n, t, v in rows
            if t in ("Real", "Integer", "Boolean")}


@pytest.fixture(scope="module")
def paper() -> scenario.Scenario:
    return scenario.load(PAPER)


@pytest.fixture(scope="module")
def individual(paper: scenario.Scenario) -> tuple[master.RunResult, Calls]:
    return _recorded_run(paper, "individual")


@pytest.fixture(scope="module")
def individual_ssp(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _export(tmp_path_factory.mktemp("ssp") / "individual.ssp", "individual")


@pytest.fixture(scope="module")
def short_scenario(write_scenario: ScenarioWriter) -> Path:
    return write_scenario(PAPER.read_text() + short_coordinated_run("short", 0.4, 0.3),
                          "short.toml")


# ---- the archive -----------------------------------------------------------------------------

def test_archive_holds_the_ssd_the_fmus_and_one_ssv_per_component(individual_ssp: Path) -> None:
    with zipfile.ZipFile(individual_ssp) as zf:
        assert sorted(zf.namelist()) == sorted([
            SSD, "resources/plant.ssv", "resources/controller.ssv",
            "resources/space_robot_plant.fmu", "resources/rac_controller.fmu"])
        for name in ("space_robot_plant", "rac_controller"):
            packed = zf.read(f"resources/{name}.fmu")
            assert packed == (fmu_dir() / f"{name}.fmu").read_bytes()


def test_ssd_and_ssvs_validate_against_the_ssp_schemas(individual_ssp: Path) -> None:
    ssd_schema = etree.XMLSchema(etree.parse(str(SCHEMAS / "SystemStructureDescription.xsd")))
    ssv_schema = etree.XMLSchema(etree.parse(str(SCHEMAS /
                                                 "SystemStructureParameterValues.xsd")))
    with zipfile.ZipFile(individual_ssp) as zf:
        ssd = etree.fromstring(zf.read(SSD))
        assert ssd_schema.validate(ssd), ssd_schema.error_log
        for member in ("resources/plant.ssv", "resources/controller.ssv"):
            ssv = etree.fromstring(zf.read(member))
            assert ssv_schema.validate(ssv), ssv_schema.error_log
    # the validator does reject a broken SSD
    del ssd.attrib["version"]
    assert not ssd_schema.validate(ssd)


def test_fmpy_reads_the_components_connections_and_parameter_sets(individual_ssp: Path) -> None:
    ssd = read_ssd(str(individual_ssp), validate=True)
    assert ssd.version == "1.0" and ssd.name == "individual"
    comps = {c.name: c for c in ssd.system.elements}
    assert {n: c.source for n, c in comps.items()} == {
        "plant": "resources/space_robot_plant.fmu", "controller": "resources/rac_controller.fmu"}
    # by name: every controller input from the plant output, every plant input tau[..] from
    # the controller (from the FMUs' own descriptions)
    ctrl = read_model_description(str(fmu_dir() / "rac_controller.fmu"))
    plant = read_model_description(str(fmu_dir() / "space_robot_plant.fmu"))
    inputs = [v.name for v in ctrl.modelVariables if v.causality == "input"]
    torques = [v.name for v in plant.modelVariables
               if v.causality == "input" and v.type == "Real"]
    assert torques == [f"tau[{i}]" for i in range(1, 16)]
    expected = {("plant", n, "controller", n) for n in inputs} | {
        ("controller", n, "plant", n) for n in torques}
    got = [(k.startElement, k.startConnector, k.endElement, k.endConnector)
           for k in ssd.system.connections]
    assert len(got) == len(expected) and set(got) == expected
    for c in comps.values():
        [binding] = c.parameterBindings
        assert binding.source == f"resources/{c.name}.ssv"
        assert binding.parameterValues[0].parameters
    # connectors carry the FMU's type and unit, and the units are defined in the SSD
    units = {u.name for u in ssd.units}
    with zipfile.ZipFile(individual_ssp) as zf:
        root = etree.fromstring(zf.read(SSD))
    tau1 = root.find(".//ssd:Component[@name='plant']/ssd:Connectors/"
                     "ssd:Connector[@name='tau[1]']/ssc:Real", NS)
    assert tau1.get("unit") == "N.m" and "N.m" in units


def test_default_experiment_and_the_step_annotation(individual_ssp: Path,
                                                    paper: scenario.Scenario) -> None:
    with zipfile.ZipFile(individual_ssp) as zf:
        root = etree.fromstring(zf.read(SSD))
    exp = root.find("ssd:DefaultExperiment", NS)
    assert float(exp.get("startTime")) == 0.0
    assert float(exp.get("stopTime")) == paper.get("path.individual_duration") == 9.0
    ann = exp.find("ssd:Annotations/ssc:Annotation", NS)
    assert ann.get("type") == "space-robot-cosim"
    assert float(ann.find("cosim:FixedStepMaster", NS).get("stepSize")) == paper.period


def test_parameters_are_exactly_what_the_master_sets(
        individual_ssp: Path, individual: tuple[master.RunResult, Calls]) -> None:
    _, calls = individual
    (plant_stem, t_plant, plant_set), (ctrl_stem, t_ctrl, ctrl_set) = calls
    assert (plant_stem, ctrl_stem, t_plant, t_ctrl) == (
        "space_robot_plant", "rac_controller", 0.0, 0.0)
    plant = _ssv(individual_ssp, "resources/plant.ssv")
    ctrl = _ssv(individual_ssp, "resources/controller.ssv")
    # same names in the same order, the same doubles
    assert [n for n, _, _ in plant] == list(plant_set)
    assert [n for n, _, _ in ctrl] == list(ctrl_set)
    assert _as_float(plant) == plant_set
    assert _as_float(ctrl) == ctrl_set
    # the goals are the plant's grasp points after its initialisation
    assert ctrl_set["goal2.r[2]"] == pytest.approx(-0.2, abs=1e-15)


# ---- running it ------------------------------------------------------------------------------

def test_run_from_the_ssp_reproduces_the_individual_run_bit_for_bit(
        individual_ssp: Path, individual: tuple[master.RunResult, Calls]) -> None:
    ref = individual[0].table
    got = run_ssp(individual_ssp, progress=False, validate=False).table  # validated: CLI test
    assert list(got.columns) == list(ref.columns)
    a, b = ref.to_numpy(float), got.to_numpy(float)
    assert a.shape == b.shape == (9001, len(ref.columns))
    assert np.nanmax(np.abs(a - b)) <= 1e-12
    assert np.array_equal(a, b, equal_nan=True)


def test_cli_run_of_an_ssp_writes_the_files_of_a_scenario_run(
        individual_ssp: Path, individual: tuple[master.RunResult, Calls],
        tmp_path: Path) -> None:
    from cosim.jobs import write_run

    out, ref = tmp_path / "ssp", tmp_path / "ref"
    assert main(["run", str(individual_ssp), "--out", str(out), "--no-progress"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "individual.csv", "individual.phases.csv", "manifest.json", "summary.csv", "summary.md"]
    write_run(individual[0], ref, 10)
    assert (out / "individual.csv").read_bytes() == (ref / "individual.csv").read_bytes()
    phases = pd.read_csv(out / "individual.phases.csv")
    assert phases["controller"][0] == f"{individual_ssp}/resources/rac_controller.fmu"
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary["phase"]) == ["individual", "all"]
    assert summary["E_abs_J"].iloc[0] == pytest.approx(1.698, abs=5e-4)


# ---- a later phase ---------------------------------------------------------------------------

def test_phase_2_starts_from_the_state_of_the_scenario_run(
        short_scenario: Path, tmp_path: Path) -> None:
    full, calls = _recorded_run(scenario.load(short_scenario), "short")
    ssp = _export(tmp_path / "p2.ssp", "short", "--phase", "2", "--scenario",
                  str(short_scenario))
    p2 = full.phases[1]
    ref = full.table.iloc[p2.row_start:].reset_index(drop=True)
    start = ref.iloc[0]
    with zipfile.ZipFile(ssp) as zf:
        exp = etree.fromstring(zf.read(SSD)).find("ssd:DefaultExperiment", NS)
    assert float(exp.get("startTime")) == p2.t_start == start["time"]
    assert float(exp.get("stopTime")) == p2.t_start + 0.3
    plant = _ssv(ssp, "resources/plant.ssv")
    values = _as_float(plant)
    # the state after phase 1 and its grasp: X_start = the output X at the phase start
    for name in ("q", "qd", "base.r", "base.quat", "base.v", "base.w", "target.r",
                 "target.quat", "target.v", "target.w", "grasp1.r", "grasp2.r"):
        cols = [c for c in ref.columns if c.startswith(name + "[")]
        assert cols
        for c in cols:
            assert values[c.replace("[", "_start[", 1)] == start[c], c
    assert ("grasp", "Boolean", "true") in plant and start["captured"] == 1
    # the controller: the phase's own parameter, its duration, and goals from the plant outputs
    ctrl = _as_float(_ssv(ssp, "resources/controller.ssv"))
    master_set = calls[-1][2]
    assert calls[-1][0] == "torque_optimal_controller"
    assert list(ctrl) == list(master_set)
    assert ctrl["phase"] == 2 and ctrl["duration"] == 0.3
    for k, v in master_set.items():
        assert ctrl[k] == pytest.approx(v, abs=1e-12), k
    # the SSD's run: the same times, captured throughout; the plant's integrals restart at 0,
    # which changes the integrator's error weights (a period may take another internal step),
    # so the rest agrees to round-off, far inside the integration tolerance (measured: tau
    # 8.5e-13 N m, q 3.6e-15 rad, hand2.r 1.3e-15 m)
    got = run_ssp(ssp, progress=False, validate=False).table
    assert np.array_equal(got["time"], ref["time"])
    assert (got["captured"] == 1).all() and (got["grasp"] == 1).all()
    assert got["E_abs"].iloc[0] == 0.0 and got["KE_lost"].iloc[-1] < 1e-12

    def diff(prefix: str) -> float:
        cols = [c for c in ref.columns if c.startswith(prefix)]
        return float(np.nanmax(np.abs(got[cols].to_numpy() - ref[cols].to_numpy())))

    assert diff("tau[") < 1e-11          # N m, of torques up to 0.8
    assert diff("q[") < 1e-13            # rad
    assert diff("hand2.r[") < 1e-13      # m


def test_phase_out_of_range(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    for phase in ("0", "3"):
        assert main(["export-ssp", "coordinated", "--phase", phase,
                     "--out", str(tmp_path / "x.ssp")]) == 2
        assert "has phases 1..2" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


# ---- bad input -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def short_ssp(short_scenario: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _export(tmp_path_factory.mktemp("ssp") / "short.ssp", "short", "--scenario",
                   str(short_scenario))


def _rewrite(src: Path, dst: Path, edit: Callable[[dict[str, bytes]], None]) -> Path:
    with zipfile.ZipFile(src) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    edit(members)
    with zipfile.ZipFile(dst, "w") as zf:
        for n, data in members.items():
            zf.writestr(n, data)
    return dst


def _replace(member: str, old: str, new: str, count: int = 1) -> Callable[[dict[str, bytes]],
                                                                           None]:
    def edit(members: dict[str, bytes]) -> None:
        text = members[member].decode()
        assert old in text, old
        members[member] = text.replace(old, new, count).encode()
    return edit


def _drop(member: str) -> Callable[[dict[str, bytes]], None]:
    return lambda members: members.pop(member) and None


BAD = {
    "no SSD": (_drop(SSD), "has no SystemStructure.ssd"),
    "schema": (_replace(SSD, ' version="1.0"', ""),
               "does not validate against the SSP 1.0 schema"),
    "not XML": (_replace(SSD, "<ssd:System ", "<ssd:System <"), "not well-formed XML"),
    "unknown component": (_replace(SSD, 'name="controller"', 'name="ctrl"'),
                          "unknown component 'ctrl'"),
    "connection to an unknown component": (
        _replace(SSD, 'endElement="controller"', 'endElement="nobody"'),
        "unknown component 'nobody'"),
    "unknown connector": (_replace(SSD, 'startConnector="q[1]"', 'startConnector="q_start[1]"'),
                          "has no connector 'q_start[1]'"),
    "variable the FMU lacks": (_replace(SSD, 'startConnector="q[1]"', 'startConnector="qq[1]"'),
                               "has no variable 'qq[1]'"),
    "connector the FMU lacks": (_replace(SSD, '<ssd:Connector name="tau[1]"',
                                         '<ssd:Connector name="foo" kind="output"/>'
                                         '<ssd:Connector name="tau[1]"'),
                                "has no variable 'foo'"),
    "connector unit": (_replace(SSD, '<ssc:Real unit="N.m"/>', '<ssc:Real unit="m"/>'),
                       "unit mismatch"),
    "parameter unit": (_replace("resources/plant.ssv", 'unit="rad"', 'unit="deg"'),
                       "unit mismatch"),
    "unknown parameter": (_replace("resources/controller.ssv", 'name="kp"', 'name="kq"'),
                          "has no variable 'kq'"),
    "missing FMU": (_drop("resources/rac_controller.fmu"), "is not in the archive"),
    "not an FMU": (lambda m: m.update({"resources/rac_controller.fmu": b"not a zip"}),
                   "resources/rac_controller.fmu is not an FMU"),
    "missing SSV": (_drop("resources/plant.ssv"), "is not in the archive"),
    "input to input": (_replace(SSD, 'startElement="controller" startConnector="tau[3]"',
                                'startElement="plant" startConnector="tau[3]"'),
                       "must join an output"),
    "unconnected torque": (_replace(SSD, '<ssd:Connection startElement="controller" '
                                    'startConnector="tau[3]" endElement="plant" '
                                    'endConnector="tau[3]"/>', ""),
                           "plant input 'tau[3]' is not connected"),
    "no step": (_replace(SSD, 'FixedStepMaster stepSize="0.001"', 'Other stepSize="0.001"'),
                "pass --step"),
}


def _snapshot(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_archive_gives_one_line_and_changes_no_result(
        case: str, short_ssp: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    # the packed FMUs are the built ones (tests/test_fmu_packaging.py validates them): skip
    # fmpy's validation, which takes most of the time of each case
    monkeypatch.setattr(master, "validate_fmu", lambda path: [])
    edit, message = BAD[case]
    bad = _rewrite(short_ssp, tmp_path / "bad.ssp", edit)
    out = tmp_path / "results"
    out.mkdir()
    (out / "short.csv").write_text("earlier result\n")
    before = _snapshot(out)
    rc = main(["run", str(bad), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert message in err
    assert err.startswith("cosim: error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert _snapshot(out) == before


def test_not_a_zip_and_scenario_options(tmp_path: Path, short_ssp: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    text = tmp_path / "x.ssp"
    text.write_text("not a zip")
    assert main(["run", str(text), "--out", str(tmp_path / "r")]) == 2
    assert "not an SSP archive" in capsys.readouterr().err
    assert main(["run", str(short_ssp), "--set", "control.kp=1", "--out",
                 str(tmp_path / "r")]) == 2
    assert "--set: scenario options do not apply" in capsys.readouterr().err
    assert main(["run", "--step", "0.002", "--out", str(tmp_path / "r")]) == 2
    assert "--step applies to a run from an SSP" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_step_option_replaces_a_missing_annotation(short_ssp: Path, tmp_path: Path) -> None:
    edit, _ = BAD["no step"]
    bare = _rewrite(short_ssp, tmp_path / "bare.ssp", edit)
    ref = run_ssp(short_ssp, progress=False, validate=False).table
    got = run_ssp(bare, step=0.001, progress=False, validate=False).table
    assert np.array_equal(ref.to_numpy(float), got.to_numpy(float), equal_nan=True)
