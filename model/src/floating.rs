//! The vehicle-arm system as a floating base (docs/SPEC.md §1, "The plant is a simulator"): the same
//! bodies as the 11-joint chain of [`Model`], with the vehicle attached to the world by a
//! free-flyer joint instead of the paper's Euler chain, so that no attitude is singular.
//!
//! Conventions are those of Pinocchio's `JointModelFreeFlyer` (Carpentier et al., "The
//! Pinocchio C++ library", SII 2019), the reference of the cross-check in `tests/pinocchio/`:
//! - configuration: the vehicle's centre of mass `p_b` in the world frame (m), its attitude `R_b`
//!   as a unit quaternion (body to world), the arm joints `q` (rad);
//! - velocity `nu = [v_b, omega_b, q']`: the velocity of `p_b` and the angular velocity, both in
//!   **body** axes (m/s, rad/s), and the joint rates (rad/s); `p_b' = R_b v_b`,
//!   `R_b' = R_b S(omega_b)`;
//! - generalised forces in the same coordinates: `[f_b^b; mu_b^b; tau]` (N, N m), the body-frame
//!   force and torque at `p_b` and the joint torques.
//!
//! The dynamics `M(x) nu' + b(x, nu) = tau` come from the same CRBA and RNEA as the Euler chain
//! ([`Kinematics`]): the free-flyer's six motion subspaces are the body axes, fixed in the vehicle,
//! so their contribution to the spatial acceleration is `S nu'` with no velocity-product term
//! (Featherstone 2008, §4.5 and §5.3).

use nalgebra::{Matrix3, Quaternion, Rotation3, SVector, UnitQuaternion, Vector3};

use crate::allocation::Wrench;
use crate::dopri::{Dopri5, IntegrationError, Tolerance};
use crate::error::ModelError;
use crate::kinematics::{euler_rate_matrix, rotation_zyx, zyx_from_rotation};
use crate::model::{Base, Kinematics, LocalBody, Model, NDOF, Vector11, check_finite, index};
use crate::params::{ARM_DOF, Payload, matrix3};
use crate::spatial::{Force, Motion};

/// Length of the flat state vector of [`FloatingState::to_vector`]:
/// `[p_b (3), quaternion (w, x, y, z) (4), q (5), nu (11)]`.
pub const NX: usize = 3 + 4 + ARM_DOF + NDOF;

/// The flat state vector of the floating-base system (units by block, see [`NX`]).
pub type FloatingVector = SVector<f64, NX>;

/// The mechanical state of the floating-base system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloatingState {
    /// Vehicle centre of mass `p_b` in the world frame (m).
    pub position: Vector3<f64>,
    /// Vehicle attitude `R_b` (body to world).
    pub attitude: UnitQuaternion<f64>,
    /// Arm joints `q` (rad).
    pub q: SVector<f64, ARM_DOF>,
    /// `nu = [v_b (m/s), omega_b (rad/s), q' (rad/s)]`, velocities in body axes.
    pub nu: Vector11,
}

/// Indices into `nu`.
pub mod nu_index {
    /// Body-frame velocity of the vehicle's centre of mass `v_b` (m/s).
    pub const V_B: std::ops::Range<usize> = 0..3;
    /// Body-frame angular velocity `omega_b` (rad/s).
    pub const OMEGA_B: std::ops::Range<usize> = 3..6;
    /// Joint rates `q'` (rad/s).
    pub const Q_DOT: std::ops::Range<usize> = 6..11;
}

