//! Rotor allocation (12) and the generalised input map (11).

use nalgebra::{Matrix3, Matrix4, SVector, Vector3, Vector4};

use crate::error::ModelError;
use crate::kinematics::{euler_rate_matrix, rotation_zyx};
use crate::model::{Vector11, check_finite};
use crate::params::{ARM_DOF, Params};

/// Total thrust and body torques produced by the four rotors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Total thrust `f_z` along the body z axis (N).
    pub thrust: f64,
    /// Body torques `mu_b^b = [mu_x, mu_y, mu_z]` about the body x, y, z axes (N m).
    pub torque: Vector3<f64>,
}

/// Eq. (12): `[f_z; mu_b^b] = Gamma f` for a "+" quadrotor with rotor arm `l` and drag/thrust
/// ratio `c`: `f_z = f1+f2+f3+f4`, `mu_x = l (f2 - f4)`, `mu_y = l (f3 - f1)`,
/// `mu_z = c (f1 - f2 + f3 - f4)`. (The paper labels the torques `[mu_psi mu_theta mu_phi]`, but
/// the rows of Gamma are body x, y, z torques: docs/SPEC.md §1.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorAllocation {
    /// Rotor arm `l` (m).
    pub rotor_arm: f64,
    /// Drag/thrust ratio `c` (m).
    pub drag_thrust_ratio: f64,
}

impl RotorAllocation {
    /// The allocation of a parameter set.
    pub fn from_params(p: &Params) -> Self {
        RotorAllocation {
            rotor_arm: p.rotor_arm,
            drag_thrust_ratio: p.drag_thrust_ratio,
        }
    }

    /// The matrix `Gamma` of eq. (12) (rows: N, N m, N m, N m per N of rotor force).
    pub fn matrix(&self) -> Matrix4<f64> {
        let (l, c) = (self.rotor_arm, self.drag_thrust_ratio);
        Matrix4::new(
            1.0, 1.0, 1.0, 1.0, //
            0.0, l, 0.0, -l, //
            -l, 0.0, l, 0.0, //
            c, -c, c, -c,
        )
    }

    /// Eq. (12): thrust and body torques from the rotor forces `f` (N).
    pub fn wrench(&self, f: &Vector4<f64>) -> Wrench {
        let (l, c) = (self.rotor_arm, self.drag_thrust_ratio);
        Wrench {
            thrust: f.sum(),
            torque: Vector3::new(
                l * (f[1] - f[3]),
                l * (f[2] - f[0]),
                c * (f[0] - f[1] + f[2] - f[3]),
            ),
        }
    }

    /// Inverse of eq. (12) in closed form: the rotor forces (N) that produce `w`.
    pub fn rotor_forces(&self, w: &Wrench) -> Vector4<f64> {
        let (l, c) = (self.rotor_arm, self.drag_thrust_ratio);
        let (fz, mx, my, mz) = (w.thrust, w.torque.x, w.torque.y, w.torque.z);
        let a = fz / 4.0;
        let z = mz / (4.0 * c);
        Vector4::new(
            a - my / (2.0 * l) + z,
            a + mx / (2.0 * l) - z,
            a + my / (2.0 * l) + z,
            a - mx / (2.0 * l) - z,
        )
    }
}

/// Rotor forces within limits ([`RotorAllocation::rotor_forces_within`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitedForces {
    /// The rotor forces, each in `[f_min, f_max]` (N).
    pub forces: Vector4<f64>,
    /// Whether the requested wrench had to be reduced (a rotor is at a limit).
    pub saturated: bool,
    /// What was reduced: the collective thrust, the roll/pitch torques, the yaw torque.
    pub cut: [bool; 3],
}

/// The largest `s` in `[0, 1]` with `base + s dir` inside `[lo, hi]` in every component, for a
/// `base` inside.
fn largest_scale(base: &Vector4<f64>, dir: &Vector4<f64>, lo: f64, hi: f64) -> f64 {
    let mut s: f64 = 1.0;
    for (b, d) in base.iter().zip(dir.iter()) {
        if *d > 0.0 {
            s = s.min((hi - b) / d);
        } else if *d < 0.0 {
            s = s.min((lo - b) / d);
        }
    }
    s.clamp(0.0, 1.0)
}

