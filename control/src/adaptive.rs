//! Adaptive compensation (33)-(37) and the inner-loop Lyapunov function (40)-(42).
//!
//! `delta_hat = Lambda(xi) chi_hat` with a block-diagonal RBF regressor: every one of the 11
//! channels of `xi` has its own weights on one shared set of radial basis functions
//! `lambda_h(xi) = exp(-||x(xi) - c_h||^2 / (2 sigma^2))` (eq. 36, with the square the paper
//! drops), where `x(xi)` is the vehicle position `p_b` (m): the case-study path moves the vehicle
//! 6 m and the attitude and joints little, so `p_b` is the coordinate that tells apart the places
//! where the uncertainty differs. An optional constant basis function (`bias_term`) captures the
//! part of the uncertainty that is the same everywhere, such as the bias the measurement noise's
//! non-zero mean puts on the tilt. Update law (37): `chi_hat' = (1/beta) Lambda^T B^T Q z`.

use nalgebra::{Matrix2, Vector3};
use serde::{Deserialize, Serialize};

use aerial_arm_model::{NDOF, Vector11};

use crate::trajectory::CaseStudy;

/// The RBF network's centres and width (SPEC §2: not given by the paper; chosen here).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RbfConfig {
    /// Centres `c_h` in vehicle-position space (m).
    pub centres: Vec<[f64; 3]>,
    /// Common width `sigma` (m).
    pub width: f64,
    /// Adds a constant basis function `lambda_0 = 1` to every channel.
    pub bias_term: bool,
}

impl RbfConfig {
    /// `n` centres equally spaced by arc length along the vehicle path of the case study (the
    /// end-effector path shifted by the initial end-effector offset `p_b0 - p_e0`), width equal
    /// to the spacing, with the bias term.
    pub fn along_case_study(n: usize, vehicle_offset: Vector3<f64>) -> Self {
        let traj = CaseStudy::default();
        let samples = 2000;
        let duration = traj.params().move_duration;
        let pts: Vec<Vector3<f64>> = (0..=samples)
            .map(|k| traj.at(duration * k as f64 / samples as f64).position + vehicle_offset)
            .collect();
        let mut arc = vec![0.0; pts.len()];
        for k in 1..pts.len() {
            arc[k] = arc[k - 1] + (pts[k] - pts[k - 1]).norm();
        }
        let total = arc[samples];
        let n = n.max(1);
        let spacing = if n > 1 { total / (n - 1) as f64 } else { total };
        let mut centres = Vec::with_capacity(n);
        let mut j = 0;
        for h in 0..n {
            let target = spacing * h as f64;
            while j + 1 < samples && arc[j + 1] < target {
                j += 1;
            }
            let seg = arc[j + 1] - arc[j];
            let w = if seg > 0.0 {
                ((target - arc[j]) / seg).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let c = pts[j] * (1.0 - w) + pts[j + 1] * w;
            centres.push([c.x, c.y, c.z]);
        }
        RbfConfig {
            centres,
            width: spacing.max(1e-3),
            bias_term: true,
        }
    }

    /// Number of basis functions per channel.
    pub fn basis_len(&self) -> usize {
        self.centres.len() + usize::from(self.bias_term)
    }

    /// Eq. (36): the basis functions at vehicle position `p_b` (m), written into `out`.
    pub fn evaluate(&self, p_b: &Vector3<f64>, out: &mut [f64]) {
        let inv = -0.5 / (self.width * self.width);
        for (o, c) in out.iter_mut().zip(self.centres.iter()) {
            let d = p_b - Vector3::from(*c);
            *o = (d.norm_squared() * inv).exp();
        }
        if self.bias_term {
            out[self.centres.len()] = 1.0;
        }
    }
}

/// Per-channel gains of the inner loop: `xi~'' = -k_V xi~' - k_P xi~ + delta~` (SPEC §2, the
/// corrected (38)), with the channel's Lyapunov weight
/// `Q = [[k_P + b k_V, b], [b, 1]]`, `0 < b < k_V`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelGains {
    /// Proportional gain `k_P` (1/s^2).
    pub kp: f64,
    /// Derivative gain `k_V` (1/s).
    pub kv: f64,
    /// Cross weight `b` of `Q` (1/s).
    pub b: f64,
}

