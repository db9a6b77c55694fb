"""Sweep files (TOML): the base scenario, the runs per case, the varied quantities (axes) and how
their values are combined into cases (studies), the metrics to keep and the maps to draw.

Every key is checked like a scenario's: an unknown key, a wrong type or a bad value is a
:class:`SweepError` whose one-line message names it. A case is a set of axis values; it becomes a
scenario through the scenario's own override mechanism (:func:`cosim.scenario.apply_overrides`
and :func:`cosim.scenario.validate`), plus controller parameters and controller FMUs per phase as
``cosim run --param`` and ``--controller`` give them. Nothing here runs anything.

Layout (``docs``: README, section "Parameter sweeps")::

    [sweep]                     # name, description, scenario, runs, set, out, metrics, ...
    [axes.NAME]                 # key | shift | param (+ phase) | controller, label, unit
    [[study]]                   # name, grid, zip, random: the cases
    [[map]]                     # study, x, y, z, file, title, mark, levels
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
import tomllib
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim import scenario as scenario_mod
from cosim.paths import SCENARIOS
from cosim.scenario import Scenario, ScenarioError
from cosim.sweep_store import HEAD, STATE, TAIL


class SweepError(ValueError):
    """The sweep file (or a --set given with it) is invalid; the message names the key."""


DEFAULT_RUNS = ("individual", "coordinated")
AXIS_KINDS = ("key", "shift", "param", "controller")
#: Columns every case row has; an axis may not take one of these names.
RESERVED = frozenset({*HEAD, *STATE, *TAIL})
_KEY_RE = re.compile(r"^([A-Za-z_][\w]*(?:\.[\w]+)+?)(?:\[(\d+)\])?$")

_SWEEP_KEYS = {"name", "description", "scenario", "runs", "set", "out", "metrics", "extremes",
               "check_reach", "reach_tolerance", "output_interval"}
_AXIS_KEYS = {*AXIS_KINDS, "phase", "run", "label", "unit"}
_STUDY_KEYS = {"name", "description", "grid", "zip", "random"}
_RANDOM_KEYS = {"n", "seed", "axes"}
_MAP_KEYS = {"study", "x", "y", "z", "file", "title", "mark", "levels"}


# ---- small checkers: each raises a SweepError that names the key ----------------------------

def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _known(table: Mapping[str, Any], known: set[str], where: str) -> None:
    unknown = sorted(set(table) - known)
    if unknown:
        raise SweepError(f"unknown key(s) {[f'{where}.{k}' for k in unknown]}; known in "
                         f"{where}: {sorted(known)}")


def _table(v: Any, where: str) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise SweepError(f"{where} must be a table, got {v!r}")
    return v


def _str(v: Any, where: str) -> str:
    if not isinstance(v, str) or not v:
        raise SweepError(f"{where} must be a non-empty string, got {v!r}")
    return v


def _str_list(v: Any, where: str) -> list[str]:
    if not isinstance(v, list) or not all(isinstance(s, str) and s for s in v):
        raise SweepError(f"{where} must be a list of strings, got {v!r}")
    return list(v)


def _number(v: Any, where: str, positive: bool = False) -> float:
    if not _is_number(v) or not math.isfinite(v):
        raise SweepError(f"{where} must be a finite number, got {v!r}")
    if positive and v <= 0:
        raise SweepError(f"{where} must be positive, got {v!r}")
    return float(v)


def _int(v: Any, where: str, minimum: int) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or v < minimum:
        raise SweepError(f"{where} must be an integer >= {minimum}, got {v!r}")
    return v


def _bool(v: Any, where: str) -> bool:
    if not isinstance(v, bool):
        raise SweepError(f"{where} must be true or false, got {v!r}")
    return v


def _numbers(v: Any, where: str, n: int) -> list[float]:
    if not isinstance(v, list) or len(v) != n or not all(_is_number(x) for x in v):
        raise SweepError(f"{where} must be a list of {n} numbers, got {v!r}")
    return [float(x) for x in v]


# ---- scenario keys: "section.key" or "section.key[i]" (1-based element of a vector) ----------

@dataclass(frozen=True)
class KeyRef:
    """A scenario value or one element of a scenario vector."""

    key: str              # dotted, as apply_overrides takes it
    index: int | None     # 1-based element, or None for the whole value

    @classmethod
    def parse(cls, text: str, where: str) -> KeyRef:
        m = _KEY_RE.match(text)
        if not m:
            raise SweepError(f"{where}: {text!r} is not a scenario key (section.key or "
                             "section.key[i])")
        index = int(m.group(2)) if m.group(2) else None
        if index == 0:
            raise SweepError(f"{where}: {text!r}: elements are numbered from 1")
        return cls(m.group(1), index)

    def __str__(self) -> str:
        return self.key if self.index is None else f"{self.key}[{self.index}]"

    def get(self, data: Mapping[str, Any]) -> Any:
        node: Any = data
        for part in self.key.split("."):
            if isinstance(node, list) and part.isdigit() and 0 < int(part) <= len(node):
                node = node[int(part) - 1]
            elif isinstance(node, dict) and part in node:
                node = node[part]
            else:
                raise ScenarioError(f"unknown key '{self.key}'")
        if self.index is None:
            return node
        if not isinstance(node, list) or self.index > len(node):
            raise ScenarioError(f"'{self.key}' has no element {self.index}")
        return node[self.index - 1]

    def kind(self) -> tuple[str, int | None] | None:
        """The scenario schema's (kind, length) of the value this refers to, if it is in it."""
        section, _, key = self.key.partition(".")
        entry = scenario_mod.SCHEMA.get(section, {}).get(key)
        if entry is None:
            return None
        return ("float", None) if self.index is not None else entry


