//! The plant (docs/SPEC.md §1, "The plant is a simulator, not the controller's model"): the same bodies
//! as the controller's model, integrated as a floating base (unit-quaternion attitude, so any
//! attitude is simulated: tumbles, flips, pitch +-90 deg) by an error-controlled Dormand-Prince
//! 5(4) integrator that honours the master's tolerance, with
//! - the case study's seeded Gaussian measurement noise (paper §5, docs/SPEC.md §3) drawn on the plant's
//!   own sensor grid (`sensor_period`), held between sensor instants, so the master's step does
//!   not change the noise sequence;
//! - a payload picked up and released by the end effector at given times (the controller is
//!   not told);
//! - optional aerodynamic drag and wind, per-rotor thrust limits, joint torque limits and a
//!   first-order rotor lag (all off by default).
//!
//! The Plant FMU wraps this type unchanged. Its interface keeps the paper's coordinates
//! (`xi = [p_b, phi_b, q]`): `phi_b` is the ZYX decomposition of the attitude, defined
//! everywhere; the Euler rates `phi_b'` are undefined at pitch +-90 deg, so the plant also gives
//! the body rates `omega_b` and says when the Euler rates are not defined
//! ([`Plant::euler_rates_defined`]).

use nalgebra::{SVector, Vector3, Vector4};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use aerial_arm_control::Measurement;
use aerial_arm_model::{
    ARM_DOF, Dopri5, FloatingState, FloatingVector, IntegrationError, IntegrationStats,
    MIN_COS_PITCH, Model, ModelError, NX, Params, Payload, Pose, Q0, RotorAllocation, State,
    Vector11, ensure_finite, floating_tolerance, free_flyer_input,
};

/// Mean and standard deviation of one Gaussian noise channel (unit of the signal).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gaussian {
    /// Mean (unit of the signal).
    pub mean: f64,
    /// Standard deviation (unit of the signal).
    pub std: f64,
}

/// Measurement noise of the case study (paper §5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// Switches all noise on or off.
    pub enabled: bool,
    /// Seed of the generator (PCG64, `seed_from_u64`).
    pub seed: u64,
    /// Vehicle position noise (m): mean 1e-3, std 5e-3.
    pub position: Gaussian,
    /// Euler-angle noise (rad): mean 1e-3, std 1e-3.
    pub orientation: Gaussian,
    /// Euler-rate noise (rad/s): mean 5e-3, std 5e-3.
    pub rates: Gaussian,
    /// Joint-position noise (rad): mean 1e-4, std 5e-4.
    pub joints: Gaussian,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        NoiseConfig {
            enabled: true,
            seed: 1,
            position: Gaussian {
                mean: 1e-3,
                std: 5e-3,
            },
            orientation: Gaussian {
                mean: 1e-3,
                std: 1e-3,
            },
            rates: Gaussian {
                mean: 5e-3,
                std: 5e-3,
            },
            joints: Gaussian {
                mean: 1e-4,
                std: 5e-4,
            },
        }
    }
}

/// The payload of docs/SPEC.md §5: a rigid body the end effector holds from `pick_time` to
/// `release_time`. Mass 0 means no payload.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PayloadConfig {
    /// Mass (kg); 0: no payload.
    pub mass: f64,
    /// Centre of mass in the end-effector frame (m).
    pub com: [f64; 3],
    /// Inertia about the centre of mass, end-effector axes, row-major (kg m^2).
    pub inertia: [[f64; 3]; 3],
    /// When the end effector picks it up (s); negative: never. It attaches moving with the end
    /// effector: the generalised velocity is continuous (no impulse).
    pub pick_time: f64,
    /// When it is released (s); negative: never.
    pub release_time: f64,
}

impl Default for PayloadConfig {
    fn default() -> Self {
        PayloadConfig {
            mass: 0.0,
            com: [0.0; 3],
            inertia: [[1e-5, 0.0, 0.0], [0.0, 1e-5, 0.0], [0.0, 0.0, 1e-5]],
            pick_time: -1.0,
            release_time: -1.0,
        }
    }
}

