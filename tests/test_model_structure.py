"""Every built FMU's modelDescription.xml (FMI 2.0 and 3.0) against the FMI schemas and against
what its binary does.

- The description is valid against the XSD of its FMI version that fmpy ships, and fmpy's
  validator finds nothing.
- <DefaultExperiment> states startTime, stopTime and stepSize (the scenario's period); an FMU
  that integrates (it has the parameter solver.rtol) also its tolerance, = solver.rtol's default.
- Every Real has a unit (unit "1": a count or dimensionless, said so in the description); the
  counters and the other discrete quantities are declared discrete; text names the description's
  own API (no fmi2 function in a 3.0 description, and vice versa); FMI 3.0's `time` is value
  reference 0 in s.
- ModelStructure from the XML alone: every <Outputs> and <InitialUnknowns> entry has its
  `dependencies` attribute, and the declared dependencies are the true ones. The test perturbs
  each known (relative 1e-6, absolute 1e-6 for a zero; an Integer by one, towards its start
  value where it was moved from it; a Boolean toggled) and compares every unknown before the
  next step. An unknown that changes beyond round-off (1e-14 of the largest magnitude its
  vector has in any state tried) must list the known; a listed known must change the unknown in
  at least one of the states tried, except where EXEMPT says why no perturbation here can show
  it.
  At communication points (<Outputs>) the knowns are the inputs; each perturbation is undone by
  restoring the FMU state (so the plant's grasp input really is a rising edge: the capture
  happens at that communication point, as the FMU says); states: just after initialisation and
  after 20 steps. In Initialization Mode (<InitialUnknowns>) the knowns are the inputs and the
  parameters (FMI 2.0: "inputs, variables with initial=exact and the independent variable"),
  each set back after its perturbation. Each mode is tried at the scenario's initial state (the
  FMUs' start values), at a generic one (every Real known moved by 1-2 %, seeded), where no
  structural dependency is zero by accident of symmetry or rest, and, for an FMU with Boolean
  (Integer) parameters, at the generic one with every one of them turned (moved by one: the
  torque-optimal controller's phase 2). String parameters and the independent variable are not
  perturbed: dependencies on them are not checked.
"""

from __future__ import annotations

import fnmatch
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.model_description import ModelDescription, ModelVariable
from fmpy.validation import validate_fmu
from fmpy_slave import Slave
from lxml import etree

from cosim import parameters as pm
from cosim.paths import fmu_dir
from cosim.scenario import load

FMUS = sorted(fmu_dir().glob("*.fmu"))
SCHEMA = Path(fmpy.__file__).parent / "schema"
RAW = load(Path(__file__).parents[1] / "scenarios" / "paper_scenario.toml").data

#: A change beyond round-off, relative to the unknown's scale (Part.observed).
ROUND_OFF = 1e-14
#: The relative (absolute, for a zero) perturbation of a Real known.
DELTA = 1e-6
#: Steps before the second check at communication points.
STEPS = 20

