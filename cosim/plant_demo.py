"""Open-loop run of the plant FMU under constant joint torques (a smoke test of the plant)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from cosim.fmu import FmuInstance, load_fmu
from cosim.results import write_csv_atomic


def run_constant_torque(
    fmu_file: str | Path,
    *,
    duration: float = 3.0,
    step: float = 1e-3,
    torque: float = 0.05,
    record_every: int = 10,
    progress: bool = True,
) -> pd.DataFrame:
    """Drive the plant from rest with tau_i = torque * (-1)^i (N m) and return the outputs."""
    if duration <= 0 or step <= 0:
        raise ValueError("duration and step must be positive")
    fmu = load_fmu(fmu_file)
    inst = FmuInstance(fmu, "plant")
    try:
        inst.initialize()
        tau_names = [n for n in fmu.names("input") if n.startswith("tau[")]
        tau = inst.real_vector(tau_names)
        inst.set(tau, torque * (-1.0) ** np.arange(len(tau_names)))
        outs = inst.real_vector(fmu.names("output"))
        nsteps = int(round(duration / step))
        rows = [np.concatenate(([0.0], inst.get(outs), tau.array))]
        for k in tqdm(range(nsteps), disable=not progress, desc="plant", unit="step",
                      mininterval=0.5):
            inst.step(step)
            if (k + 1) % record_every == 0 or k + 1 == nsteps:
                rows.append(np.concatenate(([inst.time], inst.get(outs), tau.array)))
        columns = ["time", *outs.names, *tau.names]
        return pd.DataFrame(np.array(rows), columns=columns)
    finally:
        inst.close()
        fmu.cleanup()


def main_demo(fmu_file: Path, out: Path, duration: float, torque: float) -> Path:
    df = run_constant_torque(fmu_file, duration=duration, torque=torque)
    write_csv_atomic(df, out)
    return out
