//! Controller parameters: the gains of Table 1, the two presets, and every choice the paper leaves
//! open (docs/SPEC.md §2), each a parameter with its unit.

use serde::{Deserialize, Serialize};

use aerial_arm_model::{NDOF, Params};

use crate::adaptive::{ChannelGains, MassAdaptation, RbfConfig};
use crate::clik::ClikGains;
use crate::error::ConfigError;

/// The gains of Table 1 (paper §5), all diagonal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    /// `K_p,P`: vehicle position proportional gain, eq. (18) (1/s^2).
    pub position_p: [f64; 3],
    /// `K_p,V`: vehicle position derivative gain, eq. (18) (1/s).
    pub position_v: [f64; 3],
    /// `k_psi,P`, eq. (19) (1/s^2).
    pub yaw_p: f64,
    /// `k_psi,V`, eq. (19) (1/s).
    pub yaw_v: f64,
    /// `k_theta,P`, eqs. (26)/(28) (1/s^2).
    pub pitch_p: f64,
    /// `k_theta,V`, eqs. (26)/(28) (1/s).
    pub pitch_v: f64,
    /// `k_phi,P`, eqs. (27)/(29) (1/s^2).
    pub roll_p: f64,
    /// `k_phi,V`, eqs. (27)/(29) (1/s).
    pub roll_v: f64,
    /// `K_q,P`: joint proportional gain, eq. (17) (1/s^2).
    pub joint_p: [f64; 5],
    /// `K_q,V`: joint derivative gain, eq. (17) (1/s).
    pub joint_v: [f64; 5],
    /// `K_p` of the CLIK (14): position rows (1/s^2), then orientation rows (1/s^2 per unit of
    /// the quaternion error).
    pub clik_p: [f64; 6],
    /// `K_v` of the CLIK (14) (1/s).
    pub clik_v: [f64; 6],
    /// `k_N`: damping of the internal motions projected onto the null space of `J_zeta`
    /// (the paper names the need, gives no value) (1/s).
    pub null_space_damping: f64,
    /// `k_NP`: stiffness of a null-space pull of the arm joints toward their initial
    /// configuration (1/s^2); 0 gives the paper's pure damping.
    pub null_space_posture: f64,
    /// `beta` of the update law (37) (dimensionless).
    pub beta: f64,
}

impl Gains {
    /// Table 1 verbatim. Known problems (docs/SPEC.md §2): its CLIK gains violate condition (48)
    /// (`0.6 < 7.5^2 / (2 * 7.5) = 3.75`) and its attitude loop (`k_P = 2, k_V = 1`) is slower
    /// than the position loop it serves, so the cascade is unstable; the paper gives no
    /// null-space gain (we take the `default` preset's).
    pub fn paper() -> Self {
        Gains {
            position_p: [12.0; 3],
            position_v: [5.0; 3],
            yaw_p: 8.0,
            yaw_v: 3.0,
            pitch_p: 2.0,
            pitch_v: 1.0,
            roll_p: 2.0,
            roll_v: 1.0,
            joint_p: [140.0; 5],
            joint_v: [20.0; 5],
            clik_p: [7.5; 6],
            clik_v: [0.6; 6],
            null_space_damping: 2.0,
            null_space_posture: 0.0,
            beta: 4.0,
        }
    }

