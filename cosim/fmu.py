"""A thin, fast layer over fmpy's FMI 2.0 co-simulation API.

Variables are addressed by name; vectors of value references are prepared once
(:meth:`FmuInstance.real_vector`) and read or written with preallocated ctypes buffers, so the
per-step cost is one C call per vector, not one Python conversion per value.
"""

from __future__ import annotations

import ctypes
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Boolean, fmi2Real, fmi2ValueReference
from fmpy.model_description import ModelDescription, ScalarVariable


class FmuError(RuntimeError):
    """An FMU call failed or an FMU lacks what the caller needs."""


@dataclass
class RealVector:
    """A fixed list of Real variables read or written in one call."""

    names: tuple[str, ...]
    vrs: ctypes.Array
    buf: ctypes.Array
    array: np.ndarray = field(repr=False)


@dataclass
class BoolVector:
    """A fixed list of Boolean variables read in one call (values as 0/1)."""

    names: tuple[str, ...]
    vrs: ctypes.Array
    buf: ctypes.Array
    array: np.ndarray = field(repr=False)


@dataclass
class LoadedFmu:
    path: Path
    model_description: ModelDescription
    unzip_dir: Path
    variables: dict[str, ScalarVariable]

    def cleanup(self) -> None:
        shutil.rmtree(self.unzip_dir, ignore_errors=True)


def load_fmu(path: str | Path) -> LoadedFmu:
    """Read and extract an FMU (FMI 2.0 Co-Simulation)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"FMU not found: {path}")
    md = read_model_description(str(path))
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise FmuError(f"{path}: an FMI 2.0 Co-Simulation FMU is required")
    unzip = Path(extract(str(path), unzipdir=tempfile.mkdtemp(prefix="cosim_fmu_")))
    return LoadedFmu(path, md, unzip, {v.name: v for v in md.modelVariables})


class FmuInstance:
    """One instance of a loaded FMU, with name-based access to its variables."""

    def __init__(self, fmu: LoadedFmu, instance_name: str, logger: bool = False) -> None:
        self.fmu = fmu
        md = fmu.model_description
        self.slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=str(fmu.unzip_dir),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self.slave.instantiate(loggingOn=logger)
        self._component = self.slave.component
        # Raw ctypes functions (argtypes set by fmpy): no per-call logging or conversion.
        dll = self.slave.dll
        self._get_real = dll.fmi2GetReal
        self._set_real = dll.fmi2SetReal
        self._do_step = dll.fmi2DoStep
        self.time = 0.0

    # ---- lookup -------------------------------------------------------------------------------
    def var(self, name: str) -> ScalarVariable:
        try:
            return self.fmu.variables[name]
        except KeyError:
            raise FmuError(f"{self.fmu.path.name} has no variable '{name}'") from None

    def real_vector(self, names: Sequence[str]) -> RealVector:
        vrs = (fmi2ValueReference * len(names))()
        for i, n in enumerate(names):
            v = self.var(n)
            if v.type != "Real":
                raise FmuError(f"{self.fmu.path.name}: '{n}' is {v.type}, not Real")
            vrs[i] = v.valueReference
        buf = (fmi2Real * len(names))()
        arr = np.ctypeslib.as_array(buf)
        return RealVector(tuple(names), vrs, buf, arr)

    def bool_vector(self, names: Sequence[str]) -> BoolVector:
        vrs = (fmi2ValueReference * len(names))()
        for i, n in enumerate(names):
            v = self.var(n)
            if v.type != "Boolean":
                raise FmuError(f"{self.fmu.path.name}: '{n}' is {v.type}, not Boolean")
            vrs[i] = v.valueReference
        buf = (fmi2Boolean * len(names))()
        return BoolVector(tuple(names), vrs, buf, np.ctypeslib.as_array(buf))

    def get_bool(self, vec: BoolVector) -> np.ndarray:
        status = self.slave.dll.fmi2GetBoolean(self._component, vec.vrs, len(vec.names), vec.buf)
        if status > 1:
            raise FmuError(f"{self.fmu.path.name}: fmi2GetBoolean failed (status {status})")
        return vec.array

    # ---- values -------------------------------------------------------------------------------
    def get(self, vec: RealVector) -> np.ndarray:
        """Read the vector into its buffer; returns a view (copy it to keep it)."""
        status = self._get_real(self._component, vec.vrs, len(vec.names), vec.buf)
        if status > 1:
            raise FmuError(f"{self.fmu.path.name}: fmi2GetReal failed (status {status})")
        return vec.array

    def set(self, vec: RealVector, values: np.ndarray | Sequence[float] | None = None) -> None:
        if values is not None:
            vec.array[:] = values
        status = self._set_real(self._component, vec.vrs, len(vec.names), vec.buf)
        if status > 1:
            raise FmuError(f"{self.fmu.path.name}: fmi2SetReal failed (status {status})")

    def set_values(self, values: Mapping[str, float | bool | str]) -> None:
        """Set variables of any type by name (parameters, inputs)."""
        for name, value in values.items():
            v = self.var(name)
            vr = [v.valueReference]
            if v.type == "Real":
                self.slave.setReal(vr, [float(value)])
            elif v.type == "Boolean":
                self.slave.setBoolean(vr, [bool(value)])
            elif v.type == "Integer":
                self.slave.setInteger(vr, [int(value)])
            else:
                self.slave.setString(vr, [str(value)])

    def get_value(self, name: str) -> float | bool | str:
        v = self.var(name)
        vr = [v.valueReference]
        if v.type == "Real":
            return self.slave.getReal(vr)[0]
        if v.type == "Boolean":
            return bool(self.slave.getBoolean(vr)[0])
        if v.type == "Integer":
            return self.slave.getInteger(vr)[0]
        s = self.slave.getString(vr)[0]
        return s.decode() if isinstance(s, bytes) else s

    def set_boolean(self, name: str, value: bool) -> None:
        vr = (fmi2ValueReference * 1)(self.var(name).valueReference)
        val = (fmi2Boolean * 1)(1 if value else 0)
        status = self.slave.dll.fmi2SetBoolean(self._component, vr, 1, val)
        if status > 1:
            raise FmuError(f"{self.fmu.path.name}: fmi2SetBoolean('{name}') failed")

    # ---- life cycle ---------------------------------------------------------------------------
    def initialize(self, start_time: float = 0.0, parameters: Mapping | None = None) -> None:
        self.slave.setupExperiment(startTime=start_time)
        if parameters:
            self.set_values(parameters)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        self.time = start_time

    def step(self, h: float) -> None:
        status = self._do_step(self._component, self.time, h, 1)
        if status > 1:  # fmi2Warning is logged by the FMU and the step is valid
            raise FmuError(
                f"{self.fmu.path.name}: fmi2DoStep at t={self.time:.6f} s returned status {status}"
            )
        self.time += h

    def close(self) -> None:
        try:
            self.slave.terminate()
        except Exception:  # noqa: BLE001 - terminate may be illegal after an error
            pass
        self.slave.freeInstance()
