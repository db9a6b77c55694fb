"""Checks made before anything runs: a bad input stops the invocation with one message that
names it, before any step is taken and before anything is written.

- the timing: the period divides every phase's duration (:func:`steps_of`), the output
  interval is a multiple of the period (:func:`rows_every`);
- the phases that options name exist (:func:`check_phase_numbers`);
- every parameter value has its variable's type, causality and declared range
  (:func:`check_parameter_values`);
- the controllers' robot model is the plant's (:func:`check_robot_models`);
- the results fit on the results folder's file system (:func:`check_space`): the files the
  invocation writes and the result tables that exceed the memory limit, which are kept on disk
  there (:mod:`cosim.tables`);
- a dry pass (:func:`dry_start`): the plant is initialised with its start values, and every
  phase's controller is instantiated and initialised with the parameters the master will set,
  then freed. The goals of a phase after the first are the plant's grasp points when that phase
  starts, which only the run knows: the dry pass gives every phase the grasp points at the run's
  start, which the controllers check as they check any goal (finite); where each grasp point
  lies is the reach check's (:func:`check_reach`: every grasp point within its arm's reach at
  the start, from the plant's URDF).
"""

from __future__ import annotations

import functools
import hashlib
import math
import shutil
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from fmpy.model_description import ScalarVariable

from cosim.fmu import FmuError, FmuInstance, LoadedFmu
from cosim.fmu_log import ERRORS
from cosim.paths import file_version
from cosim.robot import read_urdf
from cosim.scenario import Phase
from cosim.tables import LIMIT_VARIABLE, nearest_folder

#: Relative tolerance of "the period divides the duration" (and the output interval).
DIVIDES_RTOL = 1e-9
#: Default time between CSV rows (s), rounded to a whole number of periods.
DEFAULT_OUTPUT_INTERVAL = 0.01
#: Bytes per number of a result CSV, at most (``%.12g`` and a comma take 19 or fewer).
CSV_VALUE_BYTES = 25
#: Bytes of a run's own figures and sidecars (.snapshots.png, .tau.png, .columns.json,
#: .phases.csv), of its HTML viewer, and of the paper's figures and REPORT.md, at most.
RUN_FILES_BYTES = 2 * 10**6
VIEWER_BYTES = 10 * 10**6
PAPER_FILES_BYTES = 2 * 10**6
ROBOT_URDF = "resources/robot.urdf"
#: The instance names of the dry pass end with this.
DRY_PASS = "(dry pass)"


class CheckError(ValueError):
    """An input that a check refuses (the message names it and gives the numbers)."""


class PhasePlanLike(Protocol):
    """What the checks read of a phase's plan (:class:`cosim.master.PhasePlan`)."""

    index: int
    phase: Phase
    path: Path
    fmu: LoadedFmu
    parameters: dict[str, Any]
    steps: int
    diagnostics: list[str]


def _where(plan: PhasePlanLike) -> str:
    return f"phase {plan.index} ({plan.phase.name}): {plan.path.name}"


# ---- timing ------------------------------------------------------------------------------------

def _multiple(x: float, period: float) -> int | None:
    """n if x is n >= 1 periods to within DIVIDES_RTOL, else None."""
    if not (math.isfinite(x) and x > 0):
        return None
    n = round(x / period)
    return n if n >= 1 and abs(x - n * period) <= DIVIDES_RTOL * x else None


def steps_of(duration: float, period: float, where: str) -> int:
    """The number of periods of a phase; the period must divide its duration."""
    n = _multiple(duration, period)
    if n is None:
        raise CheckError(f"{where}: the period {period:g} s does not divide the duration "
                         f"{duration:g} s ({duration / period:.6g} periods); give a duration "
                         "that is a whole number of periods")
    return n


def rows_every(output_interval: float | None, period: float) -> int:
    """Every how many steps a CSV row is written. ``None``: the default interval, rounded to a
    whole number of periods (at least one); a given interval must be a finite positive
    multiple of the period."""
    if output_interval is None:
        return max(1, round(DEFAULT_OUTPUT_INTERVAL / period))
    n = _multiple(output_interval, period)
    if n is None:
        raise CheckError(f"--output-interval {output_interval:g} s must be a positive multiple "
                         f"of the period {period:g} s")
    return n


