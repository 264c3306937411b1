//! Adaptive compensation (33)-(37) and the inner-loop Lyapunov function (40)-(42).
//!
//! `delta_hat = Lambda(xi) chi_hat` with a block-diagonal RBF regressor: every one of the 11
//! channels of `xi` has its own weights on one shared set of radial basis functions
//! `lambda_h(xi) = exp(-||x(xi) - c_h||^2 / (2 sigma^2))` (eq. 36, with the square the paper
//! drops). The paper leaves the input `x(xi)` open; two are offered ([`RbfInput`]):
//! - the vehicle position `p_b` (m), with centres along the case-study path: the choice of the
//!   first implementation, kept for comparison. It tells apart places on one path, not the
//!   configurations the model error depends on, and on any other path no centre is near;
//! - the configuration ([`ConfigurationRbf`]): the joints `q` and the tilt `(theta, phi)`,
//!   normalised to an operating region (each coordinate mapped to [-1, 1]), with centres
//!   covering the region. The uncertainty the network must cancel (link masses and inertias,
//!   a payload, the vehicle's inertia) enters through gravity and inertia terms that are
//!   functions of `q` and the tilt, not of where the vehicle is.
//!
//! An optional constant basis function (`bias_term`) captures the part of the uncertainty that
//! is the same everywhere, such as a vehicle-mass error or the bias the measurement noise's
//! non-zero mean puts on the tilt. Update law (37): `chi_hat' = (1/beta) Lambda^T B^T Q z`.

use nalgebra::{Matrix2, Vector3};
use serde::{Deserialize, Serialize};

use aerial_arm_model::{ARM_DOF, MASS_PARAMETERS, NDOF, Q0, Vector11};

use crate::error::ConfigError;
use crate::trajectory::CaseStudy;

/// What the RBF network (36) reads (docs/SPEC.md §2: the paper does not say).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RbfInput {
    /// The vehicle position `p_b` (m), against [`RbfConfig::centres`] with width
    /// [`RbfConfig::width`] (m).
    #[default]
    VehiclePosition,
    /// The joints and the tilt, normalised to the operating region of
    /// [`RbfConfig::configuration`], against its centres and width.
    Configuration,
}

/// Number of coordinates of the configuration input: the joints `q_1..q_5`, then the tilt
/// `theta` (pitch) and `phi` (roll).
pub const CONFIGURATION_INPUTS: usize = ARM_DOF + 2;

/// The configuration input of the RBF network: an operating region (a box in joint and tilt
/// space), the normalisation that maps it to `[-1, 1]^7`, and centres that cover it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigurationRbf {
    /// Centre of the region: `q_1..q_5`, `theta`, `phi` (rad).
    pub region_centre: [f64; CONFIGURATION_INPUTS],
    /// Half-width of the region per coordinate (rad); the normalised coordinate is
    /// `(x - region_centre) / half_range`.
    pub half_range: [f64; CONFIGURATION_INPUTS],
    /// Centres `c_h` in normalised coordinates (1).
    pub centres: Vec<[f64; CONFIGURATION_INPUTS]>,
    /// Common width `sigma` in normalised coordinates (1).
    pub width: f64,
}

/// Number of centres of [`ConfigurationRbf::default`].
pub const DEFAULT_CONFIGURATION_CENTRES: usize = 32;

impl Default for ConfigurationRbf {
    /// The region around the case study's start: `q0` (rad) and a level vehicle, half-ranges
    /// 0.5 rad for the joints and 0.25 rad for the tilt; [`DEFAULT_CONFIGURATION_CENTRES`]
    /// centres, width 0.8 (the normalised spacing of 32 points in a 7-cube is about
    /// `(2^7 / 32)^(1/7) = 1.22`; a width near 2/3 of it makes neighbours overlap at about
    /// one half).
    fn default() -> Self {
        let mut region_centre = [0.0; CONFIGURATION_INPUTS];
        region_centre[..ARM_DOF].copy_from_slice(&Q0);
        let mut half_range = [0.5; CONFIGURATION_INPUTS];
        half_range[ARM_DOF] = 0.25;
        half_range[ARM_DOF + 1] = 0.25;
        ConfigurationRbf::covering(
            region_centre,
            half_range,
            DEFAULT_CONFIGURATION_CENTRES,
            0.8,
        )
    }
}

