//! The vehicle-arm system as a fixed-base chain of 11 one-DOF joints (docs/SPEC.md §1):
//! prismatic world x, y, z (`p_b`); revolute z (`psi`), y (`theta`), x (`phi`) with the vehicle's
//! inertia on the last; then the 5 revolute DH joints of the arm. In these coordinates the
//! generalised coordinates are exactly the paper's `xi = [p_b, phi_b, q]`, so CRBA gives
//! `M(xi)` and RNEA gives `C(xi, xi') xi' + g(xi)` of eq. (10) without coding `T(phi)`.
//!
//! All spatial vectors are referred to the vehicle centre of mass `p_b` with world-aligned axes:
//! the bodies are within 0.3 m of it, which keeps the parallel-axis terms small and the
//! badly conditioned mass matrix (cond ~ 5e5) accurate wherever the vehicle flies.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::error::ModelError;
use crate::kinematics::{Pose, dh_fixed, rot_x, rot_y, rot_z, rotation_zyx_sc};
use crate::params::{ARM_DOF, Params, matrix3};
use crate::spatial::{Force, Motion, SpatialInertia};

/// Number of generalised coordinates `6 + n` = 11.
pub const NDOF: usize = 6 + ARM_DOF;
/// Number of controlled variables `zeta = [p_b, psi, q]`, `n + 4` = 9.
pub const NZETA: usize = 4 + ARM_DOF;

/// A vector of generalised coordinates, velocities, accelerations or forces, ordered as
/// `xi = [p_b (m), phi_b = (psi, theta, phi) (rad), q (rad)]`.
pub type Vector11 = SVector<f64, NDOF>;
/// An 11x11 matrix in the coordinates `xi` (mass matrix: kg, kg m, kg m^2 by block).
pub type Matrix11 = SMatrix<f64, NDOF, NDOF>;
/// A 6x11 end-effector Jacobian: rows `[p_e' (m/s); omega_e (rad/s)]`, columns `xi'`.
pub type Jacobian = SMatrix<f64, 6, NDOF>;
/// The 6x9 Jacobian `J_zeta` of eq. (9).
pub type JacobianZeta = SMatrix<f64, 6, NZETA>;
/// The 6x2 Jacobian `J_sigma` of eq. (9).
pub type JacobianSigma = SMatrix<f64, 6, 2>;

/// Indices into `xi`.
pub mod index {
    /// Vehicle position `p_b` (m): `xi[0..3]`.
    pub const P_B: std::ops::Range<usize> = 0..3;
    /// Yaw `psi` (rad).
    pub const PSI: usize = 3;
    /// Pitch `theta` (rad).
    pub const THETA: usize = 4;
    /// Roll `phi` (rad).
    pub const PHI: usize = 5;
    /// Euler angles `phi_b = [psi, theta, phi]` (rad): `xi[3..6]`.
    pub const PHI_B: std::ops::Range<usize> = 3..6;
    /// Arm joints `q` (rad): `xi[6..11]`.
    pub const Q: std::ops::Range<usize> = 6..11;
    /// The controlled variables `zeta = [p_b, psi, q]` of eq. (9), as indices into `xi`.
    pub const ZETA: [usize; 9] = [0, 1, 2, 3, 6, 7, 8, 9, 10];
    /// The intermediate inputs `sigma_b = [theta, phi]` of eq. (9), as indices into `xi`.
    pub const SIGMA: [usize; 2] = [4, 5];
}

/// Configurations with `|cos(theta)|` at or below this are rejected as Euler-singular: there the
/// mass matrix's condition number exceeds ~1e12 and `T(phi)` of eq. (8) loses rank.
pub const MIN_COS_PITCH: f64 = 1e-3;

/// Number of bodies with mass: the vehicle (on joint `phi`) and the 5 arm links.
const NBODY: usize = 1 + ARM_DOF;

/// Number of columns of [`Kinematics::mass_regressor`]: the vehicle, the five links, a payload.
pub const MASS_PARAMETERS: usize = NBODY + 1;
/// Joint index carrying body 0 (the vehicle).
pub(crate) const FIRST_BODY_JOINT: usize = 5;

