"""Figures (matplotlib, PNG): in the style of the paper, robot snapshots and hand paths (Figs. 2,
3a, 3b), the torque norm against time (Fig. 4) and the energy comparison; for any run, its
snapshots and its torque norm by phase; columns of result CSVs (``cosim plot``). The palette
here is the one of every figure, animation and viewer."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.colors as mcolors  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from cosim.columns import RunInfo  # noqa: E402
from cosim.scene import Drawing, Pose, Run  # noqa: E402
from cosim.summary import torque_norm, vec  # noqa: E402

if TYPE_CHECKING:
    import matplotlib.pyplot as plt

#: The one palette of every figure, animation and viewer: arm k, the base, the target, and the
#: phases of a run (phase k in PHASE_COLORS[k - 1], cycling).
ARM_COLORS = ("tab:blue", "tab:orange")
BASE_COLOR = "0.45"
TARGET_COLOR = "tab:green"
PHASE_COLORS = ("tab:red", "tab:purple", "tab:brown", "tab:cyan", "tab:olive", "tab:pink")


def arm_color(k: int) -> str:
    """Colour of arm k (1-based)."""
    return ARM_COLORS[(k - 1) % len(ARM_COLORS)]


def phase_color(phase: int) -> str:
    """Colour of phase ``phase`` (1-based)."""
    return PHASE_COLORS[(phase - 1) % len(PHASE_COLORS)]


def hex_color(color: str) -> str:
    """A matplotlib colour as ``#rrggbb`` (for the HTML viewer)."""
    return str(mcolors.to_hex(color))


def _edges(ax: Axes, edges: list[np.ndarray], dims: tuple[int, int], color: str, lw: float,
           alpha: float) -> None:
    """Box edges as one collection, drawn as the lines ``ax.plot`` would draw one by one."""
    if edges:
        ax.add_collection(LineCollection([e[:, dims] for e in edges], colors=color,
                                         linewidths=lw, alpha=alpha, capstyle="projecting",
                                         joinstyle="round"))


def _draw_robot(ax: Axes, pose: Pose, dims: tuple[int, int], alpha: float) -> None:
    i, j = dims
    _edges(ax, pose.base_edges, dims, BASE_COLOR, 0.7, alpha)
    for k, p in enumerate(pose.arms, start=1):
        ax.plot(p[:, i], p[:, j], "-o", ms=2, lw=1.4, alpha=alpha, color=arm_color(k))
    _edges(ax, pose.target_edges, dims, TARGET_COLOR, 0.8, alpha)


def _figure(width: float, height: float) -> Figure:
    """A figure of its own (not pyplot's: nothing to close, no pyplot import)."""
    return Figure(figsize=(width, height))


#: Fixed margins of the figures drawn for every run (fractions of the figure; matplotlib's
#: tight layout of the reference runs' figures, with room for longer tick labels). Computing
#: the tight layout anew for each figure was 40 % of their drawing time.
_LAYOUT = {
    "snapshots": {"left": 0.075, "right": 0.986, "bottom": 0.122, "top": 0.858, "wspace": 0.17},
    "torque": {"left": 0.1, "right": 0.981, "bottom": 0.146, "top": 0.909},
    "bars": {"left": 0.14, "right": 0.97, "bottom": 0.098, "top": 0.909},
}


def _save(fig: Figure, layout: str, out: Path) -> Path:
    fig.subplots_adjust(**_LAYOUT[layout])
    fig.savefig(out, dpi=110)
    return out


def snapshots(df: pd.DataFrame, title: str, out: Path, drawing: Drawing,
              n_snap: int = 4) -> Path:
    """Top (x-y) and side (x-z) views: robot snapshots, hand paths, base drawn."""
    fig = _figure(11, 4.8)
    axes = fig.subplots(1, 2)
    idx = np.linspace(0, len(df) - 1, n_snap).round().astype(int)
    for ax, dims, label in ((axes[0], (0, 1), ("x [m]", "y [m]")),
                            (axes[1], (0, 2), ("x [m]", "z [m]"))):
        for n, k in enumerate(idx):
            _draw_robot(ax, drawing.pose(df.iloc[k]), dims,
                        0.25 + 0.75 * n / max(len(idx) - 1, 1))
        for h in range(1, len(drawing.arms) + 1):
            p = vec(df, f"hand{h}.r")
            ax.plot(p[:, dims[0]], p[:, dims[1]], "--", color=arm_color(h), lw=1.0,
                    label=f"hand {h} path")
        ax.set_xlabel(label[0])
        ax.set_ylabel(label[1])
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0].set_title("top view")
    axes[1].set_title("side view")
    axes[0].legend(loc="lower left", fontsize=8)
    t = df["time"].to_numpy()
    fig.suptitle(f"{title}  (snapshots at t = " + ", ".join(f"{t[k]:.1f}" for k in idx) + " s)")
    return _save(fig, "snapshots", out)


def torque_comparison(individual: pd.DataFrame, coordinated: pd.DataFrame, out: Path,
                      boundaries: list[float]) -> Path:
    """Fig. 4: |tau| against time, individual dotted, coordinated solid."""
    fig = _figure(8, 4)
    ax = fig.subplots()
    ax.plot(individual["time"], torque_norm(individual), ":", color="k", lw=1.5,
            label="individual (eq. 25)")
    ax.plot(coordinated["time"], torque_norm(coordinated), "-", color="tab:red", lw=1.2,
            label="coordinated (phase I, II)")
    for b in boundaries:
        ax.axvline(b, color="0.6", lw=0.8, ls="--")
    return _save_torque_figure(fig, ax, "Comparison of the required torque (cf. Fig. 4)", out)


