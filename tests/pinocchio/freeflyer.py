#!/usr/bin/env python3
"""Cross-check of the floating-base model (model/src/floating.rs) against Pinocchio.

Builds the docs/SPEC.md §1 system in Pinocchio with a `JointModelFreeFlyer` root joint carrying the
vehicle inertia, followed by the 5 DH arm joints, and writes reference values to
model/tests/data/pinocchio_freeflyer.json, which the Rust test model/tests/floating_pinocchio.rs
compares against. CI does not have Pinocchio: the data file is committed.

Reuse of crosscheck.py: the parameter table (`DEFAULT_PARAMS`, `merge`, `Q0`) and the whole arm
geometry are taken from it, not copied. `crosscheck.build_model` builds the 11-joint Euler chain;
this script builds that chain and transplants its arm into a free-flyer model: the vehicle's
spatial inertia (on joint `phi`) and, for each arm joint, its placement in the parent joint frame,
its spatial inertia (already moved into the joint frame by Pinocchio) and the end-effector frame
placement are read from the chain model. So the arm is built by crosscheck.py's code, exactly,
and the two reference files describe the same bodies; the command line is crosscheck.cli.

Conventions (Pinocchio's free flyer, those of floating.rs): configuration q = [p_b (world, m),
quaternion x, y, z, w (body to world), q_1..q_5 (rad)] (12); velocity v = [v_b, omega_b (body
axes), q'] (11); generalised force [f_b^b; mu_b^b; tau]. The free-flyer joint origin is the
vehicle's centre of mass.

Part (a), "states": 30 states. Six hand-picked attitudes (level at rest at the case-study
configuration q0 = (0, pi/4, -pi/2, -pi/4, 0) with u = 0; pitch exactly +90 and -90 deg; pitch
90 deg - 1e-7 rad; upside down (roll pi); upside down with yaw pi/2 and the quaternion's scalar
part negative) then 24 seeded random ones (numpy default_rng(2024)): attitude uniform on SO(3)
(a normalised Gaussian 4-vector, both quaternion signs), p_b in [-5, 5]^3 m, q in [-pi, pi]^5,
v in [-2, 2]^11 (body rates and joint rates in rad/s), u in [-10, 10]^11. Per state: crba
(upper triangle in Pinocchio: symmetrised here), nle = C v + g (and, separately, the gravity
term), aba, kinetic and potential energy, the vehicle's rotation (checks the quaternion
convention), the end-effector placement and the centroidal momentum (linear; angular about the
system's centre of mass; world axes).

Part (b), "trajectory": the 1 s free arm swing. Start at rest at p_b = 0, level, q = q0; constant
rotor forces [6.0, 5.5, 6.1, 5.7] N mapped by eq. (12) (l = 0.25 m, c = 0.025 m from the
parameters) to the generalised force [0, 0, f_z, mu_x, mu_y, mu_z, 0, 0, 0, 0, 0], zero joint
torques, gravity on. Integrated by the Runge-Kutta-Munthe-Kaas method with the classical RK4
tableau on the Lie group SE(3) x R^5 (Iserles, Munthe-Kaas, Norsett, Zanna, "Lie-group methods",
Acta Numerica 2000, §5): stage configurations q0 (+) Theta_i by `pin.integrate`, the tangent
increment obeying Theta' = dexp^-1_Theta(v) with dexp^-1 applied exactly as the inverse of
`pin.dIntegrate` (w.r.t. the velocity argument); the velocity v is a plain vector (left
trivialisation) with v' = aba. RKMK with the RK4 tableau and an exact dexp^-1 is of order 4. The
step is H_REF; the run is repeated with 2 H_REF and the Richardson estimate of the error of the
H_REF solution, max over samples and components of |y_H - y_2H| / 15, is recorded as
"error_estimate" (a third run at 4 H_REF checks that the ratio is ~16, i.e. the asymptotic
regime). States are written every 10 ms: q (Pinocchio's 12-vector) and v. Also recorded: the
largest joint rate |q'| at the samples ("max_joint_rate") and over all steps.

Figures when the file was generated: |y(H) - y(2H)| = 5.6e-10, ratio 15.6, error estimate
3.7e-11 (largest on q4' near t = 0.86 s); max joint rate 50.35 rad/s (joint 3) at the samples,
52.6 rad/s over all steps. Runtime ~10 s.

Regenerate (from the repository root; the venv of crosscheck.py's docstring):

    .venv-pin/bin/python tests/pinocchio/freeflyer.py

then run `cargo test --release -p aerial-arm-model --test floating_pinocchio`.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
import crosscheck  # noqa: E402
from crosscheck import DEFAULT_PARAMS, Q0, merge, rot_x, rot_y, rot_z  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
OUTPUT = REPO / "model" / "tests" / "data" / "pinocchio_freeflyer.json"

SEED = 2024
N_RANDOM = 24
ROTOR_FORCES = [6.0, 5.5, 6.1, 5.7]
DURATION = 1.0
SAMPLE = 0.01
H_REF = 1.0 / 64000.0  # 640 steps per 10 ms sample

# Joint ids in crosscheck's chain: 0 universe, 1-3 p_x p_y p_z, 4-6 psi theta phi, 7-11 arm.
CHAIN_VEHICLE = 6
CHAIN_ARM = range(7, 12)


def build_model(p: dict) -> tuple[pin.Model, int, pin.Model, int]:
    """The free-flyer model and its end-effector frame id, and crosscheck's chain and its id."""
    chain, chain_ee = crosscheck.build_model(p)
    model = pin.Model()
    model.gravity = chain.gravity
    parent = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.appendBodyToJoint(parent, chain.inertias[CHAIN_VEHICLE], pin.SE3.Identity())
    for k, j in enumerate(CHAIN_ARM):
        assert chain.names[j] == f"q{k + 1}", chain.names[j]
        assert chain.parents[j] == j - 1
        parent = model.addJoint(parent, pin.JointModelRZ(), chain.jointPlacements[j], f"q{k + 1}")
        # The chain's inertia is already in the joint frame (crosscheck hands Pinocchio the DH
        # placement and Pinocchio moves it); append it as is.
        model.appendBodyToJoint(parent, chain.inertias[j], pin.SE3.Identity())
    frame = chain.frames[chain_ee]
    assert frame.parentJoint == CHAIN_ARM[-1]
    ee = model.addFrame(
        pin.Frame("end_effector", parent, model.getFrameId("q5"), frame.placement,
                  pin.FrameType.OP_FRAME)
    )
    assert model.nq == 12 and model.nv == 11, (model.nq, model.nv)
    return model, ee, chain, chain_ee


