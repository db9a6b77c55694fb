"""What a result CSV's columns are: units, descriptions and, for the joint vectors ``q[i]``,
``qd[i]``, ``tau[i]``, the URDF joint names; plus what is needed to draw the run (its robot
file, hand links and target size). Written beside each CSV as ``<run>.columns.json``.

Everything comes from the FMUs' model descriptions (the plant's variables name their joint:
``description="Joint angle: arm1_joint1"``) and from the scenario the run used; nothing is typed
here.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from fmpy import read_model_description
from fmpy.model_description import ModelDescription

from cosim.paths import file_version, fmu_dir

FORMAT = "cosim-columns/1"
JOINT_VECTORS = ("q", "qd", "tau")
#: Columns the master adds to the FMUs' variables.
MASTER_COLUMNS = {
    "time": ("s", "Simulation time"),
    "phase": ("1", "Phase of the run, 1-based"),
    "grasp": ("1", "The plant's grasp command (0/1)"),
}
_DEG_PER_RAD = 180.0 / math.pi


@dataclass
class Column:
    unit: str | None = None
    description: str | None = None
    joint: str | None = None


@dataclass
class RunInfo:
    """The content of a ``<run>.columns.json``."""

    run: str = ""
    robot: str | None = None                 # the URDF file the run's plant was built for
    hand_links: list[str] = field(default_factory=list)
    target_size: list[float] | None = None   # m
    columns: dict[str, Column] = field(default_factory=dict)

    def unit(self, name: str) -> str | None:
        col = self.columns.get(name)
        return col.unit if col else None

    def label(self, name: str, deg: bool = False) -> str:
        """An axis label: ``q[1] arm1_joint1 [deg]``."""
        col = self.columns.get(name)
        text = name if col is None or not col.joint else f"{name} {col.joint}"
        unit = self.display_unit(name, deg)
        return f"{text} [{unit}]" if unit and unit != "1" else text

    def display_unit(self, name: str, deg: bool) -> str | None:
        unit = self.unit(name)
        if deg and unit is not None and _is_angular(unit):
            return "deg" + unit[3:]
        return unit

    def scale(self, name: str, deg: bool) -> float:
        """The factor from the column's values to its display unit."""
        unit = self.unit(name)
        return _DEG_PER_RAD if deg and unit is not None and _is_angular(unit) else 1.0


def _is_angular(unit: str) -> bool:
    return unit == "rad" or unit.startswith("rad/")


def _unit(v: Any) -> str | None:
    if v.unit is not None:
        return str(v.unit)
    return str(v.declaredType.unit) if v.declaredType is not None and v.declaredType.unit else None


def _joint_of(name: str, description: str | None) -> str | None:
    base = name.split("[", 1)[0]
    if base in JOINT_VECTORS and description and ": " in description:
        return description.rsplit(": ", 1)[1].strip()
    return None


def describe(md: ModelDescription, prefix: str = "") -> dict[str, Column]:
    """Columns for every variable of an FMU (``prefix``: ``<stem>.`` for a controller's)."""
    return {prefix + v.name: Column(_unit(v), v.description,
                                    _joint_of(v.name, v.description) if not prefix else None)
            for v in md.modelVariables}


def start_value(md: ModelDescription, name: str) -> str | None:
    for v in md.modelVariables:
        if v.name == name:
            return None if v.start is None else str(v.start)
    return None


def model_description(fmu: str | Path) -> ModelDescription:
    """fmpy's model description of an FMU file, read once per file version (a run's writing
    describes its columns in several tasks); do not change it."""
    return _read_description(file_version(fmu))


@functools.lru_cache(maxsize=32)
def _read_description(version: tuple[str, int, int]) -> ModelDescription:
    return read_model_description(version[0])


def _plant_columns(md: ModelDescription) -> tuple[dict[str, Column], list[str]]:
    """The master's and the plant's columns, and the plant's hand links."""
    known = {k: Column(u, d) for k, (u, d) in MASTER_COLUMNS.items()}
    known.update(describe(md))
    hands = [start_value(md, f"hand{k}.link") for k in (1, 2)]
    return known, [h for h in hands if h]


def run_info(run: str, columns: list[str], plant_fmu: Path, controllers: list[Path],
             robot: Path | None, target_size: list[float] | None) -> RunInfo:
    """The sidecar of a run: its CSV columns described by the FMUs that produced them."""
    known, hands = _plant_columns(model_description(plant_fmu))
    for path in controllers:
        known.update(describe(model_description(path), f"{Path(path).stem}."))
    return RunInfo(run, str(robot) if robot else None, hands, target_size,
                   {c: known[c] for c in columns if c in known})


def sidecar_path(csv: str | Path) -> Path:
    csv = Path(csv)
    return csv.with_name(csv.name.removesuffix(".csv") + ".columns.json")


def to_json(info: RunInfo) -> str:
    data = {"format": FORMAT, **asdict(info)}
    data["columns"] = {k: {f: v for f, v in asdict(c).items() if v is not None}
                       for k, c in info.columns.items()}
    return json.dumps(data, indent=1) + "\n"


def from_json(text: str) -> RunInfo:
    data = json.loads(text)
    if data.get("format") != FORMAT:
        raise ValueError(f"not a {FORMAT} file (format {data.get('format')!r})")
    cols = {k: Column(**v) for k, v in data.get("columns", {}).items()}
    return RunInfo(data.get("run", ""), data.get("robot"), list(data.get("hand_links", [])),
                   data.get("target_size"), cols)


def load(csv: str | Path) -> RunInfo:
    """The run information of a CSV: its sidecar if there is one, else the columns of the built
    plant FMU (a CSV written before sidecars existed, or by another tool), else nothing."""
    side = sidecar_path(csv)
    if side.exists():
        return from_json(side.read_text())
    plant = fmu_dir() / "space_robot_plant.fmu"
    if plant.exists():
        known, hands = _plant_columns(model_description(plant))
        return RunInfo(Path(csv).stem, None, hands, None, known)
    return RunInfo(Path(csv).stem)
