"""A run from an SSP 1.0 archive (``cosim run FILE.ssp``): a plant and a controller, connected
and parameterised by the archive's SSD and parameter sets, run by the package's master loop and
written as a scenario run is.

The system must have two FMU components named ``plant`` and ``controller`` (what
``cosim export-ssp`` writes). Every connector must be a variable of its FMU with the same
causality, type and unit; every connection must join an output to an input of the same name
(the master connects by name) in the same unit, every plant Real input must be driven by the
controller, and a controller input left unconnected keeps its start value (the master's own
connection check, :func:`cosim.master.check_connection`, applies as well). Parameters are set
as the parameter sets give them, before initialisation, in their order. The step is this
package's annotation of the ``DefaultExperiment`` (or ``--step``), the run goes from its
``startTime`` (default 0) to its ``stopTime``.

The checks of a scenario's run apply before anything runs (:mod:`cosim.checks`): the step
divides the duration, the controller carries the plant's robot model (unless its parameters
give one, ``model.urdf``), a dry pass initialises the plant and the controller with the
archive's parameter values, and the plant's grasp points and the controller's goals lie within
the arms' reach; ``cosim run FILE.ssp`` checks the results folder and its free space too.
"""

from __future__ import annotations

import dataclasses
import math
import re
import shutil
import tempfile
import zipfile
from collections.abc import Container, Mapping
from dataclasses import dataclass
from pathlib import Path

from cosim import checks
from cosim.fmu import LoadedFmu
from cosim.master import (
    FmuCache,
    Recorder,
    RunError,
    RunResult,
    controller_start_parameters,
    plan_phases,
    simulate,
    variable_unit,
)
from cosim.scenario import Phase
from cosim.ssd import SSD_FILE, Component, Connection, Connector, SspError, System, Value
from cosim.ssd_read import read_system
from cosim.ssp import CONTROLLER, PLANT
from cosim.tables import TableStorage

_FILE_NAME = re.compile(r"[\w.+-]+")


@dataclass
class _SspParameters:
    """The parameter source of a run from an SSP: its parameter sets, as they are."""

    path: Path
    period: float
    plant: dict[str, Value]
    controller: dict[str, Value]

    def plant_parameters(self) -> dict[str, Value]:
        return dict(self.plant)

    def controller_parameters(self, phase: Phase, plant_outputs: Mapping[str, float],
                              has: Container[str]) -> dict[str, Value]:
        return dict(self.controller)


