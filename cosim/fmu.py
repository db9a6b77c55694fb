"""A thin, fast layer over fmpy's FMI 2.0 and FMI 3.0 co-simulation APIs.

Variables are addressed by name; vectors of value references are prepared once
(:meth:`FmuInstance.real_vector`) and read or written with preallocated ctypes buffers, so the
per-step cost is one C call per vector, not one Python conversion per value. A master's step
loop goes one further with :class:`FmiCall`: a call whose arguments are all prepared ctypes
objects (the values read straight into, or written from, any memory, e.g. a row of a numpy
table), which converts and allocates nothing when it is made.
"""

from __future__ import annotations

import copy
import ctypes
import shutil
import tempfile
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Boolean, fmi2Real, fmi2ValueReference
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3ValueReference
from fmpy.model_description import ModelDescription, ScalarVariable

from cosim.fmu_log import FMI2_ROUTES, Sink, fmi3_logger, log_sink


class FmuError(RuntimeError):
    """An FMU call failed or an FMU lacks what the caller needs."""


class FmiCall:
    """One FMI call with its arguments prepared once: ``status = call.fn(*call.args)``.

    ``fn`` is a second handle on the DLL's entry point without argtypes, and every argument a
    ctypes object, so that making the call converts nothing and allocates nothing. A pointer
    argument made with :func:`pointer_arg` may be moved between calls by setting its ``value``
    (an address); the caller keeps the memory it points to alive."""

    __slots__ = ("fn", "args", "what")

    def __init__(self, fn: Callable[..., int], args: tuple[Any, ...], what: str) -> None:
        self.fn = fn
        self.args = args
        self.what = what  # "<file>: fmi2GetReal" for messages

    def __call__(self) -> int:
        return int(self.fn(*self.args))

    def check(self, status: int, t: float) -> None:
        """Raise FmuError if ``status`` (this call's) is an error."""
        if status > 1:
            raise FmuError(f"{self.what} at t={t:.6f} s returned status {status}")


def pointer_arg(address: int = 0) -> ctypes.c_void_p:
    """A pointer argument for :class:`FmiCall` (its ``value`` may be moved later)."""
    return ctypes.c_void_p(address)


@dataclass
class _Vector:
    names: tuple[str, ...]
    vrs: ctypes.Array
    buf: ctypes.Array
    array: np.ndarray = field(repr=False)


class RealVector(_Vector):
    """A fixed list of Real variables read or written in one call."""


class BoolVector(_Vector):
    """A fixed list of Boolean variables read in one call (values as 0/1)."""


