//! `AerialArmController`: the two-layer adaptive controller (SPEC §2, §5), wrapping
//! [`aerial_arm_control::Controller`] unchanged.
//!
//! Outputs have direct feedthrough: at a communication point they are computed from the inputs
//! at that point ([`Controller::evaluate`]), and `fmi2DoStep` commits that computation
//! ([`Controller::commit`]). A master sets the controller's inputs, reads its outputs, then
//! steps: the commands held over `[t, t + h)` come from the measurements at `t`, as in the
//! in-process simulation.

use std::sync::OnceLock;

use aerial_arm_control::{
    AttitudeLaw, CaseStudy, ClikTilt, Controller as Ctrl, ControllerConfig, ControllerState,
    Measurement, Pending, Preset, Reference,
};
use aerial_arm_fmi2::{Described, Slave, SlaveError, Values};
use aerial_arm_model::Params;
use aerial_arm_modeldescription::{BaseType, Builder};
use aerial_arm_sim::PlantConfig;
use nalgebra::{Quaternion, SVector, UnitQuaternion, Vector3};

use crate::fields::{Fields, physical};
use crate::{case_study_experiment, overview};

/// The variables of the Controller FMU.
pub struct Vars {
    config: Fields<ControllerConfig>,
    physical: Fields<Params>,
    preset: u32,
    attitude_law: u32,
    clik_tilt: u32,
    clik_tilt_time_constant: u32,
    adaptive_enabled: u32,
    projection_enabled: u32,
    rbf_bias_term: u32,
    // Inputs.
    p_ed: Vec<u32>,
    v_ed: Vec<u32>,
    a_ed: Vec<u32>,
    q_ed: Vec<u32>,
    w_ed: Vec<u32>,
    dw_ed: Vec<u32>,
    p_b: Vec<u32>,
    phi_b: Vec<u32>,
    dphi_b: Vec<u32>,
    q: Vec<u32>,
    // Outputs.
    rotor_thrust: Vec<u32>,
    joint_torque: Vec<u32>,
    e_p: Vec<u32>,
    e_o: Vec<u32>,
    p_r: Vec<u32>,
    psi_r: u32,
    q_r: Vec<u32>,
    theta_r: u32,
    phi_r: u32,
    thrust: u32,
    body_torque: Vec<u32>,
    v_o: u32,
    v_i: u32,
    chi_norm: u32,
    sigma_min: u32,
}

struct Fmu {
    described: Described,
    vars: Vars,
}

fn preset_of(value: i32) -> Preset {
    if value == 2 {
        Preset::Paper
    } else {
        Preset::Default
    }
}