# ---- axes ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Axis:
    """A varied quantity. kind: ``key`` (set a scenario value), ``shift`` (add the value to each
    of several scenario values: e.g. a target and its grasp points), ``param`` (a controller FMU
    parameter in phase ``phase``, 0 = every phase) or ``controller`` (the controller FMU of
    phase ``phase``, 0 = every phase); the last two in run ``run`` only, if given."""

    name: str
    kind: str
    keys: tuple[KeyRef, ...] = ()
    param: str = ""
    phase: int = 0
    run: str = ""
    label: str = ""
    unit: str = ""

    @property
    def numeric(self) -> bool:
        """Takes generated numbers (start/stop/num, random samples)."""
        if self.kind in ("shift", "param"):
            return True
        if self.kind == "key":
            kind = self.keys[0].kind()
            return kind is not None and kind[0] == "float"
        return False

    def check_value(self, v: Any, where: str) -> Any:
        """A value from the file, type-checked for this axis."""
        if self.kind == "controller":
            return _str(v, where)
        if self.kind == "param":
            if not isinstance(v, bool | int | float | str):
                raise SweepError(f"{where} must be a number, boolean or string, got {v!r}")
            return v
        if self.numeric:  # shift, a number or a vector's element
            return _number(v, where)
        kind = self.keys[0].kind()
        if kind is not None and kind[0] == "vec":
            return _numbers(v, where, int(kind[1] or 0))
        return v  # another scenario key (e.g. runs.*): checked when the case is built

    @property
    def title(self) -> str:
        text = self.label or self.name
        return f"{text} [{self.unit}]" if self.unit else text


