"""How close a run comes to its robot's joint limits: the largest |tau_i| / effort_i and
|qd_i| / velocity_i.

The limits are the URDF's ``<limit effort velocity>`` (what the plant's C core reads), of the
URDF the plant FMU carries (``resources/robot.urdf``), given to the result columns ``tau[i]``
and ``qd[i]`` by the joint each column's variable names (its description, as in
:mod:`cosim.columns`). A joint without a limit (none given, or 0) does not count; a robot with
none at all gives no ratio (NaN). The ratios are of the torques the controller gives: with
``--saturate`` the plant applies them clipped to the effort limits.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from cosim.checks import ROBOT_URDF
from cosim.columns import describe
from cosim.fmu import LoadedFmu
from cosim.robot import joint_limits

#: What a limit bounds: the column vector it applies to and the word for it.
KINDS = {"effort": ("tau", "torque"), "velocity": ("qd", "joint rate")}

#: column -> (joint, limit, unit), per kind: how RunResult.meta["limits"] holds them
Limits = dict[str, dict[str, tuple[str, float, str]]]


def of_plant(fmu: LoadedFmu) -> Limits:
    """The limits of the robot a plant FMU carries, by kind and column (module doc); read once
    per loaded FMU (do not change the result)."""
    if "limits" not in fmu.memo:
        fmu.memo["limits"] = _read(fmu)
    return fmu.memo["limits"]


def _read(fmu: LoadedFmu) -> Limits:
    urdf = fmu.unzip_dir / ROBOT_URDF
    out: Limits = {kind: {} for kind in KINDS}
    if not urdf.is_file():
        return out
    by_joint = joint_limits(urdf)
    columns = describe(fmu.model_description)
    for k, (kind, (vector, _)) in enumerate(KINDS.items()):
        for name in fmu.names("input" if vector == "tau" else "output"):
            col = columns.get(name)
            if not name.startswith(f"{vector}[") or col is None or col.joint not in by_joint:
                continue
            limit = by_joint[col.joint][k]
            if limit > 0 and math.isfinite(limit):
                out[kind][name] = (col.joint, limit, col.unit or "")
    return out


@dataclass
class Peak:
    """The largest |value| / limit over some rows, and where it is."""

    ratio: float = math.nan
    column: str = ""
    joint: str = ""
    time: float = math.nan
    value: float = math.nan
    limit: float = math.nan
    unit: str = ""

    def update(self, time: np.ndarray, values: np.ndarray, columns: list[str],
               limits: Mapping[str, tuple[str, float, str]]) -> None:
        """Take in rows (a chunk: the first row of the largest ratio is kept, whatever the
        chunking): their times, and ``values[:, j]`` of ``columns[j]``, the columns of
        ``limits`` the table has."""
        if not columns or not len(time):
            return
        values = np.abs(values)
        ratios = values / np.array([limits[c][1] for c in columns])
        if not np.isfinite(ratios).any():
            return
        i, j = np.unravel_index(int(np.nanargmax(ratios)), ratios.shape)
        if math.isnan(self.ratio) or ratios[i, j] > self.ratio:
            joint, limit, unit = limits[columns[j]]
            self.ratio, self.column, self.joint = float(ratios[i, j]), columns[j], joint
            self.time, self.value = float(time[i]), float(values[i, j])
            self.limit, self.unit = limit, unit


    def merge(self, later: Peak) -> None:
        """Take in the peak of later rows (the first of equal ratios is kept, as in
        :meth:`update`)."""
        if not math.isnan(later.ratio) and (math.isnan(self.ratio) or later.ratio > self.ratio):
            self.ratio, self.column, self.joint = later.ratio, later.column, later.joint
            self.time, self.value = later.time, later.value
            self.limit, self.unit = later.limit, later.unit


def warning(run: str, peaks: Mapping[str, Peak]) -> str | None:
    """One line for a run whose torques or joint rates exceed their limits (``peaks``: by
    kind), else None."""
    over = [(kind, p) for kind, p in peaks.items() if p.ratio > 1]
    if not over:
        return None
    parts = [f"the {KINDS[kind][1]} of {p.joint} ({p.column}) reaches {p.ratio:.3g} times its "
             f"URDF {kind} limit ({p.value:.4g} {p.unit} > {p.limit:.4g} {p.unit} at "
             f"t={p.time:.4g} s)" for kind, p in over]
    return f"run '{run}': " + "; ".join(parts)
