//! Top layer: the second-order closed-loop inverse kinematics (13)-(14) (Caccavale, Chiaverini
//! and Siciliano 1997) with the corrected quaternion error (docs/SPEC.md §2), null-space damping of the
//! internal motions, and the CLIK's own reference state `(zeta_r, zeta_r')` integrated at the
//! controller rate.

use nalgebra::{Matrix6, SVector, UnitQuaternion, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use aerial_arm_model::{JacobianZeta, Model, NZETA, split_jacobian, xi_from_zeta_sigma};

use crate::error::ControlError;
use crate::trajectory::Reference;

/// A vector of the controlled variables `zeta = [p_b (m), psi (rad), q (rad)]`.
pub type Zeta = SVector<f64, NZETA>;
/// Roll/pitch `sigma_b = [theta, phi]` (rad) or their rates.
pub type Sigma = SVector<f64, 2>;

/// The roll/pitch signals the CLIK's kinematics use (docs/SPEC.md §2 choice, see `ClikTilt`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TiltInput {
    /// `sigma_b` (rad).
    pub sigma: Sigma,
    /// `sigma_b'` (rad/s).
    pub sigma_dot: Sigma,
    /// `sigma_b''` (rad/s^2).
    pub sigma_ddot: Sigma,
}

/// What one CLIK evaluation gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClikOutput {
    /// `zeta_r` at this sample (m, rad).
    pub zeta: Zeta,
    /// `zeta_r'` (m/s, rad/s).
    pub zeta_dot: Zeta,
    /// `zeta_r''` of eq. (14) (m/s^2, rad/s^2).
    pub zeta_ddot: Zeta,
    /// Position error `e_P = p_e,d - p_e` of the CLIK's kinematics (m), eq. (15).
    pub e_p: Vector3<f64>,
    /// Orientation error `e_O = eta_e eps_d - eta_d eps_e - S(eps_d) eps_e` (docs/SPEC.md §2).
    pub e_o: Vector3<f64>,
    /// Velocity error `v_e,d - v_e` (m/s, rad/s).
    pub v_err: Vector6<f64>,
    /// The CLIK's end-effector orientation, sign-aligned with the reference's.
    pub orientation: UnitQuaternion<f64>,
    /// Estimate of the smallest singular value of `J_zeta` (mixed m, rad) by eight inverse-power
    /// iterations: never below the true value; up to ~1.4x above it on well-conditioned poses,
    /// accurate near a singularity, where it decides the damping.
    pub sigma_min: f64,
}

/// The gains of the CLIK.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClikGains {
    /// `K_p` (1/s^2), position rows then orientation rows.
    pub kp: [f64; 6],
    /// `K_v` (1/s).
    pub kv: [f64; 6],
    /// Null-space damping `k_N` (1/s).
    pub k_n: f64,
    /// Null-space posture stiffness on the joints `k_NP` (1/s^2).
    pub k_np: f64,
    /// Smallest singular value of `J_zeta` below which the inverse is damped.
    pub dls_threshold: f64,
}

/// The CLIK with its reference state.
#[derive(Debug, Clone)]
pub struct Clik {
    model: Model,
    gains: ClikGains,
    zeta: Zeta,
    zeta_dot: Zeta,
    posture: Zeta,
}

/// `J^+ a` and `J^+ J y` by `J^+ = J^T (J J^T + lambda^2 I)^-1`, `lambda = 0` unless `J J^T` is
/// near-singular (damped least squares, Chiaverini 1997): solves with one Cholesky factor.
struct PseudoInverse {
    j: JacobianZeta,
    chol: nalgebra::Cholesky<f64, nalgebra::U6>,
    sigma_min: f64,
}

impl PseudoInverse {
    fn new(j: JacobianZeta, threshold: f64) -> Result<Self, ControlError> {
        let a: Matrix6<f64> = j * j.transpose();
        // Smallest eigenvalue of J J^T by a few inverse-power iterations on its factor; enough
        // to decide whether to damp.
        let lambda_min = match a.cholesky() {
            Some(c) => {
                let mut x = Vector6::repeat(1.0 / 6f64.sqrt());
                let mut est = 0.0;
                for _ in 0..8 {
                    let y = c.solve(&x);
                    let n = y.norm();
                    est = 1.0 / n;
                    x = y / n;
                }
                est
            }
            None => 0.0,
        };
        let damping = (threshold * threshold - lambda_min).max(0.0);
        let chol = (a + Matrix6::identity() * damping)
            .cholesky()
            .ok_or(ControlError::NonFiniteOutput { name: "J_zeta" })?;
        Ok(PseudoInverse {
            j,
            chol,
            sigma_min: lambda_min.max(0.0).sqrt(),
        })
    }

    fn apply(&self, a: &Vector6<f64>) -> Zeta {
        self.j.transpose() * self.chol.solve(a)
    }
}

/// The orientation error of docs/SPEC.md §2 (the paper's (15) has the wrong sign):
/// `e_O = eta_e eps_d - eta_d eps_e - S(eps_d) eps_e`, the vector part of `q_d q_e^-1`, with the
/// actual quaternion's sign aligned to the desired one's (`q` and `-q` are the same rotation).
/// Returns `e_O` and the sign-aligned actual quaternion.
pub fn orientation_error(
    qd: &UnitQuaternion<f64>,
    qe: &UnitQuaternion<f64>,
) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let qe = if qe.coords.dot(&qd.coords) < 0.0 {
        UnitQuaternion::new_unchecked(-qe.into_inner())
    } else {
        *qe
    };
    let (eta_d, eps_d) = (qd.w, qd.imag());
    let (eta_e, eps_e) = (qe.w, qe.imag());
    (eps_d * eta_e - eps_e * eta_d - eps_d.cross(&eps_e), qe)
}