impl PayloadConfig {
    /// Whether the payload is held at time `t` (s).
    pub fn held_at(&self, t: f64) -> bool {
        self.mass > 0.0
            && self.pick_time >= 0.0
            && t >= self.pick_time
            && (self.release_time < 0.0 || t < self.release_time)
    }
}

/// Configuration of the plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// Physical parameters (docs/SPEC.md §1).
    pub params: Params,
    /// Initial coordinates `xi(0)` (m, rad); any attitude.
    pub initial_xi: [f64; 11],
    /// Initial velocities `xi'(0)` (m/s, rad/s); the case study starts at rest.
    pub initial_xi_dot: [f64; 11],
    /// Measurement noise.
    pub noise: NoiseConfig,
    /// Relative tolerance of the error-controlled integrator when the master gives none
    /// (dimensionless; absolute floor: this times one unit of each state component, see
    /// [`aerial_arm_model::floating_tolerance`]). Default 1e-8. In the 60 s closed-loop case
    /// study the tolerance never binds: one step per 4 ms communication step, the end effector
    /// within 5e-14 m of a 0.1 ms RK4 integration. An open-loop swing of the arm needs about
    /// two steps per 4 ms at 1e-8 (four at 1e-10).
    pub tolerance: f64,
    /// Largest internal step of the integrator (s).
    pub max_internal_step: f64,
    /// 0 (default): error-controlled integration. > 0: classical fixed-step RK4 with steps no
    /// longer than this (s), for a map that is smooth in the state (linearisation by finite
    /// differences) and for comparison; the tolerance is then not used.
    pub fixed_step: f64,
    /// The sensors' sampling period (s): measurements (and their noise) are drawn at
    /// `k sensor_period` and held in between, whatever the master's step. Default 4 ms.
    pub sensor_period: f64,
    /// Linear aerodynamic drag on the vehicle, `F = -c (p_b' - wind)` (N s/m); 0: off.
    pub drag_coefficient: f64,
    /// Wind velocity in the world frame (m/s).
    pub wind_velocity: [f64; 3],
    /// Clamps each rotor force to `[thrust_min, thrust_max]` when true.
    pub thrust_limits_enabled: bool,
    /// Smallest rotor force (N).
    pub thrust_min: f64,
    /// Largest rotor force (N).
    pub thrust_max: f64,
    /// Clamps each joint torque to `[-joint_torque_max, joint_torque_max]` when true.
    pub joint_torque_limits_enabled: bool,
    /// Largest joint torque magnitude (N m).
    pub joint_torque_max: f64,
    /// Time constant of a first-order lag between commanded and produced rotor force (s);
    /// 0 (default): no lag.
    pub rotor_time_constant: f64,
    /// The payload (none by default).
    pub payload: PayloadConfig,
}

/// `xi(0)` of the case study: level vehicle, zero yaw, `q = q0`, placed so that the end effector
/// is at `p_e0` (m).
pub fn case_study_initial_xi(params: &Params, p_e0: Vector3<f64>) -> Result<Vector11, ModelError> {
    let model = Model::new(params.clone())?;
    let q0 = SVector::<f64, ARM_DOF>::from(Q0);
    let offset = aerial_arm_control::vehicle_offset(&model);
    let mut xi = Vector11::zeros();
    xi.fixed_rows_mut::<3>(0).copy_from(&(p_e0 + offset));
    xi.fixed_rows_mut::<ARM_DOF>(6).copy_from(&q0);
    Ok(xi)
}

impl Default for PlantConfig {
    fn default() -> Self {
        let params = Params::default();
        let xi = case_study_initial_xi(&params, Vector3::new(1.0, 0.0, 0.0))
            .expect("default parameters are valid");
        PlantConfig {
            params,
            initial_xi: xi.into(),
            initial_xi_dot: [0.0; 11],
            noise: NoiseConfig::default(),
            tolerance: 1e-8,
            max_internal_step: 0.02,
            fixed_step: 0.0,
            sensor_period: 4e-3,
            drag_coefficient: 0.0,
            wind_velocity: [0.0; 3],
            thrust_limits_enabled: false,
            thrust_min: 0.0,
            thrust_max: 15.0,
            joint_torque_limits_enabled: false,
            joint_torque_max: 1.0,
            rotor_time_constant: 0.0,
            payload: PayloadConfig::default(),
        }
    }
}