@dataclass
class LoadedFmu:
    path: Path
    model_description: ModelDescription
    unzip_dir: Path
    variables: dict[str, ScalarVariable]
    #: facts derived from the unzipped files, computed once per load (e.g. the joint limits)
    memo: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)
    #: the fmpy slave object that loaded the binary; every instance's slave is a copy of it
    _library: Any = field(default=None, repr=False, compare=False)
    _live: int = field(default=0, repr=False, compare=False)      # instances not yet freed
    _removed: bool = field(default=False, repr=False, compare=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def names(self, causality: str, type_: str | None = "Real") -> list[str]:
        """Names of the variables of a causality (and type; None: any), in description order."""
        return [v.name for v in self.model_description.modelVariables
                if v.causality == causality and (type_ is None or v.type == type_)]

    def slave(self, instance_name: str) -> Any:
        """An fmpy slave object (FMU2Slave, FMU3Slave) for a new instance of this FMU. fmpy
        loads the binary and looks up its functions for every object it makes; here that is
        done once per loaded FMU, and each instance's object is a copy sharing them. Give it
        back with :meth:`release` when its instance is freed."""
        with self._lock:
            if self._removed:
                raise FmuError(f"{self.path.name}: its unzip folder was removed")
            if self._library is None:
                md = self.model_description
                api = _Fmi3Api if md.fmiVersion == "3.0" else _Fmi2Api
                self._library = api.slave_class(
                    guid=md.guid, unzipDirectory=str(self.unzip_dir),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="")
            slave = copy.copy(self._library)
            self._live += 1
        slave.instanceName = instance_name
        # fmpy's own freeInstance would unload the binary the instances share: free the
        # instance only (the binary stays until cleanup and the last release)
        slave.freeLibrary = _keep_library
        return slave

    def release(self) -> None:
        """An instance made from :meth:`slave` is freed (the last one after :meth:`cleanup`
        unloads the binary)."""
        with self._lock:
            self._live -= 1
            library = self._unload()
        if library is not None:
            library.freeLibrary()

    def cleanup(self) -> None:
        """Remove the unzip folder, and unload the binary once no instance is left."""
        with self._lock:
            self._removed = True
            library = self._unload()
        if library is not None:
            library.freeLibrary()
        shutil.rmtree(self.unzip_dir, ignore_errors=True)

    def _unload(self) -> Any:
        """The library to unload now (under the lock), if any."""
        if not self._removed or self._live or self._library is None:
            return None
        library, self._library = self._library, None
        return library


def _keep_library() -> None:
    """A copied slave's freeLibrary: the binary belongs to its LoadedFmu."""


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


# Raw ctypes calls, all with the same signatures: get/set(component, vrs, n, buf) and
# do_step(component, t, h, noSetFMUStatePriorToCurrentPoint).
_VectorCall = Callable[[Any, ctypes.Array, int, ctypes.Array], int]
_StepCall = Callable[[Any, float, float, int], int]


class _FmiApi:
    """The calls of one FMI version behind one interface: fmpy's ctypes functions (argtypes set
    by fmpy, no per-call logging or conversion) for the per-step vectors, the methods of its
    slave class (FMU2Slave, FMU3Slave) for the rest."""

    prefix: str                                        # "fmi2", "fmi3" (for messages)
    slave_class: type[FMU2Slave] | type[FMU3Slave]
    vr_t: type[ctypes.c_uint]                          # value reference, Float64, Boolean
    real_t: type[ctypes.c_double]
    bool_t: type[ctypes.c_int] | type[ctypes.c_bool]
    get_real: _VectorCall
    set_real: _VectorCall
    get_bool: _VectorCall
    set_bool: _VectorCall
    do_step: _StepCall
    fmpy_types: dict[str, str]                         # variable type -> fmpy's get/set name

    def __init__(self, slave: Any) -> None:
        # variable type -> the slave's (get, set) of values by value reference
        self.scalar: dict[str, tuple[Callable, Callable]] = {
            t: (getattr(slave, f"get{n}"), getattr(slave, f"set{n}"))
            for t, n in self.fmpy_types.items()}
        dll, api, real = slave.dll, self.prefix, self.fmpy_types["Real"]
        self.dll = dll
        self.get_real_name, self.set_real_name = f"{api}Get{real}", f"{api}Set{real}"
        self.get_real = self._vector_call(getattr(dll, self.get_real_name))
        self.set_real = self._vector_call(getattr(dll, self.set_real_name))
        self.get_bool = self._vector_call(getattr(dll, f"{api}GetBoolean"))
        self.set_bool = self._vector_call(getattr(dll, f"{api}SetBoolean"))

    def raw(self, name: str) -> Callable[..., int]:
        """A handle on the DLL's entry point of its own, without argtypes (every argument is
        then passed as the ctypes object it is), returning the int status."""
        fn = self.dll[name]  # item access: a new function object, not fmpy's
        fn.argtypes = None
        fn.restype = ctypes.c_int
        return fn

    def vector_args(self, component: ctypes.c_void_p, vrs: ctypes.Array, n: int,
                    values: Any) -> tuple[Any, ...]:
        """The arguments of a get/set of n values (FMI 3.0 passes n twice)."""
        return (component, vrs, ctypes.c_size_t(n), values)

    def step_args(self, component: ctypes.c_void_p, t: ctypes.c_double,
                  h: ctypes.c_double) -> tuple[Any, ...]:
        """The arguments of a doStep from t over h (noSetFMUStatePriorToCurrentPoint true)."""
        return (component, t, h, ctypes.c_int(1))

    @staticmethod
    def _vector_call(fn: Callable) -> _VectorCall:
        """A get/set function of the DLL as (component, vrs, n, buf) -> status."""
        raise NotImplementedError

    @staticmethod
    def bool_value(value: bool) -> Any:
        """A Boolean as the FMI type's ctypes value."""
        raise NotImplementedError

    @staticmethod
    def enter_initialization(slave: Any, start_time: float,
                             set_parameters: Callable[[], None]) -> None:
        """From Instantiated to Initialization Mode, the parameters set on the way."""
        raise NotImplementedError

    @staticmethod
    def instantiate(slave: Any, sink: Sink, logging_on: bool) -> Callable[[], None]:
        """Instantiate with the FMU's messages going to ``sink``; returns what to call once
        the instance is freed."""
        raise NotImplementedError


class _Fmi2Api(_FmiApi):
    prefix = "fmi2"
    slave_class = FMU2Slave
    vr_t, real_t, bool_t = fmi2ValueReference, fmi2Real, fmi2Boolean
    fmpy_types = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String"}

    def __init__(self, slave: FMU2Slave) -> None:
        super().__init__(slave)
        self.do_step = slave.dll.fmi2DoStep

    @staticmethod
    def _vector_call(fn: Callable) -> _VectorCall:
        return fn

    @staticmethod
    def bool_value(value: bool) -> Any:
        return 1 if value else 0

    @staticmethod
    def enter_initialization(slave: Any, start_time: float,
                             set_parameters: Callable[[], None]) -> None:
        slave.setupExperiment(startTime=start_time)
        set_parameters()
        slave.enterInitializationMode()

    @staticmethod
    def instantiate(slave: Any, sink: Sink, logging_on: bool) -> Callable[[], None]:
        callbacks, number = FMI2_ROUTES.callbacks(sink)
        try:
            slave.instantiate(callbacks=callbacks, loggingOn=logging_on)  # fmpy keeps them
        except BaseException:
            FMI2_ROUTES.release(number)
            raise
        return lambda: FMI2_ROUTES.release(number)


class _Fmi3Api(_FmiApi):
    prefix = "fmi3"
    slave_class = FMU3Slave
    vr_t, real_t, bool_t = fmi3ValueReference, fmi3Float64, fmi3Boolean
    fmpy_types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}

    def __init__(self, slave: FMU3Slave) -> None:
        super().__init__(slave)
        self._step_out = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
        self._step_refs = tuple(ctypes.pointer(x) for x in self._step_out)
        step3 = slave.dll.fmi3DoStep
        self.do_step = lambda c, t, h, no_set: step3(c, t, h, no_set, *self._step_refs)

    def vector_args(self, component: ctypes.c_void_p, vrs: ctypes.Array, n: int,
                    values: Any) -> tuple[Any, ...]:
        size = ctypes.c_size_t(n)
        return (component, vrs, size, values, size)

    def step_args(self, component: ctypes.c_void_p, t: ctypes.c_double,
                  h: ctypes.c_double) -> tuple[Any, ...]:
        return (component, t, h, ctypes.c_bool(True), *self._step_refs)

    @staticmethod
    def _vector_call(fn: Callable) -> _VectorCall:
        # an FMI 3.0 get/set takes the number of values twice (variables, then values)
        return lambda c, vr, n, buf: fn(c, vr, n, buf, n)

    @staticmethod
    def bool_value(value: bool) -> Any:
        return bool(value)

    @staticmethod
    def enter_initialization(slave: Any, start_time: float,
                             set_parameters: Callable[[], None]) -> None:
        # parameters in Instantiated, the experiment is part of the mode change
        set_parameters()
        slave.enterInitializationMode(startTime=start_time)

    @staticmethod
    def instantiate(slave: Any, sink: Sink, logging_on: bool) -> Callable[[], None]:
        slave.instantiate(loggingOn=logging_on, logMessage=fmi3_logger(sink))  # fmpy keeps it
        return lambda: None