/// The `k`-th element (k >= 1) of the van der Corput sequence in base `b`, in (0, 1).
fn radical_inverse(mut k: usize, b: usize) -> f64 {
    let mut f = 1.0;
    let mut x = 0.0;
    while k > 0 {
        f /= b as f64;
        x += f * (k % b) as f64;
        k /= b;
    }
    x
}

/// The first seven primes: the bases of the Halton sequence in seven dimensions.
const HALTON_BASES: [usize; CONFIGURATION_INPUTS] = [2, 3, 5, 7, 11, 13, 17];

impl ConfigurationRbf {
    /// `n` centres covering the region: the region's centre, then the first `n - 1` points of
    /// the Halton sequence (bases 2..17, a low-discrepancy cover of the cube; Halton 1960)
    /// mapped to `[-1, 1]^7`.
    pub fn covering(
        region_centre: [f64; CONFIGURATION_INPUTS],
        half_range: [f64; CONFIGURATION_INPUTS],
        n: usize,
        width: f64,
    ) -> Self {
        let centres = (0..n)
            .map(|k| {
                if k == 0 {
                    [0.0; CONFIGURATION_INPUTS]
                } else {
                    std::array::from_fn(|d| 2.0 * radical_inverse(k, HALTON_BASES[d]) - 1.0)
                }
            })
            .collect();
        ConfigurationRbf {
            region_centre,
            half_range,
            centres,
            width,
        }
    }

    /// The normalised input at the configuration `xi` (p_b, psi, theta, phi, q): each of
    /// `q_1..q_5, theta, phi` minus the region's centre over its half-range (1).
    pub fn normalised(&self, xi: &Vector11) -> [f64; CONFIGURATION_INPUTS] {
        std::array::from_fn(|d| {
            let x = if d < ARM_DOF {
                xi[6 + d]
            } else {
                xi[4 + d - ARM_DOF]
            };
            (x - self.region_centre[d]) / self.half_range[d]
        })
    }
}

/// The RBF network's input, centres and width (docs/SPEC.md §2: not given by the paper; chosen here).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RbfConfig {
    /// Centres `c_h` in vehicle-position space (m), read when `input` is the vehicle position.
    pub centres: Vec<[f64; 3]>,
    /// Common width `sigma` of those centres (m).
    pub width: f64,
    /// Adds a constant basis function `lambda_0 = 1` to every channel.
    pub bias_term: bool,
    /// Uses the radial basis functions of the centres (false: the centres are kept but no
    /// channel reads them; the regressor is the bias term alone, if on). A file that omits it
    /// gets `true` (the paper's network).
    #[serde(default = "yes")]
    pub radial: bool,
    /// Divides the radial values by their sum (a normalised RBF network, Moody and Darken 1989):
    /// they then sum to 1 wherever any is non-zero, so the adaptation gain `sum lambda_h^2`
    /// stays at most 1 whatever the width and the number of centres, and far from every centre
    /// the nearest one's weight still acts. A file that omits it gets `false` (the paper's (36)).
    #[serde(default)]
    pub normalised: bool,
    /// What the network reads. A file that omits it gets the vehicle position.
    #[serde(default)]
    pub input: RbfInput,
    /// The configuration input's region, centres and width, read when `input` is the
    /// configuration. A file that omits it gets [`ConfigurationRbf::default`].
    #[serde(default)]
    pub configuration: ConfigurationRbf,
}

fn yes() -> bool {
    true
}

