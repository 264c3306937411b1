#!/usr/bin/env python3
"""Independent cross-check of the aerial-arm rigid-body model against Pinocchio.

Builds the docs/SPEC.md §1 system in Pinocchio as the same fixed-base chain of 11 one-DOF joints that
`aerial-arm-model` uses (model/src/model.rs):

    PX, PY, PZ            world x, y, z                       xi[0..3] = p_b
    RZ, RY, RX            psi, theta, phi (R_b = Rz Ry Rx)    xi[3..6]; vehicle inertia on RX
    RZ x 5                the arm joints, standard DH          xi[6..11] = q

and writes reference values to model/tests/data/pinocchio_reference.json, which the Rust test
model/tests/pinocchio.rs compares against. CI does not have Pinocchio: the data file is committed.

Geometry (standard DH, A_i = Rz(q_i + offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)):
  * arm joint 1 sits in the RX (body) joint frame at the arm base p_b0, R_b0 = Rz(y) Ry(p) Rx(r)
    (default (0, 0, -0.08) m, Rx(pi));
  * arm joint i+1 sits in joint i's frame at Tz(d_i) Tx(a_i) Rx(alpha_i), i.e. rotation
    Rx(alpha_i), translation (a_i, 0, d_i) (times Rz(offset_{i+1}), zero by default);
  * link i's CoM and inertia are given in DH frame i, the frame after that fixed transform; they
    are handed to Pinocchio in frame i with the body placement Tz(d_i) Tx(a_i) Rx(alpha_i), so
    Pinocchio itself moves them into the joint frame (this script does not re-derive the formula
    the Rust model uses);
  * the end effector is DH frame 5 = joint-5 frame * Tz(d_5) Tx(a_5) Rx(alpha_5), an
    operational frame;
  * gravity (0, 0, -g0).

Parameters: the docs/SPEC.md §1 defaults (model/src/params.rs `Default for Params`) are hard-coded below
in the serde layout of the Rust `Params` struct and written into the JSON under "params". The Rust
test deserialises them, asserts they equal `Params::default()` (so a change of the defaults
without regenerating this file fails loudly) and builds its model from them. `--params FILE`
takes another parameter set in the same JSON layout (missing fields keep the defaults, as in
serde's `#[serde(default)]`).

States: three hand-picked ones (all zeros; the case-study configuration q0 = (0, pi/4, -pi/2,
-pi/4, 0) at rest with u = 0, i.e. free fall; the same with u = g(xi), static equilibrium)
followed by 36 seeded random ones (numpy default_rng(2014)): p_b in [-5, 5]^3 m, psi in
[-pi, pi], theta, phi in [-1.2, 1.2], q in [-pi, pi]^5 rad; xi' in [-2, 2]^11; u in [-10, 10]^11.

Per state: M = crba (upper triangle only in Pinocchio: symmetrised here), g =
computeGeneralizedGravity, C xi' = rnea(q, v, 0) - g, forward dynamics aba(q, v, u), the
end-effector pose (forwardKinematics + updateFramePlacements), and as extras the end-effector
Jacobian and its time derivative in LOCAL_WORLD_ALIGNED ([p_e'; omega_e] = J xi'), Pinocchio's
Coriolis matrix (computeCoriolisMatrix) and the kinetic and potential energies. Floats are
written with repr (shortest round-trip form: full double precision).

Regenerate (from the repository root):

    python3 -m venv .venv-pin
    .venv-pin/bin/pip install -r tests/pinocchio/requirements.txt
    .venv-pin/bin/python tests/pinocchio/crosscheck.py

then run `cargo test --release -p aerial-arm-model --test pinocchio`.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin

REPO = Path(__file__).resolve().parents[2]
OUTPUT = REPO / "model" / "tests" / "data" / "pinocchio_reference.json"

SEED = 2014
N_RANDOM = 36
Q0 = [0.0, math.pi / 4, -math.pi / 2, -math.pi / 4, 0.0]


def _diag(x: float, y: float, z: float) -> list[list[float]]:
    return [[x, 0.0, 0.0], [0.0, y, 0.0], [0.0, 0.0, z]]


def _link(a, alpha, d, mass, com, i):
    # Same arithmetic as params.rs `link()`: moments in 1e-5 kg m^2, scaled by 1e-5.
    return {
        "dh": {"a": a, "alpha": alpha, "d": d, "theta_offset": 0.0},
        "mass": mass,
        "com": list(com),
        "inertia": _diag(i[0] * 1e-5, i[1] * 1e-5, i[2] * 1e-5),
    }


# docs/SPEC.md §1 / model/src/params.rs `Default for Params`, in the Rust serde layout.
DEFAULT_PARAMS = {
    "gravity": 9.81,
    "vehicle_mass": 2.0,
    "vehicle_inertia": _diag(0.029, 0.029, 0.055),
    "rotor_arm": 0.25,
    "drag_thrust_ratio": 0.025,
    "arm_base_position": [0.0, 0.0, -0.08],
    "arm_base_rpy": [math.pi, 0.0, 0.0],
    "links": [
        _link(0.0, math.pi / 2, 0.04, 0.08, (0.0, -0.02, 0.0), (2.1, 2.1, 2.1)),
        _link(0.12, 0.0, 0.0, 0.07, (-0.06, 0.0, 0.0), (0.79, 8.4, 8.4)),
        _link(0.10, 0.0, 0.0, 0.06, (-0.05, 0.0, 0.0), (0.68, 5.0, 5.0)),
        _link(0.0, math.pi / 2, 0.0, 0.05, (0.0, 0.0, 0.0), (1.3, 1.3, 1.3)),
        _link(0.0, 0.0, 0.06, 0.04, (0.0, 0.0, -0.03), (1.2, 1.2, 0.45)),
    ],
}


def rot_x(a: float) -> np.ndarray:
    return pin.utils.rotate("x", a)


def rot_y(a: float) -> np.ndarray:
    return pin.utils.rotate("y", a)


def rot_z(a: float) -> np.ndarray:
    return pin.utils.rotate("z", a)


def dh_fixed(dh: dict) -> pin.SE3:
    """Tz(d) Tx(a) Rx(alpha): rotation Rx(alpha), translation (a, 0, d)."""
    return pin.SE3(rot_x(dh["alpha"]), np.array([dh["a"], 0.0, dh["d"]]))


def build_model(p: dict) -> tuple[pin.Model, int]:
    """The 11-joint chain; returns the model and the end-effector frame id."""
    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, 0.0, -p["gravity"]]), np.zeros(3))
    identity = pin.SE3.Identity()
    parent = 0
    for name, joint in [
        ("p_x", pin.JointModelPX()),
        ("p_y", pin.JointModelPY()),
        ("p_z", pin.JointModelPZ()),
        ("psi", pin.JointModelRZ()),
        ("theta", pin.JointModelRY()),
        ("phi", pin.JointModelRX()),
    ]:
        parent = model.addJoint(parent, joint, identity, name)
    vehicle = pin.Inertia(p["vehicle_mass"], np.zeros(3), np.array(p["vehicle_inertia"]))
    model.appendBodyToJoint(parent, vehicle, identity)

    roll, pitch, yaw = p["arm_base_rpy"]
    placement = pin.SE3(
        rot_z(yaw) @ rot_y(pitch) @ rot_x(roll), np.array(p["arm_base_position"], dtype=float)
    )
    for k, link in enumerate(p["links"]):
        offset = pin.SE3(rot_z(link["dh"].get("theta_offset", 0.0)), np.zeros(3))
        parent = model.addJoint(parent, pin.JointModelRZ(), placement * offset, f"q{k + 1}")
        fixed = dh_fixed(link["dh"])
        body = pin.Inertia(link["mass"], np.array(link["com"]), np.array(link["inertia"]))
        # Mass properties given in DH frame k+1 = joint frame * fixed: Pinocchio moves them.
        model.appendBodyToJoint(parent, body, fixed)
        placement = fixed
    ee = model.addFrame(
        pin.Frame("end_effector", parent, model.getFrameId(f"q{len(p['links'])}"),
                  placement, pin.FrameType.OP_FRAME)
    )
    assert model.nq == model.nv == 11, (model.nq, model.nv)
    return model, ee


def evaluate(model: pin.Model, ee: int, xi, xi_dot, u) -> dict:
    data = model.createData()
    q = np.asarray(xi, dtype=float)
    v = np.asarray(xi_dot, dtype=float)
    tau = np.asarray(u, dtype=float)
    zero = np.zeros(model.nv)

    m = pin.crba(model, data, q).copy()
    m = np.triu(m) + np.triu(m, 1).T  # Pinocchio fills only the upper triangle
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    coriolis = pin.rnea(model, data, q, v, zero).copy() - g
    acc = pin.aba(model, data, q, v, tau).copy()

    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    pose = data.oMf[ee]
    ee_position = pose.translation.copy()
    ee_rotation = pose.rotation.copy()

    jac = pin.computeFrameJacobian(model, data, q, ee, pin.LOCAL_WORLD_ALIGNED).copy()
    pin.computeJointJacobiansTimeVariation(model, data, q, v)
    pin.updateFramePlacements(model, data)
    jac_dot = pin.getFrameJacobianTimeVariation(model, data, ee, pin.LOCAL_WORLD_ALIGNED).copy()
    c_matrix = pin.computeCoriolisMatrix(model, data, q, v).copy()
    kinetic = float(pin.computeKineticEnergy(model, data, q, v))
    potential = float(pin.computePotentialEnergy(model, data, q))

    # Internal consistency of what is written (catches a misuse of the Python API).
    assert np.allclose(m @ acc + coriolis + g, tau, rtol=0, atol=1e-9 * (1 + np.abs(tau).max()))
    assert np.allclose(c_matrix @ v, coriolis, rtol=0, atol=1e-10 * (1 + np.abs(coriolis).max()))

    return {
        "xi": q.tolist(),
        "xi_dot": v.tolist(),
        "u": tau.tolist(),
        "mass_matrix": m.tolist(),
        "coriolis": coriolis.tolist(),
        "gravity": g.tolist(),
        "forward_dynamics": acc.tolist(),
        "ee_position": ee_position.tolist(),
        "ee_rotation": ee_rotation.tolist(),
        "ee_jacobian": jac.tolist(),
        "ee_jacobian_dot": jac_dot.tolist(),
        "coriolis_matrix": c_matrix.tolist(),
        "kinetic_energy": kinetic,
        "potential_energy": potential,
    }


def states(model: pin.Model) -> list[tuple[list[float], list[float], list[float]]]:
    zero = [0.0] * 11
    xi_q0 = [0.0] * 6 + Q0
    g_q0 = pin.computeGeneralizedGravity(model, model.createData(), np.array(xi_q0)).tolist()
    out = [
        (zero, zero, zero),  # everything zero: free fall from the origin
        (xi_q0, zero, zero),  # case-study configuration at rest, u = 0: free fall
        (xi_q0, zero, g_q0),  # same, u = g(xi): static equilibrium, xi'' = 0
    ]
    rng = np.random.default_rng(SEED)
    for _ in range(N_RANDOM):
        xi = np.concatenate(
            [
                rng.uniform(-5.0, 5.0, 3),
                rng.uniform(-math.pi, math.pi, 1),
                rng.uniform(-1.2, 1.2, 2),
                rng.uniform(-math.pi, math.pi, 5),
            ]
        )
        xi_dot = rng.uniform(-2.0, 2.0, 11)
        u = rng.uniform(-10.0, 10.0, 11)
        out.append((xi.tolist(), xi_dot.tolist(), u.tolist()))
    return out


def merge(base: dict, override: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in override.items():
        if key not in out:
            raise SystemExit(f"unknown parameter {key!r}")
        out[key] = value
    return out


def cli(description: str, output: Path) -> tuple[argparse.Namespace, dict]:
    """The command line of the reference generators: `--params FILE` (Rust `Params` JSON
    layout, merged over the defaults) and `--output FILE`."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--params", type=Path, help="parameter set, Rust `Params` JSON layout")
    parser.add_argument("--output", type=Path, default=output)
    args = parser.parse_args()
    params = DEFAULT_PARAMS
    if args.params is not None:
        params = merge(DEFAULT_PARAMS, json.loads(args.params.read_text()))
    return args, params


def main() -> None:
    args, params = cli(__doc__.split("\n\n")[0], OUTPUT)

    model, ee = build_model(params)
    result = {
        "generator": "tests/pinocchio/crosscheck.py (Pinocchio CRBA, RNEA, ABA, frame kinematics)",
        "pinocchio_version": pin.__version__,
        "seed": SEED,
        "params": params,
        "states": [evaluate(model, ee, *s) for s in states(model)],
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    # json writes floats with repr(): the shortest string that round-trips the double exactly.
    # One line per state keeps the file compact and its diffs readable.
    head = {k: v for k, v in result.items() if k != "states"}
    text = json.dumps(head, indent=1)[:-2] + ',\n "states": [\n'
    text += ",\n".join("  " + json.dumps(s) for s in result["states"]) + "\n ]\n}\n"
    assert json.loads(text) == result
    args.output.write_text(text)
    print(f"wrote {len(result['states'])} states to {args.output}")


if __name__ == "__main__":
    main()
