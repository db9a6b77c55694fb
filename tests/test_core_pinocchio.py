"""The rigid-body core (fmu_src/core, through tests/rbd_ctypes.py) against Pinocchio.

On 100 random states (random base pose with a random unit quaternion, joint angles, velocities,
accelerations and generalized forces) of the reference robot, with and without the capture target
(paper_scenario.toml: 20 kg box 0.3 x 0.6 x 0.4 m) rigidly attached to arm 1's last body, and of a
generic model (rotated joint origins, unaligned and prismatic axes, fixed joints carrying mass),
every quantity of rbd.h is compared with Pinocchio to a relative error of 1e-9 (relative to the
norm of Pinocchio's matrix or vector): frame poses, centre of mass, kinetic energy, momentum about
the inertial origin, mass matrix, nonlinear term, inverse dynamics, forward dynamics (ABA), point
Jacobians of the hands and their acceleration bias. The paper's quantities (H*, C*, J*, J_omega and
their biases) are compared with a numpy evaluation of the formulas in rbd.h built from Pinocchio's
M, c and J; at zero momentum Pinocchio confirms P = L = 0 and the hand velocity J* phidot.

Conventions (rbd.h vs Pinocchio's free-flyer):
  u = (v0, w0, phidot) with v0, w0 in world axes; Pinocchio's v = (R^T v0, R^T w0, ...) = T u
  (T = blockdiag(R^T, R^T, P) with P mapping joints by name; continuous joints are (cos, sin) in
  Pinocchio's q). Pinocchio's a is the derivative of its local velocity, so
  a = T udot + d with d = (-R^T (w0 x v0), 0, 0): hence M = T^T M_pin T, c = T^T (c_pin + M_pin d),
  Q = T^T Q_pin, J = J_pin T, and udot = 0 corresponds to a = d for the Jacobian bias.

Run directly (python tests/test_core_pinocchio.py) to print the maximum errors per quantity.
"""

from __future__ import annotations

import ctypes
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import rbd_ctypes as rbd

from cosim.paths import SCENARIOS

SCENARIO = SCENARIOS / "paper_scenario.toml"
TOL = 1e-9
N_STATES = 100
HANDS = ("arm1_hand", "arm2_hand")
EQ24_ORDER = (
    [f"arm1_joint{i}" for i in range(1, 7)]
    + [f"arm2_joint{i}" for i in range(1, 7)]
    + ["rw_x", "rw_y", "rw_z"]
)


def _link(name: str, mass: str | None = None, inertia: str = "", xyz: str | None = None,
          rpy: str = "0 0 0") -> str:
    """A URDF link; inertia "ixx ixy ixz iyy iyz izz"; no inertial origin when xyz is None."""
    if mass is None:
        return f'<link name="{name}"/>'
    origin = "" if xyz is None else f'<origin xyz="{xyz}" rpy="{rpy}"/>'
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    tensor = " ".join(f'{k}="{v}"' for k, v in zip(keys, inertia.split(), strict=True))
    return (f'<link name="{name}"><inertial>{origin}<mass value="{mass}"/>'
            f'<inertia {tensor}/></inertial></link>')