def check_phase_numbers(option: str, phases: Sequence[int], counts: Mapping[str, int]) -> None:
    """Every phase number an option names (0: every phase) exists in at least one run."""
    most = max(counts.values(), default=0)
    bad = sorted(k for k in phases if k > most)
    if bad:
        have = ", ".join(f"{run} {n} phase{'s' * (n != 1)}" for run, n in counts.items())
        raise CheckError(f"{option} for phase {', '.join(map(str, bad))}, which no run has "
                         f"({have})")


# ---- parameter values --------------------------------------------------------------------------

def _bound(v: ScalarVariable, which: str) -> float | None:
    x = getattr(v, which, None)
    if x is None and v.declaredType is not None:
        x = getattr(v.declaredType, which, None)
    return None if x is None else float(x)


def _type_problem(v: ScalarVariable, value: Any) -> str | None:
    """Why ``value`` cannot be the value of ``v`` by its type, or None."""
    t = v.type
    if t == "Boolean":
        return None if isinstance(value, bool) else "a Boolean (true or false)"
    if t == "String":
        return None if isinstance(value, str) else "a String"
    if isinstance(value, bool) or not isinstance(value, int | float):
        return "an Integer" if t in ("Integer", "Enumeration") else "a Real number"
    if t in ("Integer", "Enumeration") and not isinstance(value, int):
        return "an Integer"
    return None


def check_parameter_values(fmu: LoadedFmu, values: Mapping[str, Any], where: str) -> None:
    """Every value is of a parameter of the FMU, of its type and within its declared range."""
    for name, value in values.items():
        v = fmu.variables.get(name)
        if v is None:
            raise CheckError(f"{where}: no variable '{name}'")
        if v.causality != "parameter" or v.variability not in ("fixed", "tunable"):
            raise CheckError(f"{where}: '{name}' is not a parameter (causality {v.causality}, "
                             f"variability {v.variability})")
        problem = _type_problem(v, value)
        if problem:
            raise CheckError(f"{where}: '{name}' is {v.type}, so its value must be {problem}, "
                             f"not {value!r}")
        if v.type in ("Real", "Integer", "Enumeration"):
            lo, hi = _bound(v, "min"), _bound(v, "max")
            if (lo is not None and value < lo) or (hi is not None and value > hi):
                raise CheckError(f"{where}: '{name}' = {value!r} is outside its range "
                                 f"[{lo if lo is not None else '-inf'}, "
                                 f"{hi if hi is not None else 'inf'}]")


# ---- the robot models --------------------------------------------------------------------------

def packed_robot(fmu: LoadedFmu) -> bytes | None:
    """The URDF an FMU carries (``resources/robot.urdf``), if any."""
    f = fmu.unzip_dir / ROBOT_URDF
    return f.read_bytes() if f.is_file() else None


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def check_robot_models(plant: LoadedFmu, plans: Sequence[PhasePlanLike]) -> None:
    """The robot model each controller carries is the plant's, byte for byte, unless the phase
    gives it another on purpose (a non-empty ``model.urdf``: model-error studies)."""
    ours = packed_robot(plant)
    if ours is None:
        return
    for plan in plans:
        theirs = packed_robot(plan.fmu)
        if theirs is None or theirs == ours or plan.parameters.get("model.urdf"):
            continue
        raise CheckError(
            f"{_where(plan)} carries another robot model ({ROBOT_URDF}, sha256 "
            f"{_sha(theirs)[:12]}) than the plant {plant.path.name} (sha256 {_sha(ours)[:12]}): "
            "use controllers built for the plant's robot (cmake -DDUALARM_ROBOT_URDF=...), or "
            "give the controller a model deliberately with --param model.urdf=FILE")


# ---- disk space --------------------------------------------------------------------------------

def size_text(n: float) -> str:
    """12345678 -> '12.3 MB'."""
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} bytes"


