//! The whole two-layer controller (paper §3, docs/SPEC.md §2): measurement filters, the CLIK (top
//! layer), the hierarchical motion control (16)-(32) (bottom layer), the adaptive term
//! (33)-(37), and the rotor forces by inverting (12).

use nalgebra::{Matrix2, SVector, Vector3, Vector4};
use serde::{Deserialize, Serialize};

use aerial_arm_model::{
    ARM_DOF, Model, NDOF, RotorAllocation, Vector11, Wrench, euler_rate_matrix, index,
};

use crate::adaptive::{Adaptive, ChannelGains, MassAdaptation, MassRegressor, inner_lyapunov};
use crate::clik::{Clik, ClikOutput, Sigma, TiltInput, Zeta};
use crate::config::{AttitudeLaw, ClikTilt, ControllerConfig};
use crate::error::{ConfigError, ControlError};
use crate::filters::{FilteredDerivative, LowPass};
use crate::trajectory::Reference;

/// The measured signals of the case study (paper §5): vehicle position, Euler angles and their
/// rates, joint positions. Velocities and roll/pitch accelerations are filtered from these.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Vehicle position `p_b` (m).
    pub p_b: Vector3<f64>,
    /// ZYX angles `phi_b = [psi, theta, phi]` (rad).
    pub phi_b: Vector3<f64>,
    /// Euler-angle rates `phi_b'` (rad/s).
    pub dphi_b: Vector3<f64>,
    /// Joint positions `q` (rad).
    pub q: SVector<f64, ARM_DOF>,
}

impl Measurement {
    /// The measurement of an exact state `xi`, `xi'` (noise-free).
    pub fn exact(xi: &Vector11, xi_dot: &Vector11) -> Self {
        Measurement {
            p_b: xi.fixed_rows::<3>(0).into_owned(),
            phi_b: xi.fixed_rows::<3>(3).into_owned(),
            dphi_b: xi_dot.fixed_rows::<3>(3).into_owned(),
            q: xi.fixed_rows::<ARM_DOF>(6).into_owned(),
        }
    }

    /// The measured configuration `xi = [p_b; phi_b; q]` (m, rad).
    pub fn xi(&self) -> Vector11 {
        let mut xi = Vector11::zeros();
        xi.fixed_rows_mut::<3>(0).copy_from(&self.p_b);
        xi.fixed_rows_mut::<3>(3).copy_from(&self.phi_b);
        xi.fixed_rows_mut::<ARM_DOF>(6).copy_from(&self.q);
        xi
    }

    fn zeta(&self) -> Zeta {
        let mut z = Zeta::zeros();
        z.fixed_rows_mut::<3>(0).copy_from(&self.p_b);
        z[3] = self.phi_b[0];
        z.fixed_rows_mut::<ARM_DOF>(4).copy_from(&self.q);
        z
    }

