"""What a sweep's case table shows: maps of a metric over one or two axes, the table of its
extremes, and the report section on where the paper's one-third holds (the claim map,
``scenarios/claim_map.toml``).

The section is text made from the committed table ``results/claim_map/cases.csv`` alone, so
that ``cosim run`` (which writes REPORT.md) and ``cosim sweep scenarios/claim_map.toml`` (which
rewrites that table and refreshes the section) always agree.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from cosim.paths import RESULTS
from cosim.summary import to_markdown
from cosim.sweep_spec import SweepSpec

CLAIM_MAP_DIR = RESULTS / "claim_map"
SECTION_TITLE = "## Where the one-third holds"

_STATUS_MARK = {"not_reached": ("o", "not reached"), "failed": ("x", "failed"),
                "invalid": ("s", "invalid"), "lost": ("d", "lost")}


def _select(table: pd.DataFrame, study: str | None, columns: Sequence[str]) -> pd.DataFrame:
    df = table if study is None else table[table["study"] == study]
    if study is not None and df.empty:
        raise ValueError(f"the table has no study '{study}'; it has "
                         f"{sorted(table['study'].unique())}")
    for c in columns:
        if c not in df.columns:
            raise ValueError(f"the table has no column '{c}'")
    return df


def _others(ax: Any, df: pd.DataFrame, x: str, y: str | None, z: str) -> None:
    """Cases that are not ok, drawn with a marker per status (on a line plot at their value
    of z where they have one, else on the x axis)."""
    for status, (marker, label) in _STATUS_MARK.items():
        sel = df[df["status"] == status]
        if len(sel):
            yy = sel[y] if y else pd.to_numeric(sel[z], errors="coerce").fillna(
                ax.get_ylim()[0])
            ax.scatter(sel[x], yy, marker=marker, s=60,
                       facecolors="none" if marker == "o" else "tab:red",
                       edgecolors="tab:red", label=label, zorder=4)


def _grid(df: pd.DataFrame, x: str, y: str, z: str) -> tuple[np.ndarray, np.ndarray,
                                                              np.ndarray] | None:
    """The ok cases as a full x-y grid (NaN where a case is not ok), or None."""
    xs, ys = np.sort(df[x].unique()), np.sort(df[y].unique())
    if len(df) != len(xs) * len(ys) or len(xs) < 2 or len(ys) < 2:
        return None
    ok = df[df["status"] == "ok"]
    piv = ok.pivot_table(index=y, columns=x, values=z, aggfunc="first")
    return xs, ys, piv.reindex(index=ys, columns=xs).to_numpy(dtype=float)


def plot_map(table: pd.DataFrame, x: str, z: str, out: Path, *, y: str | None = None,
             study: str | None = None, mark: Sequence[float] = (),
             levels: Sequence[float] = (), title: str = "",
             labels: dict[str, str] | None = None) -> Path:
    """Metric z over x (a line) or over x and y (a heat map with contours, or coloured points
    when the cases are not a grid); cases that are not ok are marked by status; ``mark`` is a
    point to highlight (e.g. the paper's scenario)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    df = _select(table, study, [x, z, "status"] + ([y] if y else []))
    labels = labels or {}
    fig, ax = plt.subplots(figsize=(6.4, 4.8) if y else (6.4, 4.0))
    ok = df[df["status"] == "ok"].sort_values(x)
    if y is None:
        ax.plot(ok[x], ok[z], "-o", color="tab:blue", label="ok")
        for lv in levels:
            ax.axhline(lv, color="0.5", lw=0.8, ls="--")
        ax.set_ylabel(labels.get(z, z))
        if mark:
            ax.axvline(mark[0], color="k", lw=1.0, ls=":", label="reference")
    else:
        g = _grid(df, x, y, z)
        if g is not None:
            xs, ys, zz = g
            mesh = ax.pcolormesh(xs, ys, zz, shading="nearest", cmap="viridis")
            if levels and np.isfinite(zz).sum() >= 4:
                cs = ax.contour(xs, ys, zz, levels=list(levels), colors="w", linewidths=1.0)
                ax.clabel(cs, fmt="%.3g", fontsize=8)
            if zz.size <= 100:
                for (j, i), v in np.ndenumerate(zz):
                    if np.isfinite(v):
                        ax.text(xs[i], ys[j], f"{v:.2f}", ha="center", va="center",
                                fontsize=7, color="w")
        else:
            mesh = ax.scatter(ok[x], ok[y], c=ok[z], cmap="viridis", s=60)
        fig.colorbar(mesh, ax=ax, label=labels.get(z, z))
        ax.set_ylabel(labels.get(y, y))
        if mark:
            ax.plot(mark[0], mark[1], marker="*", ms=16, color="tab:red", mec="k",
                    ls="none", label="reference", zorder=5)
    _others(ax, df, x, y, z)
    ax.set_xlabel(labels.get(x, x))
    ax.set_title(title or z)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def extremes(table: pd.DataFrame, metrics: Sequence[str], axes: Sequence[str]) -> pd.DataFrame:
    """For each metric, the ok cases where it is smallest and largest, with their axis
    values."""
    ok = table[table["status"] == "ok"]
    rows = []
    for m in metrics:
        vals = pd.to_numeric(ok[m], errors="coerce")
        if not vals.notna().any():
            continue
        for which, idx in (("min", vals.idxmin()), ("max", vals.idxmax())):
            r = ok.loc[idx]
            where = ", ".join(f"{a} = {r[a]:.4g}" if isinstance(r[a], float) else f"{a} = {r[a]}"
                              for a in axes if a in r and pd.notna(r[a]))
            rows.append({"metric": m, "extreme": which, "value": float(vals[idx]),
                         "case": r["case_id"], "where": where})
    return pd.DataFrame(rows, columns=["metric", "extreme", "value", "case", "where"])


def write_outputs(spec: SweepSpec, table: pd.DataFrame, out_dir: Path) -> list[Path]:
    """The sweep file's maps and extremes table; for the claim map's own results folder, the
    report section too."""
    labels = {n: a.title for n, a in spec.axes.items()}
    written = [plot_map(table, m.x, m.z, out_dir / m.file, y=m.y, study=m.study, mark=m.mark,
                        levels=m.levels, title=m.title, labels=labels) for m in spec.maps]
    if spec.extremes:
        path = out_dir / "extremes.md"
        path.write_text(to_markdown(extremes(table, spec.extremes, spec.axis_order)))
        written.append(path)
    if out_dir.resolve() == CLAIM_MAP_DIR.resolve():
        written.append(refresh_report(RESULTS / "REPORT.md"))
    return written


# ---- the claim map in REPORT.md -------------------------------------------------------------

_RW = "individual.all.rw_{}_tau_sq_int_N2m2s"
_CLAIM_EXTREMES = ("E_abs_ratio", "phase1_below_fraction", "arm2_approach_m")


def _at(r: pd.Series) -> str:
    if r["study"] == "vertical":
        return f"vertical {r['vertical']:+.2f} m"
    return f"forward {r['forward']:+.2f} m, sideways {r['sideways']:+.2f} m"


def _span(values: pd.Series, unit: str = " m") -> str:
    return f"{values.min():+.2f} to {values.max():+.2f}{unit}"


def _range_text(plane: pd.DataFrame, vertical: pd.DataFrame, band: tuple[float, float]) -> str:
    r = plane["E_abs_ratio"]
    lo, hi = plane.loc[r.idxmin()], plane.loc[r.idxmax()]
    inside = plane[(r > band[0]) & (r < band[1])]
    centre = inside[inside["sideways"] == 0]["forward"]
    off = inside[inside["sideways"] != 0]
    ref = plane[(plane["forward"] == 0) & (plane["sideways"] == 0)]["E_abs_ratio"]
    where = (f"on the centre plane for forward offsets {', '.join(f'{v:+.2f}' for v in centre)}"
             f" m" if len(centre) else "nowhere on the centre plane")
    if len(off):
        where += (f", and off it at {len(off)} point(s) (sideways "
                  f"{', '.join(sorted({f'{v:+.2f}' for v in off['sideways']}))} m, ratios "
                  f"{off['E_abs_ratio'].min():.3f}-{off['E_abs_ratio'].max():.3f})")
    v = vertical["E_abs_ratio"]
    return (
        f"- **Measured range.** Over the horizontal grid ({plane['forward'].nunique()} forward "
        f"offsets {_span(plane['forward'])}, {plane['sideways'].nunique()} sideways offsets "
        f"{_span(plane['sideways'])}) the ratio runs from **{r.min():.3f}** ({_at(lo)}) to "
        f"**{r.max():.3f}** ({_at(hi)}); over the vertical offsets "
        f"({_span(vertical['vertical'])}) from **{v.min():.3f}** "
        f"({_at(vertical.loc[v.idxmin()])}) to **{v.max():.3f}** "
        f"({_at(vertical.loc[v.idxmax()])}). The paper scenario gives "
        f"{ref.iloc[0]:.3f}. \"about one third\" (a ratio between {band[0]} and {band[1]}, "
        f"the verdict's band above) holds at {len(inside)} of {len(plane)} grid points: "
        f"{where}.")


def _reason_text(plane: pd.DataFrame, vertical: pd.DataFrame) -> str:
    centre = pd.concat([plane[plane["sideways"] == 0], vertical]).drop_duplicates("key")
    roll_yaw = centre[[_RW.format("x"), _RW.format("z")]].to_numpy().max()
    pitch = centre[_RW.format("y")]
    # Spearman's rho: Pearson's of the average ranks (pandas' method="spearman" imports
    # scipy.stats, a second of start-up for one number)
    both = centre["E_abs_ratio"].notna() & pitch.notna()
    rho = centre["E_abs_ratio"][both].rank().corr(pitch[both].rank())
    few, most = centre.loc[pitch.idxmin()], centre.loc[pitch.idxmax()]
    side = plane[plane["sideways"] != 0]
    yaw = side[_RW.format("z")]
    e_ind = plane["individual.all.E_abs_J"]
    centred = plane[plane["sideways"] == 0].set_index("forward")["individual.all.E_abs_J"]
    growth = (side["individual.all.E_abs_J"] / side["forward"].map(centred)).max()
    cancel = roll_yaw < 1e-12 * pitch.min()
    mirror = (
        f"there the wheels' roll and yaw torque integrals are at most {roll_yaw:.1e} "
        f"N^2 m^2 s, zero to round-off, against {pitch.min():.3g}-{pitch.max():.3g} N^2 m^2 s "
        "in pitch: the mirror motion cancels the two arms' roll and yaw reactions and adds "
        "their pitch reactions (equal by the symmetry: twice one arm's)"
        if cancel else
        f"there the wheels' roll and yaw torque integrals reach {roll_yaw:.3g} N^2 m^2 s "
        f"against {pitch.min():.3g}-{pitch.max():.3g} N^2 m^2 s in pitch: they do NOT cancel")
    return (
        "- **Why.** With the base attitude held, the reaction wheels take what the arms leave "
        "of the reaction on the base. In the individual run both hands move at once, as mirror "
        "images about the centre plane y = 0 whenever the target is on it (sideways 0, and "
        f"every vertical offset): {mirror}. On the centre plane the ratio falls as that "
        f"pitch reaction grows (Spearman rank correlation {rho:.2f} over its "
        f"{len(centre)} cases): the reach with the least pitch ({_at(few)}: "
        f"{few[_RW.format('y')]:.3g} N^2 m^2 s) leaves coordination the least to save (ratio "
        f"{few['E_abs_ratio']:.3f}), the most pitch-heavy one ({_at(most)}: "
        f"{most[_RW.format('y')]:.3g} N^2 m^2 s) the most (ratio {most['E_abs_ratio']:.3f}). "
        "Off the centre plane the mirror is broken: roll and yaw no longer cancel (yaw up to "
        f"{yaw.max():.3g} N^2 m^2 s), the individual run needs up to {growth:.1f} times the "
        f"energy of the centred reach at the same forward offset ({e_ind.max():.3g} J at most)"
        f" and the ratio drops to {side['E_abs_ratio'].min():.3f}-"
        f"{side['E_abs_ratio'].max():.3f}. The one-third is a property of the reference "
        "geometry, whose mirror reach leaves a moderate, purely pitch reaction, not of "
        "coordination as such.")


def claim_map_section(table: pd.DataFrame) -> str:
    """The report section on where the paper's one-third holds, from the claim map's table
    (studies ``plane``: axes forward and sideways, and ``vertical``)."""
    from cosim.report import ONE_THIRD

    ok = table[table["status"] == "ok"]
    plane, vertical = ok[ok["study"] == "plane"], ok[ok["study"] == "vertical"]
    if plane.empty or vertical.empty:
        raise ValueError("the claim map needs ok cases in studies 'plane' and 'vertical'")
    below, arm2 = ok["phase1_below_fraction"], ok["arm2_approach_m"]
    away = ok[arm2 < 0]
    not_ok = table[table["status"] != "ok"]
    lines = [
        SECTION_TITLE,
        "",
        "Generated from `claim_map/cases.csv`, the table of `cosim sweep "
        "scenarios/claim_map.toml`: the target box moves, its grasp points with it, around "
        "the paper scenario (a forward x sideways grid in the horizontal plane, then the "
        "vertical offset alone), and each case runs both reference runs. Maps: "
        "`claim_map/energy_ratio.png` (the ratio coordinated / individual of E_abs over the "
        "target position, the paper scenario starred), `claim_map/below_fraction.png`, "
        "`claim_map/vertical.png`. "
        + (f"{len(table)} cases, all ok." if not_ok.empty else
           f"{len(table)} cases, {len(not_ok)} not ok (left blank in the maps)."),
        "",
        _range_text(plane, vertical, ONE_THIRD),
        _reason_text(plane, vertical),
        f"- **Fig. 4** (phase-I abs(tau) always below the individual one): below at "
        f"{below.min() * 100:.1f} % to {below.max() * 100:.1f} % of the common time; at "
        f"every instant in {int((below >= 1).sum())} case(s).",
        f"- **Fig. 3(a)** (arm 2 moves toward the target): over phase I hand 2 comes "
        f"{arm2.min():+.3f} to {arm2.max():+.3f} m closer to its grasp point; "
        + (f"it moves away in {len(away)} case(s) "
           f"({'; '.join(_at(r) for _, r in away.iterrows())})."
           if len(away) else "it never moves away."),
        "",
        to_markdown(extremes(ok, _CLAIM_EXTREMES, ["forward", "sideways", "vertical"])),
    ]
    return "\n".join(lines)


def committed_section(directory: Path = CLAIM_MAP_DIR) -> str:
    """The section from the committed claim-map table; '' if there is none."""
    path = directory / "cases.csv"
    if not path.exists():
        return ""
    return claim_map_section(pd.read_csv(path))


def splice_section(report: str, section: str) -> str:
    """The report with its claim-map section replaced by (or, if absent, followed by)
    ``section``."""
    start = report.find(SECTION_TITLE)
    if start < 0:
        return report.rstrip("\n") + "\n\n" + section
    end = report.find("\n## ", start + len(SECTION_TITLE))
    rest = report[end + 1:] if end >= 0 else ""
    return report[:start] + section + ("\n" + rest if rest else "")


def refresh_report(path: Path) -> Path:
    """Rewrite the claim-map section of an existing REPORT.md from the committed table."""
    from cosim.jobs import write_text_atomic

    if path.exists():
        write_text_atomic(splice_section(path.read_text(), committed_section()), path)
    return path
