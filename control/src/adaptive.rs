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

use aerial_arm_model::{MASS_PARAMETERS, NDOF, Vector11};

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
    /// Uses the radial basis functions of the centres (false: the centres are kept but no
    /// channel reads them; the regressor is the bias term alone, if on). A file that omits it
    /// gets `true` (the paper's network).
    #[serde(default = "yes")]
    pub radial: bool,
}

fn yes() -> bool {
    true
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
            radial: true,
        }
    }

    /// Number of basis functions per channel.
    pub fn basis_len(&self) -> usize {
        self.radial_len() + usize::from(self.bias_term)
    }

    /// Number of radial basis functions in use (0 when `radial` is off).
    pub fn radial_len(&self) -> usize {
        if self.radial { self.centres.len() } else { 0 }
    }

    /// Eq. (36): the basis functions at vehicle position `p_b` (m), written into `out`.
    pub fn evaluate(&self, p_b: &Vector3<f64>, out: &mut [f64]) {
        let inv = -0.5 / (self.width * self.width);
        for (o, c) in out.iter_mut().zip(&self.centres[..self.radial_len()]) {
            let d = p_b - Vector3::from(*c);
            *o = (d.norm_squared() * inv).exp();
        }
        if self.bias_term {
            out[self.radial_len()] = 1.0;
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
    /// `beta_i` of eq. (37) per channel (dimensionless gain; larger is slower).
    beta: [f64; NDOF],
    /// `b` of each channel's `Q` (1/s).
    b: [f64; NDOF],
    /// Projection radius per channel (units of the channel's acceleration), if any.
    radius: Option<f64>,
    /// `chi_hat`, channel-major: `chi[i * n + h]` (m/s^2 or rad/s^2 per unit basis value).
    chi: Vec<f64>,
    /// Scratch for the basis values.
    #[serde(skip)]
    basis: Vec<f64>,
    /// The mass-parameter regressor, if on.
    mass: Option<MassAdaptation>,
    /// Its adaptation gains `Gamma_p` (kg^2 s^2/m^2 in the position channels' units).
    gamma: [f64; MASS_PARAMETERS],
    /// Its estimate `theta_hat` of the mass deviations (kg): vehicle, links 1..5, payload.
    theta: [f64; MASS_PARAMETERS],
    /// The update law with its sign reversed: a negative control of the verification
    /// ([`Adaptive::reverse_update_law`], set from
    /// [`crate::ControllerConfig::reversed_update_law`]); no file or FMU parameter reaches it.
    #[serde(skip)]
    reversed: bool,
}

impl Adaptive {
    /// A zero-initialised estimator with the update gain `beta_i` of each channel.
    pub fn new(rbf: RbfConfig, beta: [f64; NDOF], b: [f64; NDOF], radius: Option<f64>) -> Self {
        let n = rbf.basis_len();
        Adaptive {
            chi: vec![0.0; NDOF * n],
            basis: vec![0.0; n],
            rbf,
            beta,
            b,
            radius,
            mass: None,
            gamma: [0.0; MASS_PARAMETERS],
            theta: [0.0; MASS_PARAMETERS],
            reversed: false,
        }
    }

    /// The same estimator with the mass-parameter regressor `mass` beside the RBF network, with
    /// the adaptation gains `Gamma_p = mass.rate / scale_p` (see [`MassAdaptation`]).
    pub fn with_mass(mut self, mass: MassAdaptation, scale: &[f64; MASS_PARAMETERS]) -> Self {
        self.gamma = std::array::from_fn(|p| mass.rate / scale[p].max(f64::MIN_POSITIVE));
        self.mass = Some(mass);
        self
    }

    /// The mass-parameter regressor, if on.
    pub fn mass(&self) -> Option<&MassAdaptation> {
        self.mass.as_ref()
    }

    /// The mass regressor's adaptation gains `Gamma_p`; zeros when it is off.
    pub fn gamma(&self) -> &[f64; MASS_PARAMETERS] {
        &self.gamma
    }

    /// `theta_hat`, the estimated mass deviations (kg); zeros when the mass regressor is off.
    pub fn theta(&self) -> &[f64; MASS_PARAMETERS] {
        &self.theta
    }

    /// Sets `theta_hat` (kg).
    pub fn set_theta(&mut self, theta: &[f64; MASS_PARAMETERS]) {
        self.theta = *theta;
    }

    /// `W theta_hat`: the mass regressor's part of `delta_hat` (m/s^2, rad/s^2); zero when off.
    pub fn mass_estimate(&self, w: &MassRegressor) -> Vector11 {
        if self.mass.is_some() {
            w * MassVector::from(self.theta)
        } else {
            Vector11::zeros()
        }
    }

    /// The rate of the mass regressor's law, `theta_hat' = Gamma W^T s` (kg/s), before the
    /// projection onto its box; zero when off.
    pub fn mass_rate(&self, w: &MassRegressor, err: &Vector11, err_dot: &Vector11) -> MassVector {
        if self.mass.is_none() {
            return MassVector::zeros();
        }
        let wts = w.transpose() * self.sliding(err, err_dot);
        MassVector::from_fn(|p, _| self.law_sign() * self.gamma[p] * wts[p])
    }

    /// Integrates the mass regressor's law over `dt` (s) by forward Euler and clips each
    /// estimate to its bounds (for a diagonal `Gamma` the clipped law keeps the Lyapunov
    /// decrease, like the projection of (37)); nothing when off.
    pub fn update_mass(&mut self, w: &MassRegressor, err: &Vector11, err_dot: &Vector11, dt: f64) {
        let rate = self.mass_rate(w, err, err_dot);
        if let Some(m) = &self.mass {
            for p in 0..MASS_PARAMETERS {
                self.theta[p] = (self.theta[p] + dt * rate[p]).clamp(m.lower[p], m.upper[p]);
            }
        }
    }

    /// `1/2 theta_hat^T Gamma^-1 theta_hat`: the mass regressor's part of `V_i` taking the
    /// true deviations as 0; zero when off.
    pub fn mass_energy(&self) -> f64 {
        if self.mass.is_none() {
            return 0.0;
        }
        (0..MASS_PARAMETERS)
            .map(|p| 0.5 * self.theta[p] * self.theta[p] / self.gamma[p])
            .sum()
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

    /// `|chi_hat_i|^2` of each channel.
    pub fn channel_norms2(&self) -> [f64; NDOF] {
        let mut out = [0.0; NDOF];
        let n = self.rbf.basis_len();
        if n > 0 {
            for (o, chi) in out.iter_mut().zip(self.chi.chunks_exact(n)) {
                *o = chi.iter().map(|x| x * x).sum();
            }
        }
        out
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
            let lambda = match self.rbf.centres[..self.rbf.radial_len()].get(h) {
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
                r[i * n + h] = self.law_sign() * s[i] * self.basis[h] / self.beta[i];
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
        if n == 0 {
            // No basis function (RBFs and bias term both off): no weights to update.
            return;
        }
        let sign = self.law_sign();
        let basis = &self.basis;
        for (i, chi) in self.chi.chunks_exact_mut(n).enumerate() {
            // The channel's rate is (s_i / beta) lambda: a scalar times the basis vector.
            let gain = sign * s[i] / self.beta[i];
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

    /// `beta_i` of each channel.
    pub fn beta(&self) -> &[f64; NDOF] {
        &self.beta
    }
}

/// Eq. (40) with the factor 1/2 (SPEC §2) and a gain per channel:
/// `V_i = sum_i (1/2 z_i^T Q_i z_i + beta_i/2 |chi~_i|^2)`, `z_i = [xi~_i, xi~_i']`,
/// `chi_tilde_norm2[i] = |chi~_i|^2`.
pub fn inner_lyapunov(
    channels: &[ChannelGains; NDOF],
    err: &Vector11,
    err_dot: &Vector11,
    beta: &[f64; NDOF],
    chi_tilde_norm2: &[f64; NDOF],
) -> f64 {
    let mut v = 0.0;
    for (i, c) in channels.iter().enumerate() {
        let z = nalgebra::Vector2::new(err[i], err_dot[i]);
        v += 0.5 * z.dot(&(c.q() * z)) + 0.5 * beta[i] * chi_tilde_norm2[i];
    }
    v
}

/// The mass-parameter regressor beside the RBF network (beyond the paper; Slotine and Li 1987
/// with the parameters restricted to masses). The uncertainty of (38) that the masses of the
/// vehicle, the links and a payload cause is `delta_m = W theta`, `W = M_hat^-1 Y(xi, xi',
/// xi'')` with `Y` the mass regressor of the dynamics
/// ([`aerial_arm_model::Kinematics::mass_regressor`]; the auxiliary accelerations `alpha`
/// stand for `xi''`) and `theta` the mass deviations (kg). It is a function of the
/// configuration and the motion, not of where the vehicle is: exact in the masses on any
/// trajectory, where the RBFs of (36) only approximate. `V_i` (40) gains
/// `1/2 theta~^T Gamma^-1 theta~`, and the law that cancels the cross term is
/// `theta_hat' = Gamma W^T s`, `s_i = b_i xi~_i + xi~_i'`, clipped to `[lower, upper]`.
/// `Gamma_p = rate / max |W_p|^2` over the operating region, so that every parameter adapts
/// at about the same rate whatever its lever: `|W_p|^2` spans five decades (2e3 for the
/// vehicle, 1e8 for a payload on the light wrist).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassAdaptation {
    /// The adaptation rate `gamma` (1/s^3 in the position channels' units): `Gamma_p` times
    /// the largest `|W_p|^2`.
    pub rate: f64,
    /// Lower bound of each estimated mass deviation (kg): vehicle, links 1..5, payload.
    pub lower: [f64; MASS_PARAMETERS],
    /// Upper bound of each estimated mass deviation (kg).
    pub upper: [f64; MASS_PARAMETERS],
    /// Where a payload's centre of mass is expected, in the end-effector frame (m).
    pub payload_point: [f64; 3],
}

impl MassAdaptation {
    /// Rate `rate` (1/s^3), each body's mass allowed to be off by `relative` of its value in
    /// `params`, a payload in `[0, payload_max]` (kg) at the end effector's origin.
    pub fn new(
        params: &aerial_arm_model::Params,
        rate: f64,
        relative: f64,
        payload_max: f64,
    ) -> Self {
        let mut upper = [0.0; MASS_PARAMETERS];
        upper[0] = relative * params.vehicle_mass;
        for (u, l) in upper[1..].iter_mut().zip(&params.links) {
            *u = relative * l.mass;
        }
        let mut lower = upper.map(|u| -u);
        upper[MASS_PARAMETERS - 1] = payload_max;
        lower[MASS_PARAMETERS - 1] = 0.0;
        MassAdaptation {
            rate,
            lower,
            upper,
            payload_point: [0.0; 3],
        }
    }

    /// The `default` preset's: rate 25 1/s^3 (measured with `sim/examples/robust_study.rs` on
    /// level P3 of the README, 40 runs: tracking passed in 26 at 50, 34 at 25, 29 at 5), each
    /// body's mass within +-50 %, a payload of up to 0.2 kg.
    pub fn preset(params: &aerial_arm_model::Params) -> Self {
        Self::new(params, 25.0, 0.5, 0.2)
    }

    /// Checks a positive finite rate, finite ordered bounds and a finite payload point.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.rate.is_finite() && self.rate > 0.0) {
            return Err(format!("rate must be finite and > 0, got {}", self.rate));
        }
        for p in 0..MASS_PARAMETERS {
            let (lo, up) = (self.lower[p], self.upper[p]);
            if !(lo.is_finite() && up.is_finite() && lo <= up) {
                return Err(format!(
                    "bounds[{}] must be finite with lower <= upper, got [{lo}, {up}]",
                    p + 1
                ));
            }
        }
        if self.payload_point.iter().any(|x| !x.is_finite()) {
            return Err("payload_point must be finite".into());
        }
        Ok(())
    }
}

/// A vector of the mass parameters (kg, or their rates).
pub type MassVector = nalgebra::SVector<f64, MASS_PARAMETERS>;

/// `W = M_hat^-1 Y` (m/s^2 per kg, rad/s^2 per kg): the mass regressor in the acceleration
/// units of (38), one column per body (vehicle, links 1..5, payload).
pub type MassRegressor = nalgebra::SMatrix<f64, NDOF, MASS_PARAMETERS>;