    /// Table 1 changed only where the checks of docs/SPEC.md §4 require:
    /// - roll and pitch `k_P = 64` (Table 1: 2, 1; `k_V` below): the attitude loop must be
    ///   faster than the position loop (`sqrt(12)` = 3.5 rad/s) that commands it, or the
    ///   linearised cascade is unstable (check 3): 8 rad/s. (the reference point of an independent simulation, 100/14,
    ///   tracks as well noise-free; with the case study's noise 8 rad/s transmits less of the
    ///   noise on the roll/pitch references into the vehicle's tilt: max `||e_o||` over seeds
    ///   1-8 fell from 0.024 to 0.022 with the level CLIK, PD law and `k_V = 11.2`.)
    /// - CLIK `K_v = 5.5` (Table 1: 0.6): condition (48) needs `K_v > K_p^2 / (2 K_p) = 3.75`.
    /// - null-space damping `k_N = 2` (the paper gives none) and a weak posture pull
    ///   `k_NP = 1` that keeps the arm near `q0` over the 6 m climb.
    /// - joints `K_q,P = 600`, `K_q,V = 70` (Table 1: 140, 20): 24.5 rad/s, damping 1.4 on the
    ///   nominal model. A payload of 0.05 kg on the end effector (links of 0.04-0.08 kg) makes
    ///   the arm's inertia up to about four times the controller's `M`, which divides the joint
    ///   loop's effective gains by as much: damping `70 / (2 sqrt(4 * 600)) = 0.71` then. The
    ///   joint noise (0.5 mrad) lets the loop be fast.
    /// - roll and pitch `k_V = 14` (damping 0.875; before the robust campaigns, 11.2, damping
    ///   0.7): a vehicle inertia up to 20 % above the model's slows the attitude loop, and with
    ///   11.2 the cascade's horizontal mode rang at about 1 Hz with 1 cm in x.
    /// - vertical position `K_p,P = 15`, `K_p,V = 7` (Table 1: 12, 5; damping 0.72 to 0.9): the
    ///   vertical channel's fast bias integration ([`DEFAULT_BETA_FACTORS`]) takes damping from
    ///   the loop; with 12/5 the vehicle rang for seconds after a payload's pick-up.
    ///
    /// Measured with `sim/examples/robust_study.rs` on level P3 of the README (vehicle mass
    /// ±10 %, inertias and links ±20 %, payload up to 0.05 kg at 20 s; 100 runs, in process):
    /// tracking passed in 85 of 100 runs with joints 600/50, attitude 64/11.2 and vertical
    /// 12/5; the three changes above, one at a time, gave 37/40 (vertical), 39/40 (and
    /// attitude), 100/100 (and joints); the nominal case study improved (max `||e_p||` p50
    /// over seeds 1-8 from 0.0114 to 0.0102 m).
    pub fn default_preset() -> Self {
        Gains {
            position_p: [12.0, 12.0, 15.0],
            position_v: [5.0, 5.0, 7.0],
            joint_p: [600.0; 5],
            joint_v: [70.0; 5],
            pitch_p: 64.0,
            pitch_v: 14.0,
            roll_p: 64.0,
            roll_v: 14.0,
            clik_v: [5.5; 6],
            null_space_damping: 2.0,
            null_space_posture: 1.0,
            ..Gains::paper()
        }
    }

    /// The inner-loop channels in `xi` order: `p (3), psi, theta, phi, q (5)`, with the
    /// Lyapunov cross weight `b = b_ratio * k_V`.
    pub fn channels(&self, b_ratio: f64) -> [ChannelGains; NDOF] {
        let kp = [
            self.position_p[0],
            self.position_p[1],
            self.position_p[2],
            self.yaw_p,
            self.pitch_p,
            self.roll_p,
            self.joint_p[0],
            self.joint_p[1],
            self.joint_p[2],
            self.joint_p[3],
            self.joint_p[4],
        ];
        let kv = [
            self.position_v[0],
            self.position_v[1],
            self.position_v[2],
            self.yaw_v,
            self.pitch_v,
            self.roll_v,
            self.joint_v[0],
            self.joint_v[1],
            self.joint_v[2],
            self.joint_v[3],
            self.joint_v[4],
        ];
        std::array::from_fn(|i| ChannelGains {
            kp: kp[i],
            kv: kv[i],
            b: b_ratio * kv[i],
        })
    }
}

/// The two gain presets of docs/SPEC.md §2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// Table 1 verbatim, the paper's CLIK form. Diverges: kept to show it.
    Paper,
    /// Table 1 changed only where the stability checks require it; see
    /// [`ControllerConfig::preset`].
    Default,
}

/// How the attitude loop uses the roll/pitch references.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AttitudeLaw {
    /// Eqs. (26)-(27): PD plus the filtered reference's first and second derivatives.
    FeedForward,
    /// Eqs. (28)-(29): PD on the filtered reference, no second derivative (less noise).
    Pd,
}