impl FloatingState {
    /// The same physical state as the paper's coordinates `(xi, xi')` (m, rad, m/s, rad/s):
    /// `R_b` of eq. (1), `omega_b = R_b^T T(phi_b) phi_b'` (eq. 8), `v_b = R_b^T p_b'`.
    pub fn from_euler(xi: &Vector11, xi_dot: &Vector11) -> Result<Self, ModelError> {
        check_finite("xi", xi)?;
        check_finite("xi_dot", xi_dot)?;
        let phi_b = xi.fixed_rows::<3>(index::PHI_B.start).into_owned();
        let r_b = rotation_zyx(&phi_b);
        let omega_world =
            euler_rate_matrix(&phi_b) * xi_dot.fixed_rows::<3>(index::PHI_B.start).into_owned();
        let v_world = xi_dot.fixed_rows::<3>(0).into_owned();
        let mut nu = Vector11::zeros();
        nu.fixed_rows_mut::<3>(0)
            .copy_from(&(r_b.transpose() * v_world));
        nu.fixed_rows_mut::<3>(3)
            .copy_from(&(r_b.transpose() * omega_world));
        nu.fixed_rows_mut::<ARM_DOF>(6)
            .copy_from(&xi_dot.fixed_rows::<ARM_DOF>(6));
        Ok(FloatingState {
            position: xi.fixed_rows::<3>(0).into_owned(),
            attitude: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r_b)),
            q: xi.fixed_rows::<ARM_DOF>(6).into_owned(),
            nu,
        })
    }

    /// The rotation matrix `R_b`.
    pub fn rotation(&self) -> Matrix3<f64> {
        self.attitude.to_rotation_matrix().into_inner()
    }

    /// The paper's coordinates `xi = [p_b, phi_b, q]` (m, rad): defined at every attitude, with
    /// `phi_b` the ZYX decomposition of `R_b` (at pitch +-pi/2 one of the many equal
    /// decompositions).
    pub fn euler_coordinates(&self) -> Vector11 {
        let mut xi = Vector11::zeros();
        xi.fixed_rows_mut::<3>(0).copy_from(&self.position);
        xi.fixed_rows_mut::<3>(3)
            .copy_from(&zyx_from_rotation(&self.rotation()));
        xi.fixed_rows_mut::<ARM_DOF>(6).copy_from(&self.q);
        xi
    }

    /// The world-frame velocity of the vehicle's centre of mass `p_b' = R_b v_b` (m/s).
    pub fn velocity_world(&self) -> Vector3<f64> {
        self.attitude * self.nu.fixed_rows::<3>(0).into_owned()
    }

    /// The body-frame angular velocity `omega_b` (rad/s).
    pub fn omega_body(&self) -> Vector3<f64> {
        self.nu.fixed_rows::<3>(3).into_owned()
    }

    /// The paper's coordinates and rates `(xi, xi')` of this state (m, rad; m/s, rad/s), the
    /// inverse of [`FloatingState::from_euler`], and whether the Euler rates are defined. They
    /// are `phi_b' = T(phi_b)^-1 R_b omega_b` (eq. 8), and `T(phi_b)` loses rank at pitch
    /// +-pi/2: where `|cos theta| <= min_cos_pitch` the rates are computed with the pitch held
    /// at `acos(min_cos_pitch)` (same sign), finite but not exact, and `defined` is false.
    pub fn to_euler(&self, min_cos_pitch: f64) -> (Vector11, Vector11, bool) {
        let xi = self.euler_coordinates();
        let (psi, theta, phi) = (xi[index::PSI], xi[index::THETA], xi[index::PHI]);
        let defined = theta.cos().abs() > min_cos_pitch;
        let pitch = if defined {
            theta
        } else {
            min_cos_pitch.acos().copysign(theta)
        };
        let omega_world = self.attitude * self.omega_body();
        let rates = euler_rate_matrix(&Vector3::new(psi, pitch, phi))
            .try_inverse()
            .map_or_else(Vector3::zeros, |t_inv| t_inv * omega_world);
        let mut xi_dot = Vector11::zeros();
        xi_dot
            .fixed_rows_mut::<3>(0)
            .copy_from(&self.velocity_world());
        xi_dot.fixed_rows_mut::<3>(3).copy_from(&rates);
        xi_dot
            .fixed_rows_mut::<ARM_DOF>(6)
            .copy_from(&self.nu.fixed_rows::<ARM_DOF>(6));
        (xi, xi_dot, defined)
    }

    /// The flat vector `[p_b, (w, x, y, z), q, nu]` of [`NX`] elements, for an integrator.
    pub fn to_vector(&self) -> FloatingVector {
        let mut x = FloatingVector::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&self.position);
        let c = self.attitude.quaternion();
        x.fixed_rows_mut::<4>(3)
            .copy_from(&nalgebra::Vector4::new(c.w, c.i, c.j, c.k));
        x.fixed_rows_mut::<ARM_DOF>(7).copy_from(&self.q);
        x.fixed_rows_mut::<NDOF>(7 + ARM_DOF).copy_from(&self.nu);
        x
    }

    /// The state of a flat vector: the quaternion is normalised; fails on a non-finite element
    /// or a quaternion of norm below 1e-6 (not an attitude).
    pub fn from_vector(x: &FloatingVector) -> Result<Self, ModelError> {
        check_finite("floating state", x)?;
        let quaternion = Quaternion::new(x[3], x[4], x[5], x[6]);
        let norm = quaternion.norm();
        if norm < 1e-6 {
            return Err(ModelError::NonFinite {
                quantity: "attitude quaternion norm",
                index: 0,
                value: norm,
            });
        }
        Ok(FloatingState {
            position: x.fixed_rows::<3>(0).into_owned(),
            attitude: UnitQuaternion::from_quaternion(quaternion),
            q: x.fixed_rows::<ARM_DOF>(7).into_owned(),
            nu: x.fixed_rows::<NDOF>(7 + ARM_DOF).into_owned(),
        })
    }
}

