"""A thin, fast layer over fmpy's FMI 2.0 and FMI 3.0 co-simulation APIs.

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
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3ValueReference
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

    def names(self, causality: str, type_: str | None = "Real") -> list[str]:
        """Names of the variables of a causality (and type; None: any), in description order."""
        return [v.name for v in self.model_description.modelVariables
                if v.causality == causality and (type_ is None or v.type == type_)]

    def cleanup(self) -> None:
        shutil.rmtree(self.unzip_dir, ignore_errors=True)


# FMI 3.0 type names -> the FMI 2.0 names the master checks connections with (Real, Integer).
_FMI3_TYPES = {"Float64": "Real", "Int32": "Integer"}


def load_fmu(path: str | Path) -> LoadedFmu:
    """Read and extract an FMU (FMI 2.0 or FMI 3.0 Co-Simulation). The variables of an FMI 3.0
    FMU are given the FMI 2.0 type names (Float64 -> Real, Int32 -> Integer) so that a 3.0
    controller connects to a 2.0 plant by name, type and unit like any other."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"FMU not found: {path}")
    md = read_model_description(str(path))
    if md.fmiVersion not in ("2.0", "3.0") or md.coSimulation is None:
        raise FmuError(f"{path}: an FMI 2.0 or FMI 3.0 Co-Simulation FMU is required")
    if md.fmiVersion == "3.0":
        for v in md.modelVariables:
            if v.type not in (*_FMI3_TYPES, "Boolean", "String"):
                raise FmuError(f"{path}: variable '{v.name}' has type {v.type}, which the master "
                               "does not handle")
            v.type = _FMI3_TYPES.get(v.type, v.type)
    unzip = Path(extract(str(path), unzipdir=tempfile.mkdtemp(prefix="cosim_fmu_")))
    return LoadedFmu(path, md, unzip, {v.name: v for v in md.modelVariables})


