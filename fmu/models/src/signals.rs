//! The signal tables that two FMUs share: the reference (the Trajectory's outputs, the
//! Controller's inputs) and the measurement (the Plant's measured outputs, the Controller's
//! inputs). Each signal is one entry: name, unit, description, and the field of the
//! `aerial-arm-control` type it carries.

use aerial_arm_control::{Measurement, Reference};
use aerial_arm_params::{Table, field};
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

/// The desired end-effector motion `p_ed`, `v_ed`, `a_ed`, `q_ed`, `w_ed`, `dw_ed` (docs/SPEC.md §5);
/// `position` describes `p_ed`. `q_ed` is written into the reference as given (not
/// normalised): whoever reads it checks it.
pub fn reference(position: &str) -> Table<Reference> {
    let mut f: Table<Reference> = Table::default();
    f.array_field("p_ed", "m", position, field!(position))
        .array_field(
            "v_ed",
            "m/s",
            "Desired end-effector velocity",
            field!(velocity),
        )
        .array_field(
            "a_ed",
            "m/s2",
            "Desired end-effector acceleration",
            field!(acceleration),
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
        .array_field(
            "w_ed",
            "rad/s",
            "Desired angular velocity, world frame",
            field!(angular_velocity),
        )
        .array_field(
            "dw_ed",
            "rad/s2",
            "Desired angular acceleration, world frame",
            field!(angular_acceleration),
        );
    f
}

/// The measured signals `p_b`, `phi_b`, `dphi_b`, `q` of the case study (docs/SPEC.md §3, §5).
pub fn measurement() -> Table<Measurement> {
    let mut f: Table<Measurement> = Table::default();
    f.array_field("p_b", "m", "Measured vehicle position", field!(p_b))
        .array_field(
            "phi_b",
            "rad",
            "Measured ZYX angles (psi, theta, phi)",
            field!(phi_b),
        )
        .array_field(
            "dphi_b",
            "rad/s",
            "Measured Euler-angle rates",
            field!(dphi_b),
        )
        .array_field("q", "rad", "Measured joint positions", field!(q));
    f
}
