//! `AerialArmController`: the two-layer adaptive controller (docs/SPEC.md §2, §5), wrapping
//! [`aerial_arm_control::Controller`] unchanged.
//!
//! A sampled controller (docs/SPEC.md §5, "Sampled-data semantics"): it samples its inputs at
//! `t_k = start + k period` and holds each output until the next sample (zero-order hold).
//! - A get evaluates sample `k` ([`Controller::evaluate`]) only when the inputs were set since
//!   the last committed sample and the FMU's time is `t_k`; otherwise it returns the held
//!   output, never one recomputed from stale inputs.
//! - `fmi2DoStep` from `t` by `h` takes every sample instant in `[t, t + h)`: a sample a get
//!   already evaluated is committed unchanged ([`Controller::commit`]), any other is evaluated
//!   from the inputs as set, then committed. A step shorter than the period holds; a step that
//!   does not align with the grid samples at the grid instants; at most
//!   [`MAX_SAMPLES_PER_STEP`] samples per step.
//! - The first sample initialises the controller ([`Controller::start`]) from the inputs it
//!   sees then, whether or not the master exchanged values in Initialization Mode.
//! - The gains that make sense to change mid-run are tunable (docs/SPEC.md §5; which ones:
//!   `aerial_arm_params`): the master may set them between steps, and a change applies at the
//!   next sample the controller takes, not before (set at `t_k` before the step, it applies at
//!   sample `k`, as new inputs would). That sample runs on the controller rebuilt with the new
//!   gains and its dynamic state kept ([`Ctrl::new`] then [`Ctrl::restore`]); committing it
//!   logs the change under `logEvents`. Invalid gains are an `fmi2Error` at that sample.
//!
//! So feedthrough-aware masters (set inputs, get outputs, step) and plain sequential ones (set
//! inputs, step, get outputs) get the same closed loop, at any communication step.

use aerial_arm_control::{
    CaseStudy, Controller as Ctrl, ControllerConfig, ControllerState, Measurement, Output, Pending,
    Reference,
};
use aerial_arm_fmi2::{Described, Slave, SlaveError, Values};
use aerial_arm_model::Vector11;
use aerial_arm_model::index::{PHI, PSI, THETA};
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
    /// Name and value reference of every tunable parameter (all `Real`), in table order.
    tunable: Vec<(String, u32)>,
    outputs: Bound<Output>,
}