    fn check(&self) -> Result<(), ControlError> {
        let groups: [(&'static str, &[f64]); 4] = [
            ("p_b", self.p_b.as_slice()),
            ("phi_b", self.phi_b.as_slice()),
            ("dphi_b", self.dphi_b.as_slice()),
            ("q", self.q.as_slice()),
        ];
        check_groups(&groups)
    }
}

fn check_groups(groups: &[(&'static str, &[f64])]) -> Result<(), ControlError> {
    for (name, values) in groups {
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(ControlError::NonFiniteInput {
                name,
                index,
                value: values[index],
            });
        }
    }
    Ok(())
}

/// [`ControlError::NonFiniteState`] for the first group holding NaN or an infinity.
fn check_state(groups: &[(&'static str, &[f64])]) -> Result<(), ControlError> {
    match groups
        .iter()
        .find(|(_, v)| v.iter().any(|x| !x.is_finite()))
    {
        Some((name, _)) => Err(ControlError::NonFiniteState { name }),
        None => Ok(()),
    }
}

fn check_reference(r: &Reference) -> Result<(), ControlError> {
    let q = r.orientation.coords;
    check_groups(&[
        ("p_ed", r.position.as_slice()),
        ("v_ed", r.velocity.as_slice()),
        ("a_ed", r.acceleration.as_slice()),
        ("q_ed", q.as_slice()),
        ("w_ed", r.angular_velocity.as_slice()),
        ("dw_ed", r.angular_acceleration.as_slice()),
    ])
}

/// The actuator commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Rotor forces `f_1..f_4` of eq. (12) (N).
    pub rotor_thrust: Vector4<f64>,
    /// Joint torques `tau` of eq. (32) (N m).
    pub joint_torque: SVector<f64, ARM_DOF>,
}

/// Everything the controller computed on the way: errors, references, Lyapunov functions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diagnostics {
    /// The CLIK's evaluation (its errors `e_P`, `e_O`, its reference state).
    pub clik: ClikOutput,
    /// Motion references `xi_r = [p_r, psi_r, theta_r, phi_r, q_r]` (m, rad).
    pub xi_r: Vector11,
    /// Their rates `xi_r'` (roll/pitch: filtered) (m/s, rad/s).
    pub xi_r_dot: Vector11,
    /// Motion errors `xi_r - xi` (yaw wrapped to (-pi, pi]) (m, rad).
    pub xi_err: Vector11,
    /// Their rates `xi_r' - xi'` (m/s, rad/s).
    pub xi_err_dot: Vector11,
    /// The filtered velocities `xi'` the bottom layer used (m/s, rad/s).
    pub xi_dot: Vector11,
    /// Auxiliary inputs `alpha` (17)-(19), (26)-(29) (m/s^2, rad/s^2).
    pub alpha: Vector11,
    /// Total thrust `f_z = ||u_f||` (23) (N).
    pub thrust: f64,
    /// Body torques `mu_b^b` (31) (N m).
    pub body_torque: Vector3<f64>,
    /// Adaptive estimate `delta_hat = Lambda chi_hat + W theta_hat` (m/s^2, rad/s^2).
    pub delta_hat: Vector11,
    /// The mass regressor's part of it, `W theta_hat` (m/s^2, rad/s^2); zero when off.
    pub delta_hat_mass: Vector11,
    /// The mass regressor's estimate `theta_hat` (kg): vehicle, links 1..5, payload.
    pub theta_hat: [f64; aerial_arm_model::MASS_PARAMETERS],
    /// `V_o` of eq. (45), of the CLIK's errors (dimensionless + m^2 weighted).
    pub v_o: f64,
    /// `V_i` of eq. (40) with the factor 1/2 (docs/SPEC.md §2) at this sample, taking the true `chi` as
    /// 0 (exact when the controller's model is the plant's and there is no noise).
    pub v_i: f64,
    /// `||chi_hat||` at this sample (before this step's update).
    pub chi_norm: f64,
    /// Whether an actuator limit ([`crate::ActuatorLimits`]) cut the command at this sample.
    pub saturated: bool,
    /// The channels (`xi` order) whose command a limit cut at this sample. A cut collective
    /// thrust or roll/pitch torque marks the three position channels (and roll/pitch the two
    /// tilt channels), a cut yaw torque the yaw channel, a clipped joint torque its joint.
    pub cut_channels: [bool; NDOF],
    /// The channels whose error does not drive the adaptive update at this sample: the
    /// anti-windup's ([`anti_windup_frozen`]); none without it.
    pub frozen_channels: [bool; NDOF],
}

/// One step's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// What to apply over the next period.
    pub command: Command,
    /// What the controller computed on the way.
    pub diagnostics: Diagnostics,
}

/// The filters' states, kept together so that a failed step can leave them untouched.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FilterState {
    /// `p_b` to `p_b'`.
    pub p_dot: FilteredDerivative<3>,
    /// `q` to `q'`.
    pub q_dot: FilteredDerivative<ARM_DOF>,
    /// Measured roll/pitch rates to their accelerations.
    pub sigma_ddot: FilteredDerivative<2>,
    /// Roll/pitch references to their rates.
    pub sigma_r_dot: FilteredDerivative<2>,
    /// Roll/pitch reference rates to their accelerations.
    pub sigma_r_ddot: FilteredDerivative<2>,
    /// Low-pass of the measured roll/pitch for `ClikTilt::Filtered`.
    pub tilt: LowPass<2>,
    /// Optional low-pass of the roll/pitch references.
    pub sigma_r: LowPass<2>,
}

impl FilterState {
    /// Whether every filter holds finite values.
    pub fn is_finite(&self) -> bool {
        self.p_dot.is_finite()
            && self.q_dot.is_finite()
            && self.sigma_ddot.is_finite()
            && self.sigma_r_dot.is_finite()
            && self.sigma_r_ddot.is_finite()
            && self.tilt.is_finite()
            && self.sigma_r.is_finite()
    }
}

/// The lumped dynamic state of the controller: what `fmi2GetFMUstate` must save.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    /// Whether the first measurement has initialised the CLIK.
    pub started: bool,
    /// CLIK reference `zeta_r` (m, rad).
    pub zeta: [f64; 9],
    /// CLIK reference rate `zeta_r'` (m/s, rad/s).
    pub zeta_dot: [f64; 9],
    /// CLIK null-space posture (m, rad).
    pub posture: [f64; 9],
    /// The CLIK's `zeta_r''` of the previous sample (m/s^2, rad/s^2), read by
    /// [`ClikTilt::Predicted`].
    pub last_zeta_ddot: [f64; 9],
    /// Filters.
    pub filters: FilterState,
    /// `chi_hat`.
    pub chi: Vec<f64>,
    /// `theta_hat` of the mass regressor (kg); zeros when it is off.
    #[serde(default)]
    pub mass: [f64; aerial_arm_model::MASS_PARAMETERS],
    /// Each channel's recent share of samples withheld by the actuator limits, in [0, 1], for
    /// the anti-windup ([`anti_windup_frozen`]); zeros without limits.
    #[serde(default)]
    pub withheld_share: [f64; NDOF],
}

/// The controller.
#[derive(Debug, Clone)]
pub struct Controller {
    config: ControllerConfig,
    model: Model,
    allocation: RotorAllocation,
    channels: [ChannelGains; NDOF],
    clik: Clik,
    adaptive: Adaptive,
    filters: FilterState,
    /// Per-axis `Q_P` of `V_o` (45) for `[e_P; e_P']` (solution of `Q A + A^T Q = -I`).
    q_p: [Matrix2<f64>; 3],
    /// The CLIK's `zeta_r''` of the previous sample (for [`ClikTilt::Predicted`]).
    last_zeta_ddot: Zeta,
    started: bool,
    /// Each channel's recent share of samples at which a limit cut its command in the
    /// direction its update would push ([`anti_windup_frozen`]).
    withheld_share: [f64; NDOF],
    /// The mass regressor's scale (`mass_scale`) when it is on: a function of the model
    /// parameters, the nominal factor and the mass adaptation alone, for [`Controller::new_like`].
    mass_scale: Option<[f64; aerial_arm_model::MASS_PARAMETERS]>,
}

