//! Rigid-body model of a quadrotor carrying a 5-DOF arm, after Caccavale, Giglio, Muscio and
//! Pierri, "Adaptive control for UAVs equipped with a robotic arm", IFAC World Congress 2014,
//! with the corrections and parameters of the project's docs/SPEC.md §1.
//!
//! Coordinates are the paper's `xi = [p_b, phi_b, q]` (eq. 10): vehicle position (m), ZYX
//! yaw-pitch-roll `phi_b = [psi, theta, phi]` (rad, eq. 1), arm joints (rad). The dynamics
//! `M xi'' + C xi' + g + d = u` are computed exactly by treating the system as a fixed-base chain
//! of 11 one-DOF joints and running CRBA and RNEA ([`Kinematics`]). The same bodies on a
//! free-flyer base ([`FloatingState`], [`Model::free_flyer_kinematics`]) are what the plant
//! integrates: no attitude is singular there.
//!
//! This crate knows nothing of FMI: it is plain math on nalgebra.
//!
//! ```
//! use aerial_arm_model::{Model, Params, Vector11};
//! let model = Model::new(Params::default())?;
//! let mut xi = Vector11::zeros();
//! xi[7] = std::f64::consts::FRAC_PI_4;
//! let k = model.kinematics(&xi)?;
//! let m = k.mass_matrix();
//! assert!(m.cholesky().is_some());
//! # Ok::<(), aerial_arm_model::ModelError>(())
//! ```

mod allocation;
mod dopri;
mod error;
mod floating;
mod integrate;
mod kinematics;
mod model;
mod params;
mod spatial;

pub use allocation::{LimitedForces, RotorAllocation, Wrench, generalised_input};
pub use dopri::{Dopri5, IntegrationError, Stats as IntegrationStats, Tolerance};
pub use error::ModelError;
pub use floating::{
    FloatingState, FloatingVector, NX, floating_tolerance, free_flyer_input, nu_index,
};
pub use integrate::{State, rk4};
pub use kinematics::{
    Pose, dh_fixed, dh_transform, euler_rate_matrix, euler_rate_matrix_dot, rot_x, rot_y, rot_z,
    rotation_zyx, skew, zyx_from_rotation,
};
pub use model::{
    Jacobian, JacobianSigma, JacobianZeta, Kinematics, MASS_PARAMETERS, MIN_COS_PITCH, Matrix11,
    Model, NDOF, NZETA, Vector11, ensure_finite, index, split_jacobian, xi_from_zeta_sigma,
    zeta_sigma_from_xi,
};
pub use params::{ARM_DOF, DhParams, LinkParams, Params, Payload, Q0};
