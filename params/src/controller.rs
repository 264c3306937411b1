//! The parameters of `AerialArmController` (docs/SPEC.md §5): every gain, the preset, the attitude law,
//! the CLIK's tilt, the adaptive switch, the nominal factor, the RBF set, and the physical
//! parameters of the controller's internal model, over [`ControllerConfig`].

use aerial_arm_control::{
    ActuatorLimits, AttitudeLaw, ClikTilt, ConfigurationRbf, ControllerConfig, MassAdaptation,
    Preset, RbfInput,
};

use crate::field;
use crate::physical::physical;
use crate::table::{Enumeration, NamedValue, Parameters, Table, Variable};

/// The name of the preset parameter: setting it sets every variable that
/// [follows the preset](crate::Variable::follows_preset) and was not set explicitly to the
/// value of [`preset_config`].
pub const PRESET: &str = "preset";

static PRESET_TYPE: Enumeration = Enumeration {
    name: "Preset",
    description: "Gain preset",
    items: &[
        (
            "default",
            "Table 1 changed only where the stability checks require",
        ),
        (
            "paper",
            "Table 1 verbatim, the paper's CLIK form (diverges)",
        ),
    ],
};

static ATTITUDE_LAW: Enumeration = Enumeration {
    name: "AttitudeLaw",
    description: "Attitude law",
    items: &[("feed_forward", "Eqs. (26)-(27)"), ("pd", "Eqs. (28)-(29)")],
};

static RBF_INPUT: Enumeration = Enumeration {
    name: "RbfInput",
    description: "What the RBF network reads",
    items: &[
        (
            "vehicle_position",
            "The vehicle position p_b, centres rbf_centre (m)",
        ),
        (
            "configuration",
            "The joints and the tilt, normalised to the region rbf_region_*",
        ),
    ],
};

static CLIK_TILT: Enumeration = Enumeration {
    name: "ClikTilt",
    description: "Roll/pitch seen by the CLIK",
    items: &[
        ("measured", "The paper's (14)"),
        ("level", "A level vehicle"),
        (
            "predicted",
            "Tilt predicted from the CLIK's own acceleration reference",
        ),
        ("filtered", "Measured, low-passed (clik_tilt_time_constant)"),
    ],
};

fn preset_of(value: i32) -> Preset {
    if value == 2 {
        Preset::Paper
    } else {
        Preset::Default
    }
}

/// The configuration of the preset of value `value` of the parameter [`PRESET`].
pub fn preset_config(value: i32) -> ControllerConfig {
    ControllerConfig::preset(preset_of(value))
}

fn attitude_value(a: AttitudeLaw) -> i32 {
    match a {
        AttitudeLaw::FeedForward => 1,
        AttitudeLaw::Pd => 2,
    }
}

fn attitude_of(value: i32) -> AttitudeLaw {
    if value == 1 {
        AttitudeLaw::FeedForward
    } else {
        AttitudeLaw::Pd
    }
}

fn tilt_value(t: ClikTilt) -> i32 {
    match t {
        ClikTilt::Measured => 1,
        ClikTilt::Level => 2,
        ClikTilt::Predicted => 3,
        ClikTilt::Filtered { .. } => 4,
    }
}

fn tilt_of(value: i32, time_constant: f64) -> ClikTilt {
    match value {
        1 => ClikTilt::Measured,
        2 => ClikTilt::Level,
        3 => ClikTilt::Predicted,
        _ => ClikTilt::Filtered { time_constant },
    }
}

/// The start of `clik_tilt_time_constant` when the tilt is not filtered (s).
const DEFAULT_TILT_TIME_CONSTANT: f64 = 0.3;

/// The start of `projection_radius` when projection is off (1).
const PROJECTION_RADIUS_WHEN_OFF: f64 = 5.0;

/// The getter of one setting of an optional section of the configuration (the actuator limits,
/// the mass regressor): the configured one, or the one of `fallback` when the section is off.
fn optional_get<S: 'static>(
    section: fn(&ControllerConfig) -> Option<&S>,
    fallback: fn(&ControllerConfig) -> S,
    get: fn(&S) -> f64,
) -> impl Fn(&ControllerConfig) -> f64 + Send + Sync + 'static {
    move |c| section(c).map_or_else(|| get(&fallback(c)), get)
}