/// How the vehicle is attached to the world: the first six columns of the chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Base {
    /// The paper's coordinates: prismatic world x, y, z and revolute ZYX Euler joints, each
    /// moving the next (`xi' = [p_b', phi_b', q']`).
    Euler,
    /// A free-flyer (Pinocchio's `JointModelFreeFlyer`): the body twist `[v_b; omega_b]` in
    /// vehicle axes, all six axes fixed in the vehicle (`nu = [v_b, omega_b, q']`).
    FreeFlyer,
}

impl Base {
    /// Whether column `j` is a free-flyer axis: fixed in the vehicle, so its contribution to
    /// the spatial acceleration is `S_j nu_j'` with no velocity-product term
    /// (`d/dt (X V^b) = X V^b' + V x V = X V^b'`).
    #[inline]
    fn fixed_axes(self, j: usize) -> bool {
        self == Base::FreeFlyer && j <= FIRST_BODY_JOINT
    }
}

/// Mass properties of one body in the frame of the joint that carries it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LocalBody {
    pub(crate) mass: f64,
    /// Centre of mass in the joint frame (m).
    pub(crate) com: Vector3<f64>,
    /// Inertia about the centre of mass, joint-frame axes (kg m^2).
    pub(crate) inertia: Matrix3<f64>,
}

/// The rigid-body model. Build it once from validated [`Params`]; every evaluation is pure.
#[derive(Debug, Clone)]
pub struct Model {
    params: Params,
    vehicle: LocalBody,
    pub(crate) links: [LocalBody; ARM_DOF],
    arm_base: Pose,
    pub(crate) dh: [Pose; ARM_DOF],
    /// `(sin alpha_i, cos alpha_i)` of each DH row, for the fast `R Rx(alpha)` of the chain.
    dh_alpha: [(f64, f64); ARM_DOF],
    theta_offset: [f64; ARM_DOF],
    gravity: f64,
}

/// `R Rz(q)` from `(sin q, cos q)`: a combination of the first two columns.
#[inline]
fn mul_rot_z(r: &Matrix3<f64>, (s, c): (f64, f64)) -> Matrix3<f64> {
    let (c0, c1) = (r.column(0), r.column(1));
    Matrix3::from_columns(&[c0 * c + c1 * s, c1 * c - c0 * s, r.column(2).into_owned()])
}

/// `R Rx(alpha)` from `(sin alpha, cos alpha)`: a combination of the last two columns.
#[inline]
fn mul_rot_x(r: &Matrix3<f64>, (s, c): (f64, f64)) -> Matrix3<f64> {
    let (c1, c2) = (r.column(1), r.column(2));
    Matrix3::from_columns(&[r.column(0).into_owned(), c1 * c + c2 * s, c2 * c - c1 * s])
}

/// Returns an error naming the first non-finite element of `v`.
pub(crate) fn check_finite<const N: usize>(
    quantity: &'static str,
    v: &SVector<f64, N>,
) -> Result<(), ModelError> {
    ensure_finite(quantity, v.as_slice())
}

/// Returns [`ModelError::NonFinite`] naming the first non-finite element of `v`.
pub fn ensure_finite(quantity: &'static str, v: &[f64]) -> Result<(), ModelError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(ModelError::NonFinite {
            quantity,
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}