def _parse_axis(name: str, raw: Any, base: Mapping[str, Any], runs: list[str]) -> Axis:
    where = f"axes.{name}"
    raw = _table(raw, where)
    _known(raw, _AXIS_KEYS, where)
    if name in RESERVED:
        raise SweepError(f"{where}: '{name}' is a column of the case table; choose another name")
    kinds = [k for k in AXIS_KINDS if k in raw]
    if len(kinds) != 1:
        raise SweepError(f"{where} needs exactly one of {list(AXIS_KINDS)}, has {kinds}")
    kind = kinds[0]
    label = _str(raw["label"], f"{where}.label") if "label" in raw else ""
    unit = _str(raw["unit"], f"{where}.unit") if "unit" in raw else ""
    if "phase" in raw and kind != "param":
        raise SweepError(f"{where}.phase: only a 'param' axis has a phase (a controller axis "
                         "gives it as controller = PHASE)")
    run = _str(raw["run"], f"{where}.run") if "run" in raw else ""
    if run and kind not in ("param", "controller"):
        raise SweepError(f"{where}.run: only a 'param' or 'controller' axis has a run")
    if run and run not in runs:
        raise SweepError(f"{where}.run: '{run}' is not one of sweep.runs {runs}")
    if kind == "key":
        ref = KeyRef.parse(_str(raw["key"], f"{where}.key"), f"{where}.key")
        _check_ref(ref, base, f"{where}.key")
        return Axis(name, kind, (ref,), label=label, unit=unit)
    if kind == "shift":
        texts = _str_list(raw["shift"], f"{where}.shift")
        if not texts:
            raise SweepError(f"{where}.shift must name at least one scenario key")
        refs = tuple(KeyRef.parse(t, f"{where}.shift") for t in texts)
        for ref in refs:
            _check_ref(ref, base, f"{where}.shift")
            if not _is_number(ref.get(base)):
                raise SweepError(f"{where}.shift: {ref} is not a number in the scenario")
        return Axis(name, kind, refs, label=label, unit=unit)
    if kind == "param":
        phase = _int(raw.get("phase", 0), f"{where}.phase", 0)
        return Axis(name, kind, param=_str(raw["param"], f"{where}.param"), phase=phase,
                    run=run, label=label, unit=unit)
    phase = _int(raw["controller"], f"{where}.controller", 0)
    return Axis(name, kind, phase=phase, run=run, label=label, unit=unit)


def _check_ref(ref: KeyRef, base: Mapping[str, Any], where: str) -> None:
    """The key exists in the scenario (so that apply_overrides takes it)."""
    try:
        ref.get(base)
    except ScenarioError as e:
        raise SweepError(f"{where}: {ref}: {e}") from None


def _shorthand_axis(name: str, base: Mapping[str, Any], where: str) -> Axis:
    """A name used in a study that no [axes] table defines: a scenario key."""
    ref = KeyRef.parse(name, where)
    _check_ref(ref, base, where)
    return Axis(name, "key", (ref,))


# ---- studies: the designs -------------------------------------------------------------------

def _grid_values(axis: Axis, spec: Any, where: str) -> list[Any]:
    if isinstance(spec, list):
        spec = {"values": spec}
    spec = _table(spec, where)
    if "values" in spec:
        _known(spec, {"values"}, where)
        values = spec["values"]
        if not isinstance(values, list) or not values:
            raise SweepError(f"{where}.values must be a non-empty list")
        return [axis.check_value(v, f"{where}.values[{i + 1}]") for i, v in enumerate(values)]
    _known(spec, {"start", "stop", "num"}, where)
    missing = [k for k in ("start", "stop", "num") if k not in spec]
    if missing:
        raise SweepError(f"{where} needs 'values' or start, stop and num; missing {missing}")
    if not axis.numeric:
        raise SweepError(f"{where}: start/stop/num needs a numeric axis; give 'values'")
    start = _number(spec["start"], f"{where}.start")
    stop = _number(spec["stop"], f"{where}.stop")
    num = _int(spec["num"], f"{where}.num", 1)
    # 12 significant digits: -0.3 to 0.3 in 7 steps gives -0.1, not -0.09999999999999998
    return [float(f"{v:.12g}") for v in np.linspace(start, stop, num)]