/// Which roll/pitch the CLIK's kinematics use (docs/SPEC.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "mode")]
pub enum ClikTilt {
    /// The paper's (14): measured `sigma_b`, measured rate, filtered acceleration.
    Measured,
    /// A level vehicle: `sigma = 0` in the CLIK's kinematics, no `J_sigma` terms.
    Level,
    /// The tilt the vehicle is commanded to have, predicted from the CLIK's own (noise-free)
    /// vehicle acceleration reference of the previous sample through eqs. (22)-(25) with the
    /// total mass: `theta = atan2(a_x c_psi + a_y s_psi, a_z + g0)`, `phi = asin((a_x s_psi -
    /// a_y c_psi) / ||a + g0 e_z||)`. Quasi-static: no rate or acceleration terms, which would
    /// close a loop through the third and fourth derivatives of the reference.
    Predicted,
    /// The measured `sigma_b` through a first-order low-pass of the given time constant (s),
    /// with the filter's own rate; no acceleration term.
    Filtered {
        /// Time constant of the low-pass (s).
        time_constant: f64,
    },
}

/// Everything the controller needs, with SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// The gains.
    pub gains: Gains,
    /// Controller period `h` (s); the case study runs at 250 Hz.
    pub period: f64,
    /// The controller knows the inertia matrix only as `nominal_factor * M` (paper §5: 0.9).
    pub nominal_factor: f64,
    /// Time constant of the measurement filters (velocities, roll/pitch accelerations) (s).
    pub filter_time_constant: f64,
    /// Time constant of the filters that differentiate the roll/pitch references (s).
    pub reference_filter_time_constant: f64,
    /// Time constant of a low-pass on the roll/pitch references of (24)-(25) before the attitude
    /// loop (s); 0: off (the paper's form).
    pub reference_lowpass_time_constant: f64,
    /// Attitude law: (26)-(27) or (28)-(29).
    pub attitude_law: AttitudeLaw,
    /// Roll/pitch seen by the CLIK.
    pub clik_tilt: ClikTilt,
    /// Switches the adaptive term on (Fig. 5 compares on and off).
    pub adaptive_enabled: bool,
    /// The RBF set of the regressor (36).
    pub rbf: RbfConfig,
    /// `b / k_V` in each channel's `Q = [[k_P + b k_V, b], [b, 1]]`, in (0, 1).
    pub lyapunov_b_ratio: f64,
    /// The mass-parameter regressor beside the RBF network ([`MassAdaptation`]); `None`: off.
    /// A configuration file that omits it gets `None` (the paper's law), not the `default`
    /// preset's.
    #[serde(default)]
    pub mass_adaptation: Option<MassAdaptation>,
    /// Per-channel factor on `beta`, in `xi` order (`p` (3), `psi`, `theta`, `phi`, `q` (5)):
    /// channel `i` adapts with `beta_i = beta * beta_factors[i]` in (37) and (40). The
    /// uncertainty in acceleration units differs by orders of magnitude between channels (a
    /// light link's gravity error is tens of rad/s^2, the vehicle's a fraction of m/s^2), and so
    /// does the measurement noise the update law integrates (dimensionless). A configuration
    /// file that omits it gets ones (the paper's single `beta`), not the `default` preset's.
    #[serde(default = "unit_factors")]
    pub beta_factors: [f64; NDOF],
    /// Radius of the projection ball of each channel's weights (m/s^2 or rad/s^2); `None`: off.
    pub projection_radius: Option<f64>,
    /// `||u_f||` below this is a vanishing-thrust error (Remark 1) (N).
    pub min_thrust: f64,
    /// The actuators' limits, when the controller is to respect them ([`ActuatorLimits`]);
    /// `None` (both presets): the paper's unlimited allocation (12).
    #[serde(default)]
    pub actuator_limits: Option<ActuatorLimits>,
    /// Below this smallest singular value of `J_zeta` the pseudo-inverse is damped (m or rad).
    pub dls_threshold: f64,
    /// Physical parameters of the controller's internal model (defaults equal the plant's).
    pub params: Params,
    /// A factor on the tilt [`ClikTilt::Predicted`] feeds the CLIK (1: the prediction). A
    /// negative control of the linearisation only (it must find the factor at which the loop
    /// goes unstable); no file or FMU parameter reaches it.
    #[doc(hidden)]
    #[serde(skip, default = "unit")]
    pub predicted_tilt_scale: f64,
    /// The update law (37) with its sign reversed (the adaptation pushes the wrong way). A
    /// negative control of the Lyapunov decision only; no file or FMU parameter reaches it.
    #[doc(hidden)]
    #[serde(skip)]
    pub reversed_update_law: bool,
}