def _joint(name: str, kind: str, parent_child: str, xyz: str, rpy: str,
           axis: str | None = None, limit: str | None = None) -> str:
    """A URDF joint ("parent child"); limit "lower upper" (effort 10, velocity 1)."""
    parent, child = parent_child.split()
    text = (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/>')
    if axis is not None:
        text += f'<axis xyz="{axis}"/>'
    if limit is not None:
        lower, upper = limit.split()
        text += f'<limit lower="{lower}" upper="{upper}" effort="10" velocity="1"/>'
    return text + "</joint>"


# A model that exercises what the reference robot does not: rotated joint origins, unaligned
# revolute / continuous / prismatic axes, an inertial origin with rotation and products of
# inertia, and fixed joints that carry mass (merged) or are massless frames.
GENERIC_URDF = "\n".join([
    '<?xml version="1.0"?>', '<robot name="generic">',
    _link("base", "40", "3 0.1 -0.2 4 0.05 5", "0.05 -0.02 0.01", "0.1 0.2 0.3"),
    _joint("slide", "prismatic", "base carriage", "0.3 0.1 -0.2", "0.5 -0.4 1.2", "1 2 -0.5",
           "-1 1"),
    _link("carriage", "3", "0.1 0 0 0.2 0 0.15", "0.1 0 0"),
    _joint("bolt", "fixed", "carriage bracket", "0.2 0.05 0", "0 0.7 0"),
    _link("bracket", "1.5", "0.02 0.001 0 0.03 0 0.01", "0 0 0.05", "0.3 0 0"),
    _joint("hinge", "revolute", "bracket arm", "0 0.1 0.1", "-0.2 0.1 0.4", "0.3 -0.5 0.8",
           "-3 3"),
    _link("arm", "4", "0.01 0 0 0.3 0 0.3", "0.25 0 0", "0 0 0.2"),
    _joint("tip_fixed", "fixed", "arm tip", "0.5 0 0", "0 0 0"),
    _link("tip"),
    _joint("wrist", "continuous", "arm hand", "0.5 0 0", "0 0 -0.3", "0 -1 0"),
    _link("hand", "1", "0.002 0 0 0.003 0 0.003", "0.05 0.01 0"),
    _joint("ext", "prismatic", "hand finger", "0.1 0 0", "0 0 0", "0 0 1", "-1 1"),
    _link("finger", "0.3", "0.0001 0 0 0.0001 0 0.0001", "0 0 0.02"),
    _joint("side", "revolute", "base wheel", "-0.2 0 0.1", "0 0 0", "0 0 -1", "-3 3"),
    _link("wheel", "2", "0.05 0 0 0.05 0 0.1"),
    "</robot>", ""])


@pytest.fixture(scope="module", autouse=True)
def _library() -> None:
    try:
        rbd.load_library()
    except rbd.LibraryMissingError as exc:
        pytest.fail(str(exc), pytrace=False)


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rel(a: np.ndarray | float, b: np.ndarray | float) -> float:
    """||a - b|| / ||b|| (Frobenius), b being Pinocchio's (or numpy's) value."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    nb = float(np.linalg.norm(b))
    return float(np.linalg.norm(a - b)) / (nb if nb > 0.0 else 1.0)


def target_payload() -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(mass, size, R, p): the scenario's target box held by hand 1, in arm1_link6's frame.

    The hand frame is 0.15 m ahead of arm1_link6's origin and grasps the middle of the face
    nearest the robot, so the box centre is the grasp-to-centre offset further along; a small
    rotation makes the placement generic."""
    sc = tomllib.loads(SCENARIO.read_text())["target"]
    grasp = np.array(sc["grasp_point_arm1"])
    centre = np.array(sc["center"])
    p = np.array([0.15, 0.0, 0.0]) + (centre - grasp)
    R = rbd.rpy_to_R(0.1, -0.2, 0.3)
    return float(sc["mass"]), np.array(sc["size"], dtype=float), R, p


@dataclass
class Pair:
    """The same robot in the core and in Pinocchio, with the coordinate maps between them."""

    ours: rbd.Model
    pmodel: pin.Model
    frames: tuple[str, ...]
    joints: list[tuple[int, int, int]] = field(default_factory=list)  # (idx_q, nq, idx_v)

    def __post_init__(self) -> None:
        self.pmodel.gravity = pin.Motion.Zero()
        self.pdata = self.pmodel.createData()
        self.data = rbd.Data(self.ours)
        assert self.pmodel.nv == self.ours.nv
        for name in self.ours.joint_names():
            jid = self.pmodel.getJointId(name)
            assert jid < self.pmodel.njoints, f"joint {name} not in Pinocchio's model"
            j = self.pmodel.joints[jid]
            self.joints.append((j.idx_q, j.nq, j.idx_v))

    def q(self, r0: np.ndarray, quat: np.ndarray, phi: np.ndarray) -> np.ndarray:
        q = np.zeros(self.pmodel.nq)
        q[:3] = r0
        q[3:7] = [quat[1], quat[2], quat[3], quat[0]]  # Pinocchio: (x, y, z, w)
        for k, (iq, nq, _) in enumerate(self.joints):
            if nq == 1:
                q[iq] = phi[k]
            else:
                q[iq : iq + 2] = [np.cos(phi[k]), np.sin(phi[k])]
        return q

    def T(self, R: np.ndarray) -> np.ndarray:  # noqa: N802
        """v_pin = T u."""
        nv = self.ours.nv
        T = np.zeros((nv, nv))
        T[:3, :3] = R.T
        T[3:6, 3:6] = R.T
        for k, (_, _, iv) in enumerate(self.joints):
            T[iv, 6 + k] = 1.0
        return T


def make_pair(kind: str, tmp_dir: Path) -> Pair:
    if kind == "generic":
        path = tmp_dir / "generic.urdf"
        path.write_text(GENERIC_URDF)
        return Pair(
            rbd.Model(path),
            pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer()),
            ("tip", "finger", "bracket"),
        )
    ours = rbd.Model(rbd.REFERENCE_URDF)
    pmodel = pin.buildModelFromUrdf(str(rbd.REFERENCE_URDF), pin.JointModelFreeFlyer())
    if kind == "payload":
        mass, size, R, p = target_payload()
        body = ours.find_joint("arm1_joint6")
        ours.add_payload(body, rbd.box_inertia(mass, size, R, p))
        Ibox = np.diag(
            mass
            / 12.0
            * np.array(
                [
                    size[1] ** 2 + size[2] ** 2,
                    size[0] ** 2 + size[2] ** 2,
                    size[0] ** 2 + size[1] ** 2,
                ]
            )
        )
        pmodel.appendBodyToJoint(
            pmodel.getJointId("arm1_joint6"), pin.Inertia(mass, np.zeros(3), Ibox), pin.SE3(R, p)
        )
    return Pair(ours, pmodel, HANDS)