/// The integrator's tolerance for the floating-base state at relative tolerance `relative`: the
/// absolute floor is one unit of every component (1 m, 1 (quaternion), 1 rad, 1 m/s, 1 rad/s),
/// so a component smaller than one unit is held to `relative` in absolute terms.
pub fn floating_tolerance(relative: f64) -> Tolerance<NX> {
    Tolerance {
        relative,
        floor: FloatingVector::repeat(1.0),
    }
}

/// The generalised force of the floating base `[f_b^b; mu_b^b; tau]` (N, N m) from the rotor
/// wrench (thrust along body z and body torques, eq. 12), the joint torques `tau` and an external
/// force `force_world` acting at `p_b` in world axes (drag, wind; N), at attitude `r_b`.
pub fn free_flyer_input(
    r_b: &Matrix3<f64>,
    wrench: &Wrench,
    tau: &SVector<f64, ARM_DOF>,
    force_world: &Vector3<f64>,
) -> Vector11 {
    let f_body = Vector3::new(0.0, 0.0, wrench.thrust) + r_b.transpose() * force_world;
    let mut u = Vector11::zeros();
    u.fixed_rows_mut::<3>(0).copy_from(&f_body);
    u.fixed_rows_mut::<3>(3).copy_from(&wrench.torque);
    u.fixed_rows_mut::<ARM_DOF>(6).copy_from(tau);
    u
}

impl Model {
    /// The kinematic snapshot of the floating-base system at `x` (configuration only; `x.nu` is
    /// not read): the free-flyer's motion subspaces are the body axes through `p_b`,
    /// `[0; R_b e_k]` (translation) and `[R_b e_k; 0]` (rotation).
    pub fn free_flyer_kinematics(&self, x: &FloatingState) -> Result<Kinematics, ModelError> {
        check_finite("position", &x.position)?;
        check_finite("q", &x.q)?;
        check_finite("attitude", &x.attitude.quaternion().coords)?;
        let r_b = x.rotation();
        let mut s = [Motion::ZERO; NDOF];
        for k in 0..3 {
            let axis = r_b.column(k).into_owned();
            s[k] = Motion {
                ang: Vector3::zeros(),
                lin: axis,
            };
            s[3 + k] = Motion {
                ang: axis,
                lin: Vector3::zeros(),
            };
        }
        Ok(self.chain(Base::FreeFlyer, x.position, r_b, s, &x.q))
    }

    /// The time derivative of the flat state [`FloatingState::to_vector`] under the generalised
    /// force `u` ([`free_flyer_input`]): `p_b' = R_b v_b`, `quat' = 1/2 quat (0, omega_b)`,
    /// `q' = nu[6..11]` and `nu' = M^-1 (u - b)` by CRBA, RNEA and a Cholesky solve.
    pub fn free_flyer_derivative(
        &self,
        x: &FloatingState,
        u: &Vector11,
    ) -> Result<FloatingVector, ModelError> {
        check_finite("nu", &x.nu)?;
        let k = self.free_flyer_kinematics(x)?;
        let nu_dot = k.forward_dynamics(&x.nu, u, &Vector11::zeros())?;
        let omega = x.omega_body();
        let c = x.attitude.quaternion();
        // Quaternion kinematics q' = 1/2 q (x) (0, omega) (Sola, "Quaternion kinematics for the
        // error-state Kalman filter", 2017, eq. 200).
        let w_dot = -0.5 * c.imag().dot(&omega);
        let v_dot = 0.5 * (omega * c.w + c.imag().cross(&omega));
        let mut d = FloatingVector::zeros();
        d.fixed_rows_mut::<3>(0).copy_from(&x.velocity_world());
        d[3] = w_dot;
        d.fixed_rows_mut::<3>(4).copy_from(&v_dot);
        d.fixed_rows_mut::<ARM_DOF>(7)
            .copy_from(&x.nu.fixed_rows::<ARM_DOF>(6));
        d.fixed_rows_mut::<NDOF>(7 + ARM_DOF).copy_from(&nu_dot);
        Ok(d)
    }