impl Model {
    /// Builds the model; fails with [`ModelError::InvalidParameter`] on a parameter set that is
    /// not physical (non-positive mass, non-positive-definite inertia, non-finite values, ...).
    pub fn new(params: Params) -> Result<Self, ModelError> {
        params.validate()?;
        let vehicle = LocalBody {
            mass: params.vehicle_mass,
            com: Vector3::zeros(),
            inertia: matrix3(&params.vehicle_inertia),
        };
        let mut links = [vehicle; ARM_DOF];
        let mut dh = [Pose::identity(); ARM_DOF];
        let mut dh_alpha = [(0.0, 1.0); ARM_DOF];
        let mut theta_offset = [0.0; ARM_DOF];
        for (k, l) in params.links.iter().enumerate() {
            // Frame i = (joint frame after Rz(q_i)) * Tz(d) Tx(a) Rx(alpha): move the link's
            // mass properties from frame i into the joint frame once, here.
            let fixed = dh_fixed(l.dh.a, l.dh.alpha, l.dh.d);
            let i_local = matrix3(&l.inertia);
            links[k] = LocalBody {
                mass: l.mass,
                com: fixed.transform_point(&Vector3::from(l.com)),
                inertia: fixed.rotation * i_local * fixed.rotation.transpose(),
            };
            dh[k] = fixed;
            dh_alpha[k] = l.dh.alpha.sin_cos();
            theta_offset[k] = l.dh.theta_offset;
        }
        let [roll, pitch, yaw] = params.arm_base_rpy;
        let arm_base = Pose {
            rotation: rot_z(yaw) * rot_y(pitch) * rot_x(roll),
            translation: params.arm_base_position(),
        };
        Ok(Model {
            gravity: params.gravity,
            params,
            vehicle,
            links,
            arm_base,
            dh,
            dh_alpha,
            theta_offset,
        })
    }

    /// The parameters the model was built from.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Evaluates the kinematics of the chain at `xi`: everything the dynamics and the Jacobians
    /// need at this configuration, computed once. Fails on non-finite `xi` or at the Euler
    /// singularity (`|cos theta| <= MIN_COS_PITCH`).
    pub fn kinematics(&self, xi: &Vector11) -> Result<Kinematics, ModelError> {
        Self::validate(xi)?;
        Ok(self.kinematics_unchecked(xi))
    }

    /// The checks of [`Model::kinematics`]: finite, away from the Euler singularity.
    fn validate(xi: &Vector11) -> Result<(), ModelError> {
        check_finite("xi", xi)?;
        let theta = xi[index::THETA];
        let cos_theta = theta.cos().abs();
        if cos_theta <= MIN_COS_PITCH {
            return Err(ModelError::EulerSingularity {
                theta,
                cos_theta,
                limit: MIN_COS_PITCH,
            });
        }
        Ok(())
    }

    #[inline]
    fn kinematics_unchecked(&self, xi: &Vector11) -> Kinematics {
        // Eq. (1) and eq. (8) from one evaluation of the Euler angles' sines and cosines.
        let (sps, cps) = xi[3].sin_cos();
        let (sth, cth) = xi[4].sin_cos();
        let (sph, cph) = xi[5].sin_cos();
        let r_b = rotation_zyx_sc((sps, cps), (sth, cth), (sph, cph));
        let mut s = [Motion::ZERO; NDOF];
        for (k, axis) in [Vector3::x(), Vector3::y(), Vector3::z()]
            .iter()
            .enumerate()
        {
            s[k] = Motion {
                ang: Vector3::zeros(),
                lin: *axis,
            };
        }
        // Eq. (8): the Euler joints' world axes are the columns of T(phi); they pass through p_b.
        let t_axes = [
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(-sps, cps, 0.0),
            Vector3::new(cps * cth, sps * cth, -sth),
        ];
        for (k, axis) in t_axes.iter().enumerate() {
            s[3 + k] = Motion {
                ang: *axis,
                lin: Vector3::zeros(),
            };
        }
        let p_b = Vector3::new(xi[0], xi[1], xi[2]);
        let q = SVector::<f64, ARM_DOF>::from_fn(|k, _| xi[6 + k]);
        self.chain(Base::Euler, p_b, r_b, s, &q)
    }

