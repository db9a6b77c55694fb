"""Figures (matplotlib, PNG): in the style of the paper, robot snapshots and hand paths (Figs. 2,
3a, 3b), the torque norm against time (Fig. 4) and the energy comparison; for any run, its
snapshots and its torque norm by phase; columns of result CSVs (``cosim plot``). The palette
here is the one of every figure, animation and viewer."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.colors as mcolors  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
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


def _rgba(color: str, alphas: np.ndarray) -> np.ndarray:
    """One RGBA row per alpha, all of ``color``."""
    out = np.tile(mcolors.to_rgba(color), (len(alphas), 1))
    out[:, 3] = alphas
    return out


def _lines(ax: Axes, paths: list[np.ndarray], alphas: list[float], color: str,
           lw: float) -> None:
    """Polylines (each with its alpha) as one collection, drawn as ``ax.plot`` would draw them
    one by one (caps, joins, line order)."""
    if paths:
        ax.add_collection(LineCollection(paths, colors=_rgba(color, np.asarray(alphas)),
                                         linewidths=lw, capstyle="projecting",
                                         joinstyle="round", zorder=2))


def _draw_robots(ax: Axes, poses: list[Pose], alphas: list[float], dims: tuple[int, int]) -> None:
    """The robot and target in each pose (in its alpha): one collection per colour, the arms'
    joints as one set of markers per arm."""
    i, j = dims

    def each(parts: list[list[np.ndarray]]) -> tuple[list[np.ndarray], list[float]]:
        return ([e[:, dims] for part in parts for e in part],
                [a for part, a in zip(parts, alphas, strict=True) for _ in part])

    _lines(ax, *each([p.base_edges for p in poses]), BASE_COLOR, 0.7)
    for k in range(1, len(poses[0].arms) + 1 if poses else 1):
        arms = [p.arms[k - 1] for p in poses]
        _lines(ax, [a[:, dims] for a in arms], alphas, arm_color(k), 1.4)
        pts = np.concatenate(arms)
        rgba = _rgba(arm_color(k), np.repeat(alphas, [len(a) for a in arms]))
        ax.scatter(pts[:, i], pts[:, j], s=4.0, c=rgba, marker="o", linewidths=1.0,
                   edgecolors=rgba, zorder=2)
    _lines(ax, *each([p.target_edges for p in poses]), TARGET_COLOR, 0.8)


#: Resolution of the figures, dots per inch.
DPI = 110
#: zlib level of the PNG files: 3 writes them about as small as level 6, in half the time.
PNG_LEVEL = 3


def _figure(width: float, height: float, cols: int = 1) -> tuple[Figure, list[Axes]]:
    """A figure of its own (not pyplot's: nothing to close, no pyplot import) with ``cols``
    axes side by side. Their titles sit at the top of the axes, where matplotlib would place
    them (nothing of ours is above an axes) without searching the tick labels for room
    (that search measured every y tick label a second time: a fifth of the drawing)."""
    fig = Figure(figsize=(width, height), dpi=DPI)
    with matplotlib.rc_context({"axes.titley": 1.0}):
        axes = fig.subplots(1, cols, squeeze=False)[0]
    return fig, list(axes)


def _chunk(kind: bytes, data: bytes) -> bytes:
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(kind + data)))


def png_bytes(rgba: np.ndarray, dpi: float = DPI, level: int = PNG_LEVEL) -> bytes:
    """An (h, w, 4) uint8 image as a PNG file: RGB when it is opaque (a figure on its white
    face always is), rows unfiltered (PIL tries every filter on every row: slower, hardly
    smaller for figures), zlib at ``level``, the resolution recorded."""
    h, w = rgba.shape[:2]
    opaque = bool((rgba[:, :, 3] == 255).all())
    px = rgba[:, :, :3] if opaque else rgba
    rows = np.empty((h, 1 + w * px.shape[2]), np.uint8)
    rows[:, 0] = 0  # filter type "none"
    rows[:, 1:] = px.reshape(h, -1)
    ppm = round(dpi / 0.0254)
    return b"".join((b"\x89PNG\r\n\x1a\n",
                     _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2 if opaque else 6, 0, 0, 0)),
                     _chunk(b"pHYs", struct.pack(">IIB", ppm, ppm, 1)),
                     _chunk(b"IDAT", zlib.compress(rows.tobytes(), level)),
                     _chunk(b"IEND", b"")))


def _render(fig: Figure, layout: str) -> FigureCanvasAgg:
    fig.subplots_adjust(**_LAYOUT[layout])
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas


def _write_png(canvas: FigureCanvasAgg, out: Path) -> Path:
    out.write_bytes(png_bytes(np.asarray(canvas.buffer_rgba())))
    return out


#: Fixed margins of the figures drawn for every run (fractions of the figure; matplotlib's
#: tight layout of the reference runs' figures, with room for longer tick labels). Computing
#: the tight layout anew for each figure was 40 % of their drawing time.
_LAYOUT = {
    "snapshots": {"left": 0.075, "right": 0.986, "bottom": 0.122, "top": 0.858, "wspace": 0.17},
    "torque": {"left": 0.1, "right": 0.981, "bottom": 0.146, "top": 0.909},
    "bars": {"left": 0.14, "right": 0.97, "bottom": 0.098, "top": 0.909},
}


def _save(fig: Figure, layout: str, out: Path) -> Path:
    return _write_png(_render(fig, layout), out)


def snapshots(df: pd.DataFrame, title: str, out: Path, drawing: Drawing,
              n_snap: int = 4) -> Path:
    """Top (x-y) and side (x-z) views: robot snapshots, hand paths, base drawn."""
    return snapshot_figures(df, {out: title}, drawing, n_snap)[0]


def snapshot_figures(df: pd.DataFrame, titles: Mapping[Path, str], drawing: Drawing,
                     n_snap: int = 4) -> list[Path]:
    """:func:`snapshots` written to each file of ``titles`` with its title: the views are
    drawn once, then each title on them (the title is drawn last in any case)."""
    fig, axes = _figure(11, 4.8, 2)
    idx = np.linspace(0, len(df) - 1, n_snap).round().astype(int)
    poses = drawing.poses(df, idx)
    alphas = [0.25 + 0.75 * n / max(len(idx) - 1, 1) for n in range(len(idx))]
    for ax, dims, label in ((axes[0], (0, 1), ("x [m]", "y [m]")),
                            (axes[1], (0, 2), ("x [m]", "z [m]"))):
        _draw_robots(ax, poses, alphas, dims)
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
    when = "  (snapshots at t = " + ", ".join(f"{t[k]:.1f}" for k in idx) + " s)"
    canvas = _render(fig, "snapshots")
    views = canvas.copy_from_bbox(fig.bbox) if len(titles) > 1 else None
    out = []
    for n, (path, title) in enumerate(titles.items()):
        if n and views is not None:
            canvas.restore_region(views)
        fig.suptitle(title + when).draw(canvas.get_renderer())
        out.append(_write_png(canvas, path))
    return out


def thinned(x: np.ndarray, y: np.ndarray, bins: int) -> tuple[np.ndarray, np.ndarray]:
    """The points of a curve y(x) (x ascending) a line of ``bins`` pixel columns shows: in
    each column its first, lowest, highest and last point (the M4 reduction: the line drawn
    through them covers the same pixels). A curve of few points, or with gaps (NaN), is
    returned as it is."""
    n = len(x)
    if n <= 4 * bins or not (np.isfinite(x).all() and np.isfinite(y).all()) or x[-1] <= x[0]:
        return x, y
    col = np.minimum(((x - x[0]) * (bins / (x[-1] - x[0]))).astype(np.int64), bins - 1)
    first = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])
    last = np.r_[first[1:], n] - 1
    order = np.lexsort((y, col))  # by column, then by value: each column's lowest first
    keep = np.unique(np.concatenate([first, last, order[first], order[last]]))
    return x[keep], y[keep]


def _curve(ax: Axes, x: np.ndarray, y: np.ndarray, *args: object, **kwargs: object) -> None:
    """``ax.plot`` of a curve against time, thinned to what the figure's pixels show."""
    fig = ax.get_figure()
    assert fig is not None
    xs, ys = thinned(np.asarray(x, float), np.asarray(y, float),
                     int(fig.get_figwidth() * fig.dpi))
    ax.plot(xs, ys, *args, **kwargs)


def torque_comparison(individual: pd.DataFrame, coordinated: pd.DataFrame, out: Path,
                      boundaries: list[float]) -> Path:
    """Fig. 4: |tau| against time, individual dotted, coordinated solid."""
    fig, (ax,) = _figure(8, 4)
    _curve(ax, individual["time"].to_numpy(), torque_norm(individual), ":", color="k", lw=1.5,
           label="individual (eq. 25)")
    _curve(ax, coordinated["time"].to_numpy(), torque_norm(coordinated), "-", color="tab:red",
           lw=1.2, label="coordinated (phase I, II)")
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
    fig, (ax,) = _figure(5, 4)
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
        _curve(ax, t[rows], tn[rows], color=phase_color(int(p)), lw=lw,
               label=run.phase_label(int(p)))


def run_torque(run: Run, out: Path) -> Path:
    """A run's |tau| against time, by phase."""
    fig, (ax,) = _figure(8, 4)
    shade_phases(ax, run)
    plot_tau_by_phase(ax, run)
    return _save_torque_figure(fig, ax, f"Torque norm, run '{run.name}'", out)


def run_figures(run: Run, out_dir: Path, also: Mapping[str, str] | None = None) -> list[Path]:
    """Every run's figures: ``<run>.snapshots.png`` and ``<run>.tau.png``; ``also`` (file name
    -> title): the snapshot figure under other titles too (drawn once)."""
    titles = {out_dir / f"{run.name}.snapshots.png": f"Run '{run.name}'",
              **{out_dir / name: title for name, title in (also or {}).items()}}
    return [*snapshot_figures(run.table, titles, run.drawing),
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
