//! The plant: the rigid-body model integrated between communication points, with the
//! case study's seeded Gaussian measurement noise (paper §5, SPEC §3), optional aerodynamic drag
//! and wind, and optional per-rotor thrust limits (SPEC §2, off by default). The Plant FMU wraps
//! this type unchanged.

use nalgebra::{SVector, Vector3, Vector4};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use aerial_arm_control::Measurement;
use aerial_arm_model::{
    ARM_DOF, Model, ModelError, Params, Pose, Q0, RotorAllocation, State, Vector11, Wrench,
    generalised_input,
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

/// Configuration of the plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// Physical parameters (SPEC §1).
    pub params: Params,
    /// Initial coordinates `xi(0)` (m, rad).
    pub initial_xi: [f64; 11],
    /// Initial velocities `xi'(0)` (m/s, rad/s); the case study starts at rest.
    pub initial_xi_dot: [f64; 11],
    /// Measurement noise.
    pub noise: NoiseConfig,
    /// Largest internal RK4 step (s); each communication step is split evenly into steps no
    /// longer than this. Default 2 ms (two steps per 4 ms communication step): over the 60 s
    /// closed-loop case study the end-effector position differs from a 0.25 ms integration by
    /// 7e-12 m (1 ms: 4e-13 m; one 4 ms step: 1e-10 m), far below the 5 mm measurement noise.
    pub max_internal_step: f64,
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
            max_internal_step: 2e-3,
            drag_coefficient: 0.0,
            wind_velocity: [0.0; 3],
            thrust_limits_enabled: false,
            thrust_min: 0.0,
            thrust_max: 15.0,
        }
    }
}

/// The plant's dynamic state: what a saved FMU state must hold, noise generator included.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantState {
    /// Simulation time (s).
    pub time: f64,
    /// `xi` (m, rad).
    pub xi: [f64; 11],
    /// `xi'` (m/s, rad/s).
    pub xi_dot: [f64; 11],
    /// The noise generator.
    pub rng: Pcg64,
    /// The current (noisy) measurement, drawn at `time`.
    pub measurement: [f64; 14],
}

/// The plant.
#[derive(Debug, Clone)]
pub struct Plant {
    config: PlantConfig,
    model: Model,
    allocation: RotorAllocation,
    state: State,
    time: f64,
    rng: Pcg64,
    measurement: Measurement,
    limited: bool,
}

impl Plant {
    /// A plant at its initial state; the first measurement is drawn here.
    pub fn new(config: PlantConfig) -> Result<Self, ModelError> {
        let model = Model::new(config.params.clone())?;
        let bad = |name: &str, reason: &str| ModelError::InvalidParameter {
            name: name.to_owned(),
            reason: reason.to_owned(),
        };
        if !(config.max_internal_step > 0.0 && config.max_internal_step.is_finite()) {
            return Err(bad("max_internal_step", "must be finite and > 0"));
        }
        if !(config.drag_coefficient >= 0.0 && config.drag_coefficient.is_finite()) {
            return Err(bad("drag_coefficient", "must be finite and >= 0"));
        }
        let ordered = config.thrust_min < config.thrust_max;
        if config.thrust_limits_enabled && !ordered {
            return Err(bad("thrust_min", "must be below thrust_max"));
        }
        let n = &config.noise;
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
        let xi = Vector11::from(config.initial_xi);
        let xi_dot = Vector11::from(config.initial_xi_dot);
        model.kinematics(&xi)?.kinetic_energy(&xi_dot)?;
        let mut plant = Plant {
            allocation: RotorAllocation::from_params(&config.params),
            model,
            state: State { xi, xi_dot },
            time: 0.0,
            rng: Pcg64::seed_from_u64(config.noise.seed),
            measurement: Measurement::exact(&xi, &xi_dot),
            limited: false,
            config,
        };
        plant.draw_measurement();
        Ok(plant)
    }

    /// The configuration.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Simulation time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The true state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The measurement at the current time (noisy when noise is on); drawn once per step.
    pub fn measurement(&self) -> &Measurement {
        &self.measurement
    }