class SspRun:
    """An SSP archive opened for a run: read, its FMUs extracted (until :meth:`close`) and
    loaded, and the system checked against them."""

    def __init__(self, path: str | Path, *, step: float | None = None,
                 validate: bool = True) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"SSP not found: {self.path}")
        if not zipfile.is_zipfile(self.path):
            raise SspError(f"{self.path}: not an SSP archive (not a zip file)")
        self._tmp = Path(tempfile.mkdtemp(prefix="cosim_ssp_"))
        self._cache = FmuCache(validate)
        try:
            self._open(step)
        except (SspError, zipfile.BadZipFile) as e:
            self.close()
            raise SspError(f"{self.path}: {e}") from None
        except BaseException:
            self.close()
            raise

    def _open(self, step: float | None) -> None:
        with zipfile.ZipFile(self.path) as zf:
            self.system = read_system(zf)
            comps = _components(self.system)
            files = {name: Path(zf.extract(c.source, self._tmp)) for name, c in comps.items()}
        fmus = {name: self._load(name, comps[name], f) for name, f in files.items()}
        self.period, self.start_time, stop = _timing(self.system, step)
        connected = check_system(comps, self.system.connections, fmus)
        phase = Phase(self.system.origin.get("phaseName", self.system.name),
                      str(files[CONTROLLER]), stop - self.start_time)
        [self._plan] = plan_phases([phase], fmus[PLANT], self._cache, self.period)
        self._plan.inputs = [n for n in self._plan.inputs if n in connected]
        self._plant = fmus[PLANT]
        self._source = _SspParameters(self.path, self.period,
                                      parameter_values(comps[PLANT], fmus[PLANT]),
                                      parameter_values(comps[CONTROLLER], fmus[CONTROLLER]))
        self._controller_label = f"{self.path}/{comps[CONTROLLER].source}"
        self._check()

    def _check(self) -> None:
        """The checks of a scenario's run (module doc), on the phase as the archive sets it."""
        plant, plan = self._plant, dataclasses.replace(self._plan,
                                                       parameters=dict(self._source.controller))
        checks.check_robot_models(plant, [plan])
        y, index = checks.dry_start(
            plant, self._source.plant_parameters(), [plan],
            lambda p, y, i: controller_start_parameters(self._source, self._plan, y, i))
        packed = plant.unzip_dir / checks.ROBOT_URDF
        if packed.is_file():
            checks.check_reach(packed, [plan], y, index, {plan.index: self._source.controller})

    @property
    def table_shape(self) -> tuple[int, int]:
        """(rows, columns) of the result table at the most."""
        diagnostics = [(self._plan.path.stem, self._plan.diagnostics)]
        return self._plan.steps + 1, len(Recorder.layout(self._plant, diagnostics))

    @property
    def table_bytes(self) -> int:
        """The bytes of the result table at the most."""
        return Recorder.nbytes(self._plant, [(self._plan.path.stem, self._plan.diagnostics)],
                               self._plan.steps + 1)

    def _load(self, name: str, comp: Component, file: Path) -> LoadedFmu:
        try:
            return self._cache.get(file)
        except (zipfile.BadZipFile, KeyError) as e:
            raise SspError(f"component '{name}': {comp.source} is not an FMU ({e})") from None

    @property
    def name(self) -> str:
        """The result's name: the SSD's, or the file's stem if that is no file name."""
        return self.system.name if _FILE_NAME.fullmatch(self.system.name) else self.path.stem

    def run(self, progress: bool = True, storage: TableStorage | None = None) -> RunResult:
        """Run the system; the result as a scenario run's (controller: ``FILE.ssp/resources/
        x.fmu``). ``storage``: where its table goes (default: by the memory limit, in the
        temporary folder)."""
        try:
            result = simulate(self._source, self.name, self._plant, [self._plan],
                              progress=progress, start_time=self.start_time, storage=storage)
        except RunError as e:
            self._label(e.result)
            raise
        self._label(result)
        return result

    def _label(self, result: RunResult) -> None:
        for record in result.phases:
            record.controller = self._controller_label
        if "controllers" in result.meta:
            result.meta["controllers"] = [self._controller_label]

    def close(self) -> None:
        self._cache.cleanup()
        shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self) -> SspRun:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def run_ssp(path: str | Path, *, step: float | None = None, progress: bool = True,
            validate: bool = True) -> RunResult:
    """Run an SSP archive's system (see :class:`SspRun`)."""
    with SspRun(path, step=step, validate=validate) as s:
        return s.run(progress)


def _components(system: System) -> dict[str, Component]:
    comps: dict[str, Component] = {}
    for c in system.components:
        if c.name not in (PLANT, CONTROLLER):
            raise SspError(f"unknown component '{c.name}': the system must have the components "
                           f"'{PLANT}' and '{CONTROLLER}'")
        if c.name in comps:
            raise SspError(f"component '{c.name}' appears twice")
        comps[c.name] = c
    missing = [n for n in (PLANT, CONTROLLER) if n not in comps]
    if missing:
        raise SspError(f"{SSD_FILE} has no component '{missing[0]}'")
    return comps


def _timing(system: System, step: float | None) -> tuple[float, float, float]:
    """Step size, start and stop time."""
    h = step if step is not None else system.step_size
    if h is None:
        raise SspError(f"{SSD_FILE} gives no step size (its DefaultExperiment has no "
                       "space-robot-cosim FixedStepMaster annotation): pass --step")
    if not (math.isfinite(h) and h > 0):
        raise SspError(f"the step size must be a positive number, got {h!r}")
    t0 = system.start_time if system.start_time is not None else 0.0
    if system.stop_time is None:
        raise SspError(f"{SSD_FILE}: DefaultExperiment has no stopTime")
    if not system.stop_time > t0:
        raise SspError(f"{SSD_FILE}: stopTime {system.stop_time!r} is not after the start "
                       f"time {t0!r}")
    return h, t0, system.stop_time


# ---- checks of an SSD against its FMUs -------------------------------------------------------