/// Eq. (22): the force `u_f = R_b [0, 0, f_z]` (N) of thrust `f_z` (N) at yaw `psi`, pitch
/// `theta`, roll `phi` (rad).
pub fn thrust_vector(f_z: f64, psi: f64, theta: f64, phi: f64) -> Vector3<f64> {
    aerial_arm_model::rotation_zyx(&Vector3::new(psi, theta, phi)).column(2) * f_z
}

/// Eqs. (23)-(25): total thrust `f_z = ||u_f||` (N) and the roll/pitch references that point the
/// thrust along `u_f` at yaw `psi` (rad), with atan2 for (24) and the arcsin argument of (25)
/// clamped to [-1, 1] (docs/SPEC.md §2). Returns `(f_z, theta_r, phi_r)`; at `u_f = 0` the angles are 0
/// and the caller must treat the vanishing thrust (Remark 1).
pub fn thrust_and_tilt(u_f: &Vector3<f64>, psi: f64) -> (f64, f64, f64) {
    let scale = u_f.amax();
    if scale == 0.0 {
        return (0.0, 0.0, 0.0);
    }
    // The angles depend only on the direction: compute them on u_f / max|u_f|, which cannot
    // overflow, whatever the magnitude.
    let u = u_f / scale;
    let (s, c) = psi.sin_cos();
    let theta = (u.x * c + u.y * s).atan2(u.z);
    let phi = ((u.x * s - u.y * c) / u.norm()).clamp(-1.0, 1.0).asin();
    (u_f.norm(), theta, phi)
}

/// Wraps an angle difference to (-pi, pi] (rad).
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w == -PI { PI } else { w }
}

/// Solution `Q` of `Q A + A^T Q = -I` for `A = [[0, 1], [-k, -c]]` (k, c > 0).
fn lyapunov_2x2(k: f64, c: f64) -> Matrix2<f64> {
    let q2 = 1.0 / (2.0 * k);
    let q3 = (q2 + 0.5) / c;
    let q1 = c * q2 + k * q3;
    Matrix2::new(q1, q2, q2, q3)
}

impl Controller {
    /// A controller; it starts (initialises the CLIK at the measured configuration) on its
    /// first step.
    pub fn new(config: ControllerConfig) -> Result<Self, ConfigError> {
        Self::construct(config, None)
    }

    /// [`Controller::new`] of `config`, given a controller built before: it takes from `like`
    /// what depends only on configuration the two share, so the result is that of `new(config)`.
    /// That is the mass regressor's scale (`mass_scale`, 99 evaluations of the regressor: about
    /// 170 us of the 173 us of a construction in the default preset), when the two have the
    /// same model parameters, nominal factor and mass adaptation. For a state restored (the FMU
    /// builds its controller from the restored values, like the one it runs) and for new gains.
    pub fn new_like(config: ControllerConfig, like: &Controller) -> Result<Self, ConfigError> {
        let shared = config.params == like.config.params
            && config.nominal_factor == like.config.nominal_factor
            && config.mass_adaptation == like.config.mass_adaptation;
        Self::construct(config, like.mass_scale.filter(|_| shared))
    }

    /// [`Controller::new`], with the mass scale when it is known.
    fn construct(
        config: ControllerConfig,
        known_scale: Option<[f64; aerial_arm_model::MASS_PARAMETERS]>,
    ) -> Result<Self, ConfigError> {
        config.validate()?;
        let model = Model::new(config.params.clone())
            .map_err(|e| ConfigError::new("params", e.to_string()))?;
        let g = &config.gains;
        let clik = Clik::new(model.clone(), config.clik_gains(), Zeta::zeros());
        let channels = g.channels(config.lyapunov_b_ratio);
        let mut adaptive = Adaptive::new(
            config.rbf.clone(),
            config.channel_beta(),
            std::array::from_fn(|i| channels[i].b),
            config.projection_radius,
        );
        let mut mass_scale = None;
        if let Some(m) = &config.mass_adaptation {
            let scale = match known_scale {
                Some(scale) => scale,
                None => Self::mass_scale(&model, config.nominal_factor, m)?,
            };
            adaptive = adaptive.with_mass(m.clone(), &scale);
            mass_scale = Some(scale);
        }
        if config.reversed_update_law {
            adaptive.reverse_update_law();
        }
        let q_p = std::array::from_fn(|k| {
            lyapunov_2x2(g.clik_p[k].abs().max(1e-9), g.clik_v[k].abs().max(1e-9))
        });
        let filters = Self::fresh_filters(&config);
        Ok(Controller {
            allocation: RotorAllocation::from_params(&config.params),
            model,
            channels,
            clik,
            adaptive,
            filters,
            q_p,
            last_zeta_ddot: Zeta::zeros(),
            started: false,
            withheld_share: [0.0; NDOF],
            mass_scale,
            config,
        })
    }

    fn fresh_filters(config: &ControllerConfig) -> FilterState {
        let tau = config.filter_time_constant;
        let tau_r = config.reference_filter_time_constant;
        let tilt_tau = match config.clik_tilt {
            ClikTilt::Filtered { time_constant } => time_constant,
            _ => 1.0,
        };
        FilterState {
            p_dot: FilteredDerivative::new(tau),
            q_dot: FilteredDerivative::new(tau),
            sigma_ddot: FilteredDerivative::new(tau),
            sigma_r_dot: FilteredDerivative::new(tau_r),
            sigma_r_ddot: FilteredDerivative::new(tau_r),
            tilt: LowPass::new(tilt_tau),
            sigma_r: LowPass::new(config.reference_lowpass_time_constant),
        }
    }

