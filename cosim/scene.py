"""A run as something to draw: the robot's pose in a row of the result table (base box in its
attitude, arms from joint to joint, target box), the run's phases, and the rows an animation
shows. The figures (:mod:`cosim.plots`), the animation (:mod:`cosim.animate`) and the viewer
(:mod:`cosim.viewer`) all draw from here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

from cosim import columns
from cosim.master import RunResult
from cosim.paths import SCENARIOS, fmu_dir
from cosim.robot import RobotGeometry, read_urdf
from cosim.scenario import Scenario
from cosim.scenario import load as load_scenario
from cosim.summary import torque_norm, vec

_UNIT_BOX = np.array([[i, j, k] for i in (-.5, .5) for j in (-.5, .5) for k in (-.5, .5)])
#: Every pair of the box's corners (a < b), as two index arrays.
_PAIRS = np.array([(a, b) for a in range(8) for b in range(a + 1, 8)]).T


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def box_edges(center: np.ndarray, R: np.ndarray, size: np.ndarray) -> list[np.ndarray]:  # noqa: N803
    """The 12 edges (2 x 3 arrays) of a box of edge lengths ``size`` at ``center``, axes R."""
    s = _UNIT_BOX * size
    corners = center + s @ R.T
    return list(corners[_edge_pairs(tuple(s.ravel().tolist()))])


@lru_cache(maxsize=8)
def _edge_pairs(corners: tuple[float, ...]) -> np.ndarray:
    """The pairs of box corners (flattened, 8 x 3) that differ in one coordinate: the edges, as
    an (n, 2) index array."""
    s = np.reshape(corners, (8, 3))
    return _PAIRS[:, np.count_nonzero(s[_PAIRS[0]] != s[_PAIRS[1]], axis=1) == 1].T


@dataclass(frozen=True)
class Pose:
    """The robot and target in one row: line segments and polylines in the inertial frame."""

    base_edges: list[np.ndarray]    # (2, 3) each
    arms: list[np.ndarray]          # (m, 3) each: base centre, the joints, the hand
    target_edges: list[np.ndarray]  # empty when the target size is unknown


@dataclass(frozen=True)
class Drawing:
    """How a run's robot is drawn from its table's columns."""

    base_size: np.ndarray
    arms: list[list[str]]             # per hand: the joints (with a position column) to it
    target_size: np.ndarray | None

    @classmethod
    def for_columns(cls, cols: list[str] | pd.Index, robot: RobotGeometry,
                    hand_links: list[str] | None, target_size: list[float] | np.ndarray | None,
                    ) -> Drawing:
        have = set(cols)
        arms = [[j for j in robot.chain(link) if f"{j}.r[1]" in have]
                for link in (hand_links or robot.arms())]
        size = None if target_size is None else np.asarray(target_size, dtype=float)
        return cls(robot.base_size, arms, size)

    def _names(self) -> list[str]:
        """The columns a pose is made of, in the order :meth:`_pose` reads them."""
        def point(name: str, n: int = 3) -> list[str]:
            return [f"{name}[{c}]" for c in range(1, n + 1)]

        names = point("base.r") + point("base.quat", 4)
        for k, joints in enumerate(self.arms, start=1):
            names += [c for j in joints for c in point(f"{j}.r")] + point(f"hand{k}.r")
        if self.target_size is not None:
            names += point("target.r") + point("target.quat", 4)
        return names

    def _pose(self, v: np.ndarray) -> Pose:
        """The pose of one row's values of :meth:`_names`."""
        r0 = v[0:3]
        at, arms = 7, []
        for joints in self.arms:
            n = 3 * (len(joints) + 1)
            arms.append(np.vstack([r0, v[at:at + n].reshape(-1, 3)]))
            at += n
        target: list[np.ndarray] = []
        if self.target_size is not None:
            target = box_edges(v[at:at + 3], quat_to_matrix(v[at + 3:at + 7]), self.target_size)
        return Pose(box_edges(r0, quat_to_matrix(v[3:7]), self.base_size), arms, target)

    def pose(self, row: pd.Series) -> Pose:
        return self._pose(np.array([row[c] for c in self._names()], dtype=float))

    def poses(self, table: pd.DataFrame, rows: np.ndarray | list[int]) -> list[Pose]:
        """The poses in these rows of ``table`` (positions), its columns read once."""
        values = table.iloc[np.asarray(rows, dtype=int)][self._names()].to_numpy(float)
        return [self._pose(v) for v in values]