    /// True end-effector pose (m).
    pub fn end_effector_pose(&self) -> Pose {
        self.model
            .end_effector_pose(&self.state.xi)
            .expect("the state was validated when it was reached")
    }

    /// Whether a thrust limit clipped a rotor force during the last step.
    pub fn limited(&self) -> bool {
        self.limited
    }

    fn draw_measurement(&mut self) {
        let xi = &self.state.xi;
        let xi_dot = &self.state.xi_dot;
        let mut m = Measurement::exact(xi, xi_dot);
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
        }
        self.measurement = m;
    }

    /// The disturbance `d` of eq. (10) at a state (N, N m): the reaction of linear drag on the
    /// vehicle position coordinates, `d_p = c (p_b' - wind)`.
    fn disturbance(&self, x: &State) -> Vector11 {
        let mut d = Vector11::zeros();
        if self.config.drag_coefficient > 0.0 {
            let rel = x.xi_dot.fixed_rows::<3>(0) - Vector3::from(self.config.wind_velocity);
            d.fixed_rows_mut::<3>(0)
                .copy_from(&(rel * self.config.drag_coefficient));
        }
        d
    }

    /// Advances by `dt` (s) with rotor forces `f` (N) and joint torques `tau` (N m) held
    /// (zero-order hold), then draws the measurement at the new time. On error the plant is
    /// unchanged.
    pub fn step(
        &mut self,
        f: &Vector4<f64>,
        tau: &SVector<f64, ARM_DOF>,
        dt: f64,
    ) -> Result<(), ModelError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(ModelError::InvalidParameter {
                name: "dt".into(),
                reason: format!("communication step must be finite and > 0, got {dt}"),
            });
        }
        let mut f = *f;
        let mut limited = false;
        if self.config.thrust_limits_enabled {
            for v in f.iter_mut() {
                let c = v.clamp(self.config.thrust_min, self.config.thrust_max);
                limited |= c != *v;
                *v = c;
            }
        }
        let wrench: Wrench = self.allocation.wrench(&f);
        let n = (dt / self.config.max_internal_step).ceil().max(1.0) as usize;
        let h = dt / n as f64;
        let mut x = self.state;
        for _ in 0..n {
            // The input map (11) depends on the attitude: the rotor wrench is held in the body
            // frame and mapped at each RK4 stage.
            x = self.model.rk4_step_with(&x, h, |s| {
                let phi = s.xi.fixed_rows::<3>(3).into_owned();
                Ok((generalised_input(&phi, &wrench, tau)?, self.disturbance(s)))
            })?;
        }
        self.state = x;
        self.time += dt;
        self.limited = limited;
        self.draw_measurement();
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
            xi: self.state.xi.into(),
            xi_dot: self.state.xi_dot.into(),
            rng: self.rng.clone(),
            measurement: meas,
        }
    }

    /// Restores a saved state; rejects a non-finite or Euler-singular one (nothing changes).
    pub fn restore(&mut self, s: &PlantState) -> Result<(), ModelError> {
        let xi = Vector11::from(s.xi);
        let xi_dot = Vector11::from(s.xi_dot);
        self.model.kinematics(&xi)?;
        let rest = [s.time].into_iter().chain(s.xi_dot).chain(s.measurement);
        if let Some((index, value)) = rest.enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ModelError::NonFinite {
                quantity: "saved plant state [time, xi_dot, measurement]",
                index,
                value,
            });
        }
        let m = &s.measurement;
        self.measurement = Measurement {
            p_b: Vector3::new(m[0], m[1], m[2]),
            phi_b: Vector3::new(m[3], m[4], m[5]),
            dphi_b: Vector3::new(m[6], m[7], m[8]),
            q: SVector::from_column_slice(&m[9..14]),
        };
        self.state = State { xi, xi_dot };
        self.time = s.time;
        self.rng = s.rng.clone();
        Ok(())
    }
}