impl Clik {
    /// A CLIK on `model`'s kinematics, at rest at `zeta0`, which is also the posture the
    /// null-space term pulls the joints back to.
    pub fn new(model: Model, gains: ClikGains, zeta0: Zeta) -> Self {
        Clik {
            model,
            gains,
            zeta: zeta0,
            zeta_dot: Zeta::zeros(),
            posture: zeta0,
        }
    }

    /// The reference state `(zeta_r, zeta_r')`.
    pub fn state(&self) -> (Zeta, Zeta) {
        (self.zeta, self.zeta_dot)
    }

    /// Restarts at rest at `zeta0` (also the new posture).
    pub fn reset(&mut self, zeta0: Zeta) {
        self.zeta = zeta0;
        self.zeta_dot = Zeta::zeros();
        self.posture = zeta0;
    }

    /// Overwrites the reference state (for state restore).
    pub fn set_state(&mut self, zeta: Zeta, zeta_dot: Zeta, posture: Zeta) {
        self.zeta = zeta;
        self.zeta_dot = zeta_dot;
        self.posture = posture;
    }

    /// The posture of the null-space term.
    pub fn posture(&self) -> Zeta {
        self.posture
    }

    /// Eq. (14) at the current reference state:
    /// `zeta_r'' = J+ (v_d' + K_v (v_d - v_e) + K_p e - J_zeta' zeta_r' - J_sigma sigma'' -
    /// J_sigma' sigma') + (I - J+ J)(-k_N zeta_r' - k_NP W (zeta_r - zeta_0))`, with the
    /// kinematics evaluated at `(zeta_r, sigma)`.
    pub fn evaluate(&self, r: &Reference, tilt: &TiltInput) -> Result<ClikOutput, ControlError> {
        let g = &self.gains;
        let xi = xi_from_zeta_sigma(&self.zeta, &tilt.sigma);
        let xi_dot = xi_from_zeta_sigma(&self.zeta_dot, &tilt.sigma_dot);
        let kin = self.model.kinematics(&xi)?;
        let (jz, js) = split_jacobian(&kin.jacobian());
        let (jzd, jsd) = split_jacobian(&kin.jacobian_dot(&xi_dot)?);
        let pose = kin.end_effector_pose();

        let e_p = r.position - pose.translation;
        let (e_o, qe) = orientation_error(&r.orientation, &pose.quaternion());

        let v_e = jz * self.zeta_dot + js * tilt.sigma_dot;
        let mut v_d = Vector6::zeros();
        v_d.fixed_rows_mut::<3>(0).copy_from(&r.velocity);
        v_d.fixed_rows_mut::<3>(3).copy_from(&r.angular_velocity);
        let mut a_d = Vector6::zeros();
        a_d.fixed_rows_mut::<3>(0).copy_from(&r.acceleration);
        a_d.fixed_rows_mut::<3>(3)
            .copy_from(&r.angular_acceleration);
        let mut e = Vector6::zeros();
        e.fixed_rows_mut::<3>(0).copy_from(&e_p);
        e.fixed_rows_mut::<3>(3).copy_from(&e_o);
        let v_err = v_d - v_e;

        let a_cmd =
            a_d + Vector6::from(g.kv).component_mul(&v_err) + Vector6::from(g.kp).component_mul(&e)
                - jzd * self.zeta_dot
                - js * tilt.sigma_ddot
                - jsd * tilt.sigma_dot;
        let pinv = PseudoInverse::new(jz, g.dls_threshold)?;
        let mut y = -self.zeta_dot * g.k_n;
        // The posture pull acts on the arm joints only (zeta[4..9]).
        for k in 4..NZETA {
            y[k] -= g.k_np * (self.zeta[k] - self.posture[k]);
        }
        let zeta_ddot = pinv.apply(&a_cmd) + y - pinv.apply(&(jz * y));
        if zeta_ddot.iter().any(|x| !x.is_finite()) {
            return Err(ControlError::NonFiniteOutput { name: "zeta_r''" });
        }
        Ok(ClikOutput {
            zeta: self.zeta,
            zeta_dot: self.zeta_dot,
            zeta_ddot,
            e_p,
            e_o,
            v_err,
            orientation: qe,
            sigma_min: pinv.sigma_min,
        })
    }

    /// Integrates the reference state over one period `h` (s) under constant `zeta_r''`
    /// (exact for a piecewise-constant acceleration).
    pub fn advance(&mut self, zeta_ddot: &Zeta, h: f64) {
        (self.zeta, self.zeta_dot) = self.advanced(zeta_ddot, h);
    }

    /// `(zeta_r, zeta_r')` after [`Clik::advance`] by `h` (s) at `zeta_r''`, without advancing.
    pub fn advanced(&self, zeta_ddot: &Zeta, h: f64) -> (Zeta, Zeta) {
        (
            self.zeta + (self.zeta_dot * h + zeta_ddot * (0.5 * h * h)),
            self.zeta_dot + zeta_ddot * h,
        )
    }
}
