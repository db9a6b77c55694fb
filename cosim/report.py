"""results/REPORT.md: each claim of the paper set beside our number."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from cosim.master import RunResult
from cosim.summary import to_markdown, torque_norm, vec
from cosim.sweep_report import committed_section, splice_section


def _phase_rows(res: RunResult, name: str) -> pd.DataFrame:
    for p in res.phases:
        if p.name == name:
            return res.table.iloc[p.row_start:p.row_end + 1]
    raise KeyError(name)


def _row(summary: pd.DataFrame, run: str, phase: str) -> pd.Series:
    sel = summary[(summary["run"] == run) & (summary["phase"] == phase)]
    return sel.iloc[0]


#: E_abs ratios (coordinated / individual) that count as the paper's "about one third".
ONE_THIRD = (0.2, 0.45)


def torque_below(individual: pd.DataFrame, phase1: pd.DataFrame) -> tuple[
        float, list[tuple[float, float]]]:
    """Fig. 4: the fraction of phase I's time steps, over the time both runs have, at which its
    abs(tau) is below the individual run's, and the spans where it is not. The tables hold the
    rows whose torque acts (a run's or phase's final row left out)."""
    return torque_below_norms(individual["time"].to_numpy(), torque_norm(individual),
                              phase1["time"].to_numpy(), torque_norm(phase1))


def torque_below_norms(t_ind: np.ndarray, tn_ind: np.ndarray, t1: np.ndarray, tn1: np.ndarray
                       ) -> tuple[float, list[tuple[float, float]]]:
    """:func:`torque_below` of the runs' times and abs(tau) (:func:`cosim.summary.torque_norm`)."""
    common = t1 <= t_ind[-1] + 1e-12
    tn_ind_on1 = np.interp(t1[common], t_ind, tn_ind)
    below = float(np.mean(tn1[common] < tn_ind_on1)) if common.any() else float("nan")
    above = (tn1[common] >= tn_ind_on1).astype(int)
    edges = np.diff(np.concatenate([[0], above, [0]]))
    tc = t1[common]
    spans = [(tc[a], tc[b - 1]) for a, b in zip(np.where(edges == 1)[0],
                                               np.where(edges == -1)[0], strict=True)
             if tc[b - 1] > tc[a]]
    return below, spans


@dataclass(frozen=True)
class Arm2Motion:
    """Fig. 3(a): what arm 2 does on its own in phase I (m)."""

    moved: float            # hand 2's displacement
    start_to_grasp: float   # its distance to its grasp point at the start and at the end
    end_to_grasp: float
    mirror_error: float     # at the end: distance from the mirror image of hand 1 (y -> -y)

    @property
    def approach(self) -> float:
        """How much closer hand 2 came to its grasp point (negative: it moved away)."""
        return self.start_to_grasp - self.end_to_grasp


def arm2_motion(phase1: pd.DataFrame) -> Arm2Motion:
    """Arm 2's motion over phase I's rows (the phase's final row left out)."""
    h2 = vec(phase1, "hand2.r")
    g2 = vec(phase1, "grasp2.r")
    # symmetry about the centre plane y = 0: mirror of hand 1 vs hand 2
    mirror = vec(phase1, "hand1.r") * np.array([1.0, -1.0, 1.0])
    return Arm2Motion(moved=float(np.linalg.norm(h2[-1] - h2[0])),
                      start_to_grasp=float(np.linalg.norm(h2[0] - g2[0])),
                      end_to_grasp=float(np.linalg.norm(h2[-1] - g2[-1])),
                      mirror_error=float(np.linalg.norm(mirror[-1] - h2[-1])))