impl ChannelGains {
    /// `Omega = [[0, 1], [-k_P, -k_V]]` of the corrected (39).
    pub fn omega(&self) -> Matrix2<f64> {
        Matrix2::new(0.0, 1.0, -self.kp, -self.kv)
    }

    /// `Q = [[k_P + b k_V, b], [b, 1]]`.
    pub fn q(&self) -> Matrix2<f64> {
        Matrix2::new(self.kp + self.b * self.kv, self.b, self.b, 1.0)
    }

    /// `P_z = -(Q Omega + Omega^T Q) = diag(2 b k_P, 2 (k_V - b))`.
    pub fn p_z(&self) -> Matrix2<f64> {
        let q = self.q();
        let o = self.omega();
        -(q * o + o.transpose() * q)
    }
}

/// The adaptive estimator: weights `chi_hat` (11 channels x basis functions), update law (37)
/// integrated at the controller rate, optional projection onto a ball per channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Adaptive {
    rbf: RbfConfig,
    /// `beta` of eq. (37) (dimensionless gain; larger is slower).
    beta: f64,
    /// `b` of each channel's `Q` (1/s).
    b: [f64; NDOF],
    /// Projection radius per channel (units of the channel's acceleration), if any.
    radius: Option<f64>,
    /// `chi_hat`, channel-major: `chi[i * n + h]` (m/s^2 or rad/s^2 per unit basis value).
    chi: Vec<f64>,
    /// Scratch for the basis values.
    #[serde(skip)]
    basis: Vec<f64>,
    /// The update law with its sign reversed: a negative control of the verification
    /// ([`Adaptive::reverse_update_law`], set from
    /// [`crate::ControllerConfig::reversed_update_law`]); no file or FMU parameter reaches it.
    #[serde(skip)]
    reversed: bool,
}

impl Adaptive {
    /// A zero-initialised estimator.
    pub fn new(rbf: RbfConfig, beta: f64, b: [f64; NDOF], radius: Option<f64>) -> Self {
        let n = rbf.basis_len();
        Adaptive {
            chi: vec![0.0; NDOF * n],
            basis: vec![0.0; n],
            rbf,
            beta,
            b,
            radius,
            reversed: false,
        }
    }

    /// Reverses the sign of the update law, `chi_hat' = -(1/beta) Lambda^T B^T Q z`: the
    /// adaptation then pushes the wrong way. Only for the negative controls of the Lyapunov
    /// decision (a wrong controller it must reject); nothing else calls it.
    #[doc(hidden)]
    pub fn reverse_update_law(&mut self) {
        self.reversed = true;
    }

    /// The basis values `Lambda(xi)` (36) at vehicle position `p_b` (m), one per weight of a
    /// channel (the bias term last).
    pub fn basis_at(&self, p_b: &Vector3<f64>) -> Vec<f64> {
        let mut out = vec![0.0; self.rbf.basis_len()];
        self.rbf.evaluate(p_b, &mut out);
        out
    }

    /// The sign of the update law: 1, or -1 when reversed.
    fn law_sign(&self) -> f64 {
        if self.reversed { -1.0 } else { 1.0 }
    }

    /// The RBF set.
    pub fn rbf(&self) -> &RbfConfig {
        &self.rbf
    }

    /// `chi_hat` (channel-major).
    pub fn weights(&self) -> &[f64] {
        &self.chi
    }

    /// Sets `chi_hat` (channel-major); `None` if the length is wrong.
    pub fn set_weights(&mut self, chi: &[f64]) -> Option<()> {
        (chi.len() == self.chi.len()).then(|| self.chi.copy_from_slice(chi))
    }

    /// `||chi_hat||`.
    pub fn norm(&self) -> f64 {
        self.chi.iter().map(|x| x * x).sum::<f64>().sqrt()
    }

    fn refresh_basis(&mut self, p_b: &Vector3<f64>) {
        if self.basis.len() != self.rbf.basis_len() {
            self.basis = vec![0.0; self.rbf.basis_len()];
        }
        self.rbf.evaluate(p_b, &mut self.basis);
    }

