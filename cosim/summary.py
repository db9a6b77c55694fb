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


def attitude_error_deg(df: pd.DataFrame, q_ref: np.ndarray) -> np.ndarray:
    """Rotation angle (deg) between the base orientation and q_ref (w, x, y, z)."""
    q = vec(df, "base.quat", 4)
    w0, v0 = q_ref[0], q_ref[1:]
    # relative rotation q_ref^-1 (x) q; its angle 2 atan2(|vec|, |w|) keeps tiny angles exact
    w = q[:, 0] * w0 + q[:, 1:] @ v0
    v = w0 * q[:, 1:] - q[:, :1] * v0 - np.cross(v0, q[:, 1:])
    return np.degrees(2.0 * np.arctan2(np.linalg.norm(v, axis=1), np.abs(w)))


_DIAGNOSTICS = {"hand1_pos": "ctrl.err.hand1_pos", "hand2_pos": "ctrl.err.hand2_pos",
                "e": "ctrl.err.e"}


def _nanmax(seg: pd.DataFrame, suffix: str) -> float:
    """The largest finite value of the columns ending in ``suffix`` (NaN: none)."""
    cols = [c for c in seg.columns if c.endswith(suffix)]
    if not cols:
        return float("nan")
    v = seg[cols].to_numpy()
    return float(np.nanmax(v)) if np.isfinite(v).any() else float("nan")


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

    def take(self, states: pd.DataFrame, torques: pd.DataFrame, q0: np.ndarray,
             limits: Limits) -> None:
        if len(torques):
            tn = torque_norm(torques)
            self.tau_peak = float(np.maximum(self.tau_peak, tn.max()))
            self.tau_sq.add(np.square(tn).tolist())
        for key, suffix in _DIAGNOSTICS.items():
            self.diagnostics[key] = float(np.fmax(self.diagnostics.get(key, math.nan),
                                                  _nanmax(torques, suffix)))
        self.att_peak = float(np.maximum(self.att_peak, attitude_error_deg(states, q0).max()))
        self.P_peak = float(np.maximum(self.P_peak, np.linalg.norm(vec(states, "P"),
                                                                   axis=1).max()))
        self.L_peak = float(np.maximum(self.L_peak, np.linalg.norm(vec(states, "L"),
                                                                   axis=1).max()))
        self.peaks["effort"].update(torques, limits.get("effort", {}))
        self.peaks["velocity"].update(states, limits.get("velocity", {}))


def _span(df: pd.DataFrame, a: int, b: int, q0: np.ndarray, limits: Limits) -> _Span:
    """The reductions over rows a..b, chunk by chunk."""
    out = _Span()
    for i, j in row_chunks(a, b + 1):
        states = df.iloc[i:j]
        out.take(states, states.iloc[:max(0, min(j, b) - i)], q0, limits)
    return out


def summarize(result: RunResult) -> pd.DataFrame:
    """One row per phase and one 'all' row: SI units, names say what is computed. Logs one
    warning when the run's torques or joint rates exceed their URDF limits."""
    df = result.table
    q0 = vec(df.iloc[[0]], "base.quat", 4)[0]
    limits: Limits = result.meta.get("limits", {})
    rows = []
    spans = [(p.name, p.controller, p.row_start, p.row_end, p.wall_time, p.fmu_time, p.end_reason)
             for p in result.phases]
    spans.append(("all", "", 0, len(df) - 1, result.wall_time, result.fmu_time, ""))
    h = float(result.meta.get("period", np.nan))
    for name, ctrl, a, b, wall, fmu, reason in spans:
        ends = df.iloc[[a, b]]        # states at the phase start and end
        red = _span(df, a, b, q0, limits)  # torques over [t_a, t_b), states at t_a..t_b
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