class FmuInstance:
    """One instance of a loaded FMU (FMI 2.0 or 3.0), with name-based access to its
    variables. Its log messages go to ``sink`` (default: the ``cosim.fmu`` logger, see
    :mod:`cosim.fmu_log`); ``logger``: the FMU's debug logging on."""

    def __init__(self, fmu: LoadedFmu, instance_name: str, logger: bool = False,
                 sink: Sink | None = None) -> None:
        self.fmu = fmu
        api_class = _Fmi3Api if fmu.model_description.fmiVersion == "3.0" else _Fmi2Api
        self.slave = fmu.slave(instance_name)
        try:
            self._unroute = api_class.instantiate(self.slave, sink or log_sink(instance_name),
                                                  logger)
        except BaseException:
            fmu.release()
            raise
        self._component = self.slave.component
        self._api: _FmiApi = api_class(self.slave)
        self._component_arg = ctypes.c_void_p(self._component)
        self._closed = False
        self.time = 0.0

    # ---- lookup -------------------------------------------------------------------------------
    def var(self, name: str) -> ScalarVariable:
        try:
            return self.fmu.variables[name]
        except KeyError:
            raise FmuError(f"{self.fmu.path.name} has no variable '{name}'") from None

    def _refs(self, names: Sequence[str], type_: str) -> ctypes.Array:
        vrs = (self._api.vr_t * len(names))()
        for i, n in enumerate(names):
            v = self.var(n)
            if v.type != type_:
                raise FmuError(f"{self.fmu.path.name}: '{n}' is {v.type}, not {type_}")
            vrs[i] = v.valueReference
        return vrs

    def real_vector(self, names: Sequence[str]) -> RealVector:
        vrs = self._refs(names, "Real")
        buf = (self._api.real_t * len(names))()
        return RealVector(tuple(names), vrs, buf, np.ctypeslib.as_array(buf))

    def bool_vector(self, names: Sequence[str]) -> BoolVector:
        vrs = self._refs(names, "Boolean")
        buf = (self._api.bool_t * len(names))()
        return BoolVector(tuple(names), vrs, buf, np.ctypeslib.as_array(buf))

    @property
    def bool_dtype(self) -> np.dtype:
        """The numpy type of this FMI version's Boolean (int32 in 2.0, bool in 3.0)."""
        return np.dtype(self._api.bool_t)

    # ---- prepared calls (FmiCall) --------------------------------------------------------------
    def _vector_call(self, name: str, vec: _Vector, values: Any) -> FmiCall:
        args = self._api.vector_args(self._component_arg, vec.vrs, len(vec.names),
                                     vec.buf if values is None else values)
        return FmiCall(self._api.raw(name), args, f"{self.fmu.path.name}: {name}")

    def get_call(self, vec: RealVector, into: ctypes.c_void_p | None = None) -> FmiCall:
        """A get of the vector into its buffer, or into the memory ``into`` points to."""
        return self._vector_call(self._api.get_real_name, vec, into)

    def set_call(self, vec: RealVector, source: ctypes.c_void_p | None = None) -> FmiCall:
        """A set of the vector from its buffer, or from the memory ``source`` points to."""
        return self._vector_call(self._api.set_real_name, vec, source)

    def get_bool_call(self, vec: BoolVector, into: ctypes.c_void_p | None = None) -> FmiCall:
        """A get of the Boolean vector (as :attr:`bool_dtype` values)."""
        return self._vector_call(f"{self._api.prefix}GetBoolean", vec, into)

    def step_call(self, t: ctypes.c_double, h: float) -> FmiCall:
        """A doStep from ``t.value`` over h (the caller sets t and advances :attr:`time`)."""
        args = self._api.step_args(self._component_arg, t, ctypes.c_double(h))
        name = f"{self._api.prefix}DoStep"
        return FmiCall(self._api.raw(name), args, f"{self.fmu.path.name}: {name}")

    def get_bool(self, vec: BoolVector) -> np.ndarray:
        status = self._api.get_bool(self._component, vec.vrs, len(vec.names), vec.buf)
        if status > 1:
            raise FmuError(f"{self.fmu.path.name}: {self._api.prefix}GetBoolean failed "
                           f"(status {status})")
        return vec.array

    # ---- values -------------------------------------------------------------------------------
    def get(self, vec: RealVector) -> np.ndarray:
        """Read the vector into its buffer; returns a view (copy it to keep it)."""
        status = self._api.get_real(self._component, vec.vrs, len(vec.names), vec.buf)
        if status > 1:
            raise FmuError(f"{self.fmu.path.name}: {self._api.prefix}GetReal/Float64 failed "
                           f"(status {status})")
        return vec.array

    def set(self, vec: RealVector, values: np.ndarray | Sequence[float] | None = None) -> None:
        if values is not None:
            vec.array[:] = values
        status = self._api.set_real(self._component, vec.vrs, len(vec.names), vec.buf)
        if status > 1:
            raise FmuError(f"{self.fmu.path.name}: {self._api.prefix}SetReal/Float64 failed "
                           f"(status {status})")

    def set_values(self, values: Mapping[str, float | bool | str]) -> None:
        """Set variables of any type by name (parameters, inputs)."""
        for name, value in values.items():
            v = self.var(name)
            convert = _CONVERT.get(v.type, str)
            _, setter = self._api.scalar.get(v.type, self._api.scalar["String"])
            setter([v.valueReference], [convert(value)])

    def get_value(self, name: str) -> float | bool | str:
        v = self.var(name)
        getter, _ = self._api.scalar.get(v.type, self._api.scalar["String"])
        x = getter([v.valueReference])[0]
        if v.type == "Boolean":
            return bool(x)
        return x.decode() if isinstance(x, bytes) else x

    def set_boolean(self, name: str, value: bool) -> None:
        vr = (self._api.vr_t * 1)(self.var(name).valueReference)
        val = (self._api.bool_t * 1)(self._api.bool_value(value))
        status = self._api.set_bool(self._component, vr, 1, val)
        if status > 1:
            raise FmuError(f"{self.fmu.path.name}: {self._api.prefix}SetBoolean('{name}') "
                           "failed")

    # ---- life cycle ---------------------------------------------------------------------------
    def initialize(self, start_time: float = 0.0, parameters: Mapping | None = None) -> None:
        def set_parameters() -> None:
            if parameters:
                self.set_values(parameters)

        self._api.enter_initialization(self.slave, start_time, set_parameters)
        self.slave.exitInitializationMode()
        self.time = start_time

    def step(self, h: float) -> None:
        status = self._api.do_step(self._component, self.time, h, 1)
        if status > 1:  # fmi2Warning is logged by the FMU and the step is valid
            raise FmuError(
                f"{self.fmu.path.name}: {self._api.prefix}DoStep at t={self.time:.6f} s "
                f"returned status {status}"
            )
        self.time += h

    def close(self, terminate: bool = True) -> None:
        """Terminate (``terminate``) and free the instance. After a call failed, the instance
        may be in the Error state, where terminate is illegal: give ``terminate=False`` to only
        free it (legal in every state). Closing a closed instance does nothing."""
        if self._closed:
            return
        self._closed = True
        if terminate:
            try:
                self.slave.terminate()
            except Exception:  # noqa: BLE001 - an instance that cannot terminate is still freed
                pass
        # the instance only: the binary stays loaded for the FMU's next instances
        try:
            getattr(self.slave, f"{self._api.prefix}FreeInstance")(self.slave.component)
        finally:
            self._unroute()
            self.fmu.release()


#: how set_values converts a value for a variable of each type (other types: str)
_CONVERT: dict[str, Callable[[Any], Any]] = {"Real": float, "Boolean": bool, "Integer": int}