    /// The kinematic snapshot for a base whose first six motion subspaces `s[0..6]` are given
    /// (the Euler chain's joints, or the free-flyer's body axes): the vehicle's and the links'
    /// spatial inertias, the arm's joint axes and frames, the composite inertias.
    #[inline]
    pub(crate) fn chain(
        &self,
        base: Base,
        p_b: Vector3<f64>,
        r_b: Matrix3<f64>,
        mut s: [Motion; NDOF],
        q: &SVector<f64, ARM_DOF>,
    ) -> Kinematics {
        let mut inertia = [SpatialInertia::ZERO; NBODY];
        inertia[0] = SpatialInertia::from_body(
            self.vehicle.mass,
            &Vector3::zeros(),
            &(r_b * self.vehicle.inertia * r_b.transpose()),
        );
        let mut frames = [Pose::identity(); ARM_DOF + 1];
        // Frame 0 of the arm, relative to p_b in world axes.
        let mut frame = Pose {
            rotation: r_b * self.arm_base.rotation,
            translation: r_b * self.arm_base.translation,
        };
        frames[0] = frame;
        for k in 0..ARM_DOF {
            let axis = frame.rotation.column(2).into_owned();
            s[6 + k] = Motion {
                ang: axis,
                lin: frame.translation.cross(&axis),
            };
            let joint = Pose {
                rotation: mul_rot_z(&frame.rotation, (q[k] + self.theta_offset[k]).sin_cos()),
                translation: frame.translation,
            };
            let body = &self.links[k];
            inertia[1 + k] = SpatialInertia::from_body(
                body.mass,
                &joint.transform_point(&body.com),
                &(joint.rotation * body.inertia * joint.rotation.transpose()),
            );
            // Frame i = joint frame * Tz(d) Tx(a) Rx(alpha).
            frame = Pose {
                rotation: mul_rot_x(&joint.rotation, self.dh_alpha[k]),
                translation: joint.transform_point(&self.dh[k].translation),
            };
            frames[k + 1] = frame;
        }
        let mut composite = [SpatialInertia::ZERO; NBODY];
        composite[NBODY - 1] = inertia[NBODY - 1];
        for b in (0..NBODY - 1).rev() {
            composite[b] = composite[b + 1].add(&inertia[b]);
        }
        Kinematics {
            base,
            p_b,
            r_b,
            s,
            inertia,
            composite,
            frames,
            gravity: self.gravity,
        }
    }

    /// Mass matrix `M(xi)` of eq. (10), by CRBA (kg, kg m, kg m^2 by block).
    pub fn mass_matrix(&self, xi: &Vector11) -> Result<Matrix11, ModelError> {
        Self::validate(xi)?;
        Ok(self.kinematics_unchecked(xi).mass_matrix())
    }

    /// `C(xi, xi') xi' + g(xi)` of eq. (10) by RNEA with zero acceleration (N, N m).
    pub fn bias_forces(&self, xi: &Vector11, xi_dot: &Vector11) -> Result<Vector11, ModelError> {
        Self::validate(xi)?;
        self.kinematics_unchecked(xi).bias_forces(xi_dot)
    }

    /// Gravity vector `g(xi)` of eq. (10) (N, N m).
    pub fn gravity_forces(&self, xi: &Vector11) -> Result<Vector11, ModelError> {
        Ok(self.kinematics(xi)?.gravity_forces())
    }

    /// Inverse dynamics `M xi'' + C xi' + g` (RNEA) (N, N m).
    pub fn inverse_dynamics(
        &self,
        xi: &Vector11,
        xi_dot: &Vector11,
        xi_ddot: &Vector11,
    ) -> Result<Vector11, ModelError> {
        self.kinematics(xi)?.inverse_dynamics(xi_dot, xi_ddot)
    }

    /// Forward dynamics `xi'' = M^-1 (u - C xi' - g - d)` of eq. (10) (m/s^2, rad/s^2), with the
    /// generalised input `u` of eq. (11) and disturbance `d` (N, N m).
    pub fn forward_dynamics(
        &self,
        xi: &Vector11,
        xi_dot: &Vector11,
        u: &Vector11,
        d: &Vector11,
    ) -> Result<Vector11, ModelError> {
        // Validate, then build the (large) kinematic snapshot in place rather than moving it
        // through a Result: this is the plant's inner loop.
        Self::validate(xi)?;
        self.kinematics_unchecked(xi).forward_dynamics(xi_dot, u, d)
    }