/// Why a step could not be taken: where (time) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlantError {
    /// A bad configuration, input or step.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The integrator could not advance the state (a tolerance it cannot meet, a blow-up).
    #[error("the integration stopped at t = {time} s: {reason}")]
    Integration {
        /// Time reached (s).
        time: f64,
        /// The integrator's message.
        reason: String,
    },
}

/// The plant's dynamic state: what a saved FMU state must hold, noise generators, the rotor
/// lag and the integrator's step size included (a restored plant replays bit for bit).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantState {
    /// Simulation time (s).
    pub time: f64,
    /// The floating-base state `[p_b, quaternion (w, x, y, z), q, nu]` (m, -, rad, m/s and
    /// rad/s in body axes).
    pub floating: Vec<f64>,
    /// The noise generator of the case study's channels.
    pub rng: Pcg64,
    /// The noise generator of the body-rate channel (a separate stream, so that the case
    /// study's noise sequence is the one of the Euler-angle plant).
    pub rng_gyro: Pcg64,
    /// Index of the next sensor instant `k sensor_period`.
    pub next_sensor: u64,
    /// The current (noisy) measurement `[p_b, phi_b, dphi_b, q]`, drawn at the last sensor
    /// instant.
    pub measurement: [f64; 14],
    /// The current measured body rates `omega_b` (rad/s).
    pub measured_omega_b: [f64; 3],
    /// The rotor forces being produced (N): the rotor lag's state.
    pub rotor_force: [f64; 4],
    /// Whether a command has been received (the lag starts at the first command: no
    /// transient from zero thrust at the start).
    pub rotor_started: bool,
    /// The integrator's next step size (s).
    pub next_step: f64,
    /// The relative tolerance in use.
    pub tolerance: f64,
}

impl PlantState {
    /// Overwrites the mechanical state with the one of the paper's coordinates (m, rad, m/s,
    /// rad/s): for tests and the linearisation, which perturb `xi` and `xi'`.
    pub fn set_euler(&mut self, xi: &Vector11, xi_dot: &Vector11) -> Result<(), ModelError> {
        self.floating = FloatingState::from_euler(xi, xi_dot)?
            .to_vector()
            .as_slice()
            .to_vec();
        Ok(())
    }
}

/// The plant.
#[derive(Debug, Clone)]
pub struct Plant {
    config: PlantConfig,
    model: Model,
    /// The model with the payload attached (the same as `model` without a payload).
    loaded: Model,
    allocation: RotorAllocation,
    state: FloatingState,
    time: f64,
    rng: Pcg64,
    rng_gyro: Pcg64,
    next_sensor: u64,
    measurement: Measurement,
    measured_omega_b: Vector3<f64>,
    rotor_force: Vector4<f64>,
    rotor_started: bool,
    integrator: Dopri5<NX>,
    tolerance: f64,
    limited: bool,
}

/// The largest number of internal steps in one communication step, however long: beyond it the
/// step is refused with a message (a tolerance the integrator cannot meet, a state blowing up).
pub const MAX_STEPS_PER_CALL: usize = 200_000;

/// The smallest mean internal step a communication step may need (s): a call of `h` seconds
/// may take at most `h / MIN_MEAN_STEP` internal steps ([`steps_allowed`]). Measured: along
/// a tumble the worst 4 ms call takes 4 steps at the default tolerance 1e-6, 36 at 1e-12 and
/// 81 at 1e-14 (a mean step of 49 us), so 1 us leaves a factor 50 beyond the tightest
/// tolerance. A parameter set that makes the dynamics stiffer than that (a 300 m link with a
/// light body, found by the fuzzer, needed 2e-8 s steps and took 7 s of CPU for one 4 ms call)
/// is refused in that call's time, not after 200 000 steps.
pub const MIN_MEAN_STEP: f64 = 1e-6;

