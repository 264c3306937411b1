//! The in-process closed loop of the case study (paper §5): trajectory -> controller (250 Hz,
//! sample and hold) -> plant (RK4 between samples, seeded noise), with the errors of Figs. 4-5
//! ([`ErrorNorms`](crate::ErrorNorms)).

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use aerial_arm_control::{
    CaseStudy, CaseStudyParams, ControlError, Controller, ControllerConfig, Diagnostics, Output,
    wrap_angle,
};
use aerial_arm_model::{ModelError, index};

use crate::errors::{ErrorNorms, ErrorStats};
use crate::outcome::{DivergenceLimits, Outcome};
use crate::plant::{Plant, PlantConfig};

/// A closed-loop run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// The controller.
    pub controller: ControllerConfig,
    /// The plant.
    pub plant: PlantConfig,
    /// The end-effector reference.
    pub trajectory: CaseStudyParams,
    /// Stop time (s).
    pub stop_time: f64,
    /// Errors after this time are the "after the transient" figures (s).
    pub transient: f64,
    /// The run stops as diverged when `||e_p||` exceeds this (m).
    pub divergence_position: f64,
    /// ... or when `|theta|` or `|phi|` exceeds this (rad).
    pub divergence_tilt: f64,
}

impl Default for Scenario {
    fn default() -> Self {
        let limits = DivergenceLimits::default();
        Scenario {
            controller: ControllerConfig::default(),
            plant: PlantConfig::default(),
            trajectory: CaseStudyParams::default(),
            stop_time: 60.0,
            transient: 2.0,
            divergence_position: limits.position,
            divergence_tilt: limits.tilt,
        }
    }
}

impl Scenario {
    /// The limits past which the run stops as diverged.
    pub fn divergence(&self) -> DivergenceLimits {
        DivergenceLimits {
            position: self.divergence_position,
            tilt: self.divergence_tilt,
        }
    }
}

/// One recorded sample at a communication point, before the step from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Time (s).
    pub time: f64,
    /// Desired end-effector position (m).
    pub p_ed: Vector3<f64>,
    /// True end-effector position (m).
    pub p_e: Vector3<f64>,
    /// Desired end-effector orientation.
    pub q_ed: UnitQuaternion<f64>,
    /// True end-effector orientation.
    pub q_e: UnitQuaternion<f64>,
    /// The error norms of Figs. 4-5 on the true (noise-free) state.
    pub errors: ErrorNorms,
    /// True state `xi` (m, rad).
    pub xi: [f64; 11],
    /// Rotor forces commanded (N).
    pub rotor_thrust: [f64; 4],
    /// Joint torques commanded (N m).
    pub joint_torque: [f64; 5],
    /// `V_o`, `V_i`, `||chi_hat||` from the controller.
    pub v_o: f64,
    /// `V_i`.
    pub v_i: f64,
    /// `||chi_hat||`.
    pub chi_norm: f64,
    /// The inner loop's quantities of the Lyapunov function (40) at this sample.
    pub inner: InnerSample,
}