/// Limits of the actuators the controller respects (the plant's `thrust_min`, `thrust_max`,
/// `joint_torque_max`), and the anti-windup of the adaptive term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorLimits {
    /// Smallest rotor force (N).
    pub thrust_min: f64,
    /// Largest rotor force (N).
    pub thrust_max: f64,
    /// Largest joint torque magnitude (N m).
    pub joint_torque_max: f64,
    /// Anti-windup of the adaptive term by conditional integration per channel (clamping:
    /// Åström and Hägglund, "Advanced PID Control", ISA 2006, §3.5): the error of a channel
    /// does not drive the update law (37) (nor the mass regressor's) at a sample where a limit
    /// cut that channel's command in the direction its update would push, if it did so at
    /// most of the samples of the last [`ActuatorLimits::anti_windup_window`]
    /// ([`crate::Diagnostics::frozen_channels`], [`crate::anti_windup_frozen`]). An update
    /// that would move the command back out of the limit is never stopped.
    pub anti_windup: bool,
    /// The time constant (s) over which the anti-windup averages a channel's share of cut
    /// samples; 0: every cut sample stops the update. Measured in process, 20 runs at level P1
    /// with the rotors' limit at 6.5, 6.8, 7 and 8 N (hover needs 5.6 N; attitude torque cuts
    /// the collective for a few samples at a time), tracking passes out of 20:
    /// - window 0 s: 0, 0, 0, 20 (vehicle position p50 0.027 m at 7 N: the vertical estimate
    ///   starves);
    /// - 0.1 s: 0, 13, 20, 20; 0.2 s (the default): 0, 15, 20, 20; 0.5 s and 1 s: 0, 12, 20,
    ///   20; 2 s: 0, 12, 20, 20, and at 6.5 N 6 runs lose the orientation limit;
    /// - no anti-windup: 0, 12, 20, 20, and at 6.5 N 12 of 20 runs diverge;
    /// - at 6.5 N every window up to 1 s completes all 20 runs with ‖e_p‖ p50 0.076-0.077 m.
    #[serde(default = "default_anti_windup_window")]
    pub anti_windup_window: f64,
}

impl Default for ActuatorLimits {
    /// The plant's default limits (0-15 N per rotor, 1 N m per joint), anti-windup on over a
    /// 0.2 s window.
    fn default() -> Self {
        ActuatorLimits {
            thrust_min: 0.0,
            thrust_max: 15.0,
            joint_torque_max: 1.0,
            anti_windup: true,
            anti_windup_window: default_anti_windup_window(),
        }
    }
}

impl ActuatorLimits {
    /// `thrust_min >= 0` below `thrust_max`, a positive joint torque limit, an anti-windup
    /// window >= 0, all finite.
    pub fn validate(&self) -> Result<(), String> {
        let finite = [
            self.thrust_min,
            self.thrust_max,
            self.joint_torque_max,
            self.anti_windup_window,
        ]
        .iter()
        .all(|v| v.is_finite());
        if !finite {
            return Err("limits and the anti-windup window must be finite".into());
        }
        if self.anti_windup_window < 0.0 {
            return Err(format!(
                "anti_windup_window must be >= 0, got {} s",
                self.anti_windup_window
            ));
        }
        if !(self.thrust_min >= 0.0 && self.thrust_min < self.thrust_max) {
            return Err(format!(
                "need 0 <= thrust_min < thrust_max, got {} and {} N",
                self.thrust_min, self.thrust_max
            ));
        }
        if self.joint_torque_max <= 0.0 {
            return Err(format!(
                "joint_torque_max must be > 0, got {} N m",
                self.joint_torque_max
            ));
        }
        Ok(())
    }
}