    /// Arm direct kinematics in the body frame: the poses of DH frames 0..5 relative to the
    /// vehicle body frame `Sigma_b`, for joint angles `q` (rad). Frame 5 is the end effector, so
    /// `frames[5]` gives `p_eb^b` and `R_e^b` of eqs. (2)-(3).
    pub fn arm_frames(&self, q: &SVector<f64, ARM_DOF>) -> Result<[Pose; ARM_DOF + 1], ModelError> {
        check_finite("q", q)?;
        let mut frames = [self.arm_base; ARM_DOF + 1];
        for k in 0..ARM_DOF {
            let joint = Pose {
                rotation: frames[k].rotation * rot_z(q[k] + self.theta_offset[k]),
                translation: frames[k].translation,
            };
            frames[k + 1] = joint.compose(&self.dh[k]);
        }
        Ok(frames)
    }

    /// Eqs. (2)-(3): end-effector pose `(p_e, R_e)` in the world frame (m).
    pub fn end_effector_pose(&self, xi: &Vector11) -> Result<Pose, ModelError> {
        Ok(self.kinematics(xi)?.end_effector_pose())
    }

    /// Total mechanical energy `T + U` (J) with `U` zero at world z = 0.
    pub fn energy(&self, xi: &Vector11, xi_dot: &Vector11) -> Result<f64, ModelError> {
        let k = self.kinematics(xi)?;
        Ok(k.kinetic_energy(xi_dot)? + k.potential_energy())
    }
}

/// The kinematic snapshot of the chain at one configuration `xi`, from [`Model::kinematics`].
/// Spatial quantities are referred to `p_b` with world-aligned axes. All dynamics and Jacobians
/// at that configuration are methods here, so that one configuration is evaluated once.
#[derive(Debug, Clone)]
pub struct Kinematics {
    pub(crate) base: Base,
    pub(crate) p_b: Vector3<f64>,
    pub(crate) r_b: Matrix3<f64>,
    /// Joint motion subspaces (world axes, about p_b).
    pub(crate) s: [Motion; NDOF],
    /// Body spatial inertias about p_b: vehicle, links 1..5.
    pub(crate) inertia: [SpatialInertia; NBODY],
    /// Composite inertias: `composite[b]` = sum of bodies `b..`.
    pub(crate) composite: [SpatialInertia; NBODY],
    /// Arm DH frames 0..5 relative to p_b, world axes.
    pub(crate) frames: [Pose; ARM_DOF + 1],
    pub(crate) gravity: f64,
}

impl Kinematics {
    /// Composite inertia of the subtree moved by joint `j`.
    #[inline]
    fn composite_of_joint(&self, j: usize) -> &SpatialInertia {
        &self.composite[j.saturating_sub(FIRST_BODY_JOINT)]
    }

    /// Vehicle orientation `R_b` of eq. (1).
    pub fn vehicle_rotation(&self) -> &Matrix3<f64> {
        &self.r_b
    }

    /// Mass matrix `M(xi)` by the composite-rigid-body algorithm (Featherstone 2008, §6.2):
    /// `M_ij = S_i^T I^c_j S_j` for `i <= j` in a chain.
    pub fn mass_matrix(&self) -> Matrix11 {
        let mut m = Matrix11::zeros();
        for j in 0..NDOF {
            let f = self.composite_of_joint(j).mul(&self.s[j]);
            for i in 0..=j {
                let mij = self.s[i].dot(&f);
                m[(i, j)] = mij;
                m[(j, i)] = mij;
            }
        }
        m
    }

    /// Gravity vector `g(xi)` (N, N m): `g_j = S_j^T I^c_j a_0` with `a_0 = [0; 0, 0, g0]`.
    pub fn gravity_forces(&self) -> Vector11 {
        let a0 = Motion {
            ang: Vector3::zeros(),
            lin: Vector3::new(0.0, 0.0, self.gravity),
        };
        Vector11::from_fn(|j, _| self.s[j].dot(&self.composite_of_joint(j).mul(&a0)))
    }

    /// Recursive Newton-Euler (Featherstone 2008, §5.3) in world coordinates:
    /// `M xi'' + C xi' + (g if with_gravity)`.
    fn rnea(&self, qd: &Vector11, qdd: &Vector11, with_gravity: bool) -> Vector11 {
        let (v, a) = self.body_motions(qd, qdd, with_gravity);
        let f: [Force; NBODY] = std::array::from_fn(|b| {
            let inertia = &self.inertia[b];
            inertia
                .mul(&a[b])
                .add(&v[b].cross_force(&inertia.mul(&v[b])))
        });
        let mut tau = Vector11::zeros();
        let mut total = Force::ZERO;
        for j in (0..NDOF).rev() {
            if j >= FIRST_BODY_JOINT {
                total = total.add(&f[j - FIRST_BODY_JOINT]);
            }
            tau[j] = self.s[j].dot(&total);
        }
        tau
    }