/// The inner loop at one controller sample, as the Lyapunov decision needs it (docs/SPEC.md §4.4): the
/// motion errors on the TRUE state (not the filtered, noisy measurement the controller sees),
/// the estimate the controller applied, and its weights and regressor.
#[derive(Debug, Clone, PartialEq)]
pub struct InnerSample {
    /// Time (s).
    pub time: f64,
    /// `xi_r - xi` with the true `xi` (yaw wrapped) (m, rad).
    pub xi_err: [f64; 11],
    /// `xi_r' - xi'` with the true `xi'` (m/s, rad/s).
    pub xi_err_dot: [f64; 11],
    /// `xi_r - xi` as the controller sees it (measured `xi`) (m, rad): the `z` of its update law.
    pub measured_err: [f64; 11],
    /// `xi_r' - xi'` as the controller sees it (filtered velocities) (m/s, rad/s).
    pub measured_err_dot: [f64; 11],
    /// `delta_hat = Lambda chi_hat + W theta_hat` the controller applied over the next period
    /// (m/s^2, rad/s^2).
    pub delta_hat: [f64; 11],
    /// Its mass regressor's part `W theta_hat` (m/s^2, rad/s^2); zeros when off. The decision
    /// takes it as part of the applied control: it decides the law of `chi_hat`.
    pub delta_hat_mass: [f64; 11],
    /// `chi_hat` before this sample's update, channel-major (11 x basis functions).
    pub chi_hat: Vec<f64>,
    /// `Lambda`: the basis values (36) at the measured vehicle position.
    pub basis: Vec<f64>,
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct Run {
    /// Samples at every communication point.
    pub samples: Vec<Sample>,
    /// How it ended.
    pub outcome: Outcome,
    /// Errors over the whole run.
    pub whole: ErrorStats,
    /// Errors after the transient.
    pub after_transient: ErrorStats,
    /// Fraction of steps with a commanded rotor force below zero.
    pub negative_thrust_fraction: f64,
}

/// Why a run could not start.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// Bad controller configuration.
    #[error(transparent)]
    Controller(#[from] aerial_arm_control::ConfigError),
    /// Bad plant configuration.
    #[error(transparent)]
    Plant(#[from] ModelError),
    /// Bad trajectory parameters.
    #[error("invalid trajectory parameters")]
    Trajectory,
}

fn sample(
    time: f64,
    plant: &Plant,
    traj: &CaseStudy,
    controller: &Controller,
    chi_hat: Vec<f64>,
    out: &Output,
) -> Sample {
    let r = traj.at(time);
    let pose = plant.end_effector_pose();
    let q_e = pose.quaternion();
    let state = plant.state();
    let xi = state.xi;
    let d: &Diagnostics = &out.diagnostics;
    let mut xi_err = d.xi_r - xi;
    xi_err[index::PSI] = wrap_angle(xi_err[index::PSI]);
    let inner = InnerSample {
        time,
        xi_err: xi_err.into(),
        xi_err_dot: (d.xi_r_dot - state.xi_dot).into(),
        measured_err: d.xi_err.into(),
        measured_err_dot: d.xi_err_dot.into(),
        delta_hat: d.delta_hat.into(),
        delta_hat_mass: d.delta_hat_mass.into(),
        chi_hat,
        basis: controller.adaptive().basis_at(&plant.measurement().xi()),
    };
    let errors = ErrorNorms::new(
        &r.position,
        &r.orientation,
        &pose.translation,
        &q_e,
        &d.xi_r,
        &xi,
    );
    Sample {
        time,
        p_ed: r.position,
        p_e: pose.translation,
        q_ed: r.orientation,
        q_e,
        errors,
        xi: xi.into(),
        rotor_thrust: out.command.rotor_thrust.into(),
        joint_torque: out.command.joint_torque.into(),
        v_o: d.v_o,
        v_i: d.v_i,
        chi_norm: d.chi_norm,
        inner,
    }
}

/// Runs a scenario to its stop time or to divergence (which it detects and reports with the
/// time, never producing NaN).
pub fn simulate(s: &Scenario) -> Result<Run, SetupError> {
    let traj = CaseStudy::new(s.trajectory.clone()).ok_or(SetupError::Trajectory)?;
    let mut controller = Controller::new(s.controller.clone())?;
    let mut plant = Plant::new(s.plant.clone())?;
    let h = s.controller.period;
    let steps = (s.stop_time / h).round() as usize;
    let mut samples = Vec::with_capacity(steps + 1);
    let mut outcome = Outcome::Completed;
    let mut negative = 0usize;
    let limits = s.divergence();
    // Time advances by repeated addition of the step, as in an FMI master (t_{k+1} = t_k + h)
    // and inside the FMUs, so that a co-simulation of the FMUs can reproduce this run exactly.
    let mut t = 0.0;
    for k in 0..=steps {
        if k > 0 {
            t += h;
        }
        let r = traj.at(t);
        let chi_hat = controller.adaptive().weights().to_vec();
        let out = match controller.step(&r, plant.measurement()) {
            Ok(o) => o,
            Err(e) => {
                outcome = diverged(t, &e);
                break;
            }
        };
        let smp = sample(t, &plant, &traj, &controller, chi_hat, &out);
        if let Some(reason) =
            limits.exceeded(smp.errors.e_p, smp.xi[index::THETA], smp.xi[index::PHI])
        {
            samples.push(smp);
            outcome = Outcome::Stopped { time: t, reason };
            break;
        }
        samples.push(smp);
        if k == steps {
            break;
        }
        negative += usize::from(out.command.rotor_thrust.iter().any(|f| *f < 0.0));
        if let Err(e) = plant.step(&out.command.rotor_thrust, &out.command.joint_torque, h) {
            outcome = Outcome::Stopped {
                time: t,
                reason: format!("plant: {e}"),
            };
            break;
        }
    }
    let whole = ErrorStats::of(samples.iter().map(|x| x.errors));
    let after_transient =
        ErrorStats::after(s.transient, samples.iter().map(|x| (x.time, x.errors)));
    let n = samples.len().max(1);
    Ok(Run {
        negative_thrust_fraction: negative as f64 / n as f64,
        samples,
        outcome,
        whole,
        after_transient,
    })
}

fn diverged(t: f64, e: &ControlError) -> Outcome {
    Outcome::Stopped {
        time: t,
        reason: format!("controller: {e}"),
    }
}

/// Column names of [`Run::write_csv`], in order.
pub fn csv_header() -> Vec<String> {
    let mut h: Vec<String> = vec!["time".into()];
    let arr = |h: &mut Vec<String>, name: &str, n: usize| {
        for k in 1..=n {
            h.push(format!("{name}[{k}]"));
        }
    };
    arr(&mut h, "p_ed", 3);
    arr(&mut h, "p_e", 3);
    arr(&mut h, "q_ed", 4);
    arr(&mut h, "q_e", 4);
    for n in [
        "e_p_norm",
        "e_o_norm",
        "vehicle_position_error",
        "vehicle_orientation_error",
        "joint_error",
    ] {
        h.push(n.into());
    }
    arr(&mut h, "true_p_b", 3);
    arr(&mut h, "true_phi_b", 3);
    arr(&mut h, "true_q", 5);
    arr(&mut h, "rotor_thrust", 4);
    arr(&mut h, "joint_torque", 5);
    for n in ["V_o", "V_i", "chi_norm"] {
        h.push(n.into());
    }
    h
}

impl Sample {
    /// The values of one CSV row, in [`csv_header`] order.
    pub fn row(&self) -> Vec<f64> {
        let q = |q: &UnitQuaternion<f64>| [q.w, q.i, q.j, q.k];
        let mut r = vec![self.time];
        r.extend(self.p_ed.iter());
        r.extend(self.p_e.iter());
        r.extend(q(&self.q_ed));
        r.extend(q(&self.q_e));
        let e = &self.errors;
        r.extend([
            e.e_p,
            e.e_o,
            e.vehicle_position,
            e.vehicle_orientation,
            e.joints,
        ]);
        r.extend(self.xi);
        r.extend(self.rotor_thrust);
        r.extend(self.joint_torque);
        r.extend([self.v_o, self.v_i, self.chi_norm]);
        r
    }
}

impl Run {
    /// Writes every sample as CSV: time first, quoted headers (the layout fmpy's `plot_result`
    /// and the FMI cross-check tools read), values in shortest round-trip form.
    pub fn write_csv(&self, path: &std::path::Path) -> std::io::Result<()> {
        use std::io::Write;
        let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
        let header: Vec<String> = csv_header().iter().map(|h| format!("\"{h}\"")).collect();
        writeln!(w, "{}", header.join(","))?;
        for s in &self.samples {
            let row: Vec<String> = s.row().iter().map(|x| format!("{x:?}")).collect();
            writeln!(w, "{}", row.join(","))?;
        }
        w.flush()
    }
}