def _sample(rng: np.random.Generator, axis: Axis, spec: Any, n: int, where: str) -> list[float]:
    """n seeded samples: ``{uniform = [low, high]}`` or ``{normal = [mean, std],
    bounds = [low, high]}`` (a normal within bounds: values outside are drawn again)."""
    spec = _table(spec, where)
    if not axis.numeric:
        raise SweepError(f"{where}: random samples need a numeric axis")
    _known(spec, {"uniform", "normal", "bounds"}, where)
    if ("uniform" in spec) == ("normal" in spec):
        raise SweepError(f"{where} needs exactly one of 'uniform' and 'normal'")
    if "uniform" in spec:
        if "bounds" in spec:
            raise SweepError(f"{where}.bounds: a uniform distribution is its own bounds")
        low, high = _numbers(spec["uniform"], f"{where}.uniform", 2)
        if not low < high:
            raise SweepError(f"{where}.uniform must be [low, high] with low < high")
        return [float(v) for v in rng.uniform(low, high, n)]
    mean, std = _numbers(spec["normal"], f"{where}.normal", 2)
    if not std > 0:
        raise SweepError(f"{where}.normal: the standard deviation must be positive")
    low, high = (_numbers(spec["bounds"], f"{where}.bounds", 2) if "bounds" in spec
                 else (-math.inf, math.inf))
    if not low < high:
        raise SweepError(f"{where}.bounds must be [low, high] with low < high")
    out: list[float] = []
    for _ in range(1000):
        draw = rng.normal(mean, std, max(n, 16))
        out.extend(float(v) for v in draw if low <= v <= high)
        if len(out) >= n:
            return out[:n]
    raise SweepError(f"{where}: the bounds hold almost none of the normal distribution")


@dataclass(frozen=True)
class Study:
    """A named set of cases: the product of a grid (every combination), zipped lists (stepped
    together) and seeded random samples; any of the three may be absent."""

    name: str
    description: str
    axes: tuple[str, ...]                       # axis names in column order
    blocks: tuple[tuple[dict[str, Any], ...], ...]  # each block's points; cases = product

    def points(self) -> Iterator[dict[str, Any]]:
        for combo in itertools.product(*self.blocks):
            point: dict[str, Any] = {}
            for part in combo:
                point.update(part)
            yield point


def _parse_study(k: int, raw: Any, axis_of: Callable[[str, str], Axis]) -> Study:
    where = f"study[{k + 1}]"
    raw = _table(raw, where)
    _known(raw, _STUDY_KEYS, where)
    name = _str(raw.get("name", f"study{k + 1}"), f"{where}.name")
    if not re.fullmatch(r"[\w.-]+", name):
        raise SweepError(f"{where}.name: {name!r} may hold letters, digits, '_', '.', '-' only")
    blocks: list[tuple[dict[str, Any], ...]] = []
    names: list[str] = []

    def claim(axis_name: str, w: str) -> Axis:
        if axis_name in names:
            raise SweepError(f"{w}: axis '{axis_name}' is varied twice in {where}")
        names.append(axis_name)
        return axis_of(axis_name, w)

    if "grid" in raw:
        grid = _table(raw["grid"], f"{where}.grid")
        lists = [[(n, v) for v in _grid_values(claim(n, f"{where}.grid.{n}"), spec,
                                               f"{where}.grid.{n}")]
                 for n, spec in grid.items()]
        blocks.append(tuple(dict(c) for c in itertools.product(*lists)))
    if "zip" in raw:
        zipped = _table(raw["zip"], f"{where}.zip")
        cols = {n: _grid_values(claim(n, f"{where}.zip.{n}"), v, f"{where}.zip.{n}")
                for n, v in zipped.items()}
        lengths = {len(v) for v in cols.values()}
        if len(lengths) > 1:
            raise SweepError(f"{where}.zip: the lists have different lengths "
                             f"{ {n: len(v) for n, v in cols.items()} }")
        blocks.append(tuple(dict(zip(cols, vals, strict=True))
                            for vals in zip(*cols.values(), strict=True)))
    if "random" in raw:
        rnd = _table(raw["random"], f"{where}.random")
        _known(rnd, _RANDOM_KEYS, f"{where}.random")
        n = _int(rnd.get("n"), f"{where}.random.n", 1)
        rng = np.random.default_rng(_int(rnd.get("seed", 0), f"{where}.random.seed", 0))
        dists = _table(rnd.get("axes"), f"{where}.random.axes")
        cols = {a: _sample(rng, claim(a, f"{where}.random.axes.{a}"), spec, n,
                           f"{where}.random.axes.{a}") for a, spec in dists.items()}
        blocks.append(tuple({a: cols[a][i] for a in cols} for i in range(n)))
    if not names:
        raise SweepError(f"{where} varies nothing: give grid, zip or random")
    return Study(name, str(raw.get("description", "")), tuple(names), tuple(blocks))