def compare_states(pair: Pair, seed: int, n: int = N_STATES) -> dict[str, float]:
    """Max relative error per quantity over n random states."""
    rng = np.random.default_rng(seed)
    m, d = pair.pmodel, pair.pdata
    ours, od = pair.ours, pair.data
    nv, ndof = ours.nv, ours.ndof
    err: dict[str, float] = {}

    def note(key: str, value: float) -> None:
        err[key] = max(err.get(key, 0.0), value)

    fids = {name: m.getFrameId(name) for name in ours.frame_names()}
    for _ in range(n):
        r0 = rng.uniform(-2.0, 2.0, 3)
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        phi = rng.uniform(-np.pi, np.pi, ndof)
        u = rng.uniform(-1.0, 1.0, nv)
        udot = rng.uniform(-1.0, 1.0, nv)
        Q = np.concatenate([rng.uniform(-50.0, 50.0, 6), rng.uniform(-20.0, 20.0, ndof)])

        q = pair.q(r0, quat, phi)
        od.fk(r0, quat, phi)
        od.fk_vel(u)
        R = od.field("R")[0].reshape(3, 3)
        T = pair.T(R)
        v = T @ u
        dvec = np.zeros(nv)
        dvec[:3] = -R.T @ np.cross(u[3:6], u[:3])

        # kinematics: every frame's pose, centre of mass, kinetic energy, momentum
        pin.forwardKinematics(m, d, q, v)
        pin.updateFramePlacements(m, d)
        for k, name in enumerate(ours.frame_names()):
            Rf, pf = od.frame_pose(k)
            note("frame poses", rel(pf, d.oMf[fids[name]].translation))
            note("frame poses", rel(Rf, d.oMf[fids[name]].rotation))
        note("centre of mass", rel(od.com(), pin.centerOfMass(m, d, q)))
        note("kinetic energy", rel(od.kinetic_energy(), pin.computeKineticEnergy(m, d, q, v)))
        hg = pin.computeCentroidalMomentum(m, d, q, v)
        P_ref = hg.linear
        L_ref = hg.angular + np.cross(d.com[0], hg.linear)  # about the inertial origin
        P, L = od.momentum()
        note("momentum P", rel(P, P_ref))
        note("momentum L (inertial origin)", rel(L, L_ref))

        # dynamics
        Mp = pin.crba(m, d, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        M_ref = T.T @ Mp @ T
        M = od.crba()
        note("mass matrix M", rel(M, M_ref))
        c_ref = T.T @ (pin.nonLinearEffects(m, d, q, v) + Mp @ dvec)
        c = od.rnea(u)
        note("nonlinear term c (nonLinearEffects)", rel(c, c_ref))
        note("nonlinear term c (rnea, a = d)", rel(c, T.T @ pin.rnea(m, d, q, v, dvec)))
        note("rnea with udot", rel(od.rnea(u, udot), T.T @ pin.rnea(m, d, q, v, T @ udot + dvec)))
        a_pin = pin.aba(m, d, q, v, T @ Q)
        note("aba (forward dynamics)", rel(od.aba(u, Q), T.T @ (a_pin - dvec)))

        # point Jacobians of the frames and their bias (udot = 0 <=> a_pin = d)
        pin.forwardKinematics(m, d, q, v, dvec)
        pin.updateFramePlacements(m, d)
        jac: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        for name in pair.frames:
            fid = fids[name]
            J_ref = pin.computeFrameJacobian(m, d, q, fid, pin.LOCAL_WORLD_ALIGNED) @ T
            b_ref = pin.getFrameClassicalAcceleration(m, d, fid, pin.LOCAL_WORLD_ALIGNED).vector
            J, b = od.frame_jacobian(ours.find_frame(name))
            note(f"jacobian {name}", rel(J, J_ref))
            note(f"jacobian bias {name}", rel(b, b_ref))
            jac[name] = (J, b, J_ref)
        # a general acceleration: J udot + Jdot u is the classical acceleration at a = T udot + d
        pin.forwardKinematics(m, d, q, v, T @ udot + dvec)
        for name in pair.frames:
            J, b, _ = jac[name]
            acc = pin.getFrameClassicalAcceleration(m, d, fids[name], pin.LOCAL_WORLD_ALIGNED)
            note(f"J udot + bias {name}", rel(J @ udot + b, acc.vector))
        pin.forwardKinematics(m, d, q, v, dvec)

        # the paper's quantities: numpy on Pinocchio's M, c, J against the core's end to end
        X_ref = np.linalg.solve(M_ref[:6, :6], M_ref[:6, 6:])
        y_ref = np.linalg.solve(M_ref[:6, :6], c_ref[:6])
        X, y = od.base_elim(M, c)
        note("base elimination X", rel(X, X_ref))
        note("base elimination y", rel(y, y_ref))
        H, C = od.calc_gh(M, c)
        note("H* (eq. 23)", rel(H, M_ref[6:, 6:] - M_ref[6:, :6] @ X_ref))
        note("C* (eq. 23)", rel(C, c_ref[6:] - M_ref[6:, :6] @ y_ref))
        for name in pair.frames:
            J, b, J_ref = jac[name]
            fid = fids[name]
            b_ref = pin.getFrameClassicalAcceleration(m, d, fid, pin.LOCAL_WORLD_ALIGNED).vector
            note(f"J* {name} (eq. 22)", rel(od.calc_gj(J), J_ref[:, 6:] - J_ref[:, :6] @ X_ref))
            note(f"J* bias {name}", rel(od.calc_gj_bias(J, b), b_ref - J_ref[:, :6] @ y_ref))
        Jw, bw = od.calc_jw()
        note("J_omega (eq. 19)", rel(Jw, -X_ref[3:6]))
        note("J_omega bias", rel(bw, -y_ref[3:6]))

        # zero momentum: u_b = -X phidot gives P = L = 0 (checked by Pinocchio), and the GJM
        # predicts the hand velocity that Pinocchio computes for that motion
        u0 = u.copy()
        u0[:6] = -X @ u[6:]
        v0 = T @ u0
        od.fk_vel(u0)
        P0, L0 = od.momentum()
        scale = float(np.linalg.norm(M_ref) * np.linalg.norm(u0))
        hg0 = pin.computeCentroidalMomentum(m, d, q, v0)
        note(
            "zero momentum: core |P|,|L| / (|M| |u|)", float(np.linalg.norm(np.r_[P0, L0])) / scale
        )
        note(
            "zero momentum: Pinocchio |h_G| / (|M| |u|)", float(np.linalg.norm(hg0.vector)) / scale
        )
        pin.forwardKinematics(m, d, q, v0)
        for name in pair.frames:
            J = jac[name][0]
            v_ref = pin.getFrameVelocity(m, d, fids[name], pin.LOCAL_WORLD_ALIGNED).vector
            note(f"GJM hand velocity {name}", rel(od.calc_gj(J) @ u[6:], v_ref))
        note("J_omega phidot = w0", rel(Jw @ u[6:], u0[3:6]))
    return err


_CACHE: dict[str, dict[str, float]] = {}


def errors(kind: str, tmp_dir: Path) -> dict[str, float]:
    if kind not in _CACHE:
        _CACHE[kind] = compare_states(
            make_pair(kind, tmp_dir), seed={"plain": 1, "payload": 2, "generic": 3}[kind]
        )
    return _CACHE[kind]


KINDS = ("plain", "payload", "generic")


@pytest.mark.parametrize("kind", KINDS)
def test_against_pinocchio(kind: str, tmp_path_factory: pytest.TempPathFactory) -> None:
    err = errors(kind, tmp_path_factory.mktemp(kind))
    expected = {
        "frame poses",
        "centre of mass",
        "kinetic energy",
        "momentum P",
        "momentum L (inertial origin)",
        "mass matrix M",
        "nonlinear term c (nonLinearEffects)",
        "rnea with udot",
        "aba (forward dynamics)",
        "H* (eq. 23)",
        "C* (eq. 23)",
        "J_omega (eq. 19)",
        "J_omega bias",
    }
    assert expected <= set(err), f"missing comparisons: {expected - set(err)}"
    frames = HANDS if kind != "generic" else ("tip", "finger", "bracket")
    for name in frames:
        for q in ("jacobian", "jacobian bias", "J*", "J* bias", "GJM hand velocity"):
            assert any(k.startswith(f"{q} {name}") for k in err), f"{q} {name} not compared"
    bad = {k: v for k, v in err.items() if not v <= TOL}
    assert not bad, f"{kind}: relative errors above {TOL:g}: " + ", ".join(
        f"{k} = {v:.3g}" for k, v in sorted(bad.items())
    )


def test_joint_order_is_eq24() -> None:
    model = rbd.Model(rbd.REFERENCE_URDF)
    assert model.joint_names() == EQ24_ORDER
    assert (model.nbodies, model.ndof, model.nv) == (16, 15, 21)
    assert model.frame_body(model.find_frame("arm1_hand")) == model.find_joint("arm1_joint6")
    assert model.frame_body(model.find_frame("arm2_hand")) == model.find_joint("arm2_joint6")
    pmodel = pin.buildModelFromUrdf(str(rbd.REFERENCE_URDF), pin.JointModelFreeFlyer())
    assert model.total_mass() == pytest.approx(sum(i.mass for i in pmodel.inertias), rel=1e-14)


def test_payload_changes_dynamics(tmp_path: Path) -> None:
    """The payload comparison is not vacuous: with the box, M differs from the plain robot's."""
    plain, loaded = make_pair("plain", tmp_path), make_pair("payload", tmp_path)
    assert loaded.ours.total_mass() == pytest.approx(plain.ours.total_mass() + 20.0, rel=1e-14)
    for pair in (plain, loaded):
        pair.data.fk(np.zeros(3), [1, 0, 0, 0], np.full(15, 0.3))
    assert rel(loaded.data.crba(), plain.data.crba()) > 1e-2


def test_rotation_helpers() -> None:
    rng = np.random.default_rng(4)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        R = rbd.quat_to_R(q)
        R_ref = pin.Quaternion(q[0], q[1], q[2], q[3]).toRotationMatrix()
        assert rel(R, R_ref) < 1e-14
        q2 = rbd.R_to_quat(R)
        assert abs(abs(q2 @ q) - 1.0) < 1e-14 and q2[0] >= 0.0
    for r, p, y in rng.uniform(-3, 3, (50, 3)):
        assert rel(rbd.rpy_to_R(r, p, y), pin.rpy.rpyToMatrix(r, p, y)) < 1e-14


# ---- the URDF reader's errors -------------------------------------------------------------------

LINK = (
    '<link name="{}"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" '
    'iyz="0" izz="1"/></inertial></link>'
)


def joint(name: str, parent: str, child: str, kind: str = "revolute", extra: str = "") -> str:
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<axis xyz="0 0 1"/>{extra}</joint>'
    )


