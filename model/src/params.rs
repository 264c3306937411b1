//! Physical parameters of the quadrotor + 5-DOF arm (docs/SPEC.md §1).
//!
//! The paper takes its arm from Arleo et al. (2013), whose numbers are not published. The
//! defaults here are the physically plausible proposal of docs/SPEC.md §1: a 2 kg quadrotor with a light
//! (0.30 kg) arm hanging below it. Every field carries its unit; every one is an FMU parameter.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::ModelError;

/// Number of arm joints `n`.
pub const ARM_DOF: usize = 5;

/// Standard Denavit-Hartenberg parameters of one arm joint:
/// `A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)` with `theta_i = q_i + theta_offset`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DhParams {
    /// Link length `a_i` along `x_i` (m).
    pub a: f64,
    /// Link twist `alpha_i` about `x_i` (rad).
    pub alpha: f64,
    /// Link offset `d_i` along `z_{i-1}` (m).
    pub d: f64,
    /// Constant offset added to the joint variable: `theta_i = q_i + theta_offset` (rad).
    #[serde(default)]
    pub theta_offset: f64,
}

/// One link of the arm: its DH row and its mass properties.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkParams {
    /// Denavit-Hartenberg row of the joint that moves this link.
    pub dh: DhParams,
    /// Link mass (kg).
    pub mass: f64,
    /// Centre of mass in link frame `i` (m).
    pub com: [f64; 3],
    /// Inertia tensor about the centre of mass, axes of frame `i`, row-major (kg m^2).
    pub inertia: [[f64; 3]; 3],
}

/// All physical parameters of the vehicle-arm system (docs/SPEC.md §1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Gravitational acceleration `g0`, acting along world -z (m/s^2); `>= 0`.
    pub gravity: f64,
    /// Vehicle mass `m_b` (kg).
    pub vehicle_mass: f64,
    /// Vehicle inertia tensor about its centre of mass, body axes, row-major (kg m^2).
    pub vehicle_inertia: [[f64; 3]; 3],
    /// Distance `l` from each rotor to the vehicle centre of mass, eq. (12) (m).
    pub rotor_arm: f64,
    /// Drag-to-thrust ratio `c = gamma_d / gamma_t` of the rotors, eq. (12) (m).
    pub drag_thrust_ratio: f64,
    /// Position `p_b0` of the arm base frame 0 in the body frame (m).
    pub arm_base_position: [f64; 3],
    /// Orientation of the arm base frame 0 in the body frame as roll, pitch, yaw
    /// `R_b0 = Rz(yaw) Ry(pitch) Rx(roll)` (rad). Default `Rx(pi)`: `z_0` points down.
    pub arm_base_rpy: [f64; 3],
    /// The arm links 1..5, base to tip.
    pub links: [LinkParams; ARM_DOF],
}

fn diag(x: f64, y: f64, z: f64) -> [[f64; 3]; 3] {
    [[x, 0.0, 0.0], [0.0, y, 0.0], [0.0, 0.0, z]]
}

fn link(a: f64, alpha: f64, d: f64, mass: f64, com: [f64; 3], i: [f64; 3]) -> LinkParams {
    LinkParams {
        dh: DhParams {
            a,
            alpha,
            d,
            theta_offset: 0.0,
        },
        mass,
        com,
        inertia: diag(i[0] * 1e-5, i[1] * 1e-5, i[2] * 1e-5),
    }
}

impl Default for Params {
    /// The docs/SPEC.md §1 parameter set (a plausible proposal; the paper's arm data are unpublished).
    fn default() -> Self {
        use std::f64::consts::{FRAC_PI_2, PI};
        Params {
            gravity: 9.81,
            vehicle_mass: 2.0,
            vehicle_inertia: diag(0.029, 0.029, 0.055),
            rotor_arm: 0.25,
            drag_thrust_ratio: 0.025,
            arm_base_position: [0.0, 0.0, -0.08],
            arm_base_rpy: [PI, 0.0, 0.0],
            links: [
                link(
                    0.0,
                    FRAC_PI_2,
                    0.04,
                    0.08,
                    [0.0, -0.02, 0.0],
                    [2.1, 2.1, 2.1],
                ),
                link(0.12, 0.0, 0.0, 0.07, [-0.06, 0.0, 0.0], [0.79, 8.4, 8.4]),
                link(0.10, 0.0, 0.0, 0.06, [-0.05, 0.0, 0.0], [0.68, 5.0, 5.0]),
                link(0.0, FRAC_PI_2, 0.0, 0.05, [0.0, 0.0, 0.0], [1.3, 1.3, 1.3]),
                link(0.0, 0.0, 0.06, 0.04, [0.0, 0.0, -0.03], [1.2, 1.2, 0.45]),
            ],
        }
    }
}

/// Initial joint configuration of the case study, `q0 = (0, pi/4, -pi/2, -pi/4, 0)` (rad).
/// It keeps `J_zeta` well conditioned (docs/SPEC.md §1).
pub const Q0: [f64; ARM_DOF] = [
    0.0,
    std::f64::consts::FRAC_PI_4,
    -std::f64::consts::FRAC_PI_2,
    -std::f64::consts::FRAC_PI_4,
    0.0,
];