# ---- maps -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class MapSpec:
    """A figure drawn after the sweep: metric z over axes x (and y) of one study."""

    study: str
    x: str
    z: str
    file: str
    y: str | None = None
    title: str = ""
    mark: tuple[float, ...] = ()
    levels: tuple[float, ...] = ()


def _parse_map(k: int, raw: Any, studies: Mapping[str, Study]) -> MapSpec:
    where = f"map[{k + 1}]"
    raw = _table(raw, where)
    _known(raw, _MAP_KEYS, where)
    for req in ("study", "x", "z", "file"):
        if req not in raw:
            raise SweepError(f"{where} needs '{req}'")
    study = studies.get(_str(raw["study"], f"{where}.study"))
    if study is None:
        raise SweepError(f"{where}.study: no study '{raw['study']}'; the file has "
                         f"{sorted(studies)}")
    dims = ["x", "y"] if "y" in raw else ["x"]
    for d in dims:
        if _str(raw[d], f"{where}.{d}") not in study.axes:
            raise SweepError(f"{where}.{d}: study '{study.name}' varies no axis '{raw[d]}'; it "
                             f"varies {list(study.axes)}")
    file = _str(raw["file"], f"{where}.file")
    if not file.endswith(".png") or "/" in file:
        raise SweepError(f"{where}.file must be a .png file name (written into the results "
                         "folder)")
    mark = tuple(_numbers(raw["mark"], f"{where}.mark", len(dims))) if "mark" in raw else ()
    levels = raw.get("levels", [])
    if not isinstance(levels, list) or not all(_is_number(v) for v in levels):
        raise SweepError(f"{where}.levels must be a list of numbers")
    return MapSpec(study.name, raw["x"], _str(raw["z"], f"{where}.z"), file,
                   raw.get("y"), str(raw.get("title", "")), mark,
                   tuple(sorted(float(v) for v in levels)))


# ---- cases ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """One point of a study: axis name -> value."""

    id: str
    study: str
    values: dict[str, Any]


@dataclass
class ResolvedCase:
    """A case made concrete: its scenario and what the master is given besides, per run."""

    case: Case
    scenario: Scenario
    phase_parameters: dict[str, dict[int, dict[str, Any]]]   # run -> phase -> name -> value
    controllers: dict[str, dict[int, str]]   # run -> phase (0: every phase) -> FMU id or path


def toml_literal(value: Any) -> str:
    """A value as TOML text that :func:`cosim.scenario.toml_value` reads back exactly."""
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return repr(float(value))
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_literal(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {toml_literal(v)}"
                                for k, v in value.items()) + " }"
    raise TypeError(f"no TOML literal for {value!r}")


def _set(data: dict[str, Any], ref: KeyRef, value: Any, add: bool) -> None:
    """Set (or add to) a value in a scenario dictionary, in place."""
    parts = ref.key.split(".")
    node: Any = data
    for part in parts[:-1]:
        node = node[int(part) - 1] if isinstance(node, list) else node[part]
    last: Any = int(parts[-1]) - 1 if isinstance(node, list) else parts[-1]
    if ref.index is not None:
        node = node[last]
        last = ref.index - 1
    node[last] = node[last] + value if add else value