def robot(*parts: str) -> str:
    return '<?xml version="1.0"?>\n<robot name="r">\n' + "\n".join(parts) + "\n</robot>\n"


def chain(n: int) -> str:
    parts = [LINK.format("l0")]
    for i in range(1, n + 1):
        parts += [LINK.format(f"l{i}"), joint(f"j{i}", f"l{i - 1}", f"l{i}")]
    return robot(*parts)


BAD_URDFS: dict[str, tuple[Callable[[], str], list[str]]] = {
    "unclosed element": (
        lambda: '<robot name="r"><link name="a">\n</robot>',
        ["malformed XML", "</robot>", "<link>", "line 2"],
    ),
    "garbage": (lambda: "this is not xml", ["malformed XML"]),
    "unquoted attribute": (lambda: "<robot name=r/>", ["must be quoted", "'name'"]),
    "missing attribute": (
        lambda: robot(
            LINK.format("a"),
            '<link name="b"/>',
            '<joint name="j"><parent link="a"/><child link="b"/></joint>',
        ),
        ["missing attribute 'type'", "joint", "'j'"],
    ),
    "missing link attribute": (
        lambda: robot(
            LINK.format("a"),
            LINK.format("b"),
            '<joint name="j" type="fixed"><parent/><child link="b"/></joint>',
        ),
        ["missing attribute 'link'", "<parent>", "'j'"],
    ),
    "bad number": (
        lambda: robot(
            '<link name="a"><inertial><mass value="five"/><inertia ixx="1" '
            'ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
        ),
        ["'value'", "<mass>", "'a'", "not a valid number"],
    ),
    "unknown joint type": (
        lambda: robot(LINK.format("a"), LINK.format("b"), joint("j", "a", "b", "hinge")),
        ["unknown joint type 'hinge'", "'j'"],
    ),
    "floating joint": (
        lambda: robot(LINK.format("a"), LINK.format("b"), joint("j", "a", "b", "floating")),
        ["'floating' is not supported", "'j'"],
    ),
    "planar joint": (
        lambda: robot(LINK.format("a"), LINK.format("b"), joint("j", "a", "b", "planar")),
        ["'planar' is not supported"],
    ),
    "two parents": (
        lambda: robot(
            LINK.format("a"),
            LINK.format("b"),
            LINK.format("c"),
            joint("j1", "a", "c"),
            joint("j2", "b", "c"),
        ),
        ["link 'c' has two parents", "'j1'", "'j2'"],
    ),
    "cycle": (
        lambda: robot(
            LINK.format("a"),
            LINK.format("b"),
            LINK.format("c"),
            joint("j1", "b", "c"),
            joint("j2", "c", "b"),
        ),
        ["cycle", "'a'"],
    ),
    "missing parent link": (
        lambda: robot(LINK.format("a"), joint("j", "nowhere", "a")),
        ["parent link 'nowhere' not found", "'j'"],
    ),
    "missing child link": (
        lambda: robot(LINK.format("a"), joint("j", "a", "nowhere")),
        ["child link 'nowhere' not found", "'j'"],
    ),
    "too many bodies": (
        lambda: chain(rbd.load_library().rbd_max_bodies()),
        ["too many bodies", "j40", "RBD_MAX_BODIES"],
    ),
    "zero mass on a moving body": (
        lambda: robot(
            LINK.format("a"),
            '<link name="b"><inertial><mass value="0"/><inertia '
            'ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'
            "</inertial></link>",
            joint("j", "a", "b"),
        ),
        ["non-positive mass", "'b'", "'j'"],
    ),
    "zero axis": (
        lambda: robot(
            LINK.format("a"),
            LINK.format("b"),
            '<joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
            '<axis xyz="0 0 0"/></joint>',
        ),
        ["<axis>", "'xyz'", "zero", "'j'"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_URDFS))
def test_urdf_errors(case: str, tmp_path: Path) -> None:
    make, needles = BAD_URDFS[case]
    path = tmp_path / "bad.urdf"
    path.write_text(make())
    code, msg = rbd.load_urdf_status(path)
    assert code != 0, f"{case}: accepted"
    assert str(path) in msg, msg
    for needle in needles:
        assert needle in msg, f"{case}: {needle!r} not in {msg!r}"
    with pytest.raises(rbd.UrdfError):
        rbd.Model(xml=make())


def test_urdf_limits_and_good_files(tmp_path: Path) -> None:
    n = rbd.load_library().rbd_max_bodies() - 1
    assert rbd.Model(xml=chain(n)).nbodies == n + 1
    code, msg = rbd.load_urdf_status(tmp_path / "missing.urdf")
    assert code != 0 and "missing.urdf" in msg and "cannot open" in msg


def test_missing_library_message(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setattr(rbd, "_LIB", None)
    monkeypatch.setenv("DUALARM_BUILD_DIR", str(tmp_path))
    with pytest.raises(rbd.LibraryMissingError, match="scripts/build_fmus.sh"):
        rbd.load_library()


def test_degenerate_model_aba_returns_error() -> None:
    """A jointed massless leaf makes ABA degenerate: rbd_aba reports -1 (no crash, no NaN). The
    URDF reader refuses such a leaf, so it is made by zeroing the inertia of a parsed one."""
    with pytest.raises(rbd.UrdfError, match="non-positive mass"):
        rbd.Model(xml=robot(LINK.format("base"), '<link name="ghost"/>',
                            joint("j", "base", "ghost")))
    model = rbd.Model(xml=robot(LINK.format("base"), LINK.format("ghost"),
                                joint("j", "base", "ghost")))
    model.lib.rbd_model_set_body_inertia(model.buf, 1, ctypes.byref(rbd.RbdInertia()))
    data = rbd.Data(model)
    data.fk(np.zeros(3), [1, 0, 0, 0], [0.2])
    ret, _ = data.aba_status(np.full(7, 0.1), np.ones(7))
    assert ret == -1


if __name__ == "__main__":
    import tempfile

    rbd.load_library()
    with tempfile.TemporaryDirectory() as tmp:
        for kind in KINDS:
            err = compare_states(
                make_pair(kind, Path(tmp)), seed={"plain": 1, "payload": 2, "generic": 3}[kind]
            )
            print(f"\n{kind} ({N_STATES} random states): max relative error")
            for key, value in err.items():
                print(f"  {key:48s} {value:.2e}")