class FmuInstance:
    """One instance of a loaded FMU, with name-based access to its variables."""

    def __init__(self, fmu: LoadedFmu, instance_name: str, logger: bool = False) -> None:
        self.fmu = fmu
        md = fmu.model_description
        self.fmi3 = md.fmiVersion == "3.0"
        slave_cls = FMU3Slave if self.fmi3 else FMU2Slave
        self.slave = slave_cls(
            guid=md.guid,
            unzipDirectory=str(fmu.unzip_dir),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self.slave.instantiate(loggingOn=logger)
        self._component = self.slave.component
        # Raw ctypes functions (argtypes set by fmpy): no per-call logging or conversion.
        dll = self.slave.dll
        if self.fmi3:
            self._vr_t, self._real_t, self._bool_t = fmi3ValueReference, fmi3Float64, fmi3Boolean
            get3, set3 = dll.fmi3GetFloat64, dll.fmi3SetFloat64
            self._get_real = lambda c, vr, n, buf: get3(c, vr, n, buf, n)
            self._set_real = lambda c, vr, n, buf: set3(c, vr, n, buf, n)
            self._get_bool_fn = dll.fmi3GetBoolean
            self._set_bool_fn = dll.fmi3SetBoolean
            self._step_out = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
            refs = tuple(ctypes.byref(x) for x in self._step_out)
            step3 = dll.fmi3DoStep
            self._do_step = lambda c, t, h, no_set: step3(c, t, h, no_set, *refs)
        else:
            self._vr_t, self._real_t, self._bool_t = fmi2ValueReference, fmi2Real, fmi2Boolean
            self._get_real = dll.fmi2GetReal
            self._set_real = dll.fmi2SetReal
            self._get_bool_fn = dll.fmi2GetBoolean
            self._set_bool_fn = dll.fmi2SetBoolean
            self._do_step = dll.fmi2DoStep
        self._api = "fmi3" if self.fmi3 else "fmi2"
        self.time = 0.0

    def _bool_call(self, fn, vrs: ctypes.Array, n: int, buf: ctypes.Array) -> int:  # noqa: ANN001
        return fn(self._component, vrs, n, buf, n) if self.fmi3 else fn(self._component, vrs, n,
                                                                           buf)

    # ---- lookup -------------------------------------------------------------------------------
    def var(self, name: str) -> ScalarVariable:
        try:
            return self.fmu.variables[name]
        except KeyError:
            raise FmuError(f"{self.fmu.path.name} has no variable '{name}'") from None

    def real_vector(self, names: Sequence[str]) -> RealVector:
        vrs = (self._vr_t * len(names))()
        for i, n in enumerate(names):
            v = self.var(n)
            if v.type != "Real":
                raise FmuError(f"{self.fmu.path.name}: '{n}' is {v.type}, not Real")
            vrs[i] = v.valueReference
        buf = (self._real_t * len(names))()
        arr = np.ctypeslib.as_array(buf)
        return RealVector(tuple(names), vrs, buf, arr)

    def bool_vector(self, names: Sequence[str]) -> BoolVector:
        vrs = (self._vr_t * len(names))()
        for i, n in enumerate(names):
            v = self.var(n)
            if v.type != "Boolean":
                raise FmuError(f"{self.fmu.path.name}: '{n}' is {v.type}, not Boolean")
            vrs[i] = v.valueReference
        buf = (self._bool_t * len(names))()
        return BoolVector(tuple(names), vrs, buf, np.ctypeslib.as_array(buf))

    def get_bool(self, vec: BoolVector) -> np.ndarray:
        status = self._bool_call(self._get_bool_fn, vec.vrs, len(vec.names), vec.buf)
        if status > 1:
            raise FmuError(f"{self.fmu.path.name}: {self._api}GetBoolean failed (status {status})")
        return vec.array

    # ---- values -------------------------------------------------------------------------------
    def get(self, vec: RealVector) -> np.ndarray:
        """Read the vector into its buffer; returns a view (copy it to keep it)."""
        status = self._get_real(self._component, vec.vrs, len(vec.names), vec.buf)
        if status > 1:
            raise FmuError(f"{self.fmu.path.name}: {self._api}GetReal/Float64 failed "
                           f"(status {status})")
        return vec.array

    def set(self, vec: RealVector, values: np.ndarray | Sequence[float] | None = None) -> None:
        if values is not None:
            vec.array[:] = values
        status = self._set_real(self._component, vec.vrs, len(vec.names), vec.buf)
        if status > 1:
            raise FmuError(f"{self.fmu.path.name}: {self._api}SetReal/Float64 failed "
                           f"(status {status})")

    def set_values(self, values: Mapping[str, float | bool | str]) -> None:
        """Set variables of any type by name (parameters, inputs)."""
        for name, value in values.items():
            v = self.var(name)
            vr = [v.valueReference]
            sl = self.slave
            if v.type == "Real":
                (sl.setFloat64 if self.fmi3 else sl.setReal)(vr, [float(value)])
            elif v.type == "Boolean":
                sl.setBoolean(vr, [bool(value)])
            elif v.type == "Integer":
                (sl.setInt32 if self.fmi3 else sl.setInteger)(vr, [int(value)])
            else:
                sl.setString(vr, [str(value)])

    def get_value(self, name: str) -> float | bool | str:
        v = self.var(name)
        vr = [v.valueReference]
        sl = self.slave
        if v.type == "Real":
            return (sl.getFloat64 if self.fmi3 else sl.getReal)(vr)[0]
        if v.type == "Boolean":
            return bool(sl.getBoolean(vr)[0])
        if v.type == "Integer":
            return (sl.getInt32 if self.fmi3 else sl.getInteger)(vr)[0]
        s = self.slave.getString(vr)[0]
        return s.decode() if isinstance(s, bytes) else s

    def set_boolean(self, name: str, value: bool) -> None:
        vr = (self._vr_t * 1)(self.var(name).valueReference)
        val = (self._bool_t * 1)(bool(value) if self.fmi3 else (1 if value else 0))
        status = self._bool_call(self._set_bool_fn, vr, 1, val)
        if status > 1:
            raise FmuError(f"{self.fmu.path.name}: {self._api}SetBoolean('{name}') failed")

    # ---- life cycle ---------------------------------------------------------------------------
    def initialize(self, start_time: float = 0.0, parameters: Mapping | None = None) -> None:
        if self.fmi3:
            # FMI 3.0: parameters in Instantiated, the experiment is part of the mode change.
            if parameters:
                self.set_values(parameters)
            self.slave.enterInitializationMode(startTime=start_time)
        else:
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
                f"{self.fmu.path.name}: {self._api}DoStep at t={self.time:.6f} s returned "
                f"status {status}"
            )
        self.time += h

    def close(self) -> None:
        try:
            self.slave.terminate()
        except Exception:  # noqa: BLE001 - terminate may be illegal after an error
            pass
        self.slave.freeInstance()
