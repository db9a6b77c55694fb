"""Figures in the style of the paper (matplotlib, PNG): robot snapshots and hand paths (Figs. 2,
3a, 3b), the torque norm against time (Fig. 4), and the energy comparison."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from cosim.summary import torque_norm, vec  # noqa: E402

ARMS = {1: [f"arm1_joint{j}" for j in range(1, 7)], 2: [f"arm2_joint{j}" for j in range(1, 7)]}
BASE_SIZE = 1.0  # m: edge of the cube whose inertia the URDF's base has (I = m a^2 / 6)


def _rot(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _box_edges(center: np.ndarray, R: np.ndarray, size: np.ndarray) -> list[np.ndarray]:
    s = np.array([[i, j, k] for i in (-.5, .5) for j in (-.5, .5) for k in (-.5, .5)]) * size
    corners = center + s @ R.T
    edges = []
    for a in range(8):
        for b in range(a + 1, 8):
            if np.count_nonzero(s[a] != s[b]) == 1:
                edges.append(corners[[a, b]])
    return edges


def _draw_robot(ax: plt.Axes, row: pd.Series, dims: tuple[int, int], alpha: float,
                target_size: np.ndarray) -> None:
    i, j = dims
    r0 = np.array([row[f"base.r[{c}]"] for c in (1, 2, 3)])
    R0 = _rot(np.array([row[f"base.quat[{c}]"] for c in (1, 2, 3, 4)]))
    for e in _box_edges(r0, R0, np.full(3, BASE_SIZE)):
        ax.plot(e[:, i], e[:, j], color="0.45", lw=0.7, alpha=alpha)
    for k, joints in ARMS.items():
        pts = [r0] + [np.array([row[f"{jn}.r[{c}]"] for c in (1, 2, 3)]) for jn in joints]
        pts.append(np.array([row[f"hand{k}.r[{c}]"] for c in (1, 2, 3)]))
        p = np.array(pts)
        ax.plot(p[:, i], p[:, j], "-o", ms=2, lw=1.4, alpha=alpha,
                color="tab:blue" if k == 1 else "tab:orange")
    tc = np.array([row[f"target.r[{c}]"] for c in (1, 2, 3)])
    tR = _rot(np.array([row[f"target.quat[{c}]"] for c in (1, 2, 3, 4)]))
    for e in _box_edges(tc, tR, target_size):
        ax.plot(e[:, i], e[:, j], color="tab:green", lw=0.8, alpha=alpha)


def snapshots(df: pd.DataFrame, title: str, out: Path, target_size: np.ndarray,
              n_snap: int = 4) -> Path:
    """Top (x-y) and side (x-z) views: robot snapshots, hand paths, base drawn."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    idx = np.linspace(0, len(df) - 1, n_snap).round().astype(int)
    for ax, dims, label in ((axes[0], (0, 1), ("x [m]", "y [m]")),
                            (axes[1], (0, 2), ("x [m]", "z [m]"))):
        for n, k in enumerate(idx):
            _draw_robot(ax, df.iloc[k], dims, 0.25 + 0.75 * n / max(len(idx) - 1, 1),
                        target_size)
        for h, color in ((1, "tab:blue"), (2, "tab:orange")):
            p = vec(df, f"hand{h}.r")
            ax.plot(p[:, dims[0]], p[:, dims[1]], "--", color=color, lw=1.0,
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
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def torque_comparison(individual: pd.DataFrame, coordinated: pd.DataFrame, out: Path,
                      boundaries: list[float]) -> Path:
    """Fig. 4: |tau| against time, individual dotted, coordinated solid."""
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(individual["time"], torque_norm(individual), ":", color="k", lw=1.5,
            label="individual (eq. 25)")
    ax.plot(coordinated["time"], torque_norm(coordinated), "-", color="tab:red", lw=1.2,
            label="coordinated (phase I, II)")
    for b in boundaries:
        ax.axvline(b, color="0.6", lw=0.8, ls="--")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|tau| [N m]")
    ax.set_title("Comparison of the required torque (cf. Fig. 4)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def energy_bars(summary: pd.DataFrame, out: Path) -> Path:
    """Absolute actuator energy per run, coordinated split into its phases."""
    fig, ax = plt.subplots(figsize=(5, 4))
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
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