/// The outputs: the commands, then the diagnostics (docs/SPEC.md §5).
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
        "clik_e_p",
        "m",
        "The CLIK's own position error e_P = p_e,d - p_e(zeta_r) (13): its kinematics at its \
         references, not the end effector's tracking error (that is p_e,d - the plant's p_e)",
        |o| array(&o.diagnostics.clik.e_p),
    )
    .array_out(
        "clik_e_o",
        "1",
        "The CLIK's own orientation error e_O (15) (quaternion vector part), at its references, \
         not the end effector's tracking error",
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
    )
    // What the Lyapunov decision of the harness needs (docs/SPEC.md §4.4): the reference rates, the
    // filtered velocities the bottom layer used, and the adaptive estimate applied.
    .array_out(
        "p_r_dot",
        "m/s",
        "Vehicle velocity reference p_r' from the CLIK",
        |o| part::<3>(o.diagnostics.xi_r_dot.as_slice(), 0),
    )
    .scalar_out(
        "psi_r_dot",
        "rad/s",
        "Yaw rate reference from the CLIK",
        |o| o.diagnostics.xi_r_dot[PSI],
    )
    .scalar_out(
        "theta_r_dot",
        "rad/s",
        "Pitch reference rate (filtered derivative of theta_r)",
        |o| o.diagnostics.xi_r_dot[THETA],
    )
    .scalar_out(
        "phi_r_dot",
        "rad/s",
        "Roll reference rate (filtered derivative of phi_r)",
        |o| o.diagnostics.xi_r_dot[PHI],
    )
    .array_out(
        "q_r_dot",
        "rad/s",
        "Joint rate references from the CLIK",
        |o| part::<5>(o.diagnostics.xi_r_dot.as_slice(), 6),
    )
    .array_out(
        "p_b_dot_f",
        "m/s",
        "Vehicle velocity from the measurement filter, as the bottom layer used it",
        |o| part::<3>(o.diagnostics.xi_dot.as_slice(), 0),
    )
    .array_out(
        "q_dot_f",
        "rad/s",
        "Joint rates from the measurement filter, as the bottom layer used them",
        |o| part::<5>(o.diagnostics.xi_dot.as_slice(), 6),
    )
    .array_out(
        "delta_hat_p",
        "m/s2",
        "Adaptive estimate delta_hat = Lambda chi_hat, vehicle position rows, eq. (35)",
        |o| part::<3>(o.diagnostics.delta_hat.as_slice(), 0),
    )
    .array_out(
        "delta_hat_phi",
        "rad/s2",
        "Adaptive estimate, yaw, pitch and roll rows, eq. (35)",
        |o| part::<3>(o.diagnostics.delta_hat.as_slice(), 3),
    )
    .array_out(
        "delta_hat_q",
        "rad/s2",
        "Adaptive estimate, joint rows, eq. (35)",
        |o| part::<5>(o.diagnostics.delta_hat.as_slice(), 6),
    )
    .array_out(
        "delta_hat_mass_p",
        "m/s2",
        "The mass regressor's part W theta_hat of delta_hat, vehicle position rows (0 when off)",
        |o| part::<3>(o.diagnostics.delta_hat_mass.as_slice(), 0),
    )
    .array_out(
        "delta_hat_mass_phi",
        "rad/s2",
        "The mass regressor's part of delta_hat, yaw, pitch and roll rows",
        |o| part::<3>(o.diagnostics.delta_hat_mass.as_slice(), 3),
    )
    .array_out(
        "delta_hat_mass_q",
        "rad/s2",
        "The mass regressor's part of delta_hat, joint rows",
        |o| part::<5>(o.diagnostics.delta_hat_mass.as_slice(), 6),
    )
    .array_out(
        "theta_hat",
        "kg",
        "Mass deviations the mass regressor estimates: vehicle, links 1..5, payload (0 when off)",
        |o| part::<7>(&o.diagnostics.theta_hat, 0),
    )
    .boolean_out(
        "saturated",
        "An actuator limit cut the command at this sample (false when actuator_limits_enabled is off)",
        |o| o.diagnostics.saturated,
    )
    .array_out(
        "cut_channels",
        "1",
        "1 for each channel (xi order: p, psi, theta, phi, q) whose command a limit cut at this sample, else 0",
        |o| std::array::from_fn::<f64, 11, _>(|i| f64::from(u8::from(o.diagnostics.cut_channels[i]))),
    )
    .array_out(
        "frozen_channels",
        "1",
        "1 for each channel (xi order) whose error does not drive the adaptive update at this sample (anti_windup_enabled: cut in the direction its update pushes, at most samples of the last anti_windup_window), else 0",
        |o| std::array::from_fn::<f64, 11, _>(|i| f64::from(u8::from(o.diagnostics.frozen_channels[i]))),
    );
    f
}

fn declare() -> Model<Vars> {
    let mut d = Declaring::new(
        "AerialArmController",
        "Two-layer adaptive controller of a quadrotor with a 5-DOF arm (Caccavale et al., IFAC 2014): second-order CLIK, hierarchical motion control, RBF adaptive term; the paper's defects corrected as docs/SPEC.md §2.5 lists.",
    );
    d.b.variable_step(true);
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
        tunable: params.tunable(),
        params,
        outputs: d.outputs(outputs(), true),
    };
    d.finish(vars)
}

once!(Vars, declare);