def configuration(p_b, quat_xyzw, q_arm) -> np.ndarray:
    quat = np.asarray(quat_xyzw, dtype=float)
    quat = quat / np.linalg.norm(quat)
    return np.concatenate([np.asarray(p_b, float), quat, np.asarray(q_arm, float)])


def quat_of(rotation: np.ndarray) -> np.ndarray:
    """x, y, z, w of a rotation matrix."""
    return pin.Quaternion(rotation).coeffs().copy()


def evaluate(model: pin.Model, ee: int, q, v, u) -> dict:
    data = model.createData()
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    tau = np.asarray(u, dtype=float)

    m = pin.crba(model, data, q).copy()
    m = np.triu(m) + np.triu(m, 1).T  # Pinocchio fills only the upper triangle
    nle = pin.nonLinearEffects(model, data, q, v).copy()
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    acc = pin.aba(model, data, q, v, tau).copy()
    kinetic = float(pin.computeKineticEnergy(model, data, q, v))
    potential = float(pin.computePotentialEnergy(model, data, q))

    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    pose = data.oMf[ee]
    vehicle_rotation = data.oMi[1].rotation.copy()
    hg = pin.computeCentroidalMomentum(model, data, q, v)

    # Internal consistency of what is written (catches a misuse of the Python API).
    assert np.allclose(m @ acc + nle, tau, rtol=0, atol=1e-9 * (1 + np.abs(tau).max()))
    assert np.allclose(pin.rnea(model, data, q, v, np.zeros(11)), nle, rtol=0, atol=1e-12)
    assert abs(kinetic - 0.5 * v @ m @ v) <= 1e-12 * (1 + kinetic)

    return {
        "q": q.tolist(),
        "v": v.tolist(),
        "u": tau.tolist(),
        "mass_matrix": m.tolist(),
        "nle": nle.tolist(),
        "gravity": g.tolist(),
        "forward_dynamics": acc.tolist(),
        "kinetic_energy": kinetic,
        "potential_energy": potential,
        "vehicle_rotation": vehicle_rotation.tolist(),
        "ee_position": pose.translation.tolist(),
        "ee_rotation": pose.rotation.tolist(),
        "momentum_linear": hg.linear.tolist(),
        "momentum_angular": hg.angular.tolist(),
        "com": data.com[0].tolist(),
    }