    /// The right-hand side of the flat state [`FloatingState::to_vector`] for an integrator,
    /// with the generalised force `forces(t, x)` ([`free_flyer_input`]) a function of time
    /// (a rotor lag) and of the state (the attitude, state-dependent drag).
    pub fn free_flyer_rhs<'a, F>(
        &'a self,
        forces: F,
    ) -> impl Fn(f64, &FloatingVector) -> Result<FloatingVector, ModelError> + 'a
    where
        F: Fn(f64, &FloatingState) -> Vector11 + 'a,
    {
        move |t, y| {
            let s = FloatingState::from_vector(y)?;
            self.free_flyer_derivative(&s, &forces(t, &s))
        }
    }

    /// Integrates the floating-base system from `t0` to `t1` (s) with `integrator` at tolerance
    /// `tol` under the generalised force `forces(t, x)` ([`Model::free_flyer_rhs`]). The
    /// quaternion is renormalised once at `t1` (its norm drifts only by the local error in
    /// between, and every evaluation normalises it). On error `x` is unchanged.
    pub fn free_flyer_integrate<F>(
        &self,
        integrator: &mut Dopri5<NX>,
        t0: f64,
        t1: f64,
        x: &mut FloatingState,
        tol: &Tolerance<NX>,
        forces: F,
    ) -> Result<(), IntegrationError<ModelError>>
    where
        F: Fn(f64, &FloatingState) -> Vector11,
    {
        let mut y = x.to_vector();
        integrator.integrate(t0, t1, &mut y, tol, self.free_flyer_rhs(forces))?;
        *x = FloatingState::from_vector(&y)
            .map_err(|source| IntegrationError::Rhs { time: t1, source })?;
        Ok(())
    }

    /// The same bodies with `payload` rigidly attached to the end effector: link 5's mass
    /// properties become those of link 5 and the payload together (parallel-axis theorem,
    /// about their common centre of mass). [`Model::params`] still reports the arm without it.
    pub fn with_payload(&self, payload: &Payload) -> Result<Model, ModelError> {
        payload.validate()?;
        let last = ARM_DOF - 1;
        // The end-effector frame is frame 5 = joint-5 frame * Tz(d5) Tx(a5) Rx(alpha5).
        let ee = &self.dh[last];
        let held = LocalBody {
            mass: payload.mass,
            com: ee.transform_point(&Vector3::from(payload.com)),
            inertia: ee.rotation * matrix3(&payload.inertia) * ee.rotation.transpose(),
        };
        let mut out = self.clone();
        out.links[last] = combine(&self.links[last], &held);
        Ok(out)
    }
}

/// Two bodies in one frame as one: mass, centre of mass and inertia about it (kg, m, kg m^2).
fn combine(a: &LocalBody, b: &LocalBody) -> LocalBody {
    let mass = a.mass + b.mass;
    let com = (a.com * a.mass + b.com * b.mass) / mass;
    let shift = |body: &LocalBody| {
        let d = body.com - com;
        (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * body.mass
    };
    LocalBody {
        mass,
        com,
        inertia: a.inertia + shift(a) + b.inertia + shift(b),
    }
}

impl Kinematics {
    /// The system's momentum for the velocities `v` of this snapshot's coordinates (`xi'` for
    /// the Euler chain, `nu` for the floating base): the linear momentum (kg m/s) and the
    /// angular momentum about the system's centre of mass (kg m^2/s), both in world axes.
    pub fn momentum(&self, v: &Vector11) -> Result<(Vector3<f64>, Vector3<f64>), ModelError> {
        check_finite("velocity", v)?;
        let mut twist = Motion::ZERO;
        let mut total = Force::ZERO;
        for j in 0..NDOF {
            twist = twist.add(&self.s[j].scale(v[j]));
            if j >= crate::model::FIRST_BODY_JOINT {
                total = total.add(&self.inertia[j - crate::model::FIRST_BODY_JOINT].mul(&twist));
            }
        }
        let all = &self.composite[0];
        let com = all.h / all.mass;
        Ok((total.lin, total.ang - com.cross(&total.lin)))
    }
}