/// [`ActuatorLimits::anti_windup_window`]'s default (s).
fn default_anti_windup_window() -> f64 {
    0.2
}

fn unit() -> f64 {
    1.0
}

fn unit_factors() -> [f64; NDOF] {
    [1.0; NDOF]
}

/// `beta_factors` of the `default` preset: the vertical position and the joints adapt 100
/// times faster than `beta` (their uncertainty is a mass's weight, large and constant), the
/// horizontal position, yaw and roll/pitch at `beta` (little uncertainty, noisy errors).
pub const DEFAULT_BETA_FACTORS: [f64; NDOF] =
    [1.0, 1.0, 0.01, 1.0, 1.0, 1.0, 0.01, 0.01, 0.01, 0.01, 0.01];

impl ControllerConfig {
    /// `beta_i = beta * beta_factors[i]` of each channel's update law (37).
    pub fn channel_beta(&self) -> [f64; NDOF] {
        std::array::from_fn(|i| self.gains.beta * self.beta_factors[i])
    }

    /// The gains of the top layer, eqs. (13)-(14), with the null-space terms and the damping
    /// threshold of the pseudo-inverse.
    pub fn clik_gains(&self) -> ClikGains {
        let g = &self.gains;
        ClikGains {
            kp: g.clik_p,
            kv: g.clik_v,
            k_n: g.null_space_damping,
            k_np: g.null_space_posture,
            dls_threshold: self.dls_threshold,
        }
    }

    /// The configuration of a preset.
    ///
    /// `paper`: Table 1, attitude law (26)-(27), the CLIK fed the measured roll/pitch (14), no
    /// filtering of the roll/pitch references. It diverges (docs/SPEC.md §2).
    ///
    /// `default`: [`Gains::default_preset`], and three choices the paper leaves open, measured
    /// on the noisy case study (seeds 1-8; figures in the crate README):
    /// - attitude law (28)-(29) (PD, no second derivative of the noisy references), as the paper
    ///   itself suggests for noisy references;
    /// - the CLIK on the tilt predicted from its own acceleration reference
    ///   ([`ClikTilt::Predicted`]): halves the noise-free `||e_o||` floor of the level vehicle;
    /// - a 20 ms low-pass on the roll/pitch references (the paper's "suitable filters");
    ///
    /// and an adaptive term measured on perturbed plants (the README's baselines): update gains
    /// per channel ([`DEFAULT_BETA_FACTORS`]), the bias term and the mass regressor
    /// ([`MassAdaptation::preset`]) on, the RBFs along the path off (`rbf.radial`; kept for the
    /// comparison), projection radius 100 (the joints' uncertainty reaches 50 rad/s^2, the
    /// paper-era radius 5 capped it).
    pub fn preset(preset: Preset) -> Self {
        let params = Params::default();
        let model =
            aerial_arm_model::Model::new(params.clone()).expect("default parameters are valid");
        let offset = vehicle_offset(&model);
        let (gains, clik_tilt, attitude_law, lowpass) = match preset {
            Preset::Paper => (
                Gains::paper(),
                ClikTilt::Measured,
                AttitudeLaw::FeedForward,
                0.0,
            ),
            Preset::Default => (
                Gains::default_preset(),
                ClikTilt::Predicted,
                AttitudeLaw::Pd,
                0.02,
            ),
        };
        let mut rbf = RbfConfig::along_case_study(25, offset);
        let (beta_factors, mass_adaptation, projection) = match preset {
            Preset::Paper => (unit_factors(), None, 5.0),
            Preset::Default => {
                rbf.radial = false;
                (
                    DEFAULT_BETA_FACTORS,
                    Some(MassAdaptation::preset(&params)),
                    100.0,
                )
            }
        };
        ControllerConfig {
            gains,
            period: 0.004,
            nominal_factor: 0.9,
            filter_time_constant: 0.03,
            reference_filter_time_constant: 0.03,
            reference_lowpass_time_constant: lowpass,
            attitude_law,
            clik_tilt,
            adaptive_enabled: true,
            rbf,
            lyapunov_b_ratio: 0.5,
            beta_factors,
            mass_adaptation,
            projection_radius: Some(projection),
            min_thrust: 0.1 * params.total_mass() * params.gravity,
            actuator_limits: None,
            dls_threshold: 1e-3,
            params,
            predicted_tilt_scale: 1.0,
            reversed_update_law: false,
        }
    }