/// Steps allowed in one call of `interval` seconds: `interval / MIN_MEAN_STEP`, at least
/// 1 000 (a short call keeps room for the restart after a discontinuity), at most
/// [`MAX_STEPS_PER_CALL`].
pub fn steps_allowed(interval: f64) -> usize {
    // Less a millionth of a step, so that 0.004 s / 1 us is 4 000 and not 4 001 by round-off.
    let n = (interval / MIN_MEAN_STEP - 1e-6).ceil();
    if n.is_finite() {
        (n as usize).clamp(1_000, MAX_STEPS_PER_CALL)
    } else {
        MAX_STEPS_PER_CALL
    }
}

/// The largest number of sensor instants one communication step may span (400 s at the default
/// 4 ms `sensor_period`, the controller FMU's limit of samples per step): each instant is a
/// separate integration, so a longer step is refused with a message rather than run for hours
/// (a step of 1e308 s, which nothing else bounds without a stop time, never ended).
pub const MAX_SENSOR_INSTANTS_PER_CALL: u64 = 100_000;

/// The body-rate noise stream's seed offset from `noise.seed`.
const GYRO_STREAM: u64 = 0x9E37_79B9_7F4A_7C15;

fn bad(name: &str, reason: &str) -> ModelError {
    ModelError::InvalidParameter {
        name: name.to_owned(),
        reason: reason.to_owned(),
    }
}

fn positive_finite(name: &str, v: f64) -> Result<(), ModelError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(bad(name, &format!("must be finite and > 0, got {v}")))
    }
}

fn non_negative_finite(name: &str, v: f64) -> Result<(), ModelError> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(bad(name, &format!("must be finite and >= 0, got {v}")))
    }
}

impl PlantConfig {
    /// Validates everything but the physical parameters (the model does those).
    fn validate(&self) -> Result<(), ModelError> {
        positive_finite("tolerance", self.tolerance)?;
        positive_finite("max_internal_step", self.max_internal_step)?;
        non_negative_finite("fixed_step", self.fixed_step)?;
        positive_finite("sensor_period", self.sensor_period)?;
        non_negative_finite("drag_coefficient", self.drag_coefficient)?;
        non_negative_finite("rotor_time_constant", self.rotor_time_constant)?;
        positive_finite("joint_torque_max", self.joint_torque_max)?;
        if self.wind_velocity.iter().any(|v| !v.is_finite()) {
            return Err(bad("wind_velocity", "must be finite"));
        }
        let ordered = self.thrust_min < self.thrust_max;
        if self.thrust_limits_enabled && !ordered {
            return Err(bad("thrust_min", "must be below thrust_max"));
        }
        let n = &self.noise;
        for (name, g) in [
            ("noise.position", n.position),
            ("noise.orientation", n.orientation),
            ("noise.rates", n.rates),
            ("noise.joints", n.joints),
        ] {
            if !(g.mean.is_finite() && g.std.is_finite() && g.std >= 0.0) {
                return Err(bad(name, "mean must be finite, std finite and >= 0"));
            }
        }
        let p = &self.payload;
        non_negative_finite("payload_mass", p.mass)?;
        for (name, t) in [
            ("payload_pick_time", p.pick_time),
            ("payload_release_time", p.release_time),
        ] {
            if !t.is_finite() {
                return Err(bad(name, "must be finite (negative: never)"));
            }
        }
        Ok(())
    }

    fn payload(&self) -> Payload {
        Payload {
            mass: self.payload.mass,
            com: self.payload.com,
            inertia: self.payload.inertia,
        }
    }
}

