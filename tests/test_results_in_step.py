"""The committed results (results/summary.csv, which README and REPORT.md quote) are in step
with the code: a fresh run of both reference runs gives the same figures."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cosim import master, scenario
from cosim.paths import RESULTS, SCENARIOS
from cosim.summary import summarize

COLUMNS = ["t_end_s", "peak_tau_norm_Nm", "rms_tau_norm_Nm", "E_abs_J", "tau_sq_int_N2m2s",
           "base_displacement_m", "final_hand2_to_grasp2_m"]


@pytest.fixture(scope="module")
def fresh() -> pd.DataFrame:
    scn = scenario.load(SCENARIOS / "paper_scenario.toml")
    return pd.concat([summarize(master.run(scn, r, progress=False))
                      for r in ("individual", "coordinated")], ignore_index=True)


def test_committed_summary_matches_a_fresh_run(fresh: pd.DataFrame) -> None:
    committed = pd.read_csv(RESULTS / "summary.csv")
    assert list(committed["phase"]) == list(fresh["phase"])
    np.testing.assert_allclose(committed[COLUMNS].to_numpy(), fresh[COLUMNS].to_numpy(),
                               rtol=1e-5, atol=1e-9)


def test_paper_claims_hold(fresh: pd.DataFrame) -> None:
    s = fresh.set_index(["run", "phase"])
    ind, coo = s.loc[("individual", "all")], s.loc[("coordinated", "all")]
    # energy: about one third (the paper), here 0.317
    assert 0.25 < coo["E_abs_J"] / ind["E_abs_J"] < 0.40
    # hands on their paths, base attitude held, momentum conserved
    assert ind["max_hand1_pos_err_m"] < 1e-5 and ind["max_hand2_pos_err_m"] < 1e-5
    assert max(ind["max_base_att_err_deg"], coo["max_base_att_err_deg"]) < 1e-4
    assert max(ind["max_P_norm_kgm_s"], coo["max_P_norm_kgm_s"]) < 1e-8
    assert s.loc[("coordinated", "phase2"), "final_hand2_to_grasp2_m"] < 1e-5
    assert s.loc[("coordinated", "phase1"), "peak_tau_norm_Nm"] < ind["peak_tau_norm_Nm"]
