"""Summary tables of runs: per run and phase, the torque, energy, tracking and momentum figures,
and how close the torques and joint rates come to the URDF's limits.

A table is read in chunks of rows (it may be a file on disk: :mod:`cosim.tables`), and every
figure is a reduction that does not depend on the chunking (a maximum, an exact sum), so a
table in memory and the same table on disk give the same summary, bit for bit.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from cosim.limits import KINDS, Limits, Peak, warning
from cosim.master import RunResult
from cosim.tables import row_chunks

log = logging.getLogger(__name__)


def torque_norm(df: pd.DataFrame) -> np.ndarray:
    """|tau| (N m) per row."""
    cols = [c for c in df.columns if c.startswith("tau[")]
    return np.linalg.norm(df[cols].to_numpy(), axis=1)


def vec(df: pd.DataFrame, name: str, n: int = 3) -> np.ndarray:
    return df[[f"{name}[{i}]" for i in range(1, n + 1)]].to_numpy()


_DIAGNOSTICS = {"hand1_pos": "ctrl.err.hand1_pos", "hand2_pos": "ctrl.err.hand2_pos",
                "e": "ctrl.err.e"}


class ExactSum:
    """A sum of floats kept exactly, as a few floats whose exact sum it is, so that its value
    (the correctly rounded sum, :func:`math.fsum`'s) does not depend on how the terms come in."""

    def __init__(self) -> None:
        self.parts: list[float] = []

    def add(self, values: list[float]) -> None:
        terms, parts = self.parts + values, []
        try:
            while True:  # each part takes the next 53 bits of what is left: a few rounds
                rest = math.fsum(terms + [-p for p in parts])
                if rest == 0.0:
                    break
                parts.append(rest)
                if not math.isfinite(rest):
                    break
        except OverflowError:
            parts = [math.inf]
        self.parts = parts

    @property
    def value(self) -> float:
        return math.fsum(self.parts) if self.parts else 0.0


@dataclass(frozen=True)
class _Layout:
    """The positions of the columns the reductions read (found once per table: indexing the
    columns of a pandas frame by name, chunk by chunk, cost more than the reductions)."""

    time: int
    tau: list[int]
    quat: list[int]
    P: list[int]
    L: list[int]
    diagnostics: dict[str, list[int]]   # _DIAGNOSTICS' key -> the columns ending in its name
    limited: dict[str, tuple[list[str], list[int]]]  # kind -> its limits' columns, positions
    take: list[int]                     # the table's columns these are positions among

    @classmethod
    def of(cls, columns: list[str], limits: Limits) -> _Layout:
        """The positions among the columns the reductions need (``take``, in table order)."""
        needed = {"time", *(c for c in columns if c.startswith(("tau[", "base.quat[", "P[", "L["))
                            or c.endswith(tuple(_DIAGNOSTICS.values()))),
                  *(c for kind in KINDS for c in limits.get(kind, {}))}
        take = [k for k, c in enumerate(columns) if c in needed]
        pos = {columns[k]: i for i, k in enumerate(take)}

        def v(name: str, n: int = 3) -> list[int]:
            return [pos[f"{name}[{i}]"] for i in range(1, n + 1)]

        limited = {}
        for kind in KINDS:
            cols = [c for c in limits.get(kind, {}) if c in pos]
            limited[kind] = (cols, [pos[c] for c in cols])
        return cls(pos["time"], [k for c, k in pos.items() if c.startswith("tau[")],
                   v("base.quat", 4), v("P"), v("L"),
                   {key: [k for c, k in pos.items() if c.endswith(suffix)]
                    for key, suffix in _DIAGNOSTICS.items()}, limited, take)


def _nanmax(block: np.ndarray) -> float:
    """The largest finite value of the block (NaN: none, or no column)."""
    return float(np.nanmax(block)) if block.size and np.isfinite(block).any() else math.nan


def attitude_error_deg(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Rotation angle (deg) between the orientations q (rows, w x y z) and q_ref."""
    w0, v0 = q_ref[0], q_ref[1:]
    # relative rotation q_ref^-1 (x) q; its angle 2 atan2(|vec|, |w|) keeps tiny angles exact
    w = q[:, 0] * w0 + q[:, 1:] @ v0
    v = w0 * q[:, 1:] - q[:, :1] * v0 - np.cross(v0, q[:, 1:])
    return np.degrees(2.0 * np.arctan2(np.linalg.norm(v, axis=1), np.abs(w)))


@dataclass
class _Span:
    """The reductions over a span's rows: the torques of [a, b), the states of [a, b]."""

    tau_peak: float = -math.inf     # NaN-propagating, as max() of the whole column
    tau_sq: ExactSum = field(default_factory=ExactSum)
    diagnostics: dict[str, float] = field(default_factory=dict)
    att_peak: float = -math.inf
    P_peak: float = -math.inf
    L_peak: float = -math.inf
    peaks: dict[str, Peak] = field(default_factory=lambda: {k: Peak() for k in KINDS})

    def take(self, states: np.ndarray, n_torques: int, lay: _Layout, q0: np.ndarray,
             limits: Limits) -> None:
        """``states``: rows of the table (one float array); the first ``n_torques`` of them
        also count for the torques."""
        torques = states[:n_torques]
        if n_torques:
            tn = np.linalg.norm(torques[:, lay.tau], axis=1)
            self.tau_peak = float(np.maximum(self.tau_peak, tn.max()))
            self.tau_sq.add(np.square(tn).tolist())
        for key, cols in lay.diagnostics.items():
            self.diagnostics[key] = float(np.fmax(self.diagnostics.get(key, math.nan),
                                                  _nanmax(torques[:, cols])))
        self.att_peak = float(np.maximum(self.att_peak,
                                         attitude_error_deg(states[:, lay.quat], q0).max()))
        self.P_peak = float(np.maximum(self.P_peak,
                                       np.linalg.norm(states[:, lay.P], axis=1).max()))
        self.L_peak = float(np.maximum(self.L_peak,
                                       np.linalg.norm(states[:, lay.L], axis=1).max()))
        for kind, rows in (("effort", torques), ("velocity", states)):
            cols, at = lay.limited[kind]
            self.peaks[kind].update(rows[:, lay.time], rows[:, at], cols, limits.get(kind, {}))


def _span(df: pd.DataFrame, a: int, b: int, lay: _Layout, q0: np.ndarray,
          limits: Limits) -> _Span:
    """The reductions over rows a..b, chunk by chunk (each chunk the columns they need as one
    float array)."""
    out = _Span()
    for i, j in row_chunks(a, b + 1):
        out.take(df.iloc[i:j, lay.take].to_numpy(dtype=float), max(0, min(j, b) - i), lay, q0,
                 limits)
    return out


def summarize(result: RunResult) -> pd.DataFrame:
    """One row per phase and one 'all' row: SI units, names say what is computed. Logs one
    warning when the run's torques or joint rates exceed their URDF limits."""
    df = result.table
    q0 = vec(df.iloc[[0]], "base.quat", 4)[0]
    limits: Limits = result.meta.get("limits", {})
    lay = _Layout.of(list(df.columns), limits)
    rows = []
    spans = [(p.name, p.controller, p.row_start, p.row_end, p.wall_time, p.fmu_time, p.end_reason)
             for p in result.phases]
    spans.append(("all", "", 0, len(df) - 1, result.wall_time, result.fmu_time, ""))
    h = float(result.meta.get("period", np.nan))
    for name, ctrl, a, b, wall, fmu, reason in spans:
        ends = df.iloc[[a, b]]        # states at the phase start and end
        red = _span(df, a, b, lay, q0, limits)  # torques over [t_a, t_b), states at t_a..t_b
        rows.append({
            "run": result.name,
            "phase": name,
            "controller": ctrl.rsplit("/", 1)[-1],
            "t_start_s": float(ends["time"].iloc[0]),
            "t_end_s": float(ends["time"].iloc[1]),
            "end_reason": reason,
            "peak_tau_norm_Nm": red.tau_peak if b > a else np.nan,
            "rms_tau_norm_Nm": math.sqrt(red.tau_sq.value / (b - a)) if b > a else np.nan,
            "E_abs_J": float(np.diff(ends["E_abs"].to_numpy())[0]),
            "work_J": float(np.diff(ends["work"].to_numpy())[0]),
            "tau_sq_int_N2m2s": float(np.diff(ends["tau_sq_int"].to_numpy())[0]),
            "max_hand1_pos_err_m": red.diagnostics["hand1_pos"],
            "max_hand2_pos_err_m": red.diagnostics["hand2_pos"],
            "max_e_err_m": red.diagnostics["e"],
            "max_base_att_err_deg": red.att_peak,
            "base_displacement_m": float(np.linalg.norm(np.diff(vec(ends, "base.r"), axis=0))),
            "final_hand1_to_grasp1_m": float(np.linalg.norm(
                vec(ends.iloc[[1]], "hand1.r") - vec(ends.iloc[[1]], "grasp1.r"))),
            "final_hand2_to_grasp2_m": float(np.linalg.norm(
                vec(ends.iloc[[1]], "hand2.r") - vec(ends.iloc[[1]], "grasp2.r"))),
            "max_P_norm_kgm_s": red.P_peak,
            "max_L_norm_kgm2_s": red.L_peak,
            "max_effort_ratio": red.peaks["effort"].ratio,
            "max_velocity_ratio": red.peaks["velocity"].ratio,
            "KE_lost_J": float(np.diff(ends["KE_lost"].to_numpy())[0]),
            "wall_time_s": wall,
            "fmu_time_s": fmu,
            "steps": int(b - a),
            "period_s": h,
            "coupling": result.meta.get("coupling", ""),
        })
    line = warning(result.name, red.peaks)  # the 'all' span's
    if line:
        log.warning("%s", line)
    return pd.DataFrame(rows)


def to_markdown(df: pd.DataFrame, columns: list[str] | None = None) -> str:
    """A GitHub Markdown table (no extra dependency)."""
    df = df[columns] if columns else df

    def fmt(v: object) -> str:
        if isinstance(v, float):
            if not np.isfinite(v):
                return "-"
            return f"{v:.4g}"
        return str(v)

    head = "| " + " | ".join(df.columns) + " |"
    sep = "|" + "|".join("---" for _ in df.columns) + "|"
    body = ["| " + " | ".join(fmt(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, sep, *body]) + "\n"
