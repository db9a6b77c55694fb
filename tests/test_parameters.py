"""The one map from the scenario to the FMU variables (cosim/parameters.py): every entry names
variables the FMUs have, in the entry's unit, with the entry's values as their start values;
the build's header is the table's conversion of the scenario; the master sets what the FMUs
start with."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import PAPER
from fmpy import read_model_description
from fmpy.model_description import ModelDescription, ScalarVariable

from cosim import parameters as pm
from cosim import scenario as sc
from cosim.fmu import FmuInstance, load_fmu
from cosim.paths import ROOT, build_dir, fmu_dir

RAW = tomllib.loads(PAPER.read_text())
FMUS = (pm.PLANT, *pm.CONTROLLERS)
VERSIONS = ("", "_fmi3")


def _description(ident: str, version: str) -> ModelDescription:
    path = fmu_dir() / f"{ident}{version}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run `bash scripts/build_fmus.sh` first", pytrace=False)
    return read_model_description(str(path))


def _unit(v: ScalarVariable) -> str | None:
    if v.unit is not None:
        return v.unit
    return v.declaredType.unit if v.declaredType is not None else None


def _targets() -> list[tuple[pm.Entry, pm.Target, str]]:
    return [(e, t, f) for e in pm.TABLE for t in e.targets for f in t.fmus]


def test_the_table_reads_known_scenario_keys_once() -> None:
    """Each key is one of the schema's, of the kind the entry says (number, vector or switch),
    used by one entry only; names are distinct (they become C fields and macros); the optional
    keys are the entries with a default."""
    keys = [k for e in pm.TABLE for k in e.keys]
    assert len(keys) == len(set(keys))
    assert len({e.name for e in pm.TABLE}) == len(pm.TABLE)
    for e in pm.TABLE:
        for dotted in e.keys:
            section, key = dotted.split(".")
            kind, _ = sc.SCHEMA[section][key]
            assert kind == ("bool" if e.boolean else "float" if e.scalar else "vec"), dotted
            assert (dotted in pm.OPTIONAL) == (e.default is not None), dotted
        assert all(f in FMUS for t in e.targets for f in t.fmus), e.name


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize(("entry", "target", "ident"), _targets(),
                         ids=[f"{f}:{t.variable}" for _, t, f in _targets()])
def test_every_target_is_a_variable_of_its_fmu_in_the_unit_and_with_the_start_value(
        entry: pm.Entry, target: pm.Target, ident: str, version: str) -> None:
    md = _description(ident, version)
    variables = {v.name: v for v in md.modelVariables}
    expected = entry.assignments(target.variable, RAW)
    causality = {"parameter"} if target.role is pm.Role.PARAMETER else {"input", "parameter"}
    for name, value in expected.items():
        assert name in variables, f"{ident}{version} has no variable {name}"
        v = variables[name]
        assert v.causality in causality, (name, v.causality)
        if entry.boolean:  # a switch: a Boolean without a unit
            assert v.type == "Boolean" and _unit(v) is None, name
            assert _start(v) is value, (name, v.start, value)
            continue
        assert v.type in ("Real", "Float64"), name
        assert _unit(v) == entry.unit, (name, _unit(v), entry.unit)
        assert float(v.start) == value, (name, v.start, value)  # %.17g: the same double
    # a vector has no element beyond the table's
    assert f"{target.variable}[{len(expected) + 1}]" not in variables


def test_generated_header_is_the_tables_conversion_of_the_scenario() -> None:
    header = build_dir() / "generated" / "scenario_defaults.h"
    if not header.exists():
        pytest.fail(f"{header} is missing: run `bash scripts/build_fmus.sh` first",
                    pytrace=False)
    text = header.read_text()
    assert text == pm.c_header(RAW, PAPER.name)
    macros = dict(re.findall(r"^#define (SCN_\w+) (.*)$", text, re.M))
    for e in pm.TABLE:
        literal = macros[f"SCN_{e.name.upper()}"]
        assert [float(x) for x in literal.strip("{}").split(",")] == e.values(RAW), e.name
    # degrees are converted once, here, as the master does: the old formula, bit for bit
    q = RAW["initial"]["arm1_q_deg"] + RAW["initial"]["arm2_q_deg"] + RAW["initial"]["rw_q_deg"]
    start = [float(x) for x in macros["SCN_Q_START"].strip("{}").split(",")]
    assert start == [float(x) for x in np.deg2rad(q)]
    assert int(macros["SCN_Q_START_N"]) == len(q)


def test_the_generator_needs_the_standard_library_only(tmp_path: Path) -> None:
    """The build runs it with CMake's Python: no site-packages, no cosim package import."""
    out = tmp_path / "scenario_defaults.h"
    subprocess.run([sys.executable, "-I", "-S",
                    str(ROOT / "fmu_src" / "tools" / "gen_scenario_header.py"), str(PAPER),
                    str(out)], check=True)
    assert out.read_text() == pm.c_header(RAW, PAPER.name)