fn check_finite(name: &str, values: &[f64]) -> Result<(), ModelError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => Err(ModelError::InvalidParameter {
            name: name.to_owned(),
            reason: format!("value {v} is not finite"),
        }),
        None => Ok(()),
    }
}

/// Gravity may be zero (a system in free space: the conservation tests use it), not negative.
fn check_non_negative(name: &str, value: f64) -> Result<(), ModelError> {
    check_finite(name, &[value])?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(ModelError::InvalidParameter {
            name: name.to_owned(),
            reason: format!("must be >= 0, got {value}"),
        })
    }
}

fn check_positive(name: &str, value: f64) -> Result<(), ModelError> {
    check_finite(name, &[value])?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(ModelError::InvalidParameter {
            name: name.to_owned(),
            reason: format!("must be > 0, got {value}"),
        })
    }
}

/// Checks that an inertia tensor is symmetric, positive definite (nalgebra's Cholesky) and
/// physically realisable (each principal moment at most the sum of the other two).
fn check_inertia(name: &str, inertia: &[[f64; 3]; 3]) -> Result<Matrix3<f64>, ModelError> {
    check_finite(name, inertia.as_flattened())?;
    let m = matrix3(inertia);
    let scale = m.amax();
    if (m - m.transpose()).amax() > 1e-12 * scale {
        return Err(ModelError::InvalidParameter {
            name: name.to_owned(),
            reason: "inertia tensor is not symmetric".to_owned(),
        });
    }
    if m.cholesky().is_none() {
        return Err(ModelError::InvalidParameter {
            name: name.to_owned(),
            reason: "inertia tensor is not positive definite".to_owned(),
        });
    }
    let e = m.symmetric_eigenvalues();
    for k in 0..3 {
        let others = e[(k + 1) % 3] + e[(k + 2) % 3];
        if e[k] > others * (1.0 + 1e-9) {
            return Err(ModelError::InvalidParameter {
                name: name.to_owned(),
                reason: format!(
                    "principal moments {:?} violate the triangle inequality of a rigid body",
                    [e[0], e[1], e[2]]
                ),
            });
        }
    }
    Ok(m)
}

/// Row-major `[[f64; 3]; 3]` to a nalgebra matrix.
pub(crate) fn matrix3(a: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::new(
        a[0][0], a[0][1], a[0][2], a[1][0], a[1][1], a[1][2], a[2][0], a[2][1], a[2][2],
    )
}

/// A rigid payload held by the end effector (docs/SPEC.md §1 "The plant is a simulator"): its mass, its
/// centre of mass in the end-effector frame (DH frame 5) and its inertia about that centre of
/// mass in end-effector axes. The plant attaches it to link 5; the controller is not told.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Payload {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the end-effector frame (m).
    pub com: [f64; 3],
    /// Inertia tensor about the centre of mass, end-effector axes, row-major (kg m^2).
    pub inertia: [[f64; 3]; 3],
}

impl Payload {
    /// Validates the payload: positive mass, finite centre of mass, a physical inertia tensor.
    pub fn validate(&self) -> Result<(), ModelError> {
        check_positive("payload_mass", self.mass)?;
        check_finite("payload_com", &self.com)?;
        check_inertia("payload_inertia", &self.inertia)?;
        Ok(())
    }
}

impl Params {
    /// Validates the parameter set: finite values, positive masses, lengths and gravity,
    /// symmetric positive-definite, physically realisable inertia tensors.
    pub fn validate(&self) -> Result<(), ModelError> {
        check_non_negative("gravity", self.gravity)?;
        check_positive("vehicle_mass", self.vehicle_mass)?;
        check_inertia("vehicle_inertia", &self.vehicle_inertia)?;
        check_positive("rotor_arm", self.rotor_arm)?;
        check_positive("drag_thrust_ratio", self.drag_thrust_ratio)?;
        check_finite("arm_base_position", &self.arm_base_position)?;
        check_finite("arm_base_rpy", &self.arm_base_rpy)?;
        for (i, l) in self.links.iter().enumerate() {
            let n = i + 1;
            check_finite(
                &format!("links[{n}].dh"),
                &[l.dh.a, l.dh.alpha, l.dh.d, l.dh.theta_offset],
            )?;
            check_positive(&format!("links[{n}].mass"), l.mass)?;
            check_finite(&format!("links[{n}].com"), &l.com)?;
            check_inertia(&format!("links[{n}].inertia"), &l.inertia)?;
        }
        Ok(())
    }

    /// Total mass of vehicle and arm (kg).
    pub fn total_mass(&self) -> f64 {
        self.vehicle_mass + self.links.iter().map(|l| l.mass).sum::<f64>()
    }

    /// Arm base position `p_b0` as a vector (m).
    pub fn arm_base_position(&self) -> Vector3<f64> {
        Vector3::from(self.arm_base_position)
    }
}