    /// Eq. (35): `delta_hat = Lambda(xi) chi_hat` (m/s^2, rad/s^2) at vehicle position `p_b`.
    pub fn estimate(&self, p_b: &Vector3<f64>) -> Vector11 {
        let n = self.rbf.basis_len();
        let inv = -0.5 / (self.rbf.width * self.rbf.width);
        let mut delta = Vector11::zeros();
        for h in 0..n {
            let lambda = match self.rbf.centres.get(h) {
                Some(c) => ((p_b - Vector3::from(*c)).norm_squared() * inv).exp(),
                None => 1.0, // the bias term
            };
            for (i, d) in delta.iter_mut().enumerate() {
                *d += self.chi[i * n + h] * lambda;
            }
        }
        delta
    }

    /// `B^T Q z` per channel: `s_i = b_i xi~_i + xi~_i'`.
    pub fn sliding(&self, err: &Vector11, err_dot: &Vector11) -> Vector11 {
        Vector11::from_fn(|i, _| self.b[i] * err[i] + err_dot[i])
    }

    /// The rate of eq. (37), `chi_hat' = (1/beta) Lambda^T B^T Q z`, at `p_b` with
    /// `z = [xi_r - xi; xi_r' - xi']`, before projection. Channel-major, like the weights.
    pub fn rate(&mut self, p_b: &Vector3<f64>, err: &Vector11, err_dot: &Vector11) -> Vec<f64> {
        self.refresh_basis(p_b);
        let s = self.sliding(err, err_dot);
        let n = self.basis.len();
        let mut r = vec![0.0; NDOF * n];
        for i in 0..NDOF {
            for h in 0..n {
                r[i * n + h] = self.law_sign() * s[i] * self.basis[h] / self.beta;
            }
        }
        r
    }

    /// Integrates eq. (37) over one controller period `dt` (s) by forward Euler. With a
    /// projection radius `r`, the rate's outward radial part is removed on the sphere
    /// `||chi_hat_i|| = r` (the projection operator, Astrom and Wittenmark 1995) and the result
    /// is clipped to the ball, so `||chi_hat_i|| <= r` always.
    pub fn update(&mut self, p_b: &Vector3<f64>, err: &Vector11, err_dot: &Vector11, dt: f64) {
        self.refresh_basis(p_b);
        let s = self.sliding(err, err_dot);
        let n = self.basis.len();
        let sign = self.law_sign();
        let basis = &self.basis;
        for (i, chi) in self.chi.chunks_exact_mut(n).enumerate() {
            // The channel's rate is (s_i / beta) lambda: a scalar times the basis vector.
            let gain = sign * s[i] / self.beta;
            let mut radial = 0.0;
            if let Some(radius) = self.radius {
                let norm2: f64 = chi.iter().map(|x| x * x).sum();
                let outward: f64 = gain * chi.iter().zip(basis).map(|(c, l)| c * l).sum::<f64>();
                if norm2 >= radius * radius && outward > 0.0 {
                    radial = outward / norm2;
                }
            }
            if radial == 0.0 {
                for (c, l) in chi.iter_mut().zip(basis) {
                    *c += dt * gain * l;
                }
            } else {
                for (c, l) in chi.iter_mut().zip(basis) {
                    *c += dt * (gain * l - radial * *c);
                }
            }
            if let Some(radius) = self.radius {
                let norm = chi.iter().map(|x| x * x).sum::<f64>().sqrt();
                if norm > radius {
                    chi.iter_mut().for_each(|c| *c *= radius / norm);
                }
            }
        }
    }

    /// `beta`.
    pub fn beta(&self) -> f64 {
        self.beta
    }
}

/// Eq. (40) with the factor 1/2 on the parameter term (SPEC §2):
/// `V_i = 1/2 z^T Q z + beta/2 chi~^T chi~`, summed over channels; `z_i = [xi~_i, xi~_i']`.
pub fn inner_lyapunov(
    channels: &[ChannelGains; NDOF],
    err: &Vector11,
    err_dot: &Vector11,
    beta: f64,
    chi_tilde_norm2: f64,
) -> f64 {
    let mut v = 0.0;
    for (i, c) in channels.iter().enumerate() {
        let z = nalgebra::Vector2::new(err[i], err_dot[i]);
        v += 0.5 * z.dot(&(c.q() * z));
    }
    v + 0.5 * beta * chi_tilde_norm2
}