@dataclass
class SweepSpec:
    """A parsed sweep file."""

    path: Path | None
    sha256: str
    name: str
    description: str
    scenario_path: Path
    fixed: list[str]                 # overrides of every case (sweep.set, then --set)
    base: dict[str, Any]             # the scenario's data with the fixed overrides applied
    base_scenario: Scenario
    runs: list[str]
    out: Path | None
    metrics: list[str]               # fnmatch patterns; [] = every metric
    extremes: list[str]
    check_reach: bool
    reach_tolerance: float
    output_interval: float
    axes: dict[str, Axis]
    studies: list[Study]
    maps: list[MapSpec] = field(default_factory=list)

    def cases(self) -> list[Case]:
        out: list[Case] = []
        for study in self.studies:
            for i, point in enumerate(study.points()):
                out.append(Case(f"{study.name}-{i + 1:04d}", study.name, point))
        return out

    @property
    def axis_order(self) -> list[str]:
        """Every varied axis, in the order the studies first vary them."""
        names: list[str] = []
        for s in self.studies:
            names += [a for a in s.axes if a not in names]
        return names

    def resolve(self, case: Case) -> ResolvedCase:
        """The case's scenario (through apply_overrides and validate), controller parameters
        and controllers. Raises ScenarioError for a value the scenario refuses."""
        data = copy_data(self.base)
        params: dict[str, dict[int, dict[str, Any]]] = {r: {} for r in self.runs}
        controllers: dict[str, dict[int, str]] = {r: {} for r in self.runs}
        shifts: list[tuple[KeyRef, float]] = []
        touched: list[str] = []
        for name, value in case.values.items():
            axis = self.axes[name]
            if axis.kind == "key":
                _set(data, axis.keys[0], value, add=False)
                touched.append(axis.keys[0].key)
            elif axis.kind == "shift":
                shifts += [(ref, float(value)) for ref in axis.keys]
                touched += [ref.key for ref in axis.keys]
            elif axis.kind == "param":
                for run in [axis.run] if axis.run else self.runs:
                    params[run].setdefault(axis.phase, {})[axis.param] = value
            else:
                for run in [axis.run] if axis.run else self.runs:
                    controllers[run][axis.phase] = self._controller_spec(value)
        for ref, value in shifts:
            _set(data, ref, value, add=True)
        overrides = [f"{key}={toml_literal(KeyRef(key, None).get(data))}"
                     for key in dict.fromkeys(touched)]
        applied = scenario_mod.apply_overrides(self.base, overrides)
        return ResolvedCase(case, scenario_mod.validate(applied, path=self.scenario_path),
                            params, controllers)

    def _controller_spec(self, value: str) -> str:
        """A controller axis value: a built identifier, or a path relative to the sweep file."""
        if value.endswith(".fmu") or "/" in value:
            base = self.path.parent if self.path else Path.cwd()
            return str((base / value).resolve())
        return value