#: Declared dependencies that no perturbation of this test can show:
#: (FMU file globs, unknown regex, known regex, why).
_CONTROLLERS = ("rac_controller*", "torque_optimal_controller*")
EXEMPT = [
    (("space_robot_plant*",), r"hand[12]\.", r"(q|qd)_start\[",
     "hand{1,2}.link, a String parameter the test does not change, may name any link: the "
     "hands' outputs list every joint, of which the default links move with their arm's"),
    (_CONTROLLERS, r".", r"(base\.|q\[|qd\[)",
     "model.urdf, a String parameter, may name any robot with the joint count of "
     "resources/robot.urdf, and hand{1,2}.link any link: the controllers' outputs list every "
     "robot-state input that acts on them for some robot model (with this one, for instance, the "
     "hands' roll joints and the reaction wheels move no hand)"),
    (("torque_optimal_controller*",), r"(tau\[|ctrl\.(tau_norm|null_rate_norm)$)",
     r"(target\.|grasp2\.r\[|phase$|nullspace_damping$)",
     "phase II's latch (the target's pose, mass and size, arm 2's grasp point on it), the phase "
     "and the null-space damping act on J* and tau through the controller's robot model too, "
     "which model.urdf may change (with this one the phase-II rows, for instance, do not move "
     "the null space with grasp2.r)"),
    (_CONTROLLERS, r"(tau\[|ctrl\.(tau_norm|task_residual|effort_ratio)$)", r"dls\.",
     "the damped least squares acts only where ctrl.sigma_min < dls.eps, in no state tried"),
    (_CONTROLLERS, r"ctrl\.(dls_active|dls_lambda|singular_time)$", r".",
     "0 in every state tried (ctrl.sigma_min >= dls.eps): the switch, its damping and how long "
     "it has been on change only near a singularity"),
    (("space_robot_plant*",), r"actuator\.saturated$", r"(tau\[|actuator\.saturate$)",
     "0 in every state tried: actuator.saturate clips only a torque beyond its URDF effort "
     "limit (100 N m), which no perturbation here reaches"),
    (("space_robot_plant*",), r"power$", r"actuator\.saturate$",
     "the switch changes the applied torques only beyond the effort limits (as above)"),
]

#: Quantities that change only at communication points or events: discrete (or Integer,
#: Boolean) wherever an FMU has them.
DISCRETE = {"solver.nSteps", "solver.nRHS", "solver.projection_v", "solver.projection_w",
            "KE_lost", "captured", "ctrl.started", "ctrl.phase", "ctrl.dls_active",
            "actuator.saturated"}


def _ids(p: Path) -> str:
    return p.stem


def _description(fmu: Path) -> ModelDescription:
    return read_model_description(str(fmu))


def _xml(fmu: Path) -> etree._Element:
    with zipfile.ZipFile(fmu) as z:
        return etree.fromstring(z.read("modelDescription.xml"))


# ---- the schemas and fmpy's validator -------------------------------------------------------

def test_every_fmu_is_checked() -> None:
    names = {p.stem for p in FMUS}
    for ident in (pm.PLANT, *pm.CONTROLLERS):
        assert {ident, f"{ident}_fmi3"} <= names, names


def _schema(root: etree._Element) -> etree.XMLSchema:
    """The XSD of the description's FMI version, as fmpy ships it."""
    v = root.get("fmiVersion")[0]
    return etree.XMLSchema(file=str(SCHEMA / f"fmi{v}" / f"fmi{v}ModelDescription.xsd"))


@pytest.mark.parametrize("fmu", FMUS, ids=_ids)
def test_description_is_valid_against_the_fmi_schema(fmu: Path) -> None:
    root = _xml(fmu)
    schema = _schema(root)
    assert schema.validate(root), str(schema.error_log)
    assert validate_fmu(str(fmu)) == []


@pytest.mark.parametrize("fmu", FMUS[:1] + [p for p in FMUS if p.stem.endswith("_fmi3")][:1],
                         ids=_ids)
def test_the_schema_check_can_fail(fmu: Path) -> None:
    root = _xml(fmu)
    root.append(root.find("DefaultExperiment"))  # after ModelStructure: out of order
    assert not _schema(root).validate(root)


# ---- DefaultExperiment, units, variability, text ----------------------------------------------

def _table(name: str) -> float:
    return next(e for e in pm.TABLE if e.name == name).values(RAW)[0]


@pytest.mark.parametrize("fmu", FMUS, ids=_ids)
def test_default_experiment_is_complete(fmu: Path) -> None:
    md = _description(fmu)
    e = md.defaultExperiment
    assert e is not None
    assert float(e.startTime) == 0.0
    assert float(e.stepSize) == _table("period")
    durations = {_table(k) for k in ("individual_duration", "phase1_duration",
                                     "phase2_duration")}
    assert float(e.stopTime) in durations
    rtol = next((v for v in md.modelVariables if v.name == "solver.rtol"), None)
    if rtol is None:
        assert e.tolerance is None
    else:  # the tolerance its solver uses by default
        assert float(e.tolerance) == float(rtol.start) > 0