/// The documentation's overview paragraph (HTML).
pub const OVERVIEW: &str = "A sampled controller: it samples its inputs at t_k = start + k <code>period</code> and holds each output until the next sample (zero-order hold). Outputs have direct feedthrough: a master may set the inputs at t_k and read the outputs before fmi2DoStep (that evaluates sample k, and the step commits it), or set the inputs, step, and read the held output after; both give the same closed loop. A get without new inputs returns the held output. Any communication step works: a step spanning several sample instants runs each with the inputs as set, a shorter step holds and samples when an instant falls inside it (at most 100000 samples per step). The first sample initialises the controller from the inputs it sees then. Setting <code>preset</code> resets every gain and choice that has not been set explicitly to the preset's value. The gains marked tunable (the PD gains of every channel, the CLIK gains <code>K_p</code>, <code>K_v</code>, <code>k_N</code>, <code>k_NP</code>, <code>beta</code>) may also be set between communication steps: a change takes effect at the next sample (set at a sample instant before fmi2DoStep, at that sample) and is logged under logEvents; invalid gains are an error at that sample.";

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

/// The largest number of samples one `fmi2DoStep` takes (400 s at the 4 ms period): a longer
/// step is refused with a message rather than run for minutes.
pub const MAX_SAMPLES_PER_STEP: u64 = 100_000;

/// A sample evaluated by a get, to be committed by the step.
struct Evaluated {
    /// The controller the sample runs on when it is not the committed one: retuned (new gains,
    /// same dynamic state), started from the first sample's measurement, or both.
    ctrl: Option<Box<Ctrl>>,
    /// The new gains, if the sample retunes the controller.
    retune: Option<Retune>,
    pending: Pending,
}

/// Gains a sample applies: their values (in the order of `Vars::tunable`) and the message that
/// committing the sample logs.
struct Retune {
    gains: Vec<f64>,
    message: String,
}

/// A time for messages (s): rounded to the nanosecond, so that `k period` reads `1.004`, not
/// `1.0040000000000002`.
fn seconds(t: f64) -> f64 {
    (t * 1e9).round() / 1e9
}

/// The Controller FMU.
pub struct Controller {
    /// The controller as of the last committed sample (not started before the first).
    ctrl: Ctrl,
    /// Time of sample 0 (s).
    start_time: f64,
    /// Index of the next sample to take.
    next: u64,
    /// Sample `next`, if a get evaluated it from fresh inputs.
    evaluated: Option<Evaluated>,
    /// Inputs were set since the last committed sample.
    fresh: bool,
    /// The values of the tunable parameters (`Vars::tunable`) that `ctrl` runs with: those of
    /// the last committed sample (before the first, those it was built with). A sample whose
    /// parameter values differ runs on the retuned controller.
    gains: Vec<f64>,
    /// Messages of committed samples, for [`Slave::events`].
    events: Vec<String>,
}

/// The FMU state of the controller beyond [`ControllerState`]: the sample clock and the gains
/// of the last sample.
#[derive(serde::Serialize, serde::Deserialize)]
struct SavedController {
    controller: ControllerState,
    next: u64,
    fresh: bool,
    gains: Vec<f64>,
}

impl Controller {
    fn period(&self) -> f64 {
        self.ctrl.config().period
    }

    /// How far from a sample instant a time still is that instant (s): a master advances time
    /// by repeated addition (`t += h`), which drifts from `k period` by about 1e-11 s over a
    /// minute; instants are a period apart, so a millionth of it is unambiguous.
    fn resolution(&self) -> f64 {
        1e-6 * self.period()
    }

    /// The time of sample `k` (s).
    fn sample_time(&self, k: u64) -> f64 {
        self.start_time + k as f64 * self.period()
    }