    /// Checks ranges: positive period, gains and time constants; `b` ratio in (0, 1); a factor
    /// in (0, 2]; a valid model.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = ConfigError::positive;
        let g = &self.gains;
        positive("period", self.period)?;
        positive("nominal_factor", self.nominal_factor)?;
        positive("filter_time_constant", self.filter_time_constant)?;
        positive(
            "reference_filter_time_constant",
            self.reference_filter_time_constant,
        )?;
        positive("gains.beta", g.beta)?;
        for (i, f) in self.beta_factors.iter().enumerate() {
            positive(&format!("beta_factors[{}]", i + 1), *f)?;
        }
        if !(self.reference_lowpass_time_constant >= 0.0
            && self.reference_lowpass_time_constant.is_finite())
        {
            return Err(ConfigError::new(
                "reference_lowpass_time_constant",
                format!(
                    "must be finite and >= 0, got {}",
                    self.reference_lowpass_time_constant
                ),
            ));
        }
        positive("min_thrust", self.min_thrust)?;
        positive("dls_threshold", self.dls_threshold)?;
        self.rbf.validate()?;
        if !(self.lyapunov_b_ratio > 0.0 && self.lyapunov_b_ratio < 1.0) {
            return Err(ConfigError::new(
                "lyapunov_b_ratio",
                format!("must be in (0, 1), got {}", self.lyapunov_b_ratio),
            ));
        }
        if let Some(r) = self.projection_radius {
            positive("projection_radius", r)?;
        }
        if let ClikTilt::Filtered { time_constant } = self.clik_tilt {
            positive("clik_tilt.time_constant", time_constant)?;
        }
        if let Some(l) = &self.actuator_limits {
            l.validate()
                .map_err(|e| ConfigError::new("actuator_limits", e))?;
        }
        if let Some(m) = &self.mass_adaptation {
            m.validate()
                .map_err(|e| ConfigError::new("mass_adaptation", e))?;
        }
        // Gains may be zero or negative here on purpose (the harness decides Hurwitz); they
        // must be finite.
        let scalars = [
            g.yaw_p,
            g.yaw_v,
            g.pitch_p,
            g.pitch_v,
            g.roll_p,
            g.roll_v,
            g.null_space_damping,
            g.null_space_posture,
        ];
        let mut all = g
            .position_p
            .iter()
            .chain(&g.position_v)
            .chain(&g.joint_p)
            .chain(&g.joint_v)
            .chain(&g.clik_p)
            .chain(&g.clik_v)
            .chain(&scalars);
        if let Some(v) = all.find(|v| !v.is_finite()) {
            return Err(ConfigError::new("gains", format!("non-finite gain {v}")));
        }
        self.params
            .validate()
            .map_err(|e| ConfigError::new("params", e.to_string()))
    }
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig::preset(Preset::Default)
    }
}

/// `p_b - p_e` at the case study's initial configuration (level vehicle, `q = q0`) (m): where the
/// vehicle is relative to the end effector.
pub fn vehicle_offset(model: &aerial_arm_model::Model) -> nalgebra::Vector3<f64> {
    let q0 = nalgebra::SVector::<f64, 5>::from(aerial_arm_model::Q0);
    // arm_frames fails only on non-finite joints; q0 is a constant.
    -model.arm_frames(&q0).expect("q0 is finite")[5].translation
}