    /// Inverse dynamics `M xi'' + C xi' + g` (N, N m).
    pub fn inverse_dynamics(
        &self,
        xi_dot: &Vector11,
        xi_ddot: &Vector11,
    ) -> Result<Vector11, ModelError> {
        check_finite("xi_dot", xi_dot)?;
        check_finite("xi_ddot", xi_ddot)?;
        Ok(self.rnea(xi_dot, xi_ddot, true))
    }

    /// The regressor of the dynamics (10) in the bodies' masses (Slotine and Li 1987, with the
    /// parameters restricted to masses): column `b` is `M_b xi'' + C_b xi' + g_b`, the
    /// generalised force that one kilogram more of body `b` at its centre of mass needs (the
    /// body's rotational inertia unchanged), for the vehicle (`b = 0`), the links 1..5, and a
    /// point mass at `point` in the end-effector frame (the last column: a payload) (N/kg,
    /// N m/kg). The dynamics with masses `m_b + dm_b` are the dynamics with `m_b` plus
    /// `Y dm`. Fails on non-finite velocities or accelerations.
    pub fn mass_regressor(
        &self,
        xi_dot: &Vector11,
        xi_ddot: &Vector11,
        point: &Vector3<f64>,
    ) -> Result<SMatrix<f64, NDOF, MASS_PARAMETERS>, ModelError> {
        check_finite("xi_dot", xi_dot)?;
        check_finite("xi_ddot", xi_ddot)?;
        let (v, a) = self.body_motions(xi_dot, xi_ddot, true);
        let mut y = SMatrix::<f64, NDOF, MASS_PARAMETERS>::zeros();
        let zero = Matrix3::zeros();
        for col in 0..MASS_PARAMETERS {
            let (b, c) = if col < NBODY {
                let body = &self.inertia[col];
                (col, body.h / body.mass)
            } else {
                (NBODY - 1, self.frames[ARM_DOF].transform_point(point))
            };
            let unit = SpatialInertia::from_body(1.0, &c, &zero);
            let f = unit.mul(&a[b]).add(&v[b].cross_force(&unit.mul(&v[b])));
            // The force acts on the chain through every joint up to the one that moves b.
            for j in 0..=FIRST_BODY_JOINT + b {
                y[(j, col)] = self.s[j].dot(&f);
            }
        }
        Ok(y)
    }

    /// The spatial velocity and acceleration (with gravity as a base acceleration when
    /// `with_gravity`) of every body: the forward pass of the RNEA.
    fn body_motions(
        &self,
        qd: &Vector11,
        qdd: &Vector11,
        with_gravity: bool,
    ) -> ([Motion; NBODY], [Motion; NBODY]) {
        let mut v = Motion::ZERO;
        let mut a = Motion {
            ang: Vector3::zeros(),
            lin: Vector3::new(0.0, 0.0, if with_gravity { self.gravity } else { 0.0 }),
        };
        let (mut vs, mut as_) = ([Motion::ZERO; NBODY], [Motion::ZERO; NBODY]);
        for j in 0..NDOF {
            let vj = self.s[j].scale(qd[j]);
            v = v.add(&vj);
            a = a.add(&self.s[j].scale(qdd[j]));
            if !self.base.fixed_axes(j) {
                // S_j' q_j' = v_j x S_j q_j (Featherstone 2008, eq. 2.39 and §5.3).
                a = a.add(&v.cross_motion(&vj));
            }
            if j >= FIRST_BODY_JOINT {
                vs[j - FIRST_BODY_JOINT] = v;
                as_[j - FIRST_BODY_JOINT] = a;
            }
        }
        (vs, as_)
    }