def _check_connector(comp: str, con: Connector, fmu: LoadedFmu) -> None:
    v = fmu.variables.get(con.name)
    where = f"connector '{comp}.{con.name}'"
    if v is None:
        raise SspError(f"{where}: {fmu.path.name} has no variable '{con.name}'")
    if con.kind != v.causality:
        raise SspError(f"{where} is an {con.kind}, the FMU variable an {v.causality}")
    if con.type is not None and con.type != v.type:
        raise SspError(f"{where} is {con.type}, the FMU variable {v.type}")
    if con.unit is not None and con.unit != variable_unit(v):
        raise SspError(f"unit mismatch: {where} is in '{con.unit}', the FMU variable in "
                       f"'{variable_unit(v)}'")


def _end(comps: Mapping[str, dict[str, Connector]], fmus: Mapping[str, LoadedFmu],
         k: Connection, element: str, connector: str) -> Connector:
    if element not in comps:
        raise SspError(f"connection {k}: unknown component '{element}'")
    con = comps[element].get(connector)
    if con is None:
        if connector not in fmus[element].variables:
            raise SspError(f"connection {k}: {fmus[element].path.name} has no variable "
                           f"'{connector}'")
        raise SspError(f"connection {k}: component '{element}' has no connector '{connector}'")
    return con


def _check_connection(comps: Mapping[str, dict[str, Connector]],
                      fmus: Mapping[str, LoadedFmu], k: Connection) -> tuple[str, str]:
    """(source component, variable name) of a connection from an output to an input."""
    a = _end(comps, fmus, k, k.start_element, k.start_connector)
    b = _end(comps, fmus, k, k.end_element, k.end_connector)
    ends = [(k.start_element, a), (k.end_element, b)]
    if a.kind == "input":  # start and end do not say which way the data flows
        ends.reverse()
    (src, s), (dst, d) = ends
    if (s.kind, d.kind) != ("output", "input") or src == dst:
        raise SspError(f"connection {k} must join an output of one component to an input of "
                       "the other")
    units = (variable_unit(fmus[src].variables[s.name]), variable_unit(fmus[dst].variables[d.name]))
    if units[0] != units[1]:
        raise SspError(f"unit mismatch: connection {k} joins '{units[0]}' to '{units[1]}'")
    if s.name != d.name:
        raise SspError(f"connection {k}: the master connects variables of the same name only")
    return src, s.name


def check_system(comps: Mapping[str, Component], connections: list[Connection],
                 fmus: Mapping[str, LoadedFmu]) -> set[str]:
    """Check the connectors and connections against the FMUs; returns the controller inputs
    that are connected (every plant Real input must be)."""
    declared: dict[str, dict[str, Connector]] = {}
    for name, c in comps.items():
        for con in c.connectors:
            _check_connector(name, con, fmus[name])
        declared[name] = {con.name: con for con in c.connectors}
    torques = fmus[PLANT].names("input")
    fed: dict[str, set[str]] = {PLANT: set(), CONTROLLER: set()}
    for k in connections:
        src, var = _check_connection(declared, fmus, k)
        dst = CONTROLLER if src == PLANT else PLANT
        if dst == PLANT and var not in torques:
            raise SspError(f"connection {k}: the master drives only the plant's Real inputs")
        if var in fed[dst]:
            raise SspError(f"connection {k}: input '{dst}.{var}' is connected twice")
        fed[dst].add(var)
    missing = [n for n in torques if n not in fed[PLANT]]
    if missing:
        raise SspError(f"plant input '{missing[0]}' is not connected: the controller must drive "
                       "every plant Real input")
    return fed[CONTROLLER]


def parameter_values(comp: Component, fmu: LoadedFmu) -> dict[str, Value]:
    """A component's parameter values, checked against its FMU's variables."""
    out: dict[str, Value] = {}
    for p in comp.parameters:
        v = fmu.variables.get(p.name)
        where = f"parameter '{comp.name}.{p.name}'"
        if v is None:
            raise SspError(f"{where}: {fmu.path.name} has no variable '{p.name}'")
        if v.causality not in ("parameter", "input"):
            raise SspError(f"{where}: the FMU variable is an {v.causality}, which takes no value")
        if p.type != v.type:
            raise SspError(f"{where} is {p.type}, the FMU variable {v.type}")
        if p.type == "Real" and p.unit is not None and p.unit != variable_unit(v):
            raise SspError(f"unit mismatch: {where} is in '{p.unit}', the FMU variable in "
                           f"'{variable_unit(v)}'")
        out[p.name] = p.value
    return out