    /// The controller rebuilt with the tunable parameters' values in `values`, if they differ
    /// from those of the last sample: a new controller of that configuration with the dynamic
    /// state of the current one. Comparing a few dozen floats is all it costs when nothing
    /// changed.
    fn retune(&self, values: &Values) -> Result<Option<(Ctrl, Retune)>, SlaveError> {
        let tunable = &fmu().vars.tunable;
        let changed = |(&(_, vr), &g): (&(String, u32), &f64)| values.real(vr) != g;
        if !tunable.iter().zip(&self.gains).any(changed) {
            return Ok(None);
        }
        let t = seconds(self.sample_time(self.next));
        let mut c = Ctrl::new_like(fmu().vars.params.read(values), &self.ctrl).map_err(|e| {
            SlaveError::error(format!(
                "t = {t} s: the tuned gains cannot be applied at this sample: {e}"
            ))
        })?;
        // The RBF layout is fixed, so the state always fits; refused all the same if it did not.
        if !c.restore(&self.ctrl.state()) {
            return Err(SlaveError::error(format!(
                "t = {t} s: the controller's state does not fit the tuned configuration"
            )));
        }
        let changes: Vec<String> = tunable
            .iter()
            .zip(&self.gains)
            .filter(|&x| changed(x))
            .map(|((name, vr), g)| format!("{name} {g} -> {}", values.real(*vr)))
            .collect();
        let retune = Retune {
            gains: tunable.iter().map(|(_, vr)| values.real(*vr)).collect(),
            message: format!("t = {t} s: gains applied: {}", changes.join(", ")),
        };
        Ok(Some((c, retune)))
    }

    /// Evaluates sample `next` from the inputs in `values` and writes its outputs; a sample
    /// with new gains is evaluated on the retuned controller, the first sample on a copy
    /// started from its measurement.
    fn evaluate(&self, values: &mut Values) -> Result<Evaluated, SlaveError> {
        let r = reference(values)?;
        let y = measurement(values);
        let (mut ctrl, retune) = match self.retune(values)? {
            Some((c, retune)) => (Some(Box::new(c)), Some(retune)),
            None => (None, None),
        };
        if !self.ctrl.started() {
            let c = ctrl.get_or_insert_with(|| Box::new(self.ctrl.clone()));
            c.start(&y).map_err(control_error)?;
        }
        let (out, pending) = ctrl
            .as_deref()
            .unwrap_or(&self.ctrl)
            .evaluate(&r, &y)
            .map_err(control_error)?;
        fmu().vars.outputs.write(&out, values);
        Ok(Evaluated {
            ctrl,
            retune,
            pending,
        })
    }

    /// [`Slave::build`], like the controller `like` when given ([`Ctrl::new_like`]).
    fn build_with(
        values: &Values,
        start_time: f64,
        like: Option<&Ctrl>,
    ) -> Result<Self, SlaveError> {
        let v = &fmu().vars;
        let config = v.params.read(values);
        let ctrl = match like {
            Some(like) => Ctrl::new_like(config, like),
            None => Ctrl::new(config),
        }
        .map_err(|e| SlaveError::error(e.to_string()))?;
        Ok(Controller {
            gains: v.params.tunable_values(ctrl.config()),
            ctrl,
            start_time,
            next: 0,
            evaluated: None,
            // The inputs as they are now are the first sample's, until the master sets others.
            fresh: true,
            events: Vec::new(),
        })
    }

    fn commit(&mut self, e: Evaluated) {
        if let Some(c) = e.ctrl {
            self.ctrl = *c;
        }
        if let Some(r) = e.retune {
            self.gains = r.gains;
            self.events.push(r.message);
        }
        self.ctrl.commit(e.pending);
        self.next += 1;
    }
}

fn control_error(e: aerial_arm_control::ControlError) -> SlaveError {
    SlaveError::error(e.to_string())
}

