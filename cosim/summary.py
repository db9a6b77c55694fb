"""Summary tables of runs: per run and phase, the torque, energy, tracking and momentum figures,
and how close the torques and joint rates come to the URDF's limits.

A table is read in chunks of rows (it may be a file on disk: :mod:`cosim.tables`), and every
figure is a reduction that does not depend on the chunking (a maximum, an exact sum), so a
table in memory and the same table on disk give the same summary, bit for bit.
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from cosim.limits import KINDS, Limits, Peak, warning
from cosim.master import RunResult
from cosim.tables import row_chunks

log = logging.getLogger(__name__)


def torque_norm(df: pd.DataFrame) -> np.ndarray:
    """|tau| (N m) per row."""
    return row_norms(df[torque_columns(df.columns.tolist())].to_numpy(dtype=float))


def torque_columns(columns: list[str]) -> list[str]:
    """The torque columns (``tau[i]``) among a table's columns, in order."""
    return [c for c in columns if c.startswith("tau[")]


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


#: columns of a block: a slice where they are adjacent (a view, no copy), else their positions
Index = slice | list[int]


def _index(positions: list[int]) -> Index:
    """The positions as a slice if they are adjacent and in order."""
    if positions and positions == list(range(positions[0], positions[0] + len(positions))):
        return slice(positions[0], positions[0] + len(positions))
    return positions


def _adjacent(positions: list[int]) -> list[list[int]]:
    """The positions cut into runs of adjacent ones, in order."""
    runs: list[list[int]] = []
    for k in positions:
        if runs and runs[-1][-1] + 1 == k:
            runs[-1].append(k)
        else:
            runs.append([k])
    return runs


@dataclass(frozen=True)
class _Layout:
    """The positions of the columns the reductions read (found once per table: indexing the
    columns of a pandas frame by name, chunk by chunk, cost more than the reductions)."""

    time: int
    tau: Index
    quat: Index
    P: Index
    L: Index
    diagnostics: dict[str, list[int]]   # _DIAGNOSTICS' key -> the columns ending in its name
    limited: dict[str, tuple[list[str], Index]]  # kind -> its limits' columns, positions
    take: list[int] | None              # the table's columns these are positions among (None:
                                        # all of them)

    @classmethod
    def of(cls, columns: list[str], limits: Limits, every: bool = False) -> _Layout:
        """The positions among the columns the reductions need (``take``, in table order), or
        among all the columns (``every``: blocks of whole rows)."""
        needed = {"time", *(c for c in columns if c.startswith(("tau[", "base.quat[", "P[", "L["))
                            or c.endswith(tuple(_DIAGNOSTICS.values()))),
                  *(c for kind in KINDS for c in limits.get(kind, {}))}
        take = [k for k, c in enumerate(columns) if c in needed]
        pos = {columns[k]: (k if every else i) for i, k in enumerate(take)}

        def v(name: str, n: int = 3) -> Index:
            return _index([pos[f"{name}[{i}]"] for i in range(1, n + 1)])

        limited = {}
        for kind in KINDS:
            cols = [c for c in limits.get(kind, {}) if c in pos]
            limited[kind] = (cols, _index([pos[c] for c in cols]))
        return cls(pos["time"], _index([pos[c] for c in torque_columns(list(pos))]),
                   v("base.quat", 4), v("P"), v("L"),
                   {key: [k for c, k in pos.items() if c.endswith(suffix)]
                    for key, suffix in _DIAGNOSTICS.items()}, limited,
                   None if every else take)


def _nanmax(block: np.ndarray) -> float:
    """The largest finite value of the block (NaN: none, or no column)."""
    return float(np.nanmax(block)) if block.size and np.isfinite(block).any() else math.nan


def row_norms(x: np.ndarray) -> np.ndarray:
    """The Euclidean norm of each row, its squares summed column after column: the same
    bits whatever the array's memory layout (numpy's own reduction order depends on it)."""
    acc = np.square(x[:, 0])
    for k in range(1, x.shape[1]):
        acc += np.square(x[:, k])
    return np.sqrt(acc)