impl RbfConfig {
    /// `n` centres equally spaced by arc length along the vehicle path of the case study (the
    /// end-effector path shifted by the initial end-effector offset `p_b0 - p_e0`), width equal
    /// to the spacing, with the bias term; input the vehicle position.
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
            normalised: false,
            input: RbfInput::VehiclePosition,
            configuration: ConfigurationRbf::default(),
        }
    }

    /// Number of basis functions per channel.
    pub fn basis_len(&self) -> usize {
        self.radial_len() + usize::from(self.bias_term)
    }

    /// Number of radial basis functions in use: the centres of the selected input (0 when
    /// `radial` is off).
    pub fn radial_len(&self) -> usize {
        match (self.radial, self.input) {
            (false, _) => 0,
            (true, RbfInput::VehiclePosition) => self.centres.len(),
            (true, RbfInput::Configuration) => self.configuration.centres.len(),
        }
    }

    /// Eq. (36): the basis functions at the configuration `xi` (p_b in m, psi, theta, phi, q
    /// in rad), written into `out` (`basis_len` values, the bias term last).
    pub fn evaluate(&self, xi: &Vector11, out: &mut [f64]) {
        let n = self.radial_len();
        match self.input {
            RbfInput::VehiclePosition => {
                let inv = -0.5 / (self.width * self.width);
                let p_b: Vector3<f64> = xi.fixed_rows::<3>(0).into();
                for (o, c) in out.iter_mut().zip(&self.centres[..n]) {
                    let d = p_b - Vector3::from(*c);
                    *o = (d.norm_squared() * inv).exp();
                }
            }
            RbfInput::Configuration => {
                let cfg = &self.configuration;
                let inv = -0.5 / (cfg.width * cfg.width);
                let x = cfg.normalised(xi);
                for (o, c) in out.iter_mut().zip(&cfg.centres[..n]) {
                    let d2: f64 = x.iter().zip(c).map(|(a, b)| (a - b) * (a - b)).sum();
                    *o = (d2 * inv).exp();
                }
            }
        }
        if self.normalised {
            let sum: f64 = out[..n].iter().sum();
            if sum > 0.0 {
                out[..n].iter_mut().for_each(|o| *o /= sum);
            }
        }
        if self.bias_term {
            out[n] = 1.0;
        }
    }

    /// Checks what [`RbfConfig::evaluate`] needs: positive finite widths and half-ranges,
    /// finite centres. The error names the field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = ConfigError::positive;
        let finite = |name: &str, mut values: std::slice::Iter<'_, f64>| {
            if values.all(|c| c.is_finite()) {
                Ok(())
            } else {
                Err(ConfigError::new(name, "not finite".into()))
            }
        };
        positive("rbf.width", self.width)?;
        finite("rbf.centres", self.centres.as_flattened().iter())?;
        let cfg = &self.configuration;
        positive("rbf.configuration.width", cfg.width)?;
        for &h in &cfg.half_range {
            positive("rbf.configuration.half_range", h)?;
        }
        finite("rbf.configuration.region_centre", cfg.region_centre.iter())?;
        finite(
            "rbf.configuration.centres",
            cfg.centres.as_flattened().iter(),
        )
    }
}