def space_needed(tables: Mapping[str, tuple[int, int, int]], every: int, on_disk: int, *,
                 figures: bool, viewer: bool, paper: bool) -> dict[str, int]:
    """The bytes an invocation puts on the results folder's file system, at most, by what:
    the CSV files (``tables``: run -> rows, columns and phases of its table; every
    ``every``-th row is written, and each phase's first row and the last), the figures
    (``figures``: each run's; ``viewer``: its HTML viewer; ``paper``: the paper's figures and
    REPORT.md) and the tables kept on disk while the runs last (``on_disk`` bytes)."""
    csv = sum(CSV_VALUE_BYTES * cols * (math.ceil(rows / every) + 2 * phases + 2)
              for rows, cols, phases in tables.values())
    drawn = len(tables) * (RUN_FILES_BYTES + VIEWER_BYTES * viewer) * figures \
        + PAPER_FILES_BYTES * paper
    return {"CSV files": csv, "figures": drawn,
            f"result tables beyond the memory limit ({LIMIT_VARIABLE})": on_disk}


def free_bytes(folder: Path) -> int:
    """Bytes free to this user on the file system of ``folder`` (or of its nearest existing
    parent)."""
    return shutil.disk_usage(nearest_folder(folder)).free


def check_space(target: Path, need: Mapping[str, int]) -> None:
    """What the invocation writes (``need``: bytes by what, :func:`space_needed`) fits on the
    file system of the results folder ``target``, where its staging folder and the tables kept
    on disk go."""
    total, free = sum(need.values()), free_bytes(target.parent)
    if total > free:
        parts = ", ".join(f"{what} {size_text(n)}" for what, n in need.items() if n)
        raise CheckError(f"results folder {target}: the invocation needs about "
                         f"{size_text(total)} ({total} bytes: {parts}) on its file system, which "
                         f"has {size_text(free)} ({free} bytes) free: free some space, or use a "
                         "longer control.period, shorter phases or a longer --output-interval")


# ---- the dry pass ------------------------------------------------------------------------------

def _rejected(what: str, messages: list[tuple[int, str]], e: Exception) -> FmuError:
    """The error of an FMU that refused a call: its logged errors (else all it logged, else
    the exception)."""
    said = [(status, m.strip()) for status, m in messages if m.strip()]
    errors = [m for status, m in said if status in ERRORS] or [m for _, m in said]
    return FmuError(f"{what}: {'; '.join(errors) if errors else e}")


def _initialised(fmu: LoadedFmu, name: str, params: Mapping[str, Any], what: str,
                 read: Callable[[FmuInstance], Any] | None = None) -> Any:
    """Instantiate and initialise an FMU with ``params``, ``read`` it, free it. ``what``
    names it and its values in an error, with what the FMU logged (kept, not shown, when it
    accepts them)."""
    ok = False
    messages: list[tuple[int, str]] = []

    def keep(status: int, message: str) -> None:
        messages.append((status, message))

    try:
        inst = FmuInstance(fmu, f"{name} {DRY_PASS}", sink=keep)
    except Exception as e:  # noqa: BLE001 - fmpy raises plain Exception here
        raise _rejected(f"{fmu.path.name} cannot be instantiated", messages, e) from None
    try:
        inst.initialize(start_time=0.0, parameters=params)
        out = read(inst) if read else None
        ok = True
    except Exception as e:  # noqa: BLE001 - any failure is the FMU rejecting the values
        raise _rejected(what, messages, e) from None
    finally:
        inst.close(terminate=ok)
    return out


def dry_start(plant: LoadedFmu, plant_parameters: Mapping[str, Any],
              plans: Sequence[PhasePlanLike],
              start_parameters: Callable[[PhasePlanLike, np.ndarray, Mapping[str, int]],
                                         dict[str, Any]]) -> tuple[np.ndarray, dict[str, int]]:
    """The dry pass (module doc). ``start_parameters(plan, y, index)``: the parameters the
    master sets on a phase's controller from the plant outputs ``y``. Returns the plant's
    outputs at the start and their index by name."""
    names = plant.names("output")
    y = _initialised(plant, "plant", plant_parameters,
                     f"the plant {plant.path.name} rejects its start values",
                     lambda inst: inst.get(inst.real_vector(names)).copy())
    index = {n: i for i, n in enumerate(names)}
    for plan in plans:
        params = start_parameters(plan, y, index)
        check_parameter_values(plan.fmu, params, _where(plan))
        _initialised(plan.fmu, f"controller{plan.index}", params,
                     f"{_where(plan)} rejects its parameters")
    return y, index