def _save_torque_figure(fig: Figure, ax: Axes, title: str, out: Path) -> Path:
    """Label a |tau|(t) figure and write it."""
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|tau| [N m]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, "torque", out)


def energy_bars(summary: pd.DataFrame, out: Path) -> Path:
    """Absolute actuator energy per run, coordinated split into its phases."""
    fig = _figure(5, 4)
    ax = fig.subplots()
    x = 0
    labels = []
    for run, grp in summary[summary["phase"] != "all"].groupby("run", sort=False):
        bottom = 0.0
        for _, r in grp.iterrows():
            ax.bar(x, r["E_abs_J"], bottom=bottom, label=f"{run}: {r['phase']}")
            bottom += r["E_abs_J"]
        labels.append(run)
        x += 1
    ax.set_xticks(range(len(labels)), labels)
    ax.set_ylabel("E_abs = integral of sum |tau_i qd_i| dt [J]")
    ax.set_title("Energy consumption")
    ax.legend(fontsize=8)
    return _save(fig, "bars", out)


def shade_phases(ax: Axes, run: Run, alpha: float = 0.08) -> None:
    """Each phase's time span in its colour, the boundaries dashed."""
    t, ph = run.time, run.phase
    for p in np.unique(ph):
        ts = t[ph == p]
        ax.axvspan(ts[0], ts[-1], color=phase_color(int(p)), alpha=alpha, lw=0)
    for b in t[1:][np.diff(ph) != 0]:
        ax.axvline(b, color="0.6", lw=0.8, ls="--")


def plot_tau_by_phase(ax: Axes, run: Run, lw: float = 1.2) -> None:
    """|tau| against time, each phase in its colour and labelled with its name."""
    t, ph, tn = run.time, run.phase, run.tau_norm()
    for p in np.unique(ph):
        rows = np.flatnonzero(ph == p)
        rows = np.append(rows, min(rows[-1] + 1, len(t) - 1))  # join the next phase's start
        ax.plot(t[rows], tn[rows], color=phase_color(int(p)), lw=lw,
                label=run.phase_label(int(p)))


def run_torque(run: Run, out: Path) -> Path:
    """A run's |tau| against time, by phase."""
    fig = _figure(8, 4)
    ax = fig.subplots()
    shade_phases(ax, run)
    plot_tau_by_phase(ax, run)
    return _save_torque_figure(fig, ax, f"Torque norm, run '{run.name}'", out)


def run_figures(run: Run, out_dir: Path) -> list[Path]:
    """Every run's figures: ``<run>.snapshots.png`` and ``<run>.tau.png``."""
    return [snapshots(run.table, f"Run '{run.name}'", out_dir / f"{run.name}.snapshots.png",
                      run.drawing),
            run_torque(run, out_dir / f"{run.name}.tau.png")]


def _series(df: pd.DataFrame, col: str, csv: str) -> np.ndarray:
    if col == "tau_norm":
        return torque_norm(df)
    if col not in df.columns:
        raise ValueError(f"{csv} has no column '{col}'")
    return df[col].to_numpy()


def _axis_label(cols: list[str], info: RunInfo, deg: bool) -> str:
    if len(cols) == 1:
        return "|tau| [N.m]" if cols[0] == "tau_norm" else info.label(cols[0], deg)
    units = {"N.m" if c == "tau_norm" else info.display_unit(c, deg) for c in cols}
    return f"[{units.pop()}]" if len(units) == 1 and None not in units else ""


def column_figure(csvs: list[str], ys: list[str], *, x: str = "time", deg: bool = False,
                  log: bool = False, infos: list[RunInfo] | None = None) -> plt.Figure:
    """Columns of result CSVs against ``x`` (``tau_norm``: abs(tau)); joint names and units
    from each CSV's run information; ``deg``: angles and rates in degrees; ``log``: a
    logarithmic y axis (of the absolute values)."""
    import matplotlib.pyplot as plt  # a pyplot figure: shown inline in a notebook

    infos = infos or [RunInfo() for _ in csvs]
    fig, ax = plt.subplots(figsize=(8, 4))
    for csv, info in zip(csvs, infos, strict=True):
        df = pd.read_csv(csv)
        xs = _series(df, x, csv) * (1.0 if x == "tau_norm" else info.scale(x, deg))
        for col in ys:
            v = _series(df, col, csv) * (1.0 if col == "tau_norm" else info.scale(col, deg))
            name = "|tau|" if col == "tau_norm" else info.label(col, deg).split(" [")[0]
            ax.plot(xs, np.abs(v) if log else v, label=f"{Path(csv).stem}: {name}")
    ax.set_xlabel("|tau| [N.m]" if x == "tau_norm" else infos[0].label(x, deg))
    ax.set_ylabel(("abs " if log else "") + _axis_label(ys, infos[0], deg))
    if log:
        ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_columns(csvs: list[str], ys: list[str], out: Path, *, x: str = "time",
                 deg: bool = False, log: bool = False,
                 infos: list[RunInfo] | None = None) -> Path:
    """:func:`column_figure` written as a PNG."""
    import matplotlib.pyplot as plt

    fig = column_figure(csvs, ys, x=x, deg=deg, log=log, infos=infos)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
