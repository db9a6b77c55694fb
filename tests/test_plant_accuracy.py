"""How accurately the plant integrates, and that each solver.method does what it says.

- The paper's two full runs (closed loop, through the master) at the plant's default settings:
  the joint angles stay within 1e-9 rad of a tight reference (tests/plant_reference.py) at every
  step, with one internal step per period.
- Open loop, against an integrator that shares nothing with the plant but the core's dynamics:
  classical RK4 with 32 sub-steps per period of rbd_fk + rbd_aba through tests/rbd_ctypes.py.
- Every method takes the step counts it should, they agree with each other, an FMU state carries
  its method into an instance with another one, and an unknown method is refused by name.

benchmarks/bench_plant.py --accuracy prints the error and cost of every method.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import rbd_ctypes as rbd
from fmpy.fmi1 import FMICallException
from plant_reference import joint_angle_error, per_step, reference_settings, run_with
from test_plant_physics import N_JOINTS, smooth_torques

from cosim import scenario as sc
from cosim.fmu import FmuInstance, load_fmu
from cosim.paths import SCENARIOS

#: the requirement on the joint angles (rad)
TOL_Q = 1e-9
#: solver.method -> RHS evaluations per internal step (first stage included: every step starts
#: from a new state, the projected one, and new torques)
ERK_RHS = {"BS3": 4, "DP5": 7, "V65": 8}


@pytest.mark.parametrize("run", ["individual", "coordinated"])
def test_default_settings_are_within_1e_9_rad_of_the_reference(run: str) -> None:
    scn = sc.load(SCENARIOS / "paper_scenario.toml")
    table = run_with(scn, run, {})
    reference = run_with(scn, run, reference_settings(scn.period))
    at_end, largest = joint_angle_error(table, reference)
    assert largest < TOL_Q, f"{run}: |q - q_ref| up to {largest:.3g} rad"
    assert at_end <= largest
    # one error-controlled step per period: the tolerances allow it
    assert per_step(table, "solver.nSteps") == 1.0
    assert per_step(reference, "solver.nSteps") == 4.0


def _robot_rhs(model: rbd.Model, data: rbd.Data, tau: np.ndarray
               ) -> Callable[[np.ndarray], np.ndarray]:
    """x = (r0, quat, phi, u) -> xdot, with the plant's equations (base quaternion in world
    angular velocity, udot by the articulated-body algorithm)."""
    n = model.ndof
    Q = np.r_[np.zeros(6), tau]

    def f(x: np.ndarray) -> np.ndarray:
        q, u = x[3:7], x[7 + n:]
        w = u[3:6]
        qdot = 0.5 * np.array([-w @ q[1:], w[0] * q[0] + w[1] * q[3] - w[2] * q[2],
                               -w[0] * q[3] + w[1] * q[0] + w[2] * q[1],
                               w[0] * q[2] - w[1] * q[1] + w[2] * q[0]])
        data.fk(x[:3], q, x[7:7 + n])
        return np.r_[u[:3], qdot, u[6:], data.aba(u, Q)]

    return f


def _rk4(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, h: float, m: int) -> np.ndarray:
    dt = h / m
    for _ in range(m):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def test_default_method_matches_rk4_of_the_core_open_loop(plant_fmu: Path) -> None:
    """200 steps of 5 ms under torques of up to 0.1 N m, in which the light wrist joints turn by
    radians (the integrator takes several error-controlled steps per period)."""
    h, steps, substeps = 5e-3, 200, 32
    f_tau = smooth_torques(5, peak=0.1)
    fmu = load_fmu(plant_fmu)
    inst = FmuInstance(fmu, "plant")
    try:
        inst.initialize()
        tau = inst.real_vector([f"tau[{i + 1}]" for i in range(N_JOINTS)])
        start = inst.real_vector([f"base.r[{i}]" for i in (1, 2, 3)]
                                 + [f"base.quat[{i}]" for i in (1, 2, 3, 4)]
                                 + [f"q[{i + 1}]" for i in range(N_JOINTS)])
        x = np.r_[inst.get(start), np.zeros(6 + N_JOINTS)]
        q_start = x[7:7 + N_JOINTS].copy()
        q_fmu = inst.real_vector([f"q[{i + 1}]" for i in range(N_JOINTS)])
        model = rbd.Model(rbd.REFERENCE_URDF)
        data = rbd.Data(model)
        for k in range(steps):
            t = k * h
            inst.set(tau, f_tau(t))
            inst.step(h)
            x = _rk4(_robot_rhs(model, data, f_tau(t)), x, h, substeps)
            x[3:7] /= np.linalg.norm(x[3:7])  # as the plant renormalises after each step
        moved = np.abs(x[7:7 + N_JOINTS] - q_start).max()
        err = np.abs(inst.get(q_fmu) - x[7:7 + N_JOINTS]).max()
    finally:
        inst.close()
        fmu.cleanup()
    assert moved > 1.0
    assert err < TOL_Q, f"|q_fmu - q_rk4| = {err:.3g} rad"


def _open_loop(inst: FmuInstance, t0: float, steps: int, peak: float = 1.0) -> np.ndarray:
    """q after `steps` periods of 1 ms under smooth torques from t0 (the instance is at t0)."""
    tau = inst.real_vector([f"tau[{i + 1}]" for i in range(N_JOINTS)])
    q = inst.real_vector([f"q[{i + 1}]" for i in range(N_JOINTS)])
    f_tau = smooth_torques(6, peak=peak)
    for k in range(steps):
        inst.set(tau, f_tau(t0 + k * 1e-3))
        inst.step(1e-3)
    return inst.get(q).copy()


def test_every_method_takes_its_steps_and_they_agree(plant_fmu: Path) -> None:
    """Under torques of up to 0.02 N m every ERK method takes one step per period. (With larger
    random torques BS3's error estimate asks for sub-steps, which it takes: it spins the light
    reaction-wheel rotors up to tens of rad/s within a second, unlike the paper's runs.)"""
    fmu = load_fmu(plant_fmu)
    q: dict[str, np.ndarray] = {}
    try:
        for method in [*ERK_RHS, "CVODE"]:
            inst = FmuInstance(fmu, method)
            try:
                inst.initialize(parameters={"solver.method": method})
                assert inst.get_value("solver.method") == method
                q0 = inst.get(inst.real_vector([f"q[{i + 1}]" for i in range(N_JOINTS)])).copy()
                q[method] = _open_loop(inst, 0.0, 300, peak=0.02) - q0
                steps, rhs = inst.get_value("solver.nSteps"), inst.get_value("solver.nRHS")
            finally:
                inst.close()
            if method in ERK_RHS:
                assert (steps, rhs) == (300, 300 * ERK_RHS[method]), method
            else:  # CVODE restarts its variable order at 1 in every step: several steps
                assert steps > 3 * 300 and rhs > steps, method
    finally:
        fmu.cleanup()
    assert np.abs(q["V65"]).max() > 1e-3
    for method, dq in q.items():  # CVODE's error comes from its restart at every step
        assert np.abs(dq - q["V65"]).max() < (1e-7 if method == "CVODE" else 1e-10), method


def test_a_state_carries_its_method_into_another_instance(plant_fmu: Path) -> None:
    """A serialised FMU state made with DP5 continues bit for bit in an instance set up with
    BS3 (solver.method is part of the state), and BS3 would give other numbers."""
    fmu = load_fmu(plant_fmu)
    a, b, c = FmuInstance(fmu, "a"), FmuInstance(fmu, "b"), FmuInstance(fmu, "c")
    try:
        a.initialize(parameters={"solver.method": "DP5"})
        _open_loop(a, 0.0, 100)
        state = a.slave.getFMUstate()
        blob = a.slave.serializeFMUstate(state)
        t_saved = a.time
        q_a = _open_loop(a, t_saved, 100)
        for other in (b, c):
            other.initialize(parameters={"solver.method": "BS3"})
        restored = b.slave.deSerializeFMUstate(blob)
        b.slave.setFMUstate(restored)
        b.time = t_saved
        assert b.get_value("solver.method") == "DP5"
        q_b = _open_loop(b, b.time, 100)
        _open_loop(c, 0.0, 100)
        q_c = _open_loop(c, c.time, 100)
        assert np.array_equal(q_a, q_b)
        assert not np.array_equal(q_a, q_c)
        a.slave.freeFMUstate(state)
        b.slave.freeFMUstate(restored)
    finally:
        for inst in (a, b, c):
            inst.close()
        fmu.cleanup()


def test_an_unknown_method_is_refused_with_the_list(plant_fmu: Path,
                                                    caplog: pytest.LogCaptureFixture) -> None:
    """The FMU's error message reaches Python's logging (cosim.fmu, the instance named)."""
    fmu = load_fmu(plant_fmu)
    inst = FmuInstance(fmu, "plant")
    try:
        with pytest.raises(FMICallException, match="fmi2ExitInitializationMode"):
            inst.initialize(parameters={"solver.method": "RK4"})
    finally:
        inst.close(terminate=False)
        fmu.cleanup()
    errors = [r for r in caplog.records if r.name == "cosim.fmu" and r.levelname == "ERROR"]
    assert len(errors) == 1
    out = errors[0].getMessage()
    assert out.startswith("plant: solver.method 'RK4' is none of: BS3 (")
    assert all(f"{m} (" in out for m in [*ERK_RHS, "CVODE"])