    /// The mass regressor `W = M_hat^-1 Y(xi, xi', a)` at the configuration of `kin`.
    fn mass_regressor(
        kin: &aerial_arm_model::Kinematics,
        nominal_factor: f64,
        m: &MassAdaptation,
        xi_dot: &Vector11,
        a: &Vector11,
    ) -> Result<MassRegressor, ControlError> {
        let y = kin.mass_regressor(xi_dot, a, &Vector3::from(m.payload_point))?;
        (kin.mass_matrix() * nominal_factor)
            .cholesky()
            .map(|c| c.solve(&y))
            .ok_or(ControlError::NonFiniteOutput { name: "M_hat^-1" })
    }

    /// The largest `|W_p|^2` (at rest) of each mass parameter over the operating region (at
    /// least 1e-6): the case study's initial posture `q0` and each joint moved by +-0.5 rad
    /// alone, each with roll and pitch in {-0.3, 0, 0.3} rad.
    fn mass_scale(
        model: &Model,
        nominal_factor: f64,
        m: &MassAdaptation,
    ) -> Result<[f64; aerial_arm_model::MASS_PARAMETERS], ConfigError> {
        let mut scale = [1e-6f64; aerial_arm_model::MASS_PARAMETERS];
        let q0 = SVector::<f64, ARM_DOF>::from(aerial_arm_model::Q0);
        let tilts = [-0.3, 0.0, 0.3];
        let zero = Vector11::zeros();
        for moved in 0..=2 * ARM_DOF {
            let mut q = q0;
            if moved > 0 {
                q[(moved - 1) / 2] += if moved % 2 == 1 { 0.5 } else { -0.5 };
            }
            for theta in tilts {
                for phi in tilts {
                    let mut xi = Vector11::zeros();
                    xi[index::THETA] = theta;
                    xi[index::PHI] = phi;
                    xi.fixed_rows_mut::<ARM_DOF>(6).copy_from(&q);
                    let w = model
                        .kinematics(&xi)
                        .map_err(ControlError::from)
                        .and_then(|kin| Self::mass_regressor(&kin, nominal_factor, m, &zero, &zero))
                        .map_err(|e| ConfigError::new("mass_adaptation", e.to_string()))?;
                    for (p, s) in scale.iter_mut().enumerate() {
                        *s = s.max(w.column(p).norm_squared());
                    }
                }
            }
        }
        Ok(scale)
    }

    /// The configuration.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The per-axis `Q_P` of `V_o` (45) for the CLIK's `[e_P; e_P']` (m, m/s): the solution of
    /// `Q A + A^T Q = -I` for `A = [[0, 1], [-K_p,k, -K_v,k]]`.
    pub fn v_o_position_forms(&self) -> &[Matrix2<f64>; 3] {
        &self.q_p
    }

    /// The per-channel inner-loop gains in `xi` order.
    pub fn channels(&self) -> &[ChannelGains; NDOF] {
        &self.channels
    }

    /// The adaptive estimator.
    pub fn adaptive(&self) -> &Adaptive {
        &self.adaptive
    }

    /// Back to the just-constructed state (not started, zero estimate, fresh filters).
    pub fn reset(&mut self) {
        self.filters = Self::fresh_filters(&self.config);
        self.adaptive
            .set_weights(&vec![0.0; self.adaptive.weights().len()]);
        self.adaptive.set_theta(&Default::default());
        self.clik.reset(Zeta::zeros());
        self.last_zeta_ddot = Zeta::zeros();
        self.started = false;
    }

    /// The dynamic state (for save/restore).
    pub fn state(&self) -> ControllerState {
        let (z, zd) = self.clik.state();
        ControllerState {
            started: self.started,
            zeta: z.into(),
            zeta_dot: zd.into(),
            posture: self.clik.posture().into(),
            last_zeta_ddot: self.last_zeta_ddot.into(),
            filters: self.filters,
            chi: self.adaptive.weights().to_vec(),
            mass: *self.adaptive.theta(),
            withheld_share: self.withheld_share,
        }
    }

    /// Restores a state saved by [`Controller::state`] of a controller with the same
    /// configuration; `false` (and nothing changed) if it does not fit.
    pub fn restore(&mut self, s: &ControllerState) -> bool {
        if s.chi.len() != self.adaptive.weights().len() {
            return false;
        }
        let finite = s
            .zeta
            .iter()
            .chain(&s.zeta_dot)
            .chain(&s.posture)
            .chain(&s.last_zeta_ddot)
            .chain(&s.chi)
            .chain(&s.mass)
            .all(|x| x.is_finite());
        let shares = s.withheld_share.iter().all(|x| (0.0..=1.0).contains(x));
        if !finite || !shares || !s.filters.is_finite() {
            return false;
        }
        self.adaptive.set_weights(&s.chi);
        self.adaptive.set_theta(&s.mass);
        self.clik.set_state(
            Zeta::from(s.zeta),
            Zeta::from(s.zeta_dot),
            Zeta::from(s.posture),
        );
        self.filters = s.filters;
        self.last_zeta_ddot = Zeta::from(s.last_zeta_ddot);
        self.started = s.started;
        self.withheld_share = s.withheld_share;
        true
    }