def attitude_error_deg(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Rotation angle (deg) between the orientations q (rows, w x y z) and q_ref."""
    w0, v0 = q_ref[0], q_ref[1:]
    # relative rotation q_ref^-1 (x) q; its angle 2 atan2(|vec|, |w|) keeps tiny angles exact
    w = q[:, 0] * w0 + q[:, 1] * v0[0] + q[:, 2] * v0[1] + q[:, 3] * v0[2]
    v = w0 * q[:, 1:] - q[:, :1] * v0 - np.cross(v0, q[:, 1:])
    return np.degrees(2.0 * np.arctan2(row_norms(v), np.abs(w)))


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
            tn = row_norms(torques[:, lay.tau])
            self.tau_peak = float(np.maximum(self.tau_peak, tn.max()))
            self.tau_sq.add(np.square(tn).tolist())
        for key, cols in lay.diagnostics.items():
            self.diagnostics[key] = float(np.fmax(self.diagnostics.get(key, math.nan),
                                                  _nanmax(torques[:, cols])))
        self.att_peak = float(np.maximum(self.att_peak,
                                         attitude_error_deg(states[:, lay.quat], q0).max()))
        self.P_peak = float(np.maximum(self.P_peak,
                                       row_norms(states[:, lay.P]).max()))
        self.L_peak = float(np.maximum(self.L_peak,
                                       row_norms(states[:, lay.L]).max()))
        for kind, rows in (("effort", torques), ("velocity", states)):
            cols, at = lay.limited[kind]
            self.peaks[kind].update(rows[:, lay.time], rows[:, at], cols, limits.get(kind, {}))

    def merge(self, later: _Span) -> None:
        """Take in the reductions of the span that follows this one (its first state this
        one's last): the same values as one span over both."""
        self.tau_peak = float(np.maximum(self.tau_peak, later.tau_peak))
        self.tau_sq.add(later.tau_sq.parts)
        for key, value in later.diagnostics.items():
            self.diagnostics[key] = float(np.fmax(self.diagnostics.get(key, math.nan), value))
        self.att_peak = float(np.maximum(self.att_peak, later.att_peak))
        self.P_peak = float(np.maximum(self.P_peak, later.P_peak))
        self.L_peak = float(np.maximum(self.L_peak, later.L_peak))
        for kind, peak in later.peaks.items():
            self.peaks[kind].merge(peak)


class _Rows:
    """Blocks of a run's table as float arrays: from the array the master's table is a view
    of (:attr:`RunResult.values`), else from the frame."""

    def __init__(self, result: RunResult) -> None:
        self.df = result.table
        self.values = result.values
        self.names: list[str] = self.df.columns.tolist()
        self.position = {c: k for k, c in enumerate(self.names)}

    def block(self, a: int, b: int, columns: list[int] | None) -> np.ndarray:
        """Rows [a, b) of the columns at these positions (None: all, only with values)."""
        if self.values is None:
            return self.df.iloc[a:b, columns].to_numpy(dtype=float)
        rows = self.values[a:b]
        if columns is None:
            return rows
        runs = [_index(list(g)) for g in _adjacent(columns)]  # copies of slices: no gather
        return np.concatenate([rows[:, r] for r in runs], axis=1) if len(runs) > 1 \
            else np.array(rows[:, runs[0]])

    def cells(self, rows: list[int], names: list[str]) -> dict[str, np.ndarray]:
        """The named columns at these rows, by name."""
        cols = [self.position[n] for n in names]
        if self.values is not None:
            got = self.values[rows].take(cols, axis=1)
        else:
            got = self.df.iloc[rows, cols].to_numpy(dtype=float)
        return {n: got[:, k] for k, n in enumerate(names)}


def _span(rows: _Rows, a: int, b: int, lay: _Layout, q0: np.ndarray, limits: Limits) -> _Span:
    """The reductions over rows a..b, chunk by chunk (each chunk the columns they need as one
    float array)."""
    out = _Span()
    for i, j in row_chunks(a, b + 1):
        out.take(rows.block(i, j, lay.take), max(0, min(j, b) - i), lay, q0, limits)
    return out


def _tiles(spans: list[tuple[int, int]], n_rows: int) -> bool:
    """Whether the phases' spans (a, b) cover the table's rows one after the other, each
    starting at the last state of the one before: the whole run is then their merge."""
    ends = [0, *(x for a, b in spans for x in (a, b)), n_rows - 1]
    return bool(spans) and all(ends[k] == ends[k + 1] for k in range(0, len(ends), 2))


#: the columns the summary reads at the ends of a span (states at its first and last row)
_VECTORS = ("base.r", "hand1.r", "grasp1.r", "hand2.r", "grasp2.r")
_ENDS = ["time", "E_abs", "work", "tau_sq_int", "KE_lost",
         *(f"{v}[{i}]" for v in _VECTORS for i in (1, 2, 3))]
_QUAT = [f"base.quat[{i}]" for i in range(1, 5)]


def _vector(cells: dict[str, np.ndarray], name: str, k: int, n: int = 3) -> np.ndarray:
    """The vector ``name[1..n]`` at the k-th of the rows ``cells`` holds."""
    return np.array([cells[f"{name}[{i}]"][k] for i in range(1, n + 1)])


def summarize(result: RunResult) -> pd.DataFrame:
    """One row per phase and one 'all' row: SI units, names say what is computed. Logs one
    warning when the run's torques or joint rates exceed their URDF limits."""
    return pd.DataFrame(summary_rows(result))


#: the summary's columns that reduce every row of a span (the others read its two ends)
REDUCED = ("peak_tau_norm_Nm", "rms_tau_norm_Nm", "max_hand1_pos_err_m", "max_hand2_pos_err_m",
           "max_e_err_m", "max_base_att_err_deg", "max_P_norm_kgm_s", "max_L_norm_kgm2_s",
           "max_effort_ratio", "max_velocity_ratio")


def summary_rows(result: RunResult, reduced: bool = True) -> list[dict[str, Any]]:
    """The rows of :func:`summarize`, as dicts (column -> value); without ``reduced``, the
    :data:`REDUCED` columns are NaN, not computed (nor the limits' warning)."""
    rows = _Rows(result)
    spans = [(p.name, p.controller, p.row_start, p.row_end, p.wall_time, p.fmu_time, p.end_reason)
             for p in result.phases]
    return _rows_of(result, rows, spans, _reductions(result, rows, spans) if reduced else None)


def _reductions(result: RunResult, rows: _Rows, spans: list[tuple[Any, ...]]) -> list[_Span]:
    """The reductions of each phase's span, then of the whole run's; logs the limits' warning
    of the whole run."""
    n_rows = len(rows.df)
    q0 = _vector(rows.cells([0], _QUAT), "base.quat", 0, 4)
    limits: Limits = result.meta.get("limits", {})
    lay = _Layout.of(rows.names, limits, every=rows.values is not None)
    reductions = [_span(rows, a, b, lay, q0, limits) for _, _, a, b, *_ in spans]
    if _tiles([(a, b) for _, _, a, b, *_ in spans], n_rows):
        whole = _Span()
        for red in reductions:
            whole.merge(red)
    else:
        whole = _span(rows, 0, n_rows - 1, lay, q0, limits)
    line = warning(result.name, whole.peaks)
    if line:
        log.warning("%s", line)
    return [*reductions, whole]


def _rows_of(result: RunResult, rows: _Rows, phase_spans: list[tuple[Any, ...]],
             reductions: list[_Span] | None) -> list[dict[str, Any]]:
    """The summary's rows of the phases and the whole run (``reductions``: theirs; None: not
    computed, the :data:`REDUCED` columns NaN)."""
    n_rows = len(rows.df)
    spans = [*phase_spans, ("all", "", 0, n_rows - 1, result.wall_time, result.fmu_time, "")]
    blank = reductions is None
    reductions = reductions or [_Span() for _ in spans]
    h = float(result.meta.get("period", np.nan))
    out = []
    for (name, ctrl, a, b, wall, fmu, reason), red in zip(spans, reductions, strict=True):
        e = rows.cells([a, b], _ENDS)   # states at the phase start and end
        start, end = (functools.partial(_vector, e, k=k) for k in (0, 1))
        out.append({
            "run": result.name,
            "phase": name,
            "controller": ctrl.rsplit("/", 1)[-1],
            "t_start_s": float(e["time"][0]),
            "t_end_s": float(e["time"][1]),
            "end_reason": reason,
            "peak_tau_norm_Nm": red.tau_peak if b > a else np.nan,
            "rms_tau_norm_Nm": math.sqrt(red.tau_sq.value / (b - a)) if b > a else np.nan,
            "E_abs_J": float(e["E_abs"][1] - e["E_abs"][0]),
            "work_J": float(e["work"][1] - e["work"][0]),
            "tau_sq_int_N2m2s": float(e["tau_sq_int"][1] - e["tau_sq_int"][0]),
            "max_hand1_pos_err_m": red.diagnostics.get("hand1_pos", math.nan),
            "max_hand2_pos_err_m": red.diagnostics.get("hand2_pos", math.nan),
            "max_e_err_m": red.diagnostics.get("e", math.nan),
            "max_base_att_err_deg": red.att_peak,
            "base_displacement_m": float(np.linalg.norm(end("base.r") - start("base.r"))),
            "final_hand1_to_grasp1_m": float(np.linalg.norm(end("hand1.r") - end("grasp1.r"))),
            "final_hand2_to_grasp2_m": float(np.linalg.norm(end("hand2.r") - end("grasp2.r"))),
            "max_P_norm_kgm_s": red.P_peak,
            "max_L_norm_kgm2_s": red.L_peak,
            "max_effort_ratio": red.peaks["effort"].ratio,
            "max_velocity_ratio": red.peaks["velocity"].ratio,
            "KE_lost_J": float(e["KE_lost"][1] - e["KE_lost"][0]),
            "wall_time_s": wall,
            "fmu_time_s": fmu,
            "steps": int(b - a),
            "period_s": h,
            "coupling": result.meta.get("coupling", ""),
        })
        if blank:
            out[-1].update(dict.fromkeys(REDUCED, math.nan))
    return out


def columns_array(result: RunResult, names: list[str], a: int = 0, b: int | None = None,
                  rows: list[int] | None = None) -> np.ndarray:
    """The named columns of a run's rows [a, b) (or of only these rows of them, counted from
    a, negative from b) as one float array of their own."""
    table = _Rows(result)
    b = len(table.df) if b is None else b
    if rows is not None:
        got = table.cells([a + r if r >= 0 else b + r for r in rows], names)
        return np.stack([got[n] for n in names], axis=1)
    return table.block(a, b, [table.position[n] for n in names])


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