def _start(v: ScalarVariable) -> float | bool:
    if v.type == "Boolean":
        return str(v.start).lower() in ("true", "1")
    return float(v.start)


def _start_values(ident: str, names: Any) -> dict[str, float | bool]:
    variables = {v.name: v for v in _description(ident, "").modelVariables}
    return {n: _start(variables[n]) for n in names}


def test_the_master_sets_the_plant_to_its_own_start_values_for_the_paper_scenario() -> None:
    scn = sc.load(PAPER)
    p = scn.plant_parameters()
    assert len(p) == 15 + 3 + 4 + 1 + 3 + 3 + 4 + 3 + 3 + 1
    assert p == _start_values(pm.PLANT, p)
    assert p["actuator.saturate"] is False


@pytest.mark.parametrize(("run", "ident"), [("individual", pm.RAC),
                                            ("coordinated", pm.TORQUE_OPTIMAL)])
def test_the_master_sets_a_controller_to_its_start_values_at_the_paper_start(
        run: str, ident: str) -> None:
    """At the scenario's start (the goals from the plant's grasp points there), the master's
    controller parameters are the FMU's start values; a torque-optimal `duration` of 0 is the
    phase's default, the scenario's phase duration."""
    scn = sc.load(PAPER)
    phase = scn.runs[run][0]
    plant_start = _start_values(pm.PLANT, [f"grasp{g}.r_start[{c}]" for g in (1, 2)
                                           for c in (1, 2, 3)])
    outputs = {k.replace("_start", ""): v for k, v in plant_start.items()}
    variables = {v.name for v in _description(ident, "").modelVariables}
    params = scn.controller_parameters(phase, outputs, variables)
    assert {"kp", "kd", "duration", "goal1.r[1]", "goal2.r[3]"} <= set(params)
    starts = _start_values(ident, params)
    if ident == pm.TORQUE_OPTIMAL:
        assert starts.pop("duration") == 0.0
        assert params.pop("duration") == RAW["path"]["phase1_duration"]
    assert params == starts


@pytest.mark.parametrize(("ident", "phase", "key"), [
    (pm.RAC, None, "individual_duration"),
    (pm.TORQUE_OPTIMAL, 1, "phase1_duration"),
    (pm.TORQUE_OPTIMAL, 2, "phase2_duration"),
])
def test_the_c_duration_defaults_are_the_tables(ident: str, phase: int | None, key: str) -> None:
    """With no duration set, a controller's path lasts the table's duration (a C default the
    modelDescription does not show for the torque-optimal controller)."""
    entry = next(e for e in pm.TABLE if e.name == key)
    fmu = load_fmu(fmu_dir() / f"{ident}.fmu")
    inst = FmuInstance(fmu, "c")
    try:
        inst.initialize(parameters={"phase": phase} if phase else None)
        assert inst.get_value("ctrl.duration") == entry.values(RAW)[0]
    finally:
        inst.close()
        fmu.cleanup()