    /// `C(xi, xi') xi' + g(xi)` (N, N m): RNEA with zero acceleration.
    pub fn bias_forces(&self, xi_dot: &Vector11) -> Result<Vector11, ModelError> {
        check_finite("xi_dot", xi_dot)?;
        Ok(self.rnea(xi_dot, &Vector11::zeros(), true))
    }

    /// `C(xi, xi') xi'` alone (N, N m): RNEA with zero acceleration and no gravity.
    pub fn coriolis_forces(&self, xi_dot: &Vector11) -> Result<Vector11, ModelError> {
        check_finite("xi_dot", xi_dot)?;
        Ok(self.rnea(xi_dot, &Vector11::zeros(), false))
    }

    /// The Coriolis/centrifugal matrix `C(xi, xi')` built from the Christoffel symbols of `M`
    /// (the choice that makes `M' - 2C` skew-symmetric). `h(v) = C(xi, v) v` is a quadratic form
    /// in `v` whose coefficients are the Christoffel symbols; its polarisation
    /// `B(x, y) = (h(x + y) - h(x - y)) / 4` gives column `j` as `C e_j = B(e_j, xi')`.
    pub fn coriolis_matrix(&self, xi_dot: &Vector11) -> Result<Matrix11, ModelError> {
        check_finite("xi_dot", xi_dot)?;
        let zero = Vector11::zeros();
        // Scale e_j to the size of xi' so that the polarisation does not lose digits.
        let scale = xi_dot.norm().max(f64::MIN_POSITIVE.sqrt());
        let mut c = Matrix11::zeros();
        for j in 0..NDOF {
            let mut x = Vector11::zeros();
            x[j] = scale;
            let plus = self.rnea(&(x + xi_dot), &zero, false);
            let minus = self.rnea(&(x - xi_dot), &zero, false);
            c.set_column(j, &((plus - minus) / (4.0 * scale)));
        }
        Ok(c)
    }

    /// Forward dynamics `xi'' = M^-1 (u - C xi' - g - d)` of eq. (10) (m/s^2, rad/s^2), by CRBA,
    /// RNEA and a Cholesky solve.
    pub fn forward_dynamics(
        &self,
        xi_dot: &Vector11,
        u: &Vector11,
        d: &Vector11,
    ) -> Result<Vector11, ModelError> {
        check_finite("u", u)?;
        check_finite("d", d)?;
        let rhs = u - self.bias_forces(xi_dot)? - d;
        let chol = self
            .mass_matrix()
            .cholesky()
            .ok_or(ModelError::SingularMassMatrix)?;
        Ok(chol.solve(&rhs))
    }

    /// Kinetic energy `1/2 xi'^T M xi'` (J), as the sum over bodies of `1/2 V^T I V`.
    pub fn kinetic_energy(&self, xi_dot: &Vector11) -> Result<f64, ModelError> {
        check_finite("xi_dot", xi_dot)?;
        let mut v = Motion::ZERO;
        let mut t = 0.0;
        for j in 0..NDOF {
            v = v.add(&self.s[j].scale(xi_dot[j]));
            if j >= FIRST_BODY_JOINT {
                t += 0.5 * v.dot(&self.inertia[j - FIRST_BODY_JOINT].mul(&v));
            }
        }
        Ok(t)
    }

    /// Potential energy `U = g0 sum_k m_k z_k` (J), zero at world z = 0.
    pub fn potential_energy(&self) -> f64 {
        let all = &self.composite[0];
        self.gravity * (all.mass * self.p_b.z + all.h.z)
    }

    /// Position of the system's centre of mass in the world frame (m).
    pub fn centre_of_mass(&self) -> Vector3<f64> {
        let all = &self.composite[0];
        self.p_b + all.h / all.mass
    }

    /// Eqs. (2)-(3): end-effector pose `p_e = p_b + R_b p_eb^b`, `R_e = R_b R_e^b` (world; m).
    pub fn end_effector_pose(&self) -> Pose {
        let ee = &self.frames[ARM_DOF];
        Pose {
            rotation: ee.rotation,
            translation: self.p_b + ee.translation,
        }
    }