/// The setter of one setting of an optional section: applied only when the section is on (after
/// its `..._enabled` switch, in table order).
fn optional_set<S: 'static>(
    section: fn(&mut ControllerConfig) -> Option<&mut S>,
    set: fn(&mut S, f64),
) -> impl Fn(&mut ControllerConfig, f64) + Send + Sync + 'static {
    move |c, v| {
        if let Some(s) = section(c) {
            set(s, v);
        }
    }
}

/// The getter of one actuator limit: the configured one, or its default when the limits are off.
fn limit_get(
    get: fn(&ActuatorLimits) -> f64,
) -> impl Fn(&ControllerConfig) -> f64 + Send + Sync + 'static {
    optional_get(
        |c| c.actuator_limits.as_ref(),
        |_| ActuatorLimits::default(),
        get,
    )
}

/// The setter of one actuator limit (only when the limits are on).
fn limit_set(
    set: fn(&mut ActuatorLimits, f64),
) -> impl Fn(&mut ControllerConfig, f64) + Send + Sync + 'static {
    optional_set(|c| c.actuator_limits.as_mut(), set)
}

/// The getter of one mass-regressor setting: the configured one, or the preset's when the
/// regressor is off.
fn mass_get(
    get: fn(&MassAdaptation) -> f64,
) -> impl Fn(&ControllerConfig) -> f64 + Send + Sync + 'static {
    optional_get(
        |c| c.mass_adaptation.as_ref(),
        |c| MassAdaptation::preset(&c.params),
        get,
    )
}

/// The setter of one mass-regressor setting (only when the regressor is on).
fn mass_set(
    set: fn(&mut MassAdaptation, f64),
) -> impl Fn(&mut ControllerConfig, f64) + Send + Sync + 'static {
    optional_set(|c| c.mass_adaptation.as_mut(), set)
}

/// The parameters of the Controller FMU, in declaration order, with the start values of the
/// `default` preset. The preset comes first: setting it resets the configuration to the
/// preset's, and the entries after it overwrite what they set.
pub fn parameters() -> Parameters<ControllerConfig> {
    let mut f: Table<ControllerConfig> = Table::default();
    // Building a preset's configuration places the RBF centres along the case study (hundreds
    // of trajectory samples): a configuration that already is the default preset's is kept.
    let default = ControllerConfig::default();
    f.enumeration(
        PRESET,
        &PRESET_TYPE,
        "Gain preset; sets every gain and choice below that is not set explicitly",
        // A configuration does not record its preset: the start is `default`.
        |_| 1,
        move |c, v| {
            if !(v == 1 && *c == default) {
                *c = preset_config(v);
            }
        },
    )
    .enumeration(
        "attitude_law",
        &ATTITUDE_LAW,
        "Attitude law",
        |c| attitude_value(c.attitude_law),
        |c, v| c.attitude_law = attitude_of(v),
    )
    .following_preset()
    .entry(
        vec![
            Variable::enumeration(
                "clik_tilt",
                &CLIK_TILT,
                "Roll/pitch seen by the CLIK's kinematics",
            )
            .following_preset(),
            Variable::real(
                "clik_tilt_time_constant",
                "s",
                "Low-pass time constant when clik_tilt = filtered",
            )
            .min(0.0),
        ],
        |c, out| {
            out[0] = NamedValue::Integer(tilt_value(c.clik_tilt));
            out[1] = NamedValue::Real(match c.clik_tilt {
                ClikTilt::Filtered { time_constant } => time_constant,
                _ => DEFAULT_TILT_TIME_CONSTANT,
            });
        },
        |c, v| c.clik_tilt = tilt_of(v[0].integer(), v[1].real()),
    )
    .boolean_field(
        "adaptive_enabled",
        "Switches the adaptive term (33)-(37) on",
        field!(adaptive_enabled),
    )
    .boolean(
        "projection_enabled",
        "Keeps each channel's weights in a ball (each update step projected onto it)",
        |c| c.projection_radius.is_some(),
        |c, v| {
            c.projection_radius =
                v.then(|| c.projection_radius.unwrap_or(PROJECTION_RADIUS_WHEN_OFF))
        },
    )
    .boolean_field(
        "rbf_bias_term",
        "Adds a constant basis function to every channel",
        field!(rbf.bias_term),
    )
    .embed(config_fields(), |c| c, |c| c)
    .embed(
        physical("model."),
        |c: &ControllerConfig| &c.params,
        |c| &mut c.params,
    );
    Parameters {
        model: "AerialArmController",
        table: f,
        defaults: ControllerConfig::default(),
    }
}