@pytest.mark.parametrize(("ident", "stop"), [(pm.PLANT, "individual_duration"),
                                             (pm.RAC, "individual_duration"),
                                             (pm.TORQUE_OPTIMAL, "phase1_duration")])
def test_the_stop_times_are_the_scenarios(ident: str, stop: str) -> None:
    for suffix in ("", "_fmi3"):
        md = _description(fmu_dir() / f"{ident}{suffix}.fmu")
        assert float(md.defaultExperiment.stopTime) == _table(stop)


def _unit(v: ModelVariable) -> str | None:
    return v.unit or (v.declaredType.unit if v.declaredType is not None else None)


@pytest.mark.parametrize("fmu", FMUS, ids=_ids)
def test_every_real_has_a_unit(fmu: Path) -> None:
    md = _description(fmu)
    reals = [v for v in md.modelVariables if v.type in ("Real", "Float64")]
    assert [v.name for v in reals if not _unit(v)] == []
    units = {u.name for u in md.unitDefinitions}
    assert {_unit(v) for v in reals if _unit(v)} <= units


@pytest.mark.parametrize("fmu", FMUS, ids=_ids)
def test_discrete_quantities_are_discrete(fmu: Path) -> None:
    md = _description(fmu)
    have = [v for v in md.modelVariables if v.name in DISCRETE]
    assert [v.name for v in have if v.variability != "discrete"] == []


@pytest.mark.parametrize("fmu", FMUS, ids=_ids)
def test_text_names_the_descriptions_own_api(fmu: Path) -> None:
    md = _description(fmu)
    other = "fmi2" if md.fmiVersion == "3.0" else "fmi3"
    found = {v.name for v in md.modelVariables if other in (v.description or "")}
    if other in (md.description or ""):
        found.add("(model description)")
    assert found == set()


@pytest.mark.parametrize("fmu", [p for p in FMUS if p.stem.endswith("_fmi3")], ids=_ids)
def test_fmi3_time_is_value_reference_0_in_seconds(fmu: Path) -> None:
    md = _description(fmu)
    time = [v for v in md.modelVariables if v.causality == "independent"]
    assert [(v.name, v.valueReference, v.unit) for v in time] == [("time", 0, "s")]
    vrs = [v.valueReference for v in md.modelVariables]
    assert sorted(vrs) == list(range(len(vrs)))
    # the same variables as the FMI 2.0 twin, one value reference further
    md2 = _description(fmu.with_name(fmu.name.replace("_fmi3", "")))
    assert {v.name: v.valueReference + 1 for v in md2.modelVariables} == \
        {v.name: v.valueReference for v in md.modelVariables if v.name != "time"}


@pytest.mark.parametrize("fmu", FMUS, ids=_ids)
def test_every_unknown_states_its_dependencies(fmu: Path) -> None:
    root = _xml(fmu)
    if root.get("fmiVersion").startswith("2"):
        unknowns = root.findall("ModelStructure/Outputs/Unknown") + \
            root.findall("ModelStructure/InitialUnknowns/Unknown")
    else:
        unknowns = root.findall("ModelStructure/Output") + \
            root.findall("ModelStructure/InitialUnknown")
    assert unknowns
    assert [u.attrib for u in unknowns if "dependencies" not in u.attrib] == []


# ---- the declared dependencies against the binary --------------------------------------------