    /// DH frame `k` (0 = arm base, 5 = end effector) in the world frame.
    pub fn arm_frame(&self, k: usize) -> Option<Pose> {
        self.frames.get(k).map(|f| Pose {
            rotation: f.rotation,
            translation: self.p_b + f.translation,
        })
    }

    /// The end-effector geometric Jacobian in the coordinates `xi`: `v_e = [p_e'; omega_e] =
    /// J xi'`. Its columns are those of `[J_b T_A(phi_b), J_eb]` of eqs. (7)-(9); the Euler
    /// columns come out as `J_b T_A` because the chain's Euler axes are the columns of `T(phi)`.
    pub fn jacobian(&self) -> Jacobian {
        let r_e = self.frames[ARM_DOF].translation;
        let mut j = Jacobian::zeros();
        for (k, s) in self.s.iter().enumerate() {
            let lin = s.lin + s.ang.cross(&r_e);
            j.fixed_view_mut::<3, 1>(0, k).copy_from(&lin);
            j.fixed_view_mut::<3, 1>(3, k).copy_from(&s.ang);
        }
        j
    }

    /// Time derivative `J'(xi, xi')` of [`Kinematics::jacobian`] (1/s, m/s per unit rate), exact:
    /// each motion subspace moves as `S_k' = V_k x S_k` (Featherstone 2008, eq. 2.39) and the
    /// end-effector point moves with `p_e'`.
    pub fn jacobian_dot(&self, xi_dot: &Vector11) -> Result<Jacobian, ModelError> {
        check_finite("xi_dot", xi_dot)?;
        let r_e = self.frames[ARM_DOF].translation;
        let mut vel = [Motion::ZERO; NDOF];
        let mut v = Motion::ZERO;
        for k in 0..NDOF {
            v = v.add(&self.s[k].scale(xi_dot[k]));
            vel[k] = v;
        }
        if let Base::FreeFlyer = self.base {
            // The free-flyer's axes are fixed in the vehicle: they all move with its velocity.
            let vehicle = vel[FIRST_BODY_JOINT];
            vel[..FIRST_BODY_JOINT].fill(vehicle);
        }
        let pe_dot = v.lin + v.ang.cross(&r_e);
        let mut jd = Jacobian::zeros();
        for (k, (s, vk)) in self.s.iter().zip(vel.iter()).enumerate() {
            let sd = vk.cross_motion(s);
            let lin = sd.lin + sd.ang.cross(&r_e) + s.ang.cross(&pe_dot);
            jd.fixed_view_mut::<3, 1>(0, k).copy_from(&lin);
            jd.fixed_view_mut::<3, 1>(3, k).copy_from(&sd.ang);
        }
        Ok(jd)
    }
}

/// Splits a 6x11 Jacobian (or its derivative) into `J_zeta` (columns `p_b, psi, q`) and
/// `J_sigma` (columns `theta, phi`) of eq. (9).
pub fn split_jacobian(j: &Jacobian) -> (JacobianZeta, JacobianSigma) {
    let jz = JacobianZeta::from_fn(|r, c| j[(r, index::ZETA[c])]);
    let js = JacobianSigma::from_fn(|r, c| j[(r, index::SIGMA[c])]);
    (jz, js)
}

/// Assembles `xi` from `zeta = [p_b, psi, q]` and `sigma_b = [theta, phi]`.
pub fn xi_from_zeta_sigma(zeta: &SVector<f64, NZETA>, sigma: &SVector<f64, 2>) -> Vector11 {
    let mut xi = Vector11::zeros();
    for (k, &i) in index::ZETA.iter().enumerate() {
        xi[i] = zeta[k];
    }
    for (k, &i) in index::SIGMA.iter().enumerate() {
        xi[i] = sigma[k];
    }
    xi
}

/// Extracts `(zeta, sigma_b)` from `xi`.
pub fn zeta_sigma_from_xi(xi: &Vector11) -> (SVector<f64, NZETA>, SVector<f64, 2>) {
    (
        SVector::from_fn(|k, _| xi[index::ZETA[k]]),
        SVector::from_fn(|k, _| xi[index::SIGMA[k]]),
    )
}