def paper_report(results: dict[str, RunResult], summary: pd.DataFrame) -> str:
    ind, coo = results["individual"], results["coordinated"]
    si, sa = _row(summary, "individual", "all"), _row(summary, "coordinated", "all")
    s1, s2 = _row(summary, "coordinated", "phase1"), _row(summary, "coordinated", "phase2")

    # Fig. 4 claim: |tau| of phase I below the individual one, over the time both run.
    ph1 = _phase_rows(coo, "phase1").iloc[:-1]
    below, spans = torque_below(ind.table.iloc[:-1], ph1)
    where_above = ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in spans) or "nowhere"
    # arm 2 in phase I: its own motion
    arm2 = arm2_motion(ph1)
    h2_disp, d2_start, d2_end = arm2.moved, arm2.start_to_grasp, arm2.end_to_grasp
    sym_err_end = arm2.mirror_error
    ratio_abs = sa["E_abs_J"] / si["E_abs_J"]

    def verdict(ok: bool, yes: str = "reproduced", no: str = "NOT reproduced") -> str:
        return yes if ok else no

    worst_hand = max(si["max_hand1_pos_err_m"], si["max_hand2_pos_err_m"])
    if below > 0.999:
        v_fig4 = "reproduced"
    elif below > 0.5:
        v_fig4 = "partly: not at every instant"
    else:
        v_fig4 = "NOT reproduced"
    if ONE_THIRD[0] < ratio_abs < ONE_THIRD[1]:
        v_energy = "reproduced (about one third)"
    elif ratio_abs < 1:
        v_energy = "lower, as the paper says, but not one third"
    else:
        v_energy = "NOT reproduced: the coordinated control needs more energy"
    claims = [
        ("Fig. 2: with eq. (25) both hands trace exactly on the prescribed paths",
         f"max hand position error {si['max_hand1_pos_err_m']:.2e} m (hand 1), "
         f"{si['max_hand2_pos_err_m']:.2e} m (hand 2); final distance to the grasp points "
         f"{si['final_hand1_to_grasp1_m']:.2e} m, {si['final_hand2_to_grasp2_m']:.2e} m",
         verdict(worst_hand < 1e-3)),
        ("Fig. 2: the satellite attitude is maintained while the base translates a little",
         f"max base attitude error {si['max_base_att_err_deg']:.2e} deg; base displacement "
         f"{si['base_displacement_m'] * 100:.2f} cm",
         verdict(si["max_base_att_err_deg"] < 1e-2)),
        ("Fig. 3(a): in phase I hand 1 reaches the target with the base attitude held",
         f"final hand 1 distance {s1['final_hand1_to_grasp1_m']:.2e} m; max base attitude "
         f"error {s1['max_base_att_err_deg']:.2e} deg",
         verdict(s1["final_hand1_to_grasp1_m"] < 1e-3)),
        ("Fig. 3(a): arm 2 moves on its own toward the target, in a kind of symmetry with arm 1",
         f"hand 2 moved {h2_disp * 100:.1f} cm; its distance to its grasp point went from "
         f"{d2_start * 100:.1f} to {d2_end * 100:.1f} cm; at the end of phase I hand 2 is "
         f"{sym_err_end * 100:.1f} cm from the mirror image of hand 1",
         verdict(d2_end < d2_start, no="NOT reproduced: arm 2 does not approach the target")),
        ("Fig. 3(b): in phase II hand 2 reaches the target held by arm 1",
         f"final hand 2 distance {s2['final_hand2_to_grasp2_m']:.2e} m; max tracking error "
         f"of e = p_t - p_hand2 {s2['max_e_err_m']:.2e} m",
         verdict(s2["final_hand2_to_grasp2_m"] < 1e-3)),
        ("Fig. 4: the torque norm of phase I is always smaller than the individual one",
         f"phase-I abs(tau) is below the individual one at {below * 100:.1f} % of the common "
         f"time steps (not below at {where_above}, where the individual torque passes through "
         f"its minima); peak {s1['peak_tau_norm_Nm']:.3g} vs {si['peak_tau_norm_Nm']:.3g} N m; "
         f"RMS {s1['rms_tau_norm_Nm']:.3g} vs {si['rms_tau_norm_Nm']:.3g} N m",
         v_fig4),
        ("Section 4: the energy of the coordinated control (phases I + II) is about one "
         "third of the individual one",
         f"E_abs (integral of sum abs(tau_i qd_i)): {sa['E_abs_J']:.4g} J vs "
         f"{si['E_abs_J']:.4g} J, ratio {ratio_abs:.3f}. The signed work (integral of "
         f"tau . qd) is only the change of kinetic energy, near zero for rest-to-rest motions "
         f"({sa['work_J']:.2g} J and {si['work_J']:.2g} J), so the paper's energy "
         f"consumption must be the absolute one",
         v_energy),
        ("Momentum is conserved (free flying)",
         f"max abs(P) {sa['max_P_norm_kgm_s']:.1e} kg m/s, max abs(L) "
         f"{sa['max_L_norm_kgm2_s']:.1e} kg m^2/s (coordinated); the capture dissipated "
         f"{sa['KE_lost_J']:.3g} J",
         verdict(sa["max_P_norm_kgm_s"] < 1e-8, "holds", "violated")),
    ]
    lines = [
        "# Reproduction report",
        "",
        "Regenerated by `cosim run` (the README's main command) from",
        "`scenarios/paper_scenario.toml` on the reference robot",
        "`scenarios/dual_arm_space_robot.urdf`. Our robot is not the paper's (the paper gives no",
        "numbers for its model), so the figures agree in kind, not in value; where they differ",
        "we say so. Every number below is from this run.",
        "",
        "| claim of the paper | our number | verdict |",
        "|---|---|---|",
        *[f"| {c} | {n} | {v} |" for c, n, v in claims],
        "",
        "## Summary table",
        "",
        to_markdown(summary, ["run", "phase", "t_end_s", "peak_tau_norm_Nm", "rms_tau_norm_Nm",
                              "E_abs_J", "work_J", "tau_sq_int_N2m2s", "max_hand1_pos_err_m",
                              "max_hand2_pos_err_m", "max_e_err_m", "max_base_att_err_deg",
                              "base_displacement_m", "max_P_norm_kgm_s", "max_effort_ratio",
                              "max_velocity_ratio", "wall_time_s"]),
        "Figures: `fig2_individual.png`, `fig3a_phase1.png`, `fig3b_phase2.png`, "
        "`fig4_torque.png`, `energy.png`.",
        "",
    ]
    # the claim map's section, from its committed table (cosim sweep scenarios/claim_map.toml)
    section = committed_section()
    text = "\n".join(lines)
    return splice_section(text, section) if section else text