impl RotorAllocation {
    /// Rotor forces within `[f_min, f_max]` (N) for the wrench `w`, by priority, as multirotor
    /// mixers do (PX4's among them): the exact inverse of (12) when it fits; otherwise the
    /// roll/pitch torques and the thrust kept and the yaw torque scaled down as far as needed;
    /// if they do not fit either, the roll/pitch torques kept with no yaw torque and the
    /// collective thrust moved to the nearest value that fits; if the roll/pitch torques alone
    /// need more than the range, they are scaled down together to fill it. (The tilt is what
    /// steers the thrust and keeps the vehicle upright; yaw, from rotor drag, is the weakest and
    /// least urgent axis.) `f_min < f_max` is the caller's to ensure.
    pub fn rotor_forces_within(&self, w: &Wrench, f_min: f64, f_max: f64) -> LimitedForces {
        let full = self.rotor_forces(w);
        let inside = |f: &Vector4<f64>| f.iter().all(|x| (f_min..=f_max).contains(x));
        // A non-finite wrench or limit has no allocation: returned as is, for the caller's
        // finiteness check (and no clamp with NaN bounds, which would panic).
        let finite = full.iter().chain([&f_min, &f_max]).all(|x| x.is_finite());
        if !finite || inside(&full) {
            return LimitedForces {
                forces: full,
                saturated: false,
                cut: [false; 3],
            };
        }
        let part =
            |thrust: f64, torque: Vector3<f64>| self.rotor_forces(&Wrench { thrust, torque });
        let no_yaw = part(w.thrust, Vector3::new(w.torque.x, w.torque.y, 0.0));
        let (forces, cut) = if inside(&no_yaw) {
            let yaw = full - no_yaw;
            (
                no_yaw + yaw * largest_scale(&no_yaw, &yaw, f_min, f_max),
                [false, false, true],
            )
        } else {
            // The roll/pitch differential (its forces sum to zero) on a collective force `a`.
            let tilt = part(0.0, Vector3::new(w.torque.x, w.torque.y, 0.0));
            let (lo, hi) = (tilt.min(), tilt.max());
            let scale = if hi - lo > f_max - f_min {
                (f_max - f_min) / (hi - lo)
            } else {
                1.0
            };
            // The collective nearest the requested one with every rotor inside.
            let a = (w.thrust / 4.0).clamp(
                f_min - scale * lo,
                (f_max - scale * hi).max(f_min - scale * lo),
            );
            (
                tilt * scale + Vector4::repeat(a),
                [a != w.thrust / 4.0, scale < 1.0, w.torque.z != 0.0],
            )
        };
        // Rounding of the scales aside, already inside; the clamp makes it exact.
        LimitedForces {
            forces: forces.map(|f| f.clamp(f_min, f_max)),
            saturated: true,
            cut,
        }
    }
}

/// Eq. (11): the generalised input `u = [R_b f_b^b; T(phi)^T R_b mu_b^b; tau]` (N, N m) from the
/// thrust and body torques and the joint torques `tau` (N m), at attitude `phi_b` (rad).
pub fn generalised_input(
    phi_b: &Vector3<f64>,
    wrench: &Wrench,
    tau: &SVector<f64, ARM_DOF>,
) -> Result<Vector11, ModelError> {
    check_finite("phi_b", phi_b)?;
    check_finite("tau", tau)?;
    if !wrench.thrust.is_finite() {
        return Err(ModelError::NonFinite {
            quantity: "thrust",
            index: 0,
            value: wrench.thrust,
        });
    }
    check_finite("torque", &wrench.torque)?;
    let r_b: Matrix3<f64> = rotation_zyx(phi_b);
    let t = euler_rate_matrix(phi_b);
    let u_f = r_b.column(2) * wrench.thrust;
    let u_mu = t.transpose() * (r_b * wrench.torque);
    let mut u = Vector11::zeros();
    u.fixed_rows_mut::<3>(0).copy_from(&u_f);
    u.fixed_rows_mut::<3>(3).copy_from(&u_mu);
    u.fixed_rows_mut::<ARM_DOF>(6).copy_from(tau);
    Ok(u)
}