fn attitude_value(a: AttitudeLaw) -> i32 {
    match a {
        AttitudeLaw::FeedForward => 1,
        AttitudeLaw::Pd => 2,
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

const DEFAULT_TILT_TIME_CONSTANT: f64 = 0.3;

fn config_fields() -> Fields<ControllerConfig> {
    let mut f: Fields<ControllerConfig> = Fields::default();
    f.scalar(
        "period",
        "s",
        "Controller period h; every communication step must equal it",
        |c| c.period,
        |c, v| c.period = v,
    )
    .min(0.0)
    .scalar(
        "nominal_factor",
        "1",
        "The controller knows M only as nominal_factor * M (paper: 0.9)",
        |c| c.nominal_factor,
        |c, v| c.nominal_factor = v,
    )
    .min(0.0)
    .scalar(
        "filter_time_constant",
        "s",
        "Time constant of the measurement filters (paper: 0.03 s)",
        |c| c.filter_time_constant,
        |c, v| c.filter_time_constant = v,
    )
    .min(0.0)
    .scalar(
        "reference_filter_time_constant",
        "s",
        "Time constant of the filters differentiating the roll/pitch references",
        |c| c.reference_filter_time_constant,
        |c, v| c.reference_filter_time_constant = v,
    )
    .min(0.0)
    .scalar(
        "reference_lowpass_time_constant",
        "s",
        "Low-pass on the roll/pitch references (0: off)",
        |c| c.reference_lowpass_time_constant,
        |c, v| c.reference_lowpass_time_constant = v,
    )
    .min(0.0)
    .array(
        "K_pP",
        "1/s2",
        "Vehicle position proportional gain K_p,P, eq. (18)",
        |c: &ControllerConfig| c.gains.position_p,
        |c, v| c.gains.position_p = v,
    )
    .array(
        "K_pV",
        "1/s",
        "Vehicle position derivative gain K_p,V, eq. (18)",
        |c: &ControllerConfig| c.gains.position_v,
        |c, v| c.gains.position_v = v,
    )
    .scalar(
        "k_psiP",
        "1/s2",
        "Yaw proportional gain, eq. (19)",
        |c| c.gains.yaw_p,
        |c, v| c.gains.yaw_p = v,
    )
    .scalar(
        "k_psiV",
        "1/s",
        "Yaw derivative gain, eq. (19)",
        |c| c.gains.yaw_v,
        |c, v| c.gains.yaw_v = v,
    )
    .scalar(
        "k_thetaP",
        "1/s2",
        "Pitch proportional gain, eqs. (26)/(28)",
        |c| c.gains.pitch_p,
        |c, v| c.gains.pitch_p = v,
    )
    .scalar(
        "k_thetaV",
        "1/s",
        "Pitch derivative gain, eqs. (26)/(28)",
        |c| c.gains.pitch_v,
        |c, v| c.gains.pitch_v = v,
    )
    .scalar(
        "k_phiP",
        "1/s2",
        "Roll proportional gain, eqs. (27)/(29)",
        |c| c.gains.roll_p,
        |c, v| c.gains.roll_p = v,
    )
    .scalar(
        "k_phiV",
        "1/s",
        "Roll derivative gain, eqs. (27)/(29)",
        |c| c.gains.roll_v,
        |c, v| c.gains.roll_v = v,
    )
    .array(
        "K_qP",
        "1/s2",
        "Joint proportional gain K_q,P, eq. (17)",
        |c: &ControllerConfig| c.gains.joint_p,
        |c, v| c.gains.joint_p = v,
    )
    .array(
        "K_qV",
        "1/s",
        "Joint derivative gain K_q,V, eq. (17)",
        |c: &ControllerConfig| c.gains.joint_v,
        |c, v| c.gains.joint_v = v,
    )
    .array(
        "K_p",
        "1/s2",
        "CLIK gain K_p of eq. (14): position rows, then orientation rows",
        |c: &ControllerConfig| c.gains.clik_p,
        |c, v| c.gains.clik_p = v,
    )
    .array(
        "K_v",
        "1/s",
        "CLIK gain K_v of eq. (14)",
        |c: &ControllerConfig| c.gains.clik_v,
        |c, v| c.gains.clik_v = v,
    )
    .scalar(
        "k_N",
        "1/s",
        "Null-space damping of the internal motions",
        |c| c.gains.null_space_damping,
        |c, v| c.gains.null_space_damping = v,
    )
    .scalar(
        "k_NP",
        "1/s2",
        "Null-space pull of the joints toward their initial configuration",
        |c| c.gains.null_space_posture,
        |c, v| c.gains.null_space_posture = v,
    )
    .scalar(
        "beta",
        "1",
        "Gain beta of the update law (37)",
        |c| c.gains.beta,
        |c, v| c.gains.beta = v,
    )
    .min(0.0)
    .scalar(
        "lyapunov_b_ratio",
        "1",
        "b / k_V in each channel's Q = [[k_P + b k_V, b], [b, 1]], in (0, 1)",
        |c| c.lyapunov_b_ratio,
        |c, v| c.lyapunov_b_ratio = v,
    )
    .min(0.0)
    .scalar(
        "projection_radius",
        "1",
        "Radius of the projection ball of each channel's weights (when projection_enabled)",
        |c| c.projection_radius.unwrap_or(5.0),
        |c, v| c.projection_radius = Some(v),
    )
    .min(0.0)
    .scalar(
        "min_thrust",
        "N",
        "||u_f|| below this is a vanishing-thrust error (Remark 1)",
        |c| c.min_thrust,
        |c, v| c.min_thrust = v,
    )
    .min(0.0)
    .scalar(
        "dls_threshold",
        "1",
        "Smallest singular value of J_zeta below which its inverse is damped",
        |c| c.dls_threshold,
        |c, v| c.dls_threshold = v,
    )
    .min(0.0)
    .scalar(
        "rbf_width",
        "m",
        "Width sigma of the RBFs (36)",
        |c| c.rbf.width,
        |c, v| c.rbf.width = v,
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
    f
}

fn fmu() -> &'static Fmu {
    static FMU: OnceLock<Fmu> = OnceLock::new();
    FMU.get_or_init(|| {
        let mut b = Builder::new(
            "AerialArmController",
            "AerialArmController",
            "Two-layer adaptive controller of a quadrotor with a 5-DOF arm (Caccavale et al., IFAC 2014): second-order CLIK, hierarchical motion control, RBF adaptive term; SPEC corrections.",
        );
        case_study_experiment(&mut b);
        b.variable_step(false);
        b.enumeration("Preset", "Gain preset", &[("default", "Table 1 changed only where the stability checks require"), ("paper", "Table 1 verbatim, the paper's CLIK form (diverges)")]);
        b.enumeration("AttitudeLaw", "Attitude law", &[("feed_forward", "Eqs. (26)-(27)"), ("pd", "Eqs. (28)-(29)")]);
        b.enumeration("ClikTilt", "Roll/pitch seen by the CLIK", &[("measured", "The paper's (14)"), ("level", "A level vehicle"), ("predicted", "Tilt predicted from the CLIK's own acceleration reference"), ("filtered", "Measured, low-passed (clik_tilt_time_constant)")]);
        let defaults = ControllerConfig::default();
        let traj = CaseStudy::default();
        let r0 = traj.at(0.0);
        let plant = PlantConfig::default();
        let xi0 = plant.initial_xi;
        let q0 = r0.orientation;
        let p_ed = b.inputs("p_ed", "m", r0.position.as_slice(), "Desired end-effector position");
        let v_ed = b.inputs("v_ed", "m/s", &[0.0; 3], "Desired end-effector velocity");
        let a_ed = b.inputs("a_ed", "m/s2", &[0.0; 3], "Desired end-effector acceleration");
        let q_ed = b.inputs("q_ed", "1", &[q0.w, q0.i, q0.j, q0.k], "Desired end-effector orientation, unit quaternion (w, x, y, z)");
        let w_ed = b.inputs("w_ed", "rad/s", &[0.0; 3], "Desired angular velocity, world frame");
        let dw_ed = b.inputs("dw_ed", "rad/s2", &[0.0; 3], "Desired angular acceleration, world frame");
        let p_b = b.inputs("p_b", "m", &xi0[0..3], "Measured vehicle position");
        let phi_b = b.inputs("phi_b", "rad", &xi0[3..6], "Measured ZYX angles (psi, theta, phi)");
        let dphi_b = b.inputs("dphi_b", "rad/s", &[0.0; 3], "Measured Euler-angle rates");
        let q = b.inputs("q", "rad", &xi0[6..11], "Measured joint positions");
        let preset = b.enum_parameter("preset", "Preset", 1, "Gain preset; sets every gain and choice below that is not set explicitly");
        let attitude_law = b.enum_parameter("attitude_law", "AttitudeLaw", attitude_value(defaults.attitude_law), "Attitude law");
        let clik_tilt = b.enum_parameter("clik_tilt", "ClikTilt", tilt_value(defaults.clik_tilt), "Roll/pitch seen by the CLIK's kinematics");
        let clik_tilt_time_constant = b.parameter_in("clik_tilt_time_constant", "s", DEFAULT_TILT_TIME_CONSTANT, Some(0.0), None, "Low-pass time constant when clik_tilt = filtered");
        let adaptive_enabled = b.bool_parameter("adaptive_enabled", defaults.adaptive_enabled, "Switches the adaptive term (33)-(37) on");
        let projection_enabled = b.bool_parameter("projection_enabled", defaults.projection_radius.is_some(), "Keeps each channel's weights in a ball (projection operator)");
        let rbf_bias_term = b.bool_parameter("rbf_bias_term", defaults.rbf.bias_term, "Adds a constant basis function to every channel");
        let mut config = config_fields();
        config.declare(&mut b, &defaults);
        let mut phys = physical("model.");
        phys.declare(&mut b, &defaults.params);
        let vars = Vars {
            config,
            physical: phys,
            preset,
            attitude_law,
            clik_tilt,
            clik_tilt_time_constant,
            adaptive_enabled,
            projection_enabled,
            rbf_bias_term,
            p_ed,
            v_ed,
            a_ed,
            q_ed,
            w_ed,
            dw_ed,
            p_b,
            phi_b,
            dphi_b,
            q,
            rotor_thrust: b.outputs("rotor_thrust", 4, "N", true, "Rotor force f_i, eq. (12)"),
            joint_torque: b.outputs("joint_torque", 5, "N.m", true, "Joint torque tau_i, eq. (32)"),
            e_p: b.outputs("e_p", 3, "m", true, "CLIK position error e_P = p_e,d - p_e (its kinematics)"),
            e_o: b.outputs("e_o", 3, "1", true, "CLIK orientation error e_O (quaternion vector part)"),
            p_r: b.outputs("p_r", 3, "m", true, "Vehicle position reference from the CLIK"),
            psi_r: b.output("psi_r", "rad", true, "Yaw reference from the CLIK"),
            q_r: b.outputs("q_r", 5, "rad", true, "Joint references from the CLIK"),
            theta_r: b.output("theta_r", "rad", true, "Pitch reference, eq. (24)"),
            phi_r: b.output("phi_r", "rad", true, "Roll reference, eq. (25)"),
            thrust: b.output("thrust", "N", true, "Total thrust f_z = ||u_f||, eq. (23)"),
            body_torque: b.outputs("body_torque", 3, "N.m", true, "Body torques mu_b, eq. (31)"),
            v_o: b.output("V_o", "1", true, "Lyapunov function V_o of eq. (45)"),
            v_i: b.output("V_i", "1", true, "Lyapunov function V_i of eq. (40) with the factor 1/2"),
            chi_norm: b.output("chi_norm", "1", true, "Norm of the adaptive weights chi_hat"),
            sigma_min: b.output("sigma_min_J", "1", true, "Smallest singular value of J_zeta"),
        };
        Fmu {
            described: Described::new(b.finish()),
            vars,
        }
    })
}

/// The documentation's overview paragraph.
pub fn overview_html() -> String {
    overview(
        "Outputs have direct feedthrough: set the reference and measurement inputs at a communication point, read rotor_thrust and joint_torque, then call fmi2DoStep, which commits that computation (CLIK integration, filters, adaptive update). Every communication step must equal the parameter <code>period</code>. Setting <code>preset</code> resets every gain and choice that has not been set explicitly to the preset's value.",
    )
}

pub(crate) fn config_from(values: &Values) -> ControllerConfig {
    let v = &fmu().vars;
    let mut c = ControllerConfig::preset(preset_of(values.integer(v.preset)));
    v.config.read(values, &mut c);
    if !values.boolean(v.projection_enabled) {
        c.projection_radius = None;
    }
    v.physical.read(values, &mut c.params);
    c.adaptive_enabled = values.boolean(v.adaptive_enabled);
    c.rbf.bias_term = values.boolean(v.rbf_bias_term);
    c.attitude_law = if values.integer(v.attitude_law) == 1 {
        AttitudeLaw::FeedForward
    } else {
        AttitudeLaw::Pd
    };
    c.clik_tilt = match values.integer(v.clik_tilt) {
        1 => ClikTilt::Measured,
        2 => ClikTilt::Level,
        3 => ClikTilt::Predicted,
        _ => ClikTilt::Filtered {
            time_constant: values.real(v.clik_tilt_time_constant),
        },
    };
    c
}

fn reference(values: &Values) -> Result<Reference, SlaveError> {
    let v = &fmu().vars;
    let [w, x, y, z] = values.reals::<4>(&v.q_ed);
    let q = Quaternion::new(w, x, y, z);
    let n = q.norm();
    if !(n > 0.5 && n < 1.5) {
        return Err(SlaveError::error(format!(
            "q_ed = ({w}, {x}, {y}, {z}) is not a unit quaternion (norm {n})"
        )));
    }
    // Within rounding of a unit quaternion the value is used as given, so that an FMU master
    // reproduces the in-process run bit for bit; otherwise it is normalised.
    let orientation = if (n - 1.0).abs() <= 1e-12 {
        UnitQuaternion::new_unchecked(q)
    } else {
        UnitQuaternion::from_quaternion(q)
    };
    Ok(Reference {
        position: Vector3::from(values.reals::<3>(&v.p_ed)),
        velocity: Vector3::from(values.reals::<3>(&v.v_ed)),
        acceleration: Vector3::from(values.reals::<3>(&v.a_ed)),
        orientation,
        angular_velocity: Vector3::from(values.reals::<3>(&v.w_ed)),
        angular_acceleration: Vector3::from(values.reals::<3>(&v.dw_ed)),
    })
}

fn measurement(values: &Values) -> Measurement {
    let v = &fmu().vars;
    Measurement {
        p_b: Vector3::from(values.reals::<3>(&v.p_b)),
        phi_b: Vector3::from(values.reals::<3>(&v.phi_b)),
        dphi_b: Vector3::from(values.reals::<3>(&v.dphi_b)),
        q: SVector::from(values.reals::<5>(&v.q)),
    }
}

/// The Controller FMU.
pub struct Controller {
    ctrl: Ctrl,
    pending: Option<Pending>,
}

fn control_error(e: aerial_arm_control::ControlError) -> SlaveError {
    SlaveError::error(e.to_string())
}

impl Slave for Controller {
    fn described() -> &'static Described {
        &fmu().described
    }

    fn build(values: &Values, _start_time: f64) -> Result<Self, SlaveError> {
        let mut ctrl =
            Ctrl::new(config_from(values)).map_err(|e| SlaveError::error(e.to_string()))?;
        ctrl.start(&measurement(values)).map_err(control_error)?;
        Ok(Controller {
            ctrl,
            pending: None,
        })
    }

    fn calculate(&mut self, values: &mut Values, _time: f64) -> Result<(), SlaveError> {
        let v = &fmu().vars;
        let r = reference(values)?;
        let (out, pending) = self
            .ctrl
            .evaluate(&r, &measurement(values))
            .map_err(control_error)?;
        let d = &out.diagnostics;
        values.set_reals(&v.rotor_thrust, out.command.rotor_thrust.as_slice());
        values.set_reals(&v.joint_torque, out.command.joint_torque.as_slice());
        values.set_reals(&v.e_p, d.clik.e_p.as_slice());
        values.set_reals(&v.e_o, d.clik.e_o.as_slice());
        values.set_reals(&v.p_r, &d.clik.zeta.as_slice()[0..3]);
        values.real[v.psi_r as usize] = d.clik.zeta[3];
        values.set_reals(&v.q_r, &d.clik.zeta.as_slice()[4..9]);
        values.real[v.theta_r as usize] = d.xi_r[aerial_arm_model::index::THETA];
        values.real[v.phi_r as usize] = d.xi_r[aerial_arm_model::index::PHI];
        values.real[v.thrust as usize] = d.thrust;
        values.set_reals(&v.body_torque, d.body_torque.as_slice());
        values.real[v.v_o as usize] = d.v_o;
        values.real[v.v_i as usize] = d.v_i;
        values.real[v.chi_norm as usize] = d.chi_norm;
        values.real[v.sigma_min as usize] = d.clik.sigma_min;
        self.pending = Some(pending);
        Ok(())
    }

    fn do_step(&mut self, values: &mut Values, time: f64, h: f64) -> Result<(), SlaveError> {
        let period = self.ctrl.config().period;
        if (h - period).abs() > 1e-9 * period {
            return Err(SlaveError::error(format!(
                "communication step {h} s differs from the controller period {period} s (parameter `period`)"
            )));
        }
        if self.pending.is_none() {
            self.calculate(values, time)?;
        }
        let pending = self.pending.take().expect("calculated just above");
        self.ctrl.commit(pending);
        Ok(())
    }

    fn on_set(values: &mut Values, t: BaseType, vr: u32) {
        let v = &fmu().vars;
        if t != BaseType::Integer || vr != v.preset {
            return;
        }
        let c = ControllerConfig::preset(preset_of(values.integer(v.preset)));
        v.config.write_unset(&c, values);
        for (vr, x) in [
            (v.attitude_law, attitude_value(c.attitude_law)),
            (v.clik_tilt, tilt_value(c.clik_tilt)),
        ] {
            if !values.was_set(BaseType::Integer, vr) {
                values.integer[vr as usize] = x;
            }
        }
    }

    fn save(&self) -> Vec<u8> {
        serde_json::to_vec(&self.ctrl.state()).expect("a controller state always serialises")
    }

    fn restore(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        let s: ControllerState = serde_json::from_slice(state)
            .map_err(|e| SlaveError::error(format!("controller state does not parse: {e}")))?;
        if self.ctrl.restore(&s) {
            self.pending = None;
            Ok(())
        } else {
            Err(SlaveError::error(
                "controller state rejected: wrong number of adaptive weights or non-finite values",
            ))
        }
    }
}