impl Plant {
    /// A plant at its initial state; the first measurement is drawn here (sensor instant 0).
    pub fn new(config: PlantConfig) -> Result<Self, ModelError> {
        config.validate()?;
        let model = Model::new(config.params.clone())?;
        let loaded = if config.payload.mass > 0.0 {
            model.with_payload(&config.payload())?
        } else {
            model.clone()
        };
        let xi = Vector11::from(config.initial_xi);
        let xi_dot = Vector11::from(config.initial_xi_dot);
        let state = FloatingState::from_euler(&xi, &xi_dot)?;
        model
            .free_flyer_kinematics(&state)?
            .kinetic_energy(&state.nu)?;
        let mut plant = Plant {
            allocation: RotorAllocation::from_params(&config.params),
            model,
            loaded,
            state,
            time: 0.0,
            rng: Pcg64::seed_from_u64(config.noise.seed),
            rng_gyro: Pcg64::seed_from_u64(config.noise.seed ^ GYRO_STREAM),
            next_sensor: 0,
            measurement: Measurement::exact(&xi, &xi_dot),
            measured_omega_b: Vector3::zeros(),
            rotor_force: Vector4::zeros(),
            rotor_started: false,
            integrator: Dopri5::new(config.max_internal_step, MAX_STEPS_PER_CALL),
            tolerance: config.tolerance,
            limited: false,
            config,
        };
        plant.sense();
        Ok(plant)
    }

    /// The configuration.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// The model of the arm without payload (the controller's bodies).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Simulation time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Sets the relative tolerance of the integrator (the master's `tolerance` of
    /// `fmi2SetupExperiment`); `None` restores the configured default.
    pub fn set_tolerance(&mut self, tolerance: Option<f64>) -> Result<(), ModelError> {
        let t = tolerance.unwrap_or(self.config.tolerance);
        positive_finite("tolerance", t)?;
        self.tolerance = t;
        Ok(())
    }

    /// The relative tolerance in use.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// The true floating-base state.
    pub fn floating(&self) -> &FloatingState {
        &self.state
    }

    /// The true state in the paper's coordinates: `xi` (always defined) and `xi'`, whose Euler
    /// rates are computed with `|cos theta|` held at [`MIN_COS_PITCH`] or above near pitch
    /// +-90 deg, where they are undefined ([`Plant::euler_rates_defined`]): finite, not exact.
    pub fn state(&self) -> State {
        self.euler().0
    }

    /// [`Plant::state`] and whether its Euler rates are defined, from one decomposition of the
    /// attitude ([`FloatingState::to_euler`]).
    pub fn euler(&self) -> (State, bool) {
        let (xi, xi_dot, defined) = self.state.to_euler(MIN_COS_PITCH);
        (State { xi, xi_dot }, defined)
    }

    /// Whether the Euler rates `phi_b'` are defined at the current attitude
    /// (`|cos theta| > MIN_COS_PITCH`).
    pub fn euler_rates_defined(&self) -> bool {
        self.euler().1
    }

    /// The true body rates `omega_b` (rad/s).
    pub fn omega_b(&self) -> Vector3<f64> {
        self.state.omega_body()
    }

    /// The measurement at the last sensor instant (noisy when noise is on).
    pub fn measurement(&self) -> &Measurement {
        &self.measurement
    }

    /// The measured body rates at the last sensor instant (rad/s).
    pub fn measured_omega_b(&self) -> Vector3<f64> {
        self.measured_omega_b
    }

    /// Whether the payload is held now.
    pub fn payload_held(&self) -> bool {
        self.config.payload.held_at(self.time)
    }

    /// The integrator's counters since the plant was built.
    pub fn integration_stats(&self) -> IntegrationStats {
        self.integrator.stats
    }

    /// True end-effector pose (m).
    pub fn end_effector_pose(&self) -> Pose {
        self.model
            .free_flyer_kinematics(&self.state)
            .expect("the state was validated when it was reached")
            .end_effector_pose()
    }

    /// Whether a thrust or torque limit clipped a command during the last step.
    pub fn limited(&self) -> bool {
        self.limited
    }