    /// Initialises at a measurement: CLIK at rest at the measured `zeta`, filters primed with
    /// zero rates. Called by the first [`Controller::step`] if not before.
    pub fn start(&mut self, y: &Measurement) -> Result<(), ControlError> {
        y.check()?;
        self.filters = Self::fresh_filters(&self.config);
        self.filters.p_dot.reset_to(&y.p_b, &Vector3::zeros());
        self.filters.q_dot.reset_to(&y.q, &SVector::zeros());
        let sigma = Sigma::new(y.phi_b[1], y.phi_b[2]);
        let sigma_dot = Sigma::new(y.dphi_b[1], y.dphi_b[2]);
        self.filters
            .sigma_ddot
            .reset_to(&sigma_dot, &Sigma::zeros());
        self.filters.tilt.update(&sigma, self.config.period);
        self.clik.reset(y.zeta());
        self.last_zeta_ddot = Zeta::zeros();
        self.started = true;
        Ok(())
    }

    /// The tilt predicted from the CLIK's previous vehicle acceleration reference (see
    /// [`ClikTilt::Predicted`]) (rad).
    fn predicted_tilt(&self) -> Sigma {
        let a = self.last_zeta_ddot.fixed_rows::<3>(0);
        // Eq. (21) with the total mass and a level, massless-arm approximation: the thrust is
        // along a + g0 e_z; then (23)-(25).
        let f = Vector3::new(a[0], a[1], a[2] + self.config.params.gravity);
        let (_, theta, phi) = thrust_and_tilt(&f, self.clik.state().0[3]);
        Sigma::new(theta, phi) * self.config.predicted_tilt_scale
    }

    /// One controller period: reads the reference and the measurement at sample `k`, returns
    /// the commands to hold until sample `k + 1`, and advances the CLIK, the filters and the
    /// adaptive estimate ([`Controller::evaluate`] then [`Controller::commit`]). Starts the
    /// controller at `y` if it has not started. On error nothing changes.
    pub fn step(&mut self, r: &Reference, y: &Measurement) -> Result<Output, ControlError> {
        if !self.started {
            // Start a copy, so that a first step that fails leaves this controller untouched.
            let mut started = self.clone();
            started.start(y)?;
            let (out, pending) = started.evaluate(r, y)?;
            *self = started;
            self.commit(pending);
            return Ok(out);
        }
        let (out, pending) = self.evaluate(r, y)?;
        self.commit(pending);
        Ok(out)
    }

    /// Whether the controller has started (its CLIK initialised at a measurement).
    pub fn started(&self) -> bool {
        self.started
    }

    /// Advances the controller by the step that [`Controller::evaluate`] computed.
    pub fn commit(&mut self, p: Pending) {
        self.filters = p.filters;
        self.clik.set_state(p.zeta, p.zeta_dot, self.clik.posture());
        self.last_zeta_ddot = p.zeta_ddot;
        self.withheld_share = p.withheld_share;
        if let Some(chi) = p.chi {
            self.adaptive.replace_weights(chi);
        }
        self.adaptive.set_theta(&p.theta);
    }