/// The gains and settings of [`ControllerConfig`] that a preset sets. The gains that make sense
/// to change while the controller runs are [tunable](Table::tunable) (docs/SPEC.md §5, "Sampled-data
/// semantics"): the PD gains of every channel, eqs. (17)-(19), (26)-(29), the CLIK's `K_p`, `K_v`
/// of eq. (14), its null-space gains `k_N`, `k_NP`, and `beta` of the update law (37). The
/// period, the filters, the RBF layout and the choices are fixed: they shape the controller's
/// state, not only its law.
fn config_fields() -> Table<ControllerConfig> {
    let mut f: Table<ControllerConfig> = Table::default();
    f.scalar_field(
        "period",
        "s",
        "Sample period h: the controller samples its inputs at start + k h and holds its outputs in between (any communication step works)",
        field!(period),
    )
    .min(0.0)
    .scalar_field(
        "nominal_factor",
        "1",
        "The controller knows M only as nominal_factor * M (paper: 0.9)",
        field!(nominal_factor),
    )
    .min(0.0)
    .scalar_field(
        "filter_time_constant",
        "s",
        "Time constant of the measurement filters (paper: 0.03 s)",
        field!(filter_time_constant),
    )
    .min(0.0)
    .scalar_field(
        "reference_filter_time_constant",
        "s",
        "Time constant of the filters differentiating the roll/pitch references",
        field!(reference_filter_time_constant),
    )
    .min(0.0)
    .scalar_field(
        "reference_lowpass_time_constant",
        "s",
        "Low-pass on the roll/pitch references (0: off)",
        field!(reference_lowpass_time_constant),
    )
    .min(0.0)
    .array_field(
        "K_pP",
        "1/s2",
        "Vehicle position proportional gain K_p,P, eq. (18)",
        field!(gains.position_p),
    )
    .tunable()
    .array_field(
        "K_pV",
        "1/s",
        "Vehicle position derivative gain K_p,V, eq. (18)",
        field!(gains.position_v),
    )
    .tunable()
    .scalar_field(
        "k_psiP",
        "1/s2",
        "Yaw proportional gain, eq. (19)",
        field!(gains.yaw_p),
    )
    .tunable()
    .scalar_field(
        "k_psiV",
        "1/s",
        "Yaw derivative gain, eq. (19)",
        field!(gains.yaw_v),
    )
    .tunable()
    .scalar_field(
        "k_thetaP",
        "1/s2",
        "Pitch proportional gain, eqs. (26)/(28)",
        field!(gains.pitch_p),
    )
    .tunable()
    .scalar_field(
        "k_thetaV",
        "1/s",
        "Pitch derivative gain, eqs. (26)/(28)",
        field!(gains.pitch_v),
    )
    .tunable()
    .scalar_field(
        "k_phiP",
        "1/s2",
        "Roll proportional gain, eqs. (27)/(29)",
        field!(gains.roll_p),
    )
    .tunable()
    .scalar_field(
        "k_phiV",
        "1/s",
        "Roll derivative gain, eqs. (27)/(29)",
        field!(gains.roll_v),
    )
    .tunable()
    .array_field(
        "K_qP",
        "1/s2",
        "Joint proportional gain K_q,P, eq. (17)",
        field!(gains.joint_p),
    )
    .tunable()
    .array_field(
        "K_qV",
        "1/s",
        "Joint derivative gain K_q,V, eq. (17)",
        field!(gains.joint_v),
    )
    .tunable()
    .array_field(
        "K_p",
        "1/s2",
        "CLIK gain K_p of eq. (14): position rows, then orientation rows",
        field!(gains.clik_p),
    )
    .tunable()
    .array_field(
        "K_v",
        "1/s",
        "CLIK gain K_v of eq. (14)",
        field!(gains.clik_v),
    )
    .tunable()
    .scalar_field(
        "k_N",
        "1/s",
        "Null-space damping of the internal motions",
        field!(gains.null_space_damping),
    )
    .tunable()
    .scalar_field(
        "k_NP",
        "1/s2",
        "Null-space pull of the joints toward their initial configuration",
        field!(gains.null_space_posture),
    )
    .tunable()
    .scalar_field(
        "beta",
        "1",
        "Gain beta of the update law (37)",
        field!(gains.beta),
    )
    .tunable()
    .min(0.0)
    .array_field(
        "beta_factors",
        "1",
        "Per-channel factor on beta (p, psi, theta, phi, q): channel i adapts with beta * beta_factors[i]",
        field!(beta_factors),
    )
    .min(0.0)
    .boolean_field(
        "rbf_radial",
        "Uses the radial basis functions of the selected input (off: the bias term alone)",
        field!(rbf.radial),
    )
    .boolean_field(
        "rbf_normalised",
        "Divides the radial values by their sum (normalised RBF network; off: the paper's (36))",
        field!(rbf.normalised),
    )
    .enumeration(
        "rbf_input",
        &RBF_INPUT,
        "What the RBFs (36) read",
        |c| match c.rbf.input {
            RbfInput::VehiclePosition => 1,
            RbfInput::Configuration => 2,
        },
        |c, v| {
            c.rbf.input = if v == 2 {
                RbfInput::Configuration
            } else {
                RbfInput::VehiclePosition
            }
        },
    )
    .integer(
        "rbf_configuration_centres",
        (1, 256),
        "Number of RBF centres covering the configuration region (the region's centre, then Halton points)",
        |c| c.rbf.configuration.centres.len() as i32,
        |c, v| {
            let q = &c.rbf.configuration;
            c.rbf.configuration =
                ConfigurationRbf::covering(q.region_centre, q.half_range, v.max(1) as usize, q.width);
        },
    )
    .scalar_field(
        "rbf_configuration_width",
        "1",
        "Width sigma of the configuration RBFs (36), in normalised coordinates",
        field!(rbf.configuration.width),
    )
    .min(0.0)
    .array_field(
        "rbf_region_centre",
        "rad",
        "Centre of the configuration region: q1..q5, theta, phi",
        field!(rbf.configuration.region_centre),
    )
    .array_field(
        "rbf_region_half_range",
        "rad",
        "Half-width of the configuration region per coordinate (q1..q5, theta, phi): the RBFs read (x - centre) / half_range",
        field!(rbf.configuration.half_range),
    )
    .min(0.0)
    .boolean(
        "mass_adaptation_enabled",
        "Adds the mass regressor (vehicle, links, payload masses) beside the RBF network",
        |c| c.mass_adaptation.is_some(),
        |c, v| {
            c.mass_adaptation = if v {
                c.mass_adaptation
                    .clone()
                    .or_else(|| Some(MassAdaptation::preset(&c.params)))
            } else {
                None
            }
        },
    )
    .scalar(
        "mass_adaptation_rate",
        "1/s3",
        "Adaptation rate gamma of the mass regressor (Gamma_p = gamma / max |W_p|^2; when mass_adaptation_enabled)",
        mass_get(|m| m.rate),
        mass_set(|m, v| m.rate = v),
    )
    .min(0.0)
    .scalar(
        "mass_adaptation_payload_rate",
        "1/s3",
        "Adaptation rate of the payload's mass in the mass regressor (Gamma = rate / max |W|^2 as for mass_adaptation_rate): a payload arrives as a step at a pick-up and must be identified within seconds (when mass_adaptation_enabled)",
        mass_get(|m| m.payload_rate),
        mass_set(|m, v| m.payload_rate = v),
    )
    .min(0.0)
    .scalar(
        "mass_payload_max",
        "kg",
        "Largest payload mass the mass regressor may estimate (when mass_adaptation_enabled)",
        mass_get(|m| m.upper[6]),
        mass_set(|m, v| m.upper[6] = v),
    )
    .min(0.0)
    .scalar_field(
        "lyapunov_b_ratio",
        "1",
        "b / k_V in each channel's Q = [[k_P + b k_V, b], [b, 1]], in (0, 1)",
        field!(lyapunov_b_ratio),
    )
    .min(0.0)
    .scalar(
        "projection_radius",
        "1",
        "Radius of the projection ball of each channel's weights (when projection_enabled)",
        // Applied after `projection_enabled` (table order): sets the radius only when on.
        |c| c.projection_radius.unwrap_or(PROJECTION_RADIUS_WHEN_OFF),
        |c, v| {
            if let Some(r) = &mut c.projection_radius {
                *r = v;
            }
        },
    )
    .min(0.0)
    .scalar_field(
        "min_thrust",
        "N",
        "||u_f|| below this is a vanishing-thrust error (Remark 1)",
        field!(min_thrust),
    )
    .min(0.0)
    .boolean(
        "actuator_limits_enabled",
        "The controller respects the actuator limits below: rotor forces by priority (roll/pitch, then thrust, then yaw), joint torques clipped",
        |c| c.actuator_limits.is_some(),
        |c, v| {
            c.actuator_limits = if v {
                c.actuator_limits.clone().or_else(|| Some(ActuatorLimits::default()))
            } else {
                None
            }
        },
    )
    .scalar(
        "thrust_min",
        "N",
        "Smallest rotor force the allocation may command (when actuator_limits_enabled)",
        limit_get(|l| l.thrust_min),
        limit_set(|l, v| l.thrust_min = v),
    )
    .min(0.0)
    .scalar(
        "thrust_max",
        "N",
        "Largest rotor force the allocation may command (when actuator_limits_enabled)",
        limit_get(|l| l.thrust_max),
        limit_set(|l, v| l.thrust_max = v),
    )
    .min(0.0)
    .scalar(
        "joint_torque_max",
        "N.m",
        "Largest joint torque magnitude the controller may command (when actuator_limits_enabled)",
        limit_get(|l| l.joint_torque_max),
        limit_set(|l, v| l.joint_torque_max = v),
    )
    .min(0.0)
    .boolean(
        "anti_windup_enabled",
        "The error of a channel does not drive the adaptive update at a sample where an actuator limit cut its command in the direction the update would push, if it did at most samples of the last anti_windup_window (when actuator_limits_enabled)",
        |c| c.actuator_limits.clone().unwrap_or_default().anti_windup,
        |c, v| {
            if let Some(l) = &mut c.actuator_limits {
                l.anti_windup = v;
            }
        },
    )
    .scalar(
        "anti_windup_window",
        "s",
        "Time constant over which the anti-windup averages a channel's share of cut samples; 0: every cut sample stops the update (when actuator_limits_enabled)",
        limit_get(|l| l.anti_windup_window),
        limit_set(|l, v| l.anti_windup_window = v),
    )
    .min(0.0)
    .scalar_field(
        "dls_threshold",
        "1",
        "Smallest singular value of J_zeta below which its inverse is damped",
        field!(dls_threshold),
    )
    .min(0.0)
    .scalar_field(
        "rbf_width",
        "m",
        "Width sigma of the RBFs (36)",
        field!(rbf.width),
    )
    .min(0.0);
    let n = ControllerConfig::default().rbf.centres.len();
    for h in 0..n {
        for k in 0..3 {
            f.scalar(
                format!("rbf_centre[{},{}]", h + 1, k + 1),
                "m",
                format!(
                    "Centre {} of the RBFs (36), vehicle-position coordinate {}",
                    h + 1,
                    k + 1
                ),
                move |c| c.rbf.centres[h][k],
                move |c, v| c.rbf.centres[h][k] = v,
            );
        }
    }
    f.all_following_preset()
}