def copy_data(data: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of plain TOML data."""
    return json.loads(json.dumps(data))


def _parse_sweep_table(raw: Any, path: Path | None) -> dict[str, Any]:
    sw = _table(raw, "sweep")
    _known(sw, _SWEEP_KEYS, "sweep")
    out: dict[str, Any] = {
        "name": _str(sw.get("name", path.stem if path else "sweep"), "sweep.name"),
        "description": str(sw.get("description", "")),
        "runs": _str_list(sw.get("runs", list(DEFAULT_RUNS)), "sweep.runs"),
        "set": _str_list(sw.get("set", []), "sweep.set"),
        "metrics": _str_list(sw.get("metrics", []), "sweep.metrics"),
        "extremes": _str_list(sw.get("extremes", []), "sweep.extremes"),
        "check_reach": _bool(sw.get("check_reach", True), "sweep.check_reach"),
        "reach_tolerance": _number(sw.get("reach_tolerance", 1e-3), "sweep.reach_tolerance",
                                   positive=True),
        "output_interval": _number(sw.get("output_interval", 0.01), "sweep.output_interval",
                                   positive=True),
    }
    if not re.fullmatch(r"[\w.-]+", out["name"]):
        raise SweepError(f"sweep.name: {out['name']!r} may hold letters, digits, '_', '.', "
                         "'-' only")
    if not out["runs"]:
        raise SweepError("sweep.runs must name at least one run")
    base = path.parent if path else Path.cwd()
    scn = sw.get("scenario")
    out["scenario"] = (base / _str(scn, "sweep.scenario")).resolve() if scn is not None \
        else SCENARIOS / "paper_scenario.toml"
    out["out"] = (base / _str(sw["out"], "sweep.out")).resolve() if "out" in sw else None
    return out


def parse(raw: dict[str, Any], path: Path | None = None,
          overrides: list[str] | None = None, sha256: str = "") -> SweepSpec:
    """Check a sweep dictionary (a parsed TOML file); ``overrides`` are added to sweep.set."""
    _known(raw, {"sweep", "axes", "study", "map"}, "the top level")
    if "sweep" not in raw:
        raise SweepError("missing section [sweep]")
    sw = _parse_sweep_table(raw["sweep"], path)
    fixed = sw["set"] + list(overrides or [])
    try:
        scn = scenario_mod.load(sw["scenario"], fixed)
    except ScenarioError as e:
        raise SweepError(f"sweep.scenario / sweep.set: {e}") from None
    base = scenario_mod.apply_overrides(tomllib.loads(sw["scenario"].read_text()), fixed)
    missing = [r for r in sw["runs"] if r not in scn.runs]
    if missing:
        raise SweepError(f"sweep.runs: the scenario has no run(s) {missing}; it has "
                         f"{sorted(scn.runs)}")
    axes = {n: _parse_axis(n, a, base, sw["runs"])
            for n, a in _table(raw.get("axes", {}), "axes").items()}

    def axis_of(name: str, where: str) -> Axis:
        if name not in axes:
            axes[name] = _shorthand_axis(name, base, where)
        return axes[name]

    studies_raw = raw.get("study")
    if not isinstance(studies_raw, list) or not studies_raw:
        raise SweepError("the file needs at least one [[study]]")
    studies = [_parse_study(k, s, axis_of) for k, s in enumerate(studies_raw)]
    names = [s.name for s in studies]
    if len(set(names)) != len(names):
        raise SweepError(f"study names must differ, got {names}")
    unused = sorted(set(axes) - {a for s in studies for a in s.axes})
    if unused:
        raise SweepError(f"axes {unused} are defined but no study varies them")
    maps_raw = raw.get("map", [])
    if not isinstance(maps_raw, list):
        raise SweepError("map must be an array of tables ([[map]])")
    maps = [_parse_map(k, m, {s.name: s for s in studies}) for k, m in enumerate(maps_raw)]
    return SweepSpec(path=path, sha256=sha256, name=sw["name"], description=sw["description"],
                     scenario_path=sw["scenario"], fixed=fixed, base=base, base_scenario=scn,
                     runs=sw["runs"], out=sw["out"], metrics=sw["metrics"],
                     extremes=sw["extremes"], check_reach=sw["check_reach"],
                     reach_tolerance=sw["reach_tolerance"],
                     output_interval=sw["output_interval"], axes=axes, studies=studies,
                     maps=maps)


def load(path: str | Path, overrides: list[str] | None = None) -> SweepSpec:
    """Read and check a sweep file; ``overrides`` (``section.key=value``) apply to every case."""
    path = Path(path)
    if not path.exists():
        raise SweepError(f"sweep file {path} does not exist")
    text = path.read_bytes()
    try:
        raw = tomllib.loads(text.decode())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise SweepError(f"{path}: {e}") from None
    return parse(raw, path.resolve(), overrides, hashlib.sha256(text).hexdigest())