    /// The outputs at sample `k` from the reference and measurement at `k`, without changing
    /// the controller: a direct-feedthrough evaluation (the Controller FMU computes its outputs
    /// with this when its inputs change, and commits in `fmi2DoStep`). A controller that has not
    /// started is evaluated as if started at `y`.
    pub fn evaluate(
        &self,
        r: &Reference,
        y: &Measurement,
    ) -> Result<(Output, Pending), ControlError> {
        check_reference(r)?;
        y.check()?;
        if !self.started {
            let mut started = self.clone();
            started.start(y)?;
            return started.evaluate(r, y);
        }
        let h = self.config.period;
        let gains = &self.config.gains;
        let mut filters = self.filters;

        // Measurement filters (paper §5).
        let p_dot = filters.p_dot.update(&y.p_b, h);
        let q_dot = filters.q_dot.update(&y.q, h);
        let sigma = Sigma::new(y.phi_b[1], y.phi_b[2]);
        let sigma_dot = Sigma::new(y.dphi_b[1], y.dphi_b[2]);
        let sigma_ddot = filters.sigma_ddot.update(&sigma_dot, h);
        let tilt_lp = filters.tilt.update(&sigma, h);

        // Top layer.
        let tilt = match self.config.clik_tilt {
            ClikTilt::Measured => TiltInput {
                sigma,
                sigma_dot,
                sigma_ddot,
            },
            ClikTilt::Level => TiltInput::default(),
            ClikTilt::Predicted => TiltInput {
                sigma: self.predicted_tilt(),
                ..TiltInput::default()
            },
            ClikTilt::Filtered { time_constant } => TiltInput {
                sigma: tilt_lp,
                sigma_dot: (sigma - tilt_lp) / time_constant,
                sigma_ddot: Sigma::zeros(),
            },
        };
        let clik = self.clik.evaluate(r, &tilt)?;

        // Bottom layer at the measured configuration.
        let xi = y.xi();
        let mut xi_dot = Vector11::zeros();
        xi_dot.fixed_rows_mut::<3>(0).copy_from(&p_dot);
        xi_dot.fixed_rows_mut::<3>(3).copy_from(&y.dphi_b);
        xi_dot.fixed_rows_mut::<ARM_DOF>(6).copy_from(&q_dot);
        let kin = self.model.kinematics(&xi)?;
        // Nominal inertia (paper §5): every element of M scaled; C and g with true parameters.
        let m_hat = kin.mass_matrix() * self.config.nominal_factor;
        let bias = kin.bias_forces(&xi_dot)?;
        let (zr, zr_dot, zr_ddot) = (clik.zeta, clik.zeta_dot, clik.zeta_ddot);
        let pr = zr.fixed_rows::<3>(0);
        let pr_dot = zr_dot.fixed_rows::<3>(0);
        let pr_ddot = zr_ddot.fixed_rows::<3>(0);
        let qr = zr.fixed_rows::<ARM_DOF>(4);
        let qr_dot = zr_dot.fixed_rows::<ARM_DOF>(4);
        let qr_ddot = zr_ddot.fixed_rows::<ARM_DOF>(4);
        // Eq. (17).
        let alpha_q = qr_ddot
            + SVector::<f64, ARM_DOF>::from(gains.joint_v).component_mul(&(qr_dot - q_dot))
            + SVector::<f64, ARM_DOF>::from(gains.joint_p).component_mul(&(qr - y.q));
        // Eq. (18).
        let alpha_p = pr_ddot
            + Vector3::from(gains.position_v).component_mul(&(pr_dot - p_dot))
            + Vector3::from(gains.position_p).component_mul(&(pr - y.p_b));
        // Eq. (19).
        let psi_err = wrap_angle(zr[3] - y.phi_b[0]);
        let alpha_psi =
            zr_ddot[3] + gains.yaw_v * (zr_dot[3] - y.dphi_b[0]) + gains.yaw_p * psi_err;

        // The adaptive estimate: the RBF network (35) and, if on, the mass regressor at the
        // auxiliary accelerations, which stand for `xi''` (the roll/pitch rows, not known before
        // (24)-(25), taken as 0).
        let mass_regressor = match (&self.config.mass_adaptation, self.config.adaptive_enabled) {
            (Some(m), true) => {
                let mut a = Vector11::zeros();
                a.fixed_rows_mut::<3>(0).copy_from(&alpha_p);
                a[index::PSI] = alpha_psi;
                a.fixed_rows_mut::<ARM_DOF>(6).copy_from(&alpha_q);
                Some(Self::mass_regressor(
                    &kin,
                    self.config.nominal_factor,
                    m,
                    &xi_dot,
                    &a,
                )?)
            }
            _ => None,
        };
        let delta_hat_mass = mass_regressor
            .as_ref()
            .map_or_else(Vector11::zeros, |w| self.adaptive.mass_estimate(w));
        let delta_hat = if self.config.adaptive_enabled {
            self.adaptive.estimate(&xi) + delta_hat_mass
        } else {
            Vector11::zeros()
        };
        let d_hat = m_hat * delta_hat;

        // Eq. (21): M-bar keeps only the psi column of M_p-phi.
        let u_f: Vector3<f64> = m_hat.fixed_view::<3, 3>(0, 0) * alpha_p
            + m_hat.fixed_view::<3, 1>(0, index::PSI) * alpha_psi
            + m_hat.fixed_view::<3, ARM_DOF>(0, 6) * alpha_q
            + bias.fixed_rows::<3>(0)
            + d_hat.fixed_rows::<3>(0);
        let (thrust, theta_r, phi_r) = thrust_and_tilt(&u_f, y.phi_b[0]);
        if thrust.is_nan() || thrust < self.config.min_thrust {
            return Err(ControlError::VanishingThrust {
                thrust,
                min: self.config.min_thrust,
            });
        }
        let mut sigma_r = Sigma::new(theta_r, phi_r);
        if self.config.reference_lowpass_time_constant > 0.0 {
            sigma_r = filters.sigma_r.update(&sigma_r, h);
        }
        let (theta_r, phi_r) = (sigma_r[0], sigma_r[1]);
        let sigma_r_dot = filters.sigma_r_dot.update(&sigma_r, h);
        let sigma_r_ddot = filters.sigma_r_ddot.update(&sigma_r_dot, h);
        let kp_s = Sigma::new(gains.pitch_p, gains.roll_p);
        let kv_s = Sigma::new(gains.pitch_v, gains.roll_v);
        let pd =
            kv_s.component_mul(&(sigma_r_dot - sigma_dot)) + kp_s.component_mul(&(sigma_r - sigma));
        // Eqs. (26)-(27), or the PD form (28)-(29).
        let alpha_sigma = match self.config.attitude_law {
            AttitudeLaw::FeedForward => sigma_r_ddot + pd,
            AttitudeLaw::Pd => pd,
        };

        let mut alpha = Vector11::zeros();
        alpha.fixed_rows_mut::<3>(0).copy_from(&alpha_p);
        alpha[index::PSI] = alpha_psi;
        alpha[index::THETA] = alpha_sigma[0];
        alpha[index::PHI] = alpha_sigma[1];
        alpha.fixed_rows_mut::<ARM_DOF>(6).copy_from(&alpha_q);
        let m_alpha = m_hat * alpha;
        // Eq. (30) and eq. (32) with the corrected first term M_pq^T alpha_p (docs/SPEC.md §2): the
        // rows of M alpha + C xi' + g + d_hat.
        let u = m_alpha + bias + d_hat;
        let u_mu = u.fixed_rows::<3>(3).into_owned();
        let tau = u.fixed_rows::<ARM_DOF>(6).into_owned();
        // Eq. (31): mu_b = R_b^T T^-T u_mu.
        let t = euler_rate_matrix(&y.phi_b);
        let world_torque = t
            .transpose()
            .lu()
            .solve(&u_mu)
            .ok_or(ControlError::NonFiniteOutput { name: "T(phi)^-T" })?;
        let body_torque = kin.vehicle_rotation().transpose() * world_torque;
        let wrench = Wrench {
            thrust,
            torque: body_torque,
        };
        // Within the actuator limits when the controller knows them: the allocation by
        // priority (roll/pitch, then thrust, then yaw) and the joint torques clipped.
        let mut cut_channels = [false; NDOF];
        // What the limits withheld, `u` requested minus `u` delivered (N, N m), in the rows of
        // eq. (11).
        let mut deficit = Vector11::zeros();
        let (rotor_thrust, tau) = match &self.config.actuator_limits {
            Some(l) => {
                let f = self
                    .allocation
                    .rotor_forces_within(&wrench, l.thrust_min, l.thrust_max);
                let [thrust_cut, tilt_cut, yaw_cut] = f.cut;
                if thrust_cut || tilt_cut {
                    cut_channels[..3].fill(true);
                }
                if tilt_cut {
                    cut_channels[index::THETA] = true;
                    cut_channels[index::PHI] = true;
                }
                cut_channels[index::PSI] = yaw_cut;
                let m = l.joint_torque_max;
                let clipped = tau.map(|t| t.clamp(-m, m));
                for (j, (a, b)) in clipped.iter().zip(tau.iter()).enumerate() {
                    cut_channels[6 + j] = a != b;
                }
                let delivered = self.allocation.wrench(&f.forces);
                // Eq. (11): the collective's deficit acts along the requested force u_f (of
                // norm `thrust`), the torques' through T(phi)^T R_b.
                deficit
                    .fixed_rows_mut::<3>(0)
                    .copy_from(&(u_f * ((thrust - delivered.thrust) / thrust)));
                deficit.fixed_rows_mut::<3>(3).copy_from(
                    &(t.transpose() * (kin.vehicle_rotation() * (body_torque - delivered.torque))),
                );
                deficit
                    .fixed_rows_mut::<ARM_DOF>(6)
                    .copy_from(&(tau - clipped));
                (f.forces, clipped)
            }
            None => (self.allocation.rotor_forces(&wrench), tau),
        };
        let saturated = cut_channels.iter().any(|c| *c);
        if rotor_thrust
            .iter()
            .chain(tau.iter())
            .any(|v| !v.is_finite())
        {
            return Err(ControlError::NonFiniteOutput {
                name: "rotor_thrust",
            });
        }

        // Errors z = [xi_r - xi; xi_r' - xi'] of the update law (37).
        let mut xi_r = Vector11::zeros();
        xi_r.fixed_rows_mut::<3>(0).copy_from(&pr);
        xi_r[index::PSI] = zr[3];
        xi_r[index::THETA] = theta_r;
        xi_r[index::PHI] = phi_r;
        xi_r.fixed_rows_mut::<ARM_DOF>(6).copy_from(&qr);
        let mut xi_r_dot = Vector11::zeros();
        xi_r_dot.fixed_rows_mut::<3>(0).copy_from(&pr_dot);
        xi_r_dot[index::PSI] = zr_dot[3];
        xi_r_dot[index::THETA] = sigma_r_dot[0];
        xi_r_dot[index::PHI] = sigma_r_dot[1];
        xi_r_dot.fixed_rows_mut::<ARM_DOF>(6).copy_from(&qr_dot);
        let mut xi_err = xi_r - xi;
        xi_err[index::PSI] = psi_err;
        let xi_err_dot = xi_r_dot - xi_dot;

        // V_o of eq. (45).
        let qd = r.orientation;
        let qe = clik.orientation;
        let mut v_o = (qd.w - qe.w).powi(2) + (qd.imag() - qe.imag()).norm_squared();
        let w_err = clik.v_err.fixed_rows::<3>(3);
        v_o += w_err.norm_squared();
        for k in 0..3 {
            let e = nalgebra::Vector2::new(clik.e_p[k], clik.v_err[k]);
            v_o += e.dot(&(self.q_p[k] * e));
        }

        // Anti-windup ([`ActuatorLimits::anti_windup`]).
        let (frozen, withheld_share) = match &self.config.actuator_limits {
            Some(l) if l.anti_windup => anti_windup_frozen(
                &Withheld {
                    cut: cut_channels,
                    // Marked exactly when the roll/pitch torques were cut.
                    tilt_cut: cut_channels[index::THETA],
                    push: self.adaptive.update_direction(&xi_err, &xi_err_dot),
                    deficit,
                },
                &self.withheld_share,
                h,
                l.anti_windup_window,
            ),
            _ => ([false; NDOF], [0.0; NDOF]),
        };
        let chi_norm = self.adaptive.norm();
        let v_i = inner_lyapunov(
            &self.channels,
            &xi_err,
            &xi_err_dot,
            self.adaptive.beta(),
            &self.adaptive.channel_norms2(),
        ) + self.adaptive.mass_energy();
        // The update law (37) and the mass regressor's, over the period. No update of the
        // estimate from the error of a frozen channel (that error grows for want of actuation,
        // not of compensation).
        let (chi, theta) = if self.config.adaptive_enabled {
            let (err, err_dot) = anti_windup_errors(&frozen, &xi_err, &xi_err_dot);
            let theta = match &mass_regressor {
                Some(w) => self.adaptive.updated_mass(w, &err, &err_dot, h),
                None => *self.adaptive.theta(),
            };
            (Some(self.adaptive.updated(&xi, &err, &err_dot, h)), theta)
        } else {
            (None, *self.adaptive.theta())
        };
        let (zeta, zeta_dot) = self.clik.advanced(&zr_ddot, h);
        // The state after the sample is finite, or the sample fails: a state that is not could
        // neither be saved (JSON has no NaN) nor restored ([`Controller::restore`]).
        check_state(&[
            ("zeta_r", zeta.as_slice()),
            ("zeta_r'", zeta_dot.as_slice()),
            ("zeta_r''", zr_ddot.as_slice()),
            ("chi_hat", chi.as_deref().unwrap_or_default()),
            ("theta_hat", &theta),
        ])?;
        if !filters.is_finite() {
            return Err(ControlError::NonFiniteState { name: "filters" });
        }
        let pending = Pending {
            filters,
            zeta,
            zeta_dot,
            zeta_ddot: zr_ddot,
            chi,
            theta,
            withheld_share,
        };
        Ok((
            Output {
                command: Command {
                    rotor_thrust,
                    joint_torque: tau,
                },
                diagnostics: Diagnostics {
                    clik,
                    xi_r,
                    xi_r_dot,
                    xi_err,
                    xi_err_dot,
                    xi_dot,
                    alpha,
                    thrust,
                    body_torque,
                    delta_hat,
                    delta_hat_mass,
                    theta_hat: *self.adaptive.theta(),
                    v_o,
                    v_i,
                    chi_norm,
                    saturated,
                    cut_channels,
                    frozen_channels: frozen,
                },
            },
            pending,
        ))
    }
}