    /// Draws the measurement at the current (sensor) instant.
    fn sense(&mut self) {
        let x = self.state();
        let mut m = Measurement::exact(&x.xi, &x.xi_dot);
        let mut omega = self.state.omega_body();
        let n = self.config.noise;
        if n.enabled {
            let rng = &mut self.rng;
            let mut draw = |g: Gaussian| {
                let z: f64 = StandardNormal.sample(rng);
                g.mean + g.std * z
            };
            for k in 0..3 {
                m.p_b[k] += draw(n.position);
            }
            for k in 0..3 {
                m.phi_b[k] += draw(n.orientation);
            }
            for k in 0..3 {
                m.dphi_b[k] += draw(n.rates);
            }
            for k in 0..ARM_DOF {
                m.q[k] += draw(n.joints);
            }
            for w in omega.iter_mut() {
                let z: f64 = StandardNormal.sample(&mut self.rng_gyro);
                *w += n.rates.mean + n.rates.std * z;
            }
        }
        self.measurement = m;
        self.measured_omega_b = omega;
        self.next_sensor += 1;
    }

    /// The time of sensor instant `k` (s).
    fn sensor_time(&self, k: u64) -> f64 {
        k as f64 * self.config.sensor_period
    }

    /// The tolerance (s) within which a time is a sensor instant: a millionth of the sensor
    /// period. A master advances time by repeated addition (t_k = t_{k-1} + h), which drifts
    /// from k period by about 1e-11 s over a minute; `step`'s count of instants, `advance` and
    /// `restore`'s clock check use this one figure, so they agree on which instants a time has
    /// reached.
    fn sensor_eps(&self) -> f64 {
        1e-6 * self.config.sensor_period
    }