def states() -> list[tuple[np.ndarray, list[float], list[float]]]:
    zero = [0.0] * 11
    rng = np.random.default_rng(SEED)
    out = [(configuration([0, 0, 0], [0, 0, 0, 1], Q0), zero, zero)]
    # Hand-picked attitudes with random p_b, q, v, u.
    for rotation, negate in [
        (rot_y(math.pi / 2), False),  # pitch +90 deg exactly
        (rot_z(0.3) @ rot_y(-math.pi / 2) @ rot_x(0.2), False),  # pitch -90 deg exactly
        (rot_z(-1.0) @ rot_y(math.pi / 2 - 1e-7) @ rot_x(0.7), False),  # 1e-7 rad from it
        (rot_x(math.pi), False),  # upside down
        (rot_z(math.pi / 2) @ rot_x(math.pi), True),  # upside down, yawed, -quaternion
    ]:
        quat = quat_of(rotation)
        if negate == (quat[3] > 0):
            quat = -quat
        out.append(
            (
                configuration(rng.uniform(-5, 5, 3), quat, rng.uniform(-math.pi, math.pi, 5)),
                rng.uniform(-2, 2, 11).tolist(),
                rng.uniform(-10, 10, 11).tolist(),
            )
        )
    for _ in range(N_RANDOM):
        quat = rng.normal(size=4)
        out.append(
            (
                configuration(rng.uniform(-5, 5, 3), quat, rng.uniform(-math.pi, math.pi, 5)),
                rng.uniform(-2, 2, 11).tolist(),
                rng.uniform(-10, 10, 11).tolist(),
            )
        )
    return out


def check_against_chain(model, ee, chain, chain_ee, q, v) -> None:
    """Where the ZYX angles are regular, the free-flyer state and the chain state it maps to
    must have the same energies and end-effector pose (checks the transplant)."""
    rotation = pin.Quaternion(q[3:7]).toRotationMatrix()
    theta = -math.asin(max(-1.0, min(1.0, rotation[2, 0])))
    if abs(math.cos(theta)) < 1e-3:
        return
    psi = math.atan2(rotation[1, 0], rotation[0, 0])
    phi = math.atan2(rotation[2, 1], rotation[2, 2])
    assert np.allclose(rot_z(psi) @ rot_y(theta) @ rot_x(phi), rotation, atol=1e-12)
    # omega_world = T(phi_b) phi_b', T's columns the Euler axes (eq. (8)).
    t = np.column_stack(
        [[0, 0, 1], [-math.sin(psi), math.cos(psi), 0],
         [math.cos(psi) * math.cos(theta), math.sin(psi) * math.cos(theta), -math.sin(theta)]]
    )
    xi = np.concatenate([q[:3], [psi, theta, phi], q[7:]])
    xi_dot = np.concatenate([rotation @ v[:3], np.linalg.solve(t, rotation @ v[3:6]), v[6:]])
    d1, d2 = model.createData(), chain.createData()
    k1 = pin.computeKineticEnergy(model, d1, q, v)
    k2 = pin.computeKineticEnergy(chain, d2, xi, xi_dot)
    assert abs(k1 - k2) <= 1e-9 * (1 + k1), (k1, k2)
    u1 = pin.computePotentialEnergy(model, d1, q)
    u2 = pin.computePotentialEnergy(chain, d2, xi)
    assert abs(u1 - u2) <= 1e-12 * (1 + abs(u1)), (u1, u2)
    for m, d, x, f in [(model, d1, q, ee), (chain, d2, xi, chain_ee)]:
        pin.forwardKinematics(m, d, x)
        pin.updateFramePlacements(m, d)
    assert np.allclose(d1.oMf[ee].homogeneous, d2.oMf[chain_ee].homogeneous, atol=1e-13)


def swing_input(p: dict) -> np.ndarray:
    """eq. (12) for ROTOR_FORCES, as the free-flyer generalised force."""
    f1, f2, f3, f4 = ROTOR_FORCES
    l, c = p["rotor_arm"], p["drag_thrust_ratio"]
    u = np.zeros(11)
    u[2] = f1 + f2 + f3 + f4
    u[3] = l * (f2 - f4)
    u[4] = l * (f3 - f1)
    u[5] = c * (f1 - f2 + f3 - f4)
    return u


def rkmk4(model: pin.Model, u: np.ndarray, h: float, n_steps: int, every: int):
    """RKMK with the classical RK4 tableau; returns the samples (t, q, v) every `every` steps
    and the largest joint rate |q'| over all steps (rad/s)."""
    data = model.createData()
    q = configuration([0, 0, 0], [0, 0, 0, 1], Q0)
    v = np.zeros(11)

    def stage(theta: np.ndarray, dv: np.ndarray):
        qs = pin.integrate(model, q, theta)
        vs = v + dv
        # q(t) = q0 (+) Theta(t): v = J(Theta) Theta', J = d(q0 (+) Theta)/dTheta.
        jac = pin.dIntegrate(model, q, theta, pin.ArgumentPosition.ARG1)
        return np.linalg.solve(jac, vs), pin.aba(model, data, qs, vs, u).copy()

    samples = [(0.0, q.copy(), v.copy())]
    max_rate = 0.0
    for n in range(1, n_steps + 1):
        k1 = stage(np.zeros(11), np.zeros(11))
        k2 = stage(0.5 * h * k1[0], 0.5 * h * k1[1])
        k3 = stage(0.5 * h * k2[0], 0.5 * h * k2[1])
        k4 = stage(h * k3[0], h * k3[1])
        theta = h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        dv = h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        q = pin.integrate(model, q, theta)
        q[3:7] /= np.linalg.norm(q[3:7])  # rounding only: exp keeps the quaternion unit
        v = v + dv
        max_rate = max(max_rate, float(np.abs(v[6:]).max()))
        if n % every == 0:
            samples.append((n * h, q.copy(), v.copy()))
    return samples, max_rate