/// What the actuator limits withheld from each channel at a sample (`xi` order), for
/// [`anti_windup_frozen`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Withheld {
    /// The channels whose command a limit cut ([`Diagnostics::cut_channels`]).
    pub cut: [bool; NDOF],
    /// Whether the cut was of the roll/pitch torques, which steer the position channels'
    /// force: those channels are then cut in no direction of their own.
    pub tilt_cut: bool,
    /// The direction the update law would move each channel's estimate
    /// ([`crate::Adaptive::update_direction`]).
    pub push: Vector11,
    /// The generalised force requested minus that delivered, in the rows of eq. (11) (N, N m):
    /// the collective's deficit along the requested force `u_f`, the body torques' through
    /// `T(phi)^T R_b`, the joint torques' as clipped.
    pub deficit: Vector11,
}

/// Anti-windup by conditional integration (clamping: Åström and Hägglund, "Advanced PID
/// Control", ISA 2006, §3.5), per channel, for an intermittent saturation. A channel is
/// withheld at a sample when a limit cut its command and its update would ask for more of
/// what was withheld (`push_i deficit_i > 0`; under a roll/pitch cut the position channels,
/// whatever their direction). Its share of withheld samples is averaged over the last
/// `window` (s): `share_k = share_(k-1) + h / (window + h) (withheld_k - share_(k-1))`, a
/// first-order low-pass (backward Euler) of the 0/1 indicator. The update stops at a sample
/// when the channel is withheld there and was over most of the window (share > 1/2): the
/// estimate then cannot act through the command, and its growth would be wind-up. Withheld at
/// fewer samples, the uncut ones carry the estimate's growth, and it adapts. `window = 0`
/// stops it at every withheld sample. Returns the channels whose update stops and the new
/// shares (dimensionless, in [0, 1]), from the previous `share` and the period `h` (s).
pub fn anti_windup_frozen(
    w: &Withheld,
    share: &[f64; NDOF],
    h: f64,
    window: f64,
) -> ([bool; NDOF], [f64; NDOF]) {
    let a = h / (window + h);
    let withheld: [bool; NDOF] = std::array::from_fn(|i| {
        w.cut[i] && ((w.tilt_cut && i < 3) || w.push[i] * w.deficit[i] > 0.0)
    });
    let next: [f64; NDOF] =
        std::array::from_fn(|i| share[i] + a * (f64::from(u8::from(withheld[i])) - share[i]));
    (std::array::from_fn(|i| withheld[i] && next[i] > 0.5), next)
}