@dataclass
class Part:
    """One part of ModelStructure: its unknowns, the knowns they may depend on, the declared
    dependencies (unknown -> knowns), and what the perturbations showed: the largest change of
    each unknown under each known, and the largest magnitude of each vector of unknowns."""

    unknowns: list[ModelVariable]
    knowns: list[ModelVariable]
    declared: dict[str, set[str]]
    change: np.ndarray = field(init=False)
    magnitude: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.change = np.zeros((len(self.unknowns), len(self.knowns)))

    def observed(self) -> set[tuple[str, str]]:
        """(unknown, known) pairs where the unknown changed beyond round-off: more than
        ROUND_OFF times the largest magnitude its vector (`name[k]`) had in any state (so that
        neither a component that happens to be near zero nor an FMU at rest turns round-off
        into a dependency)."""
        scale = np.array([self.magnitude[_vector(u)] for u in self.unknowns])
        rows, cols = np.nonzero(self.change > ROUND_OFF * scale[:, None])
        return {(self.unknowns[i].name, self.knowns[j].name) for i, j in zip(rows, cols,
                                                                               strict=True)}


def _vector(v: ModelVariable) -> str:
    return v.name.split("[")[0]


def _perturbable(v: ModelVariable) -> bool:
    return v.type != "String"


def _part(md: ModelDescription, initial: bool) -> Part:
    entries = md.initialUnknowns if initial else md.outputs
    causalities = ("input", "parameter") if initial else ("input",)
    knowns = [v for v in md.modelVariables if v.causality in causalities and _perturbable(v)]
    every = {k.name for k in knowns}
    declared = {u.variable.name: every if u.dependencies is None
                else {d.name for d in u.dependencies} & every for u in entries}
    unknowns = [u.variable for u in entries if _perturbable(u.variable)]
    return Part(unknowns, knowns, declared)


def _perturbed(v: ModelVariable, x: float | int | bool) -> float | int | bool:
    if v.type == "Boolean":
        return not x
    if v.type in ("Integer", "Int32"):
        # one down where one up leaves the range or moves further from the start value
        down = (v.max is not None and x + 1 > int(v.max)) or x > int(v.start)
        return x - 1 if down else x + 1
    return x + (DELTA * abs(x) if x else DELTA)


def _observe(s: Slave, part: Part, restore_state: bool) -> None:
    """Perturb each known at the current state; note how much each unknown changed."""
    read = s.reader(part.unknowns)
    y0 = read()
    for u, y in zip(part.unknowns, np.abs(y0), strict=True):
        part.magnitude[_vector(u)] = max(part.magnitude.get(_vector(u), 0.0), y)
    for j, k in enumerate(part.knowns):
        x = s.get(k.name)
        state = s.save() if restore_state else None
        s.set(k.name, _perturbed(k, x))
        y1 = read()
        if restore_state:
            s.restore(state)
        else:
            s.set(k.name, x)
        part.change[:, j] = np.maximum(part.change[:, j], np.abs(y1 - y0))
    assert np.array_equal(read(), y0), "a perturbation was not undone"


def _generic_values(md: ModelDescription, seed: int = 1) -> dict[str, float]:
    """Every Real input and parameter moved by 1-2 % with a random sign, a zero to 0.01-0.02
    (a zero start is often a bound: a step limit, a "by default" duration)."""
    rng = np.random.default_rng(seed)
    out = {}
    for v in md.modelVariables:
        if v.causality in ("input", "parameter") and v.type in ("Real", "Float64"):
            x, r = float(v.start), rng.uniform(0.01, 0.02)
            out[v.name] = x * (1 + rng.choice((-1, 1)) * r) if x else r
    return out


def _states(md: ModelDescription) -> list[dict[str, float | int | bool]]:
    """The values set before initialisation for each state tried: none (the scenario's), the
    generic ones, and, when the FMU has Boolean or Integer parameters (a switch, a mode such as
    the torque-optimal controller's phase, that can make other dependencies act), the generic
    ones with every switch turned, every Integer parameter moved by one (as _perturbed does)."""
    generic: dict[str, float | int | bool] = dict(_generic_values(md))
    params = [v for v in md.modelVariables if v.causality == "parameter"]
    switches = {v.name: v.start not in ("true", "1") for v in params if v.type == "Boolean"}
    modes = {v.name: _perturbed(v, int(v.start)) for v in params
             if v.type in ("Integer", "Int32")}
    return [{}, generic] + [{**generic, **other} for other in (switches, modes) if other]