def flat(samples) -> np.ndarray:
    return np.array([np.concatenate([q, v]) for _, q, v in samples])


def trajectory(model: pin.Model, p: dict) -> dict:
    u = swing_input(p)
    runs = {}
    for factor in (1, 2, 4):
        h = H_REF * factor
        n_steps = round(DURATION / h)
        every = round(SAMPLE / h)
        assert abs(n_steps * h - DURATION) < 1e-12 and abs(every * h - SAMPLE) < 1e-12
        runs[factor] = rkmk4(model, u, h, n_steps, every)
    y1, y2, y4 = (flat(runs[f][0]) for f in (1, 2, 4))
    d12 = np.abs(y1 - y2).max()
    d24 = np.abs(y2 - y4).max()
    estimate = d12 / 15.0
    ratio = d24 / d12
    v = y1[:, 12:]
    max_joint_rate = float(np.abs(v[:, 6:]).max())
    worst = np.unravel_index(np.abs(y1 - y2).argmax(), y1.shape)
    print(f"per-joint max |q'| (rad/s): {np.abs(v[:, 6:]).max(axis=0).round(2).tolist()}; "
          f"largest difference at t = {worst[0] * SAMPLE:.2f} s, component {worst[1]}")
    print(f"trajectory: |y(H) - y(2H)| = {d12:.2e}, |y(2H) - y(4H)| = {d24:.2e}, "
          f"ratio {ratio:.1f} (16 for order 4); error estimate of y(H) {estimate:.1e}")
    print(f"max joint rate at the samples {max_joint_rate:.2f} rad/s "
          f"(joint {int(np.abs(v[:, 6:]).max(axis=0).argmax()) + 1}), over all steps "
          f"{runs[1][1]:.2f} rad/s")
    assert estimate < 1e-10, estimate
    assert 10.0 < ratio < 22.0, ratio
    return {
        "method": "RKMK4 (classical RK4 tableau on SE(3) x R^5, exact dexp^-1 by pin.dIntegrate)",
        "step": H_REF,
        "duration": DURATION,
        "sample_interval": SAMPLE,
        "rotor_forces": ROTOR_FORCES,
        "u": u.tolist(),
        "difference_step_vs_double_step": float(d12),
        "difference_double_vs_quadruple_step": float(d24),
        "convergence_ratio": float(ratio),
        "error_estimate": float(estimate),
        "max_joint_rate": max_joint_rate,
        "max_joint_rate_all_steps": runs[1][1],
        "samples": [
            {"t": t, "q": q.tolist(), "v": vv.tolist()} for t, q, vv in runs[1][0]
        ],
    }


def main() -> None:
    args, params = crosscheck.cli(__doc__.split("\n\n")[0], OUTPUT)

    model, ee, chain, chain_ee = build_model(params)
    cases = states()
    for q, v, _ in cases:
        check_against_chain(model, ee, chain, chain_ee, q, np.asarray(v))
    result = {
        "generator": "tests/pinocchio/freeflyer.py (Pinocchio free flyer: CRBA, NLE, ABA, "
                     "energies, frame kinematics; RKMK4 reference trajectory)",
        "pinocchio_version": pin.__version__,
        "seed": SEED,
        "params": params,
        "states": [evaluate(model, ee, *s) for s in cases],
        "trajectory": trajectory(model, params),
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    # json writes floats with repr(): the shortest string that round-trips the double exactly.
    # One line per state or sample keeps the file compact and its diffs readable.
    head = {k: v for k, v in result.items() if k not in ("states", "trajectory")}
    traj = result["trajectory"]
    traj_head = {k: v for k, v in traj.items() if k != "samples"}
    text = json.dumps(head, indent=1)[:-2] + ',\n "states": [\n'
    text += ",\n".join("  " + json.dumps(s) for s in result["states"]) + "\n ],\n"
    text += ' "trajectory": ' + json.dumps(traj_head, indent=1).replace("\n", "\n ")[:-2]
    text += ',\n  "samples": [\n'
    text += ",\n".join("   " + json.dumps(s) for s in traj["samples"]) + "\n  ]\n }\n}\n"
    assert json.loads(text) == result
    args.output.write_text(text)
    print(f"wrote {len(result['states'])} states and {len(traj['samples'])} samples "
          f"to {args.output}")


if __name__ == "__main__":
    main()