@dataclass
class Run:
    """A result table with what is needed to draw it."""

    name: str
    table: pd.DataFrame
    drawing: Drawing
    phase_names: dict[int, str] = field(default_factory=dict)
    info: columns.RunInfo = field(default_factory=columns.RunInfo)

    @property
    def time(self) -> np.ndarray:
        return self.table["time"].to_numpy()

    @property
    def phase(self) -> np.ndarray:
        return self.table["phase"].to_numpy().astype(int)

    def phase_label(self, phase: int) -> str:
        return self.phase_names.get(phase, f"phase {phase}")

    def tau_norm(self) -> np.ndarray:
        """|tau| per row; the final row (no torque) repeats the last value."""
        tn = torque_norm(self.table)
        bad = ~np.isfinite(tn)
        if bad.any() and (~bad).any():
            tn[bad] = np.interp(np.flatnonzero(bad), np.flatnonzero(~bad), tn[~bad])
        return tn

    def hand_paths(self) -> list[np.ndarray]:
        return [vec(self.table, f"hand{k}.r") for k in range(1, len(self.drawing.arms) + 1)]

    def frame_rows(self, fps: float, speed: float) -> np.ndarray:
        """Rows shown by an animation at ``fps`` frames per second playing ``speed`` times
        real time: the row at or just after each frame's time, and the last row."""
        if fps <= 0 or speed <= 0:
            raise ValueError("fps and speed must be positive")
        t = self.time
        n = int(np.floor((t[-1] - t[0]) * fps / speed + 1e-9)) + 1
        rows = np.searchsorted(t, t[0] + np.arange(n) * speed / fps - 1e-12)
        rows = np.unique(np.append(np.minimum(rows, len(t) - 1), len(t) - 1))
        return rows

    def bounds(self, margin: float = 0.05, samples: int = 200) -> tuple[np.ndarray, np.ndarray]:
        """A box (lower, upper corner) that holds the robot, the target and the hand paths in
        every row (the poses of ``samples`` rows spread over the run, and every hand point)."""
        rows = np.unique(np.linspace(0, len(self.table) - 1, samples).round().astype(int))
        pts = list(self.hand_paths())
        for pose in self.drawing.poses(self.table, rows):
            pts += [*pose.base_edges, *pose.arms, *pose.target_edges]
        allp = np.concatenate(pts)
        return allp.min(axis=0) - margin, allp.max(axis=0) + margin


def from_result(scenario: Scenario, result: RunResult,
                plant_fmu: str | Path | None = None) -> Run:
    """A run just computed, with its column descriptions (from the FMUs it used: ``plant_fmu``,
    default the built plant) and the scenario's robot and target."""
    plant = Path(plant_fmu) if plant_fmu else fmu_dir() / "space_robot_plant.fmu"
    info = columns.run_info(result.name, list(result.table.columns), plant,
                            [Path(c) for c in result.meta.get("controllers", [])],
                            scenario.robot, scenario.target_size)
    drawing = Drawing.for_columns(result.table.columns, read_urdf(scenario.robot),
                                  info.hand_links, scenario.target_size)
    return Run(result.name, result.table, drawing, {p.index: p.name for p in result.phases},
               info)


def _phase_names(csv: Path) -> dict[int, str]:
    side = csv.with_name(csv.name.removesuffix(".csv") + ".phases.csv")
    if not side.exists():
        return {}
    ph = pd.read_csv(side)
    return {int(i): str(n) for i, n in zip(ph["index"], ph["name"], strict=True)}


def load_run(csv: str | Path, scenario: str | Path | None = None) -> Run:
    """A result CSV with its sidecars (``.columns.json``, ``.phases.csv``). The robot and the
    target size are the scenario's when one is given, else the sidecar's; a CSV without a
    sidecar is drawn with the paper scenario's."""
    csv = Path(csv)
    table = pd.read_csv(csv)
    info = columns.load(csv)
    robot_file, size = info.robot, info.target_size
    if scenario is not None or robot_file is None or size is None \
            or not Path(robot_file).exists():
        scn = load_scenario(scenario or SCENARIOS / "paper_scenario.toml")
        robot_file, size = str(scn.robot), scn.target_size
    drawing = Drawing.for_columns(table.columns, read_urdf(robot_file), info.hand_links, size)
    name = csv.name.removesuffix(".csv")
    return Run(name, table, drawing, _phase_names(csv), info)
