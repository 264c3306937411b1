//! The signal tables that two FMUs share: the reference (the Trajectory's outputs, the
//! Controller's inputs) and the measurement (the Plant's measured outputs, the Controller's
//! inputs). Each signal is one entry: name, unit, description, and the field of the
//! `aerial-arm-control` type it carries.

use aerial_arm_control::{Measurement, Reference};
use aerial_arm_params::Table;
use nalgebra::{Quaternion, SVector, UnitQuaternion};

/// The elements of a vector, for an array signal.
pub fn array<const N: usize>(v: &SVector<f64, N>) -> [f64; N] {
    std::array::from_fn(|k| v[k])
}

/// `N` elements of `v` from index `from`.
pub fn part<const N: usize>(v: &[f64], from: usize) -> [f64; N] {
    std::array::from_fn(|k| v[from + k])
}

/// A unit quaternion as `(w, x, y, z)`.
pub fn wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// The desired end-effector motion `p_ed`, `v_ed`, `a_ed`, `q_ed`, `w_ed`, `dw_ed` (SPEC §5);
/// `position` describes `p_ed`. `q_ed` is written into the reference as given (not
/// normalised): whoever reads it checks it.
pub fn reference(position: &str) -> Table<Reference> {
    let mut f: Table<Reference> = Table::default();
    f.array(
        "p_ed",
        "m",
        position,
        |r: &Reference| array(&r.position),
        |r, v| r.position = v.into(),
    )
    .array(
        "v_ed",
        "m/s",
        "Desired end-effector velocity",
        |r: &Reference| array(&r.velocity),
        |r, v| r.velocity = v.into(),
    )
    .array(
        "a_ed",
        "m/s2",
        "Desired end-effector acceleration",
        |r: &Reference| array(&r.acceleration),
        |r, v| r.acceleration = v.into(),
    )
    .array(
        "q_ed",
        "1",
        "Desired end-effector orientation, unit quaternion (w, x, y, z)",
        |r: &Reference| wxyz(&r.orientation),
        |r, [w, x, y, z]| {
            r.orientation = UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z));
        },
    )
    .array(
        "w_ed",
        "rad/s",
        "Desired angular velocity, world frame",
        |r: &Reference| array(&r.angular_velocity),
        |r, v| r.angular_velocity = v.into(),
    )
    .array(
        "dw_ed",
        "rad/s2",
        "Desired angular acceleration, world frame",
        |r: &Reference| array(&r.angular_acceleration),
        |r, v| r.angular_acceleration = v.into(),
    );
    f
}

/// The measured signals `p_b`, `phi_b`, `dphi_b`, `q` of the case study (SPEC §3, §5).
pub fn measurement() -> Table<Measurement> {
    let mut f: Table<Measurement> = Table::default();
    f.array(
        "p_b",
        "m",
        "Measured vehicle position",
        |m: &Measurement| array(&m.p_b),
        |m, v| m.p_b = v.into(),
    )
    .array(
        "phi_b",
        "rad",
        "Measured ZYX angles (psi, theta, phi)",
        |m: &Measurement| array(&m.phi_b),
        |m, v| m.phi_b = v.into(),
    )
    .array(
        "dphi_b",
        "rad/s",
        "Measured Euler-angle rates",
        |m: &Measurement| array(&m.dphi_b),
        |m, v| m.dphi_b = v.into(),
    )
    .array(
        "q",
        "rad",
        "Measured joint positions",
        |m: &Measurement| array(&m.q),
        |m, v| m.q = v.into(),
    );
    f
}