impl Slave for Controller {
    fn described() -> &'static Described {
        &fmu().described
    }

    fn built() -> Vec<&'static dyn aerial_arm_fmi2::Release> {
        crate::built()
    }

    fn build(values: &Values, start_time: f64) -> Result<Self, SlaveError> {
        Self::build_with(values, start_time, None)
    }

    /// The controller built like `like`'s ([`Ctrl::new_like`]: its mass scale, 170 of the 173 us
    /// a build takes, is reused when the model parameters, nominal factor and mass adaptation
    /// are the same).
    fn build_like(values: &Values, start_time: f64, like: &Self) -> Result<Self, SlaveError> {
        Self::build_with(values, start_time, Some(&like.ctrl))
    }

    fn calculate(&mut self, values: &mut Values, time: f64) -> Result<(), SlaveError> {
        let due = (time - self.sample_time(self.next)).abs() <= self.resolution();
        if self.fresh && due {
            self.evaluated = Some(self.evaluate(values)?);
            self.fresh = false;
        }
        Ok(())
    }

    fn inputs_set(&mut self) {
        self.fresh = true;
    }

    fn events(&mut self) -> Vec<String> {
        std::mem::take(&mut self.events)
    }

    fn do_step(&mut self, values: &mut Values, time: f64, h: f64) -> Result<(), SlaveError> {
        let end = time + h;
        let eps = self.resolution();
        // Sample instants t_k in [time, end): k from `next` while t_k < end.
        let last = ((end - eps - self.start_time) / self.period())
            .ceil()
            .max(0.0) as u64;
        let count = last.saturating_sub(self.next);
        if count > MAX_SAMPLES_PER_STEP {
            return Err(SlaveError::error(format!(
                "a step of {h} s spans {count} samples of the period {} s, more than {MAX_SAMPLES_PER_STEP}: take shorter communication steps",
                self.period()
            )));
        }
        while self.sample_time(self.next) < end - eps {
            let e = match self.evaluated.take() {
                Some(e) => e,
                None => self.evaluate(values)?,
            };
            self.commit(e);
        }
        self.fresh = false;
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
        let saved = SavedController {
            controller: self.ctrl.state(),
            next: self.next,
            // A sample evaluated but not committed is evaluated again from the same inputs.
            fresh: self.fresh || self.evaluated.is_some(),
            gains: self.gains.clone(),
        };
        serde_json::to_vec(&saved).expect("a controller state always serialises")
    }

    /// The sample clock must be where the instance's time puts it, as `do_step` leaves it:
    /// sample `next` is the first at or after the time (within the resolution). A state whose
    /// clock disagrees (its time forged, checksum recomputed) would run, at its next step,
    /// every sample between its clock and its time with the inputs held (a clock at 24 ms and
    /// a time of 315 s: 78 750 samples), or none until its clock caught up.
    fn check_time(&self, time: f64) -> Result<(), SlaveError> {
        let eps = self.resolution();
        let at_or_after = self.sample_time(self.next) >= time - eps;
        let previous_before = self.next == 0 || self.sample_time(self.next - 1) < time - eps;
        if at_or_after && previous_before {
            return Ok(());
        }
        Err(SlaveError::error(format!(
            "controller state rejected: its next sample {} (at {} s) is not the first at or \
             after its time {time} s",
            self.next,
            self.sample_time(self.next)
        )))
    }

    fn restore(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        let s: SavedController = serde_json::from_slice(state)
            .map_err(|e| SlaveError::error(format!("controller state does not parse: {e}")))?;
        // The model was built from the restored values, whose tunable parameters may hold gains
        // set after the last sample: it runs again with the gains of that sample, so the next
        // sample applies (and logs) the new ones, as it would have without the save.
        let v = &fmu().vars;
        let n = v.tunable.len();
        if s.gains.len() != n || !s.gains.iter().all(|g| g.is_finite()) {
            return Err(SlaveError::error(format!(
                "controller state rejected: it must hold {n} finite gains, got {:?}",
                s.gains
            )));
        }
        if s.gains != self.gains {
            let config = v.params.with_tunable(self.ctrl.config(), &s.gains);
            self.ctrl = Ctrl::new_like(config, &self.ctrl).map_err(|e| {
                SlaveError::error(format!("controller state rejected: its gains: {e}"))
            })?;
        }
        if self.ctrl.restore(&s.controller) {
            self.next = s.next;
            self.fresh = s.fresh;
            self.evaluated = None;
            self.gains = s.gains;
            self.events.clear();
            Ok(())
        } else {
            Err(SlaveError::error(
                "controller state rejected: wrong number of adaptive weights, non-finite values or anti-windup shares outside [0, 1]",
            ))
        }
    }
}