# ---- reach -------------------------------------------------------------------------------------

def arm_reach(urdf: Path, hand_link: str) -> tuple[str, float]:
    """The first moving joint of the chain from the base to ``hand_link`` and the reach from it:
    the sum of the joint-to-joint distances after it, up to the hand's frame (no configuration
    puts the hand farther from that joint). Read once per file version (a sweep asks for the
    same file's reach in every case)."""
    return _arm_reach(file_version(urdf), hand_link)


@functools.lru_cache(maxsize=64)
def _arm_reach(version: tuple[str, int, int], hand_link: str) -> tuple[str, float]:
    urdf = Path(version[0])
    root = ET.parse(urdf).getroot()
    joints = {j.get("name", ""): j for j in root.findall("joint")}
    chain = read_urdf(urdf).chain(hand_link)
    moving = [j for j in chain if joints[j].get("type") != "fixed"]
    if not moving:
        raise CheckError(f"{urdf}: link '{hand_link}' is not moved by any joint")
    first = chain.index(moving[0])

    def offset(j: str) -> float:
        origin = joints[j].find("origin")
        xyz = origin.get("xyz", "0 0 0") if origin is not None else "0 0 0"
        return float(np.linalg.norm([float(c) for c in xyz.split()]))

    return moving[0], sum(offset(j) for j in chain[first + 1:])


def _vec(y: np.ndarray, index: Mapping[str, int], name: str) -> np.ndarray | None:
    keys = [f"{name}[{c}]" for c in (1, 2, 3)]
    return np.array([y[index[k]] for k in keys]) if all(k in index for k in keys) else None


def _hand_link(plan: PhasePlanLike, k: int) -> str | None:
    name = f"hand{k}.link"
    if name in plan.parameters:
        return str(plan.parameters[name])
    v = plan.fmu.variables.get(name)
    return None if v is None or v.start is None else str(v.start)


def _given(params: Mapping[str, Any], name: str) -> np.ndarray | None:
    keys = [f"{name}[{c}]" for c in (1, 2, 3)]
    ok = all(isinstance(params.get(k), int | float) for k in keys)
    return np.array([float(params[k]) for k in keys]) if ok else None


def check_reach(urdf: Path, plans: Sequence[PhasePlanLike], y: np.ndarray,
                index: Mapping[str, int],
                goals: Mapping[int, Mapping[str, Any]] | None = None) -> None:
    """Each grasp point that a phase's controller takes as hand k's goal (it has ``goalk.r``)
    lies within arm k's reach from its first moving joint, at the start (the plant outputs
    ``y``; the base and the target move during a run, by a few centimetres in the paper's).
    ``goals``: a phase's (by its index) controller parameters where they give the goals
    themselves (an SSP's): each ``goalk.r`` must be within reach too."""
    done: set[tuple[int, str, tuple[float, ...]]] = set()
    for plan in plans:
        for k in (1, 2):
            link = _hand_link(plan, k)
            if f"goal{k}.r[1]" not in plan.fmu.variables or link is None:
                continue
            joint, reach = arm_reach(urdf, link)
            shoulder = _vec(y, index, f"{joint}.r")
            points = {f"grasp point {k}": _vec(y, index, f"grasp{k}.r"),
                      f"the goal of hand {k} (goal{k}.r)":
                      _given((goals or {}).get(plan.index, {}), f"goal{k}.r")}
            for what, point in points.items():
                if point is None or shoulder is None or (k, link, tuple(point)) in done:
                    continue
                done.add((k, link, tuple(point)))
                dist = float(np.linalg.norm(point - shoulder))
                if dist > reach:
                    at = ", ".join(f"{c:.4g}" for c in point)
                    raise CheckError(
                        f"{_where(plan)}: {what} at ({at}) m is {dist:.4g} m from {joint}, "
                        f"beyond the reach of hand {k} ({link}): {reach:.4g} m (the sum of its "
                        "joint-to-joint distances in the plant's URDF)")