def _explore(fmu: Path) -> tuple[Part, Part]:
    """Both parts, observed in every state of _states."""
    md = _description(fmu)
    outputs, initial = _part(md, False), _part(md, True)
    h = float(md.defaultExperiment.stepSize)
    for values in _states(md):
        s = Slave(fmu)
        try:
            s.enter_initialization(values)
            _observe(s, initial, restore_state=False)
            s.exit_initialization()
            _observe(s, outputs, restore_state=True)
            for _ in range(STEPS):
                s.step(h)
            _observe(s, outputs, restore_state=True)
        finally:
            s.close()
    return outputs, initial


def _exempt(fmu: Path, unknown: str, known: str) -> bool:
    return any(any(fnmatch.fnmatch(fmu.name, g) for g in globs) and re.match(u, unknown)
               and re.match(k, known) for globs, u, k, _ in EXEMPT)


def _check(fmu: Path, part: Part, what: str) -> None:
    declared = {(u, k) for u, ks in part.declared.items() for k in ks}
    observed = part.observed()
    missing = sorted(observed - declared)
    spurious = sorted(p for p in declared - observed if not _exempt(fmu, *p))
    assert missing == [], f"{what}: {len(missing)} undeclared dependencies, e.g. {missing[:12]}"
    assert spurious == [], f"{what}: {len(spurious)} spurious dependencies, e.g. {spurious[:12]}"


@pytest.fixture(scope="module", params=FMUS, ids=_ids)
def explored(request: pytest.FixtureRequest) -> tuple[Path, Part, Part]:
    return request.param, *_explore(request.param)


def test_outputs_list_exactly_the_inputs_they_depend_on(explored: tuple[Path, Part, Part]) -> None:
    fmu, outputs, _ = explored
    _check(fmu, outputs, "ModelStructure/Outputs")


def test_initial_unknowns_list_exactly_the_knowns_they_depend_on(
        explored: tuple[Path, Part, Part]) -> None:
    fmu, _, initial = explored
    _check(fmu, initial, "ModelStructure/InitialUnknowns")


def test_the_plants_structure_is_what_its_physics_says() -> None:
    """The dependencies that matter to an importer, spelled out for the plant: at communication
    points only power depends on the torques (and the count of the torques clipped at their
    effort limits, which the reaction wheels have none of) and a capture changes the velocities,
    not the positions or the momentum; in Initialization Mode grasp does nothing."""
    for suffix in ("", "_fmi3"):
        md = _description(fmu_dir() / f"{pm.PLANT}{suffix}.fmu")
        outputs, initial = _part(md, False), _part(md, True)
        taus = {f"tau[{i}]" for i in range(1, 16)}
        assert {u for u, ks in outputs.declared.items() if ks & taus} == \
            {"power", "actuator.saturated"}
        assert outputs.declared["power"] == taus | {"grasp"}
        assert outputs.declared["actuator.saturated"] == {f"tau[{i}]" for i in range(1, 13)}
        on_grasp = {u for u, ks in outputs.declared.items() if "grasp" in ks}
        assert {"qd[1]", "base.v[1]", "hand2.w[3]", "KE", "KE_lost", "captured"} <= on_grasp
        assert not on_grasp & {"q[1]", "hand1.r[1]", "P[1]", "L[2]", "com[3]", "E_abs"}
        assert all("grasp" not in ks for ks in initial.declared.values())
        assert initial.declared["base.r[1]"] == {"base.r_start[1]"}
        assert initial.declared["solver.rtol_effective"] == {"solver.rtol"}
        assert initial.declared["power"] == taus | {f"qd_start[{i}]" for i in range(1, 16)} | \
            {"actuator.saturate"}
        assert initial.declared["E_abs"] == set()