/// Per-channel gains of the inner loop: `xi~'' = -k_V xi~' - k_P xi~ + delta~` (docs/SPEC.md §2, the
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
    /// the adaptation gains `Gamma_p = mass.rate / scale_p` (`mass.payload_rate / scale_p` for
    /// the payload; see [`MassAdaptation`]).
    pub fn with_mass(mut self, mass: MassAdaptation, scale: &[f64; MASS_PARAMETERS]) -> Self {
        self.gamma = std::array::from_fn(|p| {
            let rate = if p == MASS_PARAMETERS - 1 {
                mass.payload_rate
            } else {
                mass.rate
            };
            rate / scale[p].max(f64::MIN_POSITIVE)
        });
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
        self.theta = self.updated_mass(w, err, err_dot, dt);
    }

    /// The estimate [`Adaptive::update_mass`] leaves, without changing the estimator (kg).
    pub fn updated_mass(
        &self,
        w: &MassRegressor,
        err: &Vector11,
        err_dot: &Vector11,
        dt: f64,
    ) -> [f64; MASS_PARAMETERS] {
        let rate = self.mass_rate(w, err, err_dot);
        let mut theta = self.theta;
        if let Some(m) = &self.mass {
            for p in 0..MASS_PARAMETERS {
                theta[p] = (theta[p] + dt * rate[p]).clamp(m.lower[p], m.upper[p]);
            }
        }
        theta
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

    /// The basis values `Lambda(xi)` (36) at the configuration `xi` (p_b in m, psi, theta,
    /// phi, q in rad), one per weight of a channel (the bias term last).
    pub fn basis_at(&self, xi: &Vector11) -> Vec<f64> {
        let mut out = vec![0.0; self.rbf.basis_len()];
        self.rbf.evaluate(xi, &mut out);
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

    /// Replaces `chi_hat` by `chi` of the same length, without a copy (for
    /// [`crate::Controller::commit`]); `None`, and nothing changed, if the length is wrong.
    pub(crate) fn replace_weights(&mut self, chi: Vec<f64>) -> Option<()> {
        (chi.len() == self.chi.len()).then(|| self.chi = chi)
    }

    /// Sets `chi_hat` (channel-major); `None` if the length is wrong.
    pub fn set_weights(&mut self, chi: &[f64]) -> Option<()> {
        (chi.len() == self.chi.len()).then(|| self.chi.copy_from_slice(chi))
    }

    /// `||chi_hat||` ([`euclidean_norm`]: finite for finite weights unless the norm itself
    /// exceeds `f64::MAX`).
    pub fn norm(&self) -> f64 {
        euclidean_norm(&self.chi)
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

    /// Eq. (35): `delta_hat = Lambda(xi) chi_hat` (m/s^2, rad/s^2) at the configuration `xi`.
    pub fn estimate(&self, xi: &Vector11) -> Vector11 {
        let mut delta = Vector11::zeros();
        let n = self.rbf.basis_len();
        if n == 0 {
            return delta;
        }
        self.with_basis(xi, |basis| {
            for (d, chi) in delta.iter_mut().zip(self.chi.chunks_exact(n)) {
                *d = chi.iter().zip(basis).map(|(c, l)| c * l).sum();
            }
        });
        delta
    }

    /// Calls `f` with the basis values `Lambda(xi)`, on the stack for networks of up to 64
    /// functions.
    fn with_basis<R>(&self, xi: &Vector11, f: impl FnOnce(&[f64]) -> R) -> R {
        let n = self.rbf.basis_len();
        let mut stack = [0.0; 64];
        let mut heap = Vec::new();
        let basis: &mut [f64] = if n <= stack.len() {
            &mut stack[..n]
        } else {
            heap.resize(n, 0.0);
            &mut heap
        };
        self.rbf.evaluate(xi, basis);
        f(basis)
    }

    /// `B^T Q z` per channel: `s_i = b_i xi~_i + xi~_i'`.
    pub fn sliding(&self, err: &Vector11, err_dot: &Vector11) -> Vector11 {
        Vector11::from_fn(|i, _| self.b[i] * err[i] + err_dot[i])
    }

    /// The sign, per channel, in which the update law (37) moves that channel's estimate
    /// `delta_hat_i` at the errors `z` (the law's sign times `s_i`; each channel's rate is
    /// `s_i / beta_i` times its basis, so `delta_hat_i` changes by `s_i / beta_i |Lambda|^2`).
    pub fn update_direction(&self, err: &Vector11, err_dot: &Vector11) -> Vector11 {
        self.sliding(err, err_dot) * self.law_sign()
    }

    /// The rate of eq. (37), `chi_hat' = (1/beta) Lambda^T B^T Q z`, at the configuration
    /// `xi` with `z = [xi_r - xi; xi_r' - xi']`, before projection. Channel-major, like the
    /// weights.
    pub fn rate(&self, xi: &Vector11, err: &Vector11, err_dot: &Vector11) -> Vec<f64> {
        let basis = self.basis_at(xi);
        let s = self.sliding(err, err_dot);
        let n = basis.len();
        let mut r = vec![0.0; NDOF * n];
        for i in 0..NDOF {
            for h in 0..n {
                r[i * n + h] = self.law_sign() * s[i] * basis[h] / self.beta[i];
            }
        }
        r
    }

    /// Integrates eq. (37) over one controller period `dt` (s) by forward Euler. With a
    /// projection radius `r`, each channel's step is projected onto the ball
    /// `||chi_hat_i|| <= r` ([`projected_step`]), so `||chi_hat_i|| <= r` always.
    pub fn update(&mut self, xi: &Vector11, err: &Vector11, err_dot: &Vector11, dt: f64) {
        self.chi = self.updated(xi, err, err_dot, dt);
    }

    /// The weights [`Adaptive::update`] leaves, without changing the estimator (channel-major).
    pub fn updated(&self, xi: &Vector11, err: &Vector11, err_dot: &Vector11, dt: f64) -> Vec<f64> {
        let mut chi = self.chi.clone();
        let n = self.rbf.basis_len();
        if n == 0 {
            // No basis function (RBFs and bias term both off): no weights to update.
            return chi;
        }
        let s = self.sliding(err, err_dot);
        let sign = self.law_sign();
        self.with_basis(xi, |basis| {
            for (i, chi) in chi.chunks_exact_mut(n).enumerate() {
                // The channel's rate is (s_i / beta) lambda: a scalar times the basis vector.
                projected_step(chi, basis, sign * s[i] / self.beta[i], dt, self.radius);
            }
        });
        chi
    }

    /// `beta_i` of each channel.
    pub fn beta(&self) -> &[f64; NDOF] {
        &self.beta
    }
}

/// `||x||` without the squares' underflow or overflow: the plain square root of the sum of
/// squares where that sum is finite and far above the subnormals (no square then lost more than
/// an ulp of it), else [`scaled_norm`]. Nonzero for a nonzero `x`, finite for a finite one
/// unless the norm itself exceeds `f64::MAX`, NaN if any entry is.
pub fn euclidean_norm(x: &[f64]) -> f64 {
    let plain: f64 = x.iter().map(|v| v * v).sum();
    if plain.is_finite() && plain >= f64::MIN_POSITIVE / f64::EPSILON {
        plain.sqrt()
    } else {
        scaled_norm(x)
    }
}

/// `||x||` as the sum of squares of `x / max |x_i|`, times `max |x_i|` (the scaling of
/// LAPACK's `dnrm2`; Blue, "A portable Fortran program to find the Euclidean norm of a vector",
/// ACM TOMS 4(1), 1978), the quotients taken as products with `1 / max |x_i|` (divided by
/// a subnormal maximum, whose reciprocal may overflow):
/// exactly `2^k ||x||` for `2^k x` while no entry is subnormal, so that the projected law is
/// exactly equivariant under scaling by powers of 2 (`projection_keeps_weights_in_ball` checks
/// it). 0 for zeros, NaN if any entry is, inf for an infinite entry.
fn scaled_norm(x: &[f64]) -> f64 {
    let m = x
        .iter()
        .map(|v| v.abs())
        .fold(0.0, |m: f64, a| if a > m || a.is_nan() { a } else { m });
    if m == 0.0 || !m.is_finite() {
        return m;
    }
    let inverse = 1.0 / m;
    let ratio = |v: f64| {
        if m >= f64::MIN_POSITIVE {
            v * inverse
        } else {
            v / m
        }
    };
    m * x.iter().map(|v| ratio(*v) * ratio(*v)).sum::<f64>().sqrt()
}

/// One forward-Euler step of one channel's law (37), `chi += dt gain lambda` (`gain = s_i /
/// beta_i` with the law's sign), projected onto the ball `||chi|| <= radius`: a step that
/// leaves the ball is scaled back onto its sphere, the Euclidean projection onto a closed
/// convex set. That projection is non-expansive (Bertsekas, "Nonlinear Programming", 2nd ed.,
/// 1999, Prop. 2.1.3): for the ideal weights `chi*` in the ball, `||chi' - chi*||` is at most
/// the unprojected step's, so the projection never adds to the estimate part of `V_i` (40).
///
/// It replaces forward Euler of the continuous projection operator (Astrom and Wittenmark
/// 1995: on the sphere the rate's outward radial part `(gain lambda . u) u` removed, `u = chi /
/// ||chi||`, then the clip), which multiplies the components across `u` by `1 - dt along /
/// ||chi||` each step (`along = gain lambda . u`): for `dt along / ||chi|| > 2` they swung in
/// sign with growing amplitude inside the ball, chaotically (a channel of gain 787 at radius
/// 0.5, found by `projection_keeps_weights_in_ball` comparing runs at two scales; and at the
/// fuzzer's radius of 3.8e-258 the ratio was 1e255). The norm is [`scaled_norm`], whose squares
/// neither over- nor underflow: at that radius `||chi||^2` underflowed to 0, and the radial rate
/// was 0/0 (NaN weights, found by the closed-loop fuzzer).
fn projected_step(chi: &mut [f64], basis: &[f64], gain: f64, dt: f64, radius: Option<f64>) {
    for (c, l) in chi.iter_mut().zip(basis) {
        *c += dt * gain * l;
    }
    if let Some(r) = radius {
        let norm = scaled_norm(chi);
        if norm > r {
            let shrink = r / norm;
            chi.iter_mut().for_each(|c| *c *= shrink);
        }
    }
}

/// Eq. (40) with the factor 1/2 (docs/SPEC.md §2) and a gain per channel:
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
    /// the largest `|W_p|^2`, for the vehicle's and the links' masses.
    pub rate: f64,
    /// The same for the payload's mass (1/s^3). A payload arrives as a step at a pick-up,
    /// where the bodies' mass errors are constant: its estimate must settle within the 2 s
    /// after the pick-up, theirs can average the noise for longer. Measured (in process,
    /// 100 runs at level P3, [`MassAdaptation::preset`]'s other settings), tracking passes
    /// with a payload of exactly 0.1 kg / up to 0.1 kg / up to 0.05 kg, for a payload rate of
    /// `rate` times: 1: 0 / 54 / 100; 2: 0 (of 40) / - / 40 (of 40); 2.5: 49
    /// / 97 / 100; 3: 96 / 97 / 100; 3.5: 96 / 97 / 99; 4: 35 / - / 39 (of 40); 6: 31 / - /
    /// 38 (of 40). Faster lets the noise through the wrist's large lever (`e_o` grows).
    #[serde(default = "default_payload_rate")]
    pub payload_rate: f64,
    /// Lower bound of each estimated mass deviation (kg): vehicle, links 1..5, payload.
    pub lower: [f64; MASS_PARAMETERS],
    /// Upper bound of each estimated mass deviation (kg).
    pub upper: [f64; MASS_PARAMETERS],
    /// Where a payload's centre of mass is expected, in the end-effector frame (m).
    pub payload_point: [f64; 3],
}

/// [`MassAdaptation::payload_rate`] of the `default` preset (1/s^3): three times its `rate`.
fn default_payload_rate() -> f64 {
    75.0
}

impl MassAdaptation {
    /// Rate `rate` (1/s^3) for every mass, the payload's included, each body's mass allowed
    /// to be off by `relative` of its value in `params`, a payload in `[0, payload_max]` (kg)
    /// at the end effector's origin.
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
            payload_rate: rate,
            lower,
            upper,
            payload_point: [0.0; 3],
        }
    }

    /// The `default` preset's: rate 25 1/s^3 (measured with `sim/examples/robust_study.rs` on
    /// level P3 of the README, 40 runs: tracking passed in 26 at 50, 34 at 25, 29 at 5), the
    /// payload's 75 1/s^3 ([`MassAdaptation::payload_rate`]), each body's mass within +-50 %,
    /// a payload of up to 0.2 kg.
    pub fn preset(params: &aerial_arm_model::Params) -> Self {
        MassAdaptation {
            payload_rate: default_payload_rate(),
            ..Self::new(params, 25.0, 0.5, 0.2)
        }
    }

    /// Checks positive finite rates, finite ordered bounds and a finite payload point.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.rate.is_finite() && self.rate > 0.0) {
            return Err(format!("rate must be finite and > 0, got {}", self.rate));
        }
        if !(self.payload_rate.is_finite() && self.payload_rate > 0.0) {
            return Err(format!(
                "payload_rate must be finite and > 0, got {}",
                self.payload_rate
            ));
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
