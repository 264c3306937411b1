//! `AerialArmController`: the two-layer adaptive controller (SPEC §2, §5), wrapping
//! [`aerial_arm_control::Controller`] unchanged.
//!
//! Outputs have direct feedthrough: at a communication point they are computed from the inputs
//! at that point ([`Controller::evaluate`]), and `fmi2DoStep` commits that computation
//! ([`Controller::commit`]). A master sets the controller's inputs, reads its outputs, then
//! steps: the commands held over `[t, t + h)` come from the measurements at `t`, as in the
//! in-process simulation.

use aerial_arm_control::{
    CaseStudy, Controller as Ctrl, ControllerConfig, ControllerState, Measurement, Output, Pending,
    Reference,
};
use aerial_arm_fmi2::{Described, Slave, SlaveError, Values};
use aerial_arm_model::Vector11;
use aerial_arm_model::index::{PHI, THETA};
use aerial_arm_modeldescription::BaseType;
use aerial_arm_params::{PRESET, Table, preset_config};
use nalgebra::UnitQuaternion;

use crate::bound::{Bound, Declaring};
use crate::signals::{array, part};
use crate::{Model, once, signals};

/// The variables of the Controller FMU.
struct Vars {
    reference: Bound<Reference>,
    measurement: Bound<Measurement>,
    params: Bound<ControllerConfig>,
    /// The value reference of the parameter `preset`.
    preset: u32,
    outputs: Bound<Output>,
}

/// The outputs: the commands, then the diagnostics (SPEC §5).
fn outputs() -> Table<Output> {
    let mut f: Table<Output> = Table::default();
    f.array_out(
        "rotor_thrust",
        "N",
        "Rotor force f_i, eq. (12)",
        |o: &Output| array(&o.command.rotor_thrust),
    )
    .array_out("joint_torque", "N.m", "Joint torque tau_i, eq. (32)", |o| {
        array(&o.command.joint_torque)
    })
    .array_out(
        "e_p",
        "m",
        "CLIK position error e_P = p_e,d - p_e (its kinematics)",
        |o| array(&o.diagnostics.clik.e_p),
    )
    .array_out(
        "e_o",
        "1",
        "CLIK orientation error e_O (quaternion vector part)",
        |o| array(&o.diagnostics.clik.e_o),
    )
    .array_out(
        "p_r",
        "m",
        "Vehicle position reference from the CLIK",
        |o| part::<3>(o.diagnostics.clik.zeta.as_slice(), 0),
    )
    .scalar_out("psi_r", "rad", "Yaw reference from the CLIK", |o| {
        o.diagnostics.clik.zeta[3]
    })
    .array_out("q_r", "rad", "Joint references from the CLIK", |o| {
        part::<5>(o.diagnostics.clik.zeta.as_slice(), 4)
    })
    .scalar_out("theta_r", "rad", "Pitch reference, eq. (24)", |o| {
        o.diagnostics.xi_r[THETA]
    })
    .scalar_out("phi_r", "rad", "Roll reference, eq. (25)", |o| {
        o.diagnostics.xi_r[PHI]
    })
    .scalar_out("thrust", "N", "Total thrust f_z = ||u_f||, eq. (23)", |o| {
        o.diagnostics.thrust
    })
    .array_out("body_torque", "N.m", "Body torques mu_b, eq. (31)", |o| {
        array(&o.diagnostics.body_torque)
    })
    .scalar_out("V_o", "1", "Lyapunov function V_o of eq. (45)", |o| {
        o.diagnostics.v_o
    })
    .scalar_out(
        "V_i",
        "1",
        "Lyapunov function V_i of eq. (40) with the factor 1/2",
        |o| o.diagnostics.v_i,
    )
    .scalar_out(
        "chi_norm",
        "1",
        "Norm of the adaptive weights chi_hat",
        |o| o.diagnostics.chi_norm,
    )
    .scalar_out(
        "sigma_min_J",
        "1",
        "Smallest singular value of J_zeta",
        |o| o.diagnostics.clik.sigma_min,
    );
    f
}

fn declare() -> Model<Vars> {
    let mut d = Declaring::new(
        "AerialArmController",
        "Two-layer adaptive controller of a quadrotor with a 5-DOF arm (Caccavale et al., IFAC 2014): second-order CLIK, hierarchical motion control, RBF adaptive term; SPEC corrections.",
    );
    d.b.variable_step(false);
    // Input start values: the case study's reference held at its start, the plant's initial
    // state measured exactly, at rest.
    let r0 = CaseStudy::default().at(0.0);
    let xi0 = Vector11::from(aerial_arm_sim::PlantConfig::default().initial_xi);
    let reference = signals::reference("Desired end-effector position");
    let reference = d.inputs(reference, Reference::hold(r0.position, r0.orientation));
    let measured = Measurement::exact(&xi0, &Vector11::zeros());
    let measurement = d.inputs(signals::measurement(), measured);
    let params = d.parameters(aerial_arm_params::controller());
    let vars = Vars {
        reference,
        measurement,
        preset: params.vr(PRESET),
        params,
        outputs: d.outputs(outputs(), true),
    };
    d.finish(vars)
}

once!(Vars, declare);

/// The documentation's overview paragraph (HTML).
pub const OVERVIEW: &str = "Outputs have direct feedthrough: set the reference and measurement inputs at a communication point, read rotor_thrust and joint_torque, then call fmi2DoStep, which commits that computation (CLIK integration, filters, adaptive update). Every communication step must equal the parameter <code>period</code>. Setting <code>preset</code> resets every gain and choice that has not been set explicitly to the preset's value.";

/// The reference of the inputs, its orientation `q_ed` checked: within rounding of a unit
/// quaternion the value is used as given, so that an FMU master reproduces the in-process run
/// bit for bit; otherwise it is normalised; far from unit norm it is an error.
fn reference(values: &Values) -> Result<Reference, SlaveError> {
    let mut r = fmu().vars.reference.read(values);
    let q = *r.orientation.quaternion();
    let n = q.norm();
    if !(n > 0.5 && n < 1.5) {
        let (w, x, y, z) = (q.w, q.i, q.j, q.k);
        return Err(SlaveError::error(format!(
            "q_ed = ({w}, {x}, {y}, {z}) is not a unit quaternion (norm {n})"
        )));
    }
    if (n - 1.0).abs() > 1e-12 {
        r.orientation = UnitQuaternion::from_quaternion(q);
    }
    Ok(r)
}

fn measurement(values: &Values) -> Measurement {
    fmu().vars.measurement.read(values)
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
        let mut ctrl = Ctrl::new(fmu().vars.params.read(values))
            .map_err(|e| SlaveError::error(e.to_string()))?;
        ctrl.start(&measurement(values)).map_err(control_error)?;
        Ok(Controller {
            ctrl,
            pending: None,
        })
    }

    fn calculate(&mut self, values: &mut Values, _time: f64) -> Result<(), SlaveError> {
        let r = reference(values)?;
        let (out, pending) = self
            .ctrl
            .evaluate(&r, &measurement(values))
            .map_err(control_error)?;
        fmu().vars.outputs.write(&out, values);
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
        let c = preset_config(values.integer(vr));
        v.params.write_unset(&c, values, |p| p.follows_preset);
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