/// The errors that drive the adaptive update under anti-windup: those of the `frozen` channels
/// zeroed (their update stops; the update laws are per channel, and the mass regressor's sums
/// the channels' errors).
pub fn anti_windup_errors(
    frozen: &[bool; NDOF],
    err: &Vector11,
    err_dot: &Vector11,
) -> (Vector11, Vector11) {
    let keep = Vector11::from_fn(|i, _| if frozen[i] { 0.0 } else { 1.0 });
    (err.component_mul(&keep), err_dot.component_mul(&keep))
}

/// A step computed by [`Controller::evaluate`], to be applied by [`Controller::commit`].
#[derive(Debug, Clone)]
pub struct Pending {
    filters: FilterState,
    /// `zeta_r`, `zeta_r'` after the period ([`Clik::advanced`]).
    zeta: Zeta,
    zeta_dot: Zeta,
    /// `zeta_r''` of the sample (the predicted tilt's input at the next).
    zeta_ddot: Zeta,
    /// `chi_hat` after the update ([`crate::Adaptive::updated`]); `None` without adaptation.
    chi: Option<Vec<f64>>,
    /// `theta_hat` after the update (kg).
    theta: [f64; aerial_arm_model::MASS_PARAMETERS],
    withheld_share: [f64; NDOF],
}