    /// Advances by `dt` (s) with rotor forces `f` (N) and joint torques `tau` (N m) held
    /// (zero-order hold; limits and the rotor lag applied), stopping at every sensor instant
    /// (measurement drawn) and payload event inside the step. On error the plant is unchanged
    /// and the error says where and why.
    pub fn step(
        &mut self,
        f: &Vector4<f64>,
        tau: &SVector<f64, ARM_DOF>,
        dt: f64,
    ) -> Result<(), PlantError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(bad(
                "dt",
                &format!("communication step must be finite and > 0, got {dt}"),
            )
            .into());
        }
        ensure_finite("rotor_thrust", f.as_slice())?;
        ensure_finite("joint_torque", tau.as_slice())?;
        // The sensor instants in the step: from the next one to the last at or before its end
        // (within `sensor_eps`), counted in floating point (the index of the end can pass u64).
        let period = self.config.sensor_period;
        let last = ((self.time + dt + self.sensor_eps()) / period).floor();
        let instants = last + 1.0 - self.next_sensor as f64;
        if instants > MAX_SENSOR_INSTANTS_PER_CALL as f64 {
            return Err(bad(
                "dt",
                &format!(
                    "a communication step of {dt} s spans {instants} sensor instants of the \
                     period {period} s, more than {MAX_SENSOR_INSTANTS_PER_CALL}: take shorter \
                     communication steps"
                ),
            )
            .into());
        }
        let before = self.clone();
        let result = self.advance(f, tau, dt);
        if result.is_err() {
            *self = before;
        }
        result
    }

    fn advance(
        &mut self,
        f: &Vector4<f64>,
        tau: &SVector<f64, ARM_DOF>,
        dt: f64,
    ) -> Result<(), PlantError> {
        let c = &self.config;
        let mut limited = false;
        let mut f_cmd = *f;
        if c.thrust_limits_enabled {
            for v in f_cmd.iter_mut() {
                let k = v.clamp(c.thrust_min, c.thrust_max);
                limited |= k != *v;
                *v = k;
            }
        }
        let mut tau = *tau;
        if c.joint_torque_limits_enabled {
            for v in tau.iter_mut() {
                let k = v.clamp(-c.joint_torque_max, c.joint_torque_max);
                limited |= k != *v;
                *v = k;
            }
        }
        if c.rotor_time_constant == 0.0 || !self.rotor_started {
            self.rotor_force = f_cmd;
        }
        self.rotor_started = true;
        let t_end = self.time + dt;
        // Sensor instants within `sensor_eps` of the end are the end.
        let eps = self.sensor_eps();
        while self.time < t_end {
            let mut b = t_end;
            let sensor = self.sensor_time(self.next_sensor);
            let sensing = sensor <= t_end + eps;
            if sensing {
                b = sensor.min(t_end);
                if t_end - b <= eps {
                    b = t_end;
                }
            }
            let p = &self.config.payload;
            let mut event = false;
            for te in [p.pick_time, p.release_time] {
                if p.mass > 0.0 && te > self.time && te <= b {
                    b = te;
                    event = true;
                }
            }
            // A sensor instant or event that rounding put at, or within `eps` of, the current
            // time is handled now, without an integration over a sliver of time.
            let b = b.max(self.time);
            if b - self.time > eps {
                self.integrate_to(b, &f_cmd, &tau)?;
            }
            self.time = b;
            if event {
                // The right-hand side jumps: start the step-size control afresh.
                self.integrator.restart();
            }
            if sensing && (self.time - sensor).abs() <= eps {
                self.sense();
            } else if b <= t_end && sensing && sensor < self.time - eps {
                // A sensor instant behind the time can never be reached: an inconsistent clock
                // (restore refuses one), reported rather than looped over.
                return Err(PlantError::Integration {
                    time: self.time,
                    reason: format!(
                        "sensor sample {} at {sensor} s is behind the time {} s",
                        self.next_sensor, self.time
                    ),
                });
            }
        }
        self.time = t_end;
        self.limited = limited;
        Ok(())
    }

    /// Integrates from `self.time` to `t1` with the commands held.
    fn integrate_to(
        &mut self,
        t1: f64,
        f_cmd: &Vector4<f64>,
        tau: &SVector<f64, ARM_DOF>,
    ) -> Result<(), PlantError> {
        let t0 = self.time;
        let lag = self.config.rotor_time_constant;
        let f0 = self.rotor_force;
        // First-order lag with the command held, solved exactly: f(t) = f_cmd + (f0 - f_cmd)
        // exp(-(t - t0) / T).
        let rotor = move |t: f64| {
            if lag > 0.0 {
                f_cmd + (f0 - f_cmd) * (-(t - t0) / lag).exp()
            } else {
                *f_cmd
            }
        };
        let drag = self.config.drag_coefficient;
        let wind = Vector3::from(self.config.wind_velocity);
        let model = if self.config.payload.held_at(self.time) {
            &self.loaded
        } else {
            &self.model
        };
        let allocation = self.allocation;
        let forces = |t: f64, s: &FloatingState| {
            let r_b = s.rotation();
            let wrench = allocation.wrench(&rotor(t));
            let force = if drag > 0.0 {
                (s.velocity_world() - wind) * -drag
            } else {
                Vector3::zeros()
            };
            free_flyer_input(&r_b, &wrench, tau, &force)
        };
        if self.config.fixed_step > 0.0 {
            let n = ((t1 - t0) / self.config.fixed_step).ceil().max(1.0) as usize;
            let h = (t1 - t0) / n as f64;
            let rhs = model.free_flyer_rhs(forces);
            let mut y = self.state.to_vector();
            for k in 0..n {
                let t = t0 + k as f64 * h;
                y = aerial_arm_model::rk4(t, &y, h, &rhs).map_err(|e| PlantError::Integration {
                    time: t,
                    reason: e.to_string(),
                })?;
            }
            self.state = FloatingState::from_vector(&y).map_err(|e| PlantError::Integration {
                time: t1,
                reason: e.to_string(),
            })?;
        } else {
            let tol = floating_tolerance(self.tolerance);
            self.integrator.max_steps = steps_allowed(t1 - t0);
            model
                .free_flyer_integrate(&mut self.integrator, t0, t1, &mut self.state, &tol, forces)
                .map_err(|e| integration_error(t0, e))?;
        }
        self.rotor_force = rotor(t1);
        Ok(())
    }

    /// The dynamic state (for save/restore).
    pub fn save(&self) -> PlantState {
        let m = &self.measurement;
        let mut meas = [0.0; 14];
        meas[0..3].copy_from_slice(m.p_b.as_slice());
        meas[3..6].copy_from_slice(m.phi_b.as_slice());
        meas[6..9].copy_from_slice(m.dphi_b.as_slice());
        meas[9..14].copy_from_slice(m.q.as_slice());
        PlantState {
            time: self.time,
            floating: self.state.to_vector().as_slice().to_vec(),
            rng: self.rng.clone(),
            rng_gyro: self.rng_gyro.clone(),
            next_sensor: self.next_sensor,
            measurement: meas,
            measured_omega_b: self.measured_omega_b.into(),
            rotor_force: self.rotor_force.into(),
            rotor_started: self.rotor_started,
            next_step: self.integrator.next_step,
            tolerance: self.tolerance,
        }
    }

    /// Restores a saved state; rejects a non-finite or malformed one (nothing changes).
    pub fn restore(&mut self, s: &PlantState) -> Result<(), ModelError> {
        if s.floating.len() != NX {
            return Err(bad(
                "saved plant state",
                &format!("floating state has {} values, not {NX}", s.floating.len()),
            ));
        }
        let mut state =
            FloatingState::from_vector(&FloatingVector::from_column_slice(&s.floating))?;
        // The saved quaternion is the unit quaternion the plant held: taken as it is when it is
        // unit to round-off, since normalising it again can move its last bits, and the run
        // would not continue exactly as without the save.
        let f = &s.floating;
        let saved = nalgebra::Quaternion::new(f[3], f[4], f[5], f[6]);
        if (saved.norm() - 1.0).abs() < 1e-12 {
            state.attitude = nalgebra::UnitQuaternion::new_unchecked(saved);
        }
        self.model.free_flyer_kinematics(&state)?;
        let rest = [s.time, s.next_step, s.tolerance]
            .into_iter()
            .chain(s.measurement)
            .chain(s.measured_omega_b)
            .chain(s.rotor_force);
        if let Some((index, value)) = rest.enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ModelError::NonFinite {
                quantity: "saved plant state [time, next_step, tolerance, measurement, omega, rotor]",
                index,
                value,
            });
        }
        positive_finite("saved tolerance", s.tolerance)?;
        if s.next_step < 0.0 {
            return Err(bad("saved next_step", "must be >= 0"));
        }
        // The sensor clock must agree with the time: every sensor instant up to the time taken,
        // the next one after it (a state that disagrees would never reach its next instant).
        let eps = self.sensor_eps();
        let consistent = s.time >= 0.0
            && s.next_sensor >= 1
            && self.sensor_time(s.next_sensor - 1) <= s.time + eps
            && self.sensor_time(s.next_sensor) > s.time + eps;
        if !consistent {
            return Err(bad(
                "saved sensor clock",
                &format!(
                    "next sensor sample {} (at {} s) does not follow the time {} s",
                    s.next_sensor,
                    self.sensor_time(s.next_sensor),
                    s.time
                ),
            ));
        }
        let m = &s.measurement;
        self.measurement = Measurement {
            p_b: Vector3::new(m[0], m[1], m[2]),
            phi_b: Vector3::new(m[3], m[4], m[5]),
            dphi_b: Vector3::new(m[6], m[7], m[8]),
            q: SVector::from_column_slice(&m[9..14]),
        };
        self.state = state;
        self.time = s.time;
        self.rng = s.rng.clone();
        self.rng_gyro = s.rng_gyro.clone();
        self.next_sensor = s.next_sensor;
        self.measured_omega_b = Vector3::from(s.measured_omega_b);
        self.rotor_force = Vector4::from(s.rotor_force);
        self.rotor_started = s.rotor_started;
        self.integrator.next_step = s.next_step;
        self.tolerance = s.tolerance;
        Ok(())
    }
}

fn integration_error(t0: f64, e: IntegrationError<ModelError>) -> PlantError {
    let time = match &e {
        IntegrationError::Rhs { time, .. }
        | IntegrationError::StepTooSmall { time, .. }
        | IntegrationError::TooManySteps { time, .. } => *time,
        _ => t0,
    };
    PlantError::Integration {
        time,
        reason: e.to_string(),
    }
}
