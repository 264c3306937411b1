//! One co-simulation run of a scenario through the three FMUs, with the errors of the paper's
//! Figs. 4-5 computed from the FMUs' outputs: end-effector errors from the trajectory's `p_ed`,
//! `q_ed` and the plant's true `p_e`, `q_e`; vehicle and joint errors from the controller's
//! references (`p_r`, `psi_r`, `theta_r`, `phi_r`, `q_r`) and the plant's true state.

use std::time::Instant;

use aerial_arm_control::{CaseStudyParams, ControllerConfig};
use aerial_arm_params::NamedValue;
use aerial_arm_sim::{InnerSample, PlantConfig, WINDOW_TOLERANCE};
use fmi::fmi2::schema::Causality;
use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;

use crate::HarnessError;
use crate::master::{CONTROLLER, Fmus, Kind, Loop, PLANT, TRAJECTORY, Value, typed};
use crate::scenario::Scenario;

pub use aerial_arm_sim::ErrorNorms;
pub use aerial_arm_sim::{ErrorStats, Outcome, Stat};

/// The error norms of Figs. 4-5 as time series.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Errors {
    /// Time (s).
    pub time: Vec<f64>,
    /// `||p_e,d - p_e||` (m).
    pub e_p: Vec<f64>,
    /// `||e_O||` of the true end-effector orientation (quaternion vector part).
    pub e_o: Vec<f64>,
    /// `||p_r - p_b||` (m).
    pub vehicle_position: Vec<f64>,
    /// `||phi_r - phi_b||` (rad).
    pub vehicle_orientation: Vec<f64>,
    /// `||q_r - q||` (rad).
    pub joints: Vec<f64>,
    /// `V_o` of the controller.
    pub v_o: Vec<f64>,
    /// `V_i` of the controller.
    pub v_i: Vec<f64>,
}

impl Errors {
    /// The norms at sample `k`.
    pub(crate) fn norms(&self, k: usize) -> ErrorNorms {
        ErrorNorms {
            e_p: self.e_p[k],
            e_o: self.e_o[k],
            vehicle_position: self.vehicle_position[k],
            vehicle_orientation: self.vehicle_orientation[k],
            joints: self.joints[k],
        }
    }

    /// Appends the norms at time `t` (s).
    fn push(&mut self, t: f64, n: &ErrorNorms) {
        self.time.push(t);
        self.e_p.push(n.e_p);
        self.e_o.push(n.e_o);
        self.vehicle_position.push(n.vehicle_position);
        self.vehicle_orientation.push(n.vehicle_orientation);
        self.joints.push(n.joints);
    }

    /// The statistics over the samples after the transient that ends at `from` (s)
    /// ([`aerial_arm_sim::after_transient`]), leaving out the windows `excluded` (`[a, b)`, s).
    pub fn stats(&self, from: f64, excluded: &[(f64, f64)]) -> ErrorStats {
        ErrorStats::after(
            from,
            (0..self.time.len())
                .filter(|&k| !in_windows(self.time[k], excluded))
                .map(|k| (self.time[k], self.norms(k))),
        )
    }
}

/// Whether `t` (s) falls in one of the windows `[a, b)` (up to the window tolerance at `a`).
pub fn in_windows(t: f64, windows: &[(f64, f64)]) -> bool {
    windows
        .iter()
        .any(|&(a, b)| aerial_arm_sim::after_transient(t, a) && t < b - WINDOW_TOLERANCE)
}

/// How long the tracking windows leave out after a payload is picked up or released (s), like
/// the initial transient.
pub const PAYLOAD_TRANSIENT: f64 = 2.0;

impl RunRecord {
    /// The windows the tracking figures leave out besides the initial transient: the
    /// [`PAYLOAD_TRANSIENT`] after the payload's pick-up and release, when the run has one.
    pub fn payload_windows(&self) -> Vec<(f64, f64)> {
        let p = &self.plant.payload;
        if p.mass <= 0.0 {
            return Vec::new();
        }
        [p.pick_time, p.release_time]
            .into_iter()
            .filter(|t| *t >= 0.0)
            .map(|t| (t, t + PAYLOAD_TRANSIENT))
            .collect()
    }
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// Whether the adaptive term was on.
    pub adaptive: bool,
    /// Recorded signal names, `time` first (`plant.p_e[1]`, ...).
    pub names: Vec<String>,
    /// Recorded columns, parallel to `names` (empty when recording is off).
    pub columns: Vec<Vec<f64>>,
    /// The error series.
    pub errors: Errors,
    /// How it ended.
    pub outcome: Outcome,
    /// Wall time of the stepping loop (s).
    pub wall_time: f64,
    /// Fraction of steps with a commanded rotor force below zero (docs/SPEC.md §2: would hit a limit).
    pub negative_thrust_fraction: f64,
    /// Fraction of samples at which an actuator limit cut the controller's command (its
    /// `saturated` output).
    pub saturated_fraction: f64,
    /// The controller configuration the Controller FMU ran with (read back from it).
    pub controller: ControllerConfig,
    /// The plant configuration the Plant FMU ran with.
    pub plant: PlantConfig,
    /// The trajectory parameters.
    pub trajectory: CaseStudyParams,
    /// The inner loop at every sample, for the Lyapunov decision: the true errors (plant), the
    /// controller's errors (its references against its measured inputs and filtered
    /// velocities), the estimate the Controller FMU applied, and the weights and regressor of
    /// the update law (37) integrated here from the controller's errors with the control
    /// crate's `Adaptive` (the decision checks that the FMU's estimate equals them).
    pub inner: Vec<InnerSample>,
}

/// Parameters of the three FMUs from the scenario, with the campaign's overrides.
pub fn parameters(
    s: &Scenario,
    fmus: &Fmus,
    adaptive: Option<bool>,
    plant_overrides: &[(String, f64)],
) -> Result<[Vec<(String, Value)>; 3], HarnessError> {
    let mut traj = Vec::new();
    for (k, v) in &s.trajectory.parameters {
        traj.push((k.clone(), typed(&fmus.trajectory, k, v)?));
    }
    let mut ctrl = Vec::new();
    // The preset first: setting it rewrites the gains that are not set explicitly.
    if let Some(p) = &s.controller.preset {
        let v = toml::Value::String(p.clone());
        ctrl.push(("preset".to_owned(), typed(&fmus.controller, "preset", &v)?));
    }
    if let Some(a) = adaptive.or(s.controller.adaptive) {
        ctrl.push(("adaptive_enabled".into(), Value::Boolean(a)));
    }
    if let Some(f) = s.controller.nominal_factor {
        ctrl.push(("nominal_factor".into(), Value::Real(f)));
    }
    for (k, v) in &s.controller.parameters {
        ctrl.push((k.clone(), typed(&fmus.controller, k, v)?));
    }
    let mut plant = Vec::new();
    if let Some(n) = s.plant.noise {
        plant.push(("noise_enabled".into(), Value::Boolean(n)));
    }
    if let Some(seed) = s.plant.seed {
        let seed = i32::try_from(seed).map_err(|_| HarnessError::Scenario {
            path: s.path.clone(),
            problem: format!("plant.seed = {seed} does not fit the FMU's Integer noise_seed"),
        })?;
        plant.push(("noise_seed".into(), Value::Integer(seed)));
    }
    let i = &s.plant.initial;
    let arrays: [(&str, Option<&[f64]>); 3] = [
        ("initial_p_b", i.p_b.as_ref().map(|a| &a[..])),
        ("initial_phi_b", i.phi_b.as_ref().map(|a| &a[..])),
        ("initial_q", i.q.as_ref().map(|a| &a[..])),
    ];
    for (name, values) in arrays {
        for (k, x) in values.into_iter().flatten().enumerate() {
            plant.push((format!("{name}[{}]", k + 1), Value::Real(*x)));
        }
    }
    for (name, v) in [
        ("payload_mass", s.plant.payload_mass),
        ("payload_pick_time", s.plant.payload_pick_time),
        ("payload_release_time", s.plant.payload_release_time),
    ] {
        if let Some(x) = v {
            plant.push((name.into(), Value::Real(x)));
        }
    }
    for (k, v) in &s.plant.parameters {
        plant.push((k.clone(), typed(&fmus.plant, k, v)?));
    }
    for (k, x) in plant_overrides {
        fmus.plant.require(k)?;
        plant.push((k.clone(), Value::Real(*x)));
    }
    Ok([traj, ctrl, plant])
}

/// Reads every parameter of a slave back, by name.
fn read_parameters(
    lp: &mut Loop,
    fmus: &Fmus,
    k: usize,
) -> Result<Vec<(String, NamedValue)>, HarnessError> {
    let fmu = [&fmus.trajectory, &fmus.controller, &fmus.plant][k];
    let mut out = Vec::new();
    for v in fmu
        .vars
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        let s = &mut lp.slaves[k];
        let value = match v.kind {
            Kind::Real => {
                let mut x = [0.0];
                s.get_real(&[v.vr], &mut x)?;
                NamedValue::Real(x[0])
            }
            Kind::Integer | Kind::Enumeration(_) => {
                let mut x = [0];
                s.get_integer(&[v.vr], &mut x)?;
                NamedValue::Integer(x[0])
            }
            Kind::Boolean => {
                let mut x = [0];
                s.get_boolean(&[v.vr], &mut x)?;
                NamedValue::Boolean(x[0] != 0)
            }
            Kind::String => continue,
        };
        out.push((v.name.clone(), value));
    }
    Ok(out)
}

struct Probe {
    vrs: Vec<u32>,
    values: Vec<f64>,
}

impl Probe {
    fn new(fmu: &crate::master::LoadedFmu, names: &[String]) -> Result<Self, HarnessError> {
        let vrs = names
            .iter()
            .map(|n| fmu.require(n).map(|v| v.vr))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Probe {
            values: vec![0.0; vrs.len()],
            vrs,
        })
    }
}

fn arr(name: &str, n: usize) -> Vec<String> {
    (1..=n).map(|k| format!("{name}[{k}]")).collect()
}

fn real_outputs(fmu: &crate::master::LoadedFmu) -> Vec<String> {
    fmu.vars
        .iter()
        .filter(|v| v.causality == Causality::Output && v.kind == Kind::Real)
        .map(|v| v.name.clone())
        .collect()
}

/// Eleven probed values in the layout of `xi`: position (3), angles `[psi, theta, phi]` (3),
/// joints (5), each part given by its indices into `values`.
fn gather(values: &[f64], parts: &[Vec<usize>; 3]) -> [f64; 11] {
    let mut xi = [0.0; 11];
    for (x, &i) in xi.iter_mut().zip(parts.iter().flat_map(|p| p.iter())) {
        *x = values[i];
    }
    xi
}

fn quat(v: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(nalgebra::Quaternion::new(v[0], v[1], v[2], v[3]))
}

/// Runs the scenario through the FMUs. `record`: keep every output of the three FMUs (for the
/// CSV); otherwise only the error series. `progress` is called with the time now and then.
pub fn run(
    s: &Scenario,
    fmus: &Fmus,
    adaptive: Option<bool>,
    plant_overrides: &[(String, f64)],
    record: bool,
    tag: &str,
    progress: &dyn Fn(f64),
) -> Result<RunRecord, HarnessError> {
    let e = &s.experiment;
    let params = parameters(s, fmus, adaptive, plant_overrides)?;
    let mut lp = Loop::new(
        fmus,
        [&params[0], &params[1], &params[2]],
        e.start_time,
        e.stop_time,
        e.step,
        tag,
    )?;
    let read = |lp: &mut Loop, k| read_parameters(lp, fmus, k);
    let named = [
        read(&mut lp, TRAJECTORY)?,
        read(&mut lp, CONTROLLER)?,
        read(&mut lp, PLANT)?,
    ];
    let config_error = |fmu: &crate::master::LoadedFmu, e: String| HarnessError::Fmu {
        path: fmu.path.clone(),
        problem: format!("its parameters do not describe a configuration: {e}"),
    };
    let trajectory = aerial_arm_params::trajectory_params(&named[0])
        .map_err(|e| config_error(&fmus.trajectory, e))?;
    let controller = aerial_arm_params::controller_config(&named[1])
        .map_err(|e| config_error(&fmus.controller, e))?;
    let plant =
        aerial_arm_params::plant_config(&named[2]).map_err(|e| config_error(&fmus.plant, e))?;
    // The Controller FMU accepts any communication step (docs/SPEC.md §5), but the harness's checks read
    // one row per controller sample (V_o, V_i along the run, the error series): it steps at the
    // controller's period. A harness choice, not an FMU restriction.
    if (controller.period - e.step).abs() > 1e-9 * e.step {
        return Err(HarnessError::Scenario {
            path: s.path.clone(),
            problem: format!(
                "experiment.step = {} s differs from the Controller FMU's period {} s: the harness records one row per controller sample (set the controller's `period` too)",
                e.step, controller.period
            ),
        });
    }

    // What is read every step: everything when recording, otherwise what the errors and the
    // Lyapunov decision need.
    let (traj_names, ctrl_names, plant_names) = if record {
        (
            real_outputs(&fmus.trajectory),
            real_outputs(&fmus.controller),
            real_outputs(&fmus.plant),
        )
    } else {
        (
            [arr("p_ed", 3), arr("q_ed", 4)].concat(),
            [
                arr("p_r", 3),
                vec!["psi_r".into(), "theta_r".into(), "phi_r".into()],
                arr("q_r", 5),
                arr("rotor_thrust", 4),
                vec!["V_o".into(), "V_i".into()],
                arr("p_r_dot", 3),
                vec!["psi_r_dot".into(), "theta_r_dot".into(), "phi_r_dot".into()],
                arr("q_r_dot", 5),
                arr("p_b_dot_f", 3),
                arr("q_dot_f", 5),
                arr("delta_hat_p", 3),
                arr("delta_hat_phi", 3),
                arr("delta_hat_q", 5),
                arr("delta_hat_mass_p", 3),
                arr("delta_hat_mass_phi", 3),
                arr("delta_hat_mass_q", 5),
                arr("theta_hat", 7),
                arr("cut_channels", 11),
                arr("frozen_channels", 11),
            ]
            .concat(),
            [
                arr("p_e", 3),
                arr("q_e", 4),
                arr("true_p_b", 3),
                arr("true_phi_b", 3),
                arr("true_q", 5),
                arr("true_v_b", 3),
                arr("true_dphi_b", 3),
                arr("true_dq", 5),
                arr("p_b", 3),
                arr("phi_b", 3),
                arr("dphi_b", 3),
                arr("q", 5),
            ]
            .concat(),
        )
    };
    let mut probes = [
        Probe::new(&fmus.trajectory, &traj_names)?,
        Probe::new(&fmus.controller, &ctrl_names)?,
        Probe::new(&fmus.plant, &plant_names)?,
    ];
    let idx = |names: &[String], n: &str| names.iter().position(|x| x == n).expect("probed");
    let ix = |names: &[String], base: &str, n: usize| -> Vec<usize> {
        (1..=n)
            .map(|k| idx(names, &format!("{base}[{k}]")))
            .collect()
    };
    let (i_ped, i_qed) = (ix(&traj_names, "p_ed", 3), ix(&traj_names, "q_ed", 4));
    // The positions of an 11-vector [p (3); psi, theta, phi; q (5)] assembled from three arrays.
    let xi_parts = |names: &[String], [p, phi, q]: [&str; 3]| -> [Vec<usize>; 3] {
        [ix(names, p, 3), ix(names, phi, 3), ix(names, q, 5)]
    };
    let scalars = |names: &[String], n: [&str; 3]| -> Vec<usize> {
        n.iter().map(|x| idx(names, x)).collect()
    };
    let i_xi_r = [
        ix(&ctrl_names, "p_r", 3),
        scalars(&ctrl_names, ["psi_r", "theta_r", "phi_r"]),
        ix(&ctrl_names, "q_r", 5),
    ];
    let i_thrust = ix(&ctrl_names, "rotor_thrust", 4);
    let i_cut = ix(&ctrl_names, "cut_channels", 11);
    let i_frozen = ix(&ctrl_names, "frozen_channels", 11);
    let (i_vo, i_vi) = (idx(&ctrl_names, "V_o"), idx(&ctrl_names, "V_i"));
    let (i_pe, i_qe) = (ix(&plant_names, "p_e", 3), ix(&plant_names, "q_e", 4));
    let i_xi = xi_parts(&plant_names, ["true_p_b", "true_phi_b", "true_q"]);
    let i_xi_dot = xi_parts(&plant_names, ["true_v_b", "true_dphi_b", "true_dq"]);
    let i_y = xi_parts(&plant_names, ["p_b", "phi_b", "q"]);
    let i_dphi_meas = ix(&plant_names, "dphi_b", 3);
    let i_xi_r_dot = [
        ix(&ctrl_names, "p_r_dot", 3),
        scalars(&ctrl_names, ["psi_r_dot", "theta_r_dot", "phi_r_dot"]),
        ix(&ctrl_names, "q_r_dot", 5),
    ];
    let (i_pdot_f, i_qdot_f) = (
        ix(&ctrl_names, "p_b_dot_f", 3),
        ix(&ctrl_names, "q_dot_f", 5),
    );
    let i_delta_hat = xi_parts(&ctrl_names, ["delta_hat_p", "delta_hat_phi", "delta_hat_q"]);
    let i_delta_hat_mass = xi_parts(
        &ctrl_names,
        ["delta_hat_mass_p", "delta_hat_mass_phi", "delta_hat_mass_q"],
    );
    // The update law (37) as the control crate integrates it, from the controller's errors.
    let mut law = aerial_arm_control::Controller::new(controller.clone())
        .map_err(|e| config_error(&fmus.controller, e.to_string()))?
        .adaptive()
        .clone();

    let mut names = vec!["time".to_owned()];
    for (prefix, list) in [
        ("trajectory", &traj_names),
        ("controller", &ctrl_names),
        ("plant", &plant_names),
    ] {
        if record {
            names.extend(list.iter().map(|n| format!("{prefix}.{n}")));
        }
    }
    let steps = ((e.stop_time - e.start_time) / e.step).round() as usize;
    let mut inner: Vec<InnerSample> = Vec::with_capacity(steps + 1);
    let mut columns: Vec<Vec<f64>> = if record {
        vec![Vec::with_capacity(steps + 1); names.len()]
    } else {
        Vec::new()
    };
    let mut errors = Errors::default();
    let mut negative = 0usize;
    let mut saturated = 0usize;
    let mut outcome = Outcome::Completed;
    let wall = Instant::now();
    for k in 0..=steps {
        let t = lp.time();
        let step_result = (|| -> Result<(), HarnessError> {
            lp.exchange()?;
            for (j, p) in probes.iter_mut().enumerate() {
                lp.slaves[j].get_real(&p.vrs, &mut p.values)?;
            }
            Ok(())
        })();
        if let Err(err) = step_result {
            lp.mark_failed(&err);
            outcome = Outcome::Stopped {
                time: t,
                reason: err.to_string(),
            };
            break;
        }
        let [tr, ct, pl] = &probes;
        let p = |v: &[f64], i: &[usize]| Vector3::new(v[i[0]], v[i[1]], v[i[2]]);
        let qd = quat(&i_qed.iter().map(|&i| tr.values[i]).collect::<Vec<_>>());
        let qe = quat(&i_qe.iter().map(|&i| pl.values[i]).collect::<Vec<_>>());
        let xi_r = gather(&ct.values, &i_xi_r);
        let xi = gather(&pl.values, &i_xi);
        let norms = ErrorNorms::new(
            &p(&tr.values, &i_ped),
            &qd,
            &p(&pl.values, &i_pe),
            &qe,
            &xi_r.into(),
            &xi.into(),
        );
        errors.push(t, &norms);
        errors.v_o.push(ct.values[i_vo]);
        errors.v_i.push(ct.values[i_vi]);
        {
            let xi_r_dot = gather(&ct.values, &i_xi_r_dot);
            let xi_dot = gather(&pl.values, &i_xi_dot);
            let y = gather(&pl.values, &i_y);
            // The rates the controller used: filtered velocities, measured Euler rates.
            let y_dot: [f64; 11] = std::array::from_fn(|j| match j {
                0..=2 => ct.values[i_pdot_f[j]],
                3..=5 => pl.values[i_dphi_meas[j - 3]],
                _ => ct.values[i_qdot_f[j - 6]],
            });
            let mut err = [0.0; 11];
            let mut err_dot = [0.0; 11];
            let mut meas = [0.0; 11];
            let mut meas_dot = [0.0; 11];
            for j in 0..11 {
                err[j] = xi_r[j] - xi[j];
                err_dot[j] = xi_r_dot[j] - xi_dot[j];
                meas[j] = xi_r[j] - y[j];
                meas_dot[j] = xi_r_dot[j] - y_dot[j];
            }
            err[3] = aerial_arm_control::wrap_angle(err[3]);
            meas[3] = aerial_arm_control::wrap_angle(meas[3]);
            let y_xi = aerial_arm_model::Vector11::from(y);
            inner.push(InnerSample {
                time: t,
                xi_err: err,
                xi_err_dot: err_dot,
                measured_err: meas,
                measured_err_dot: meas_dot,
                delta_hat: gather(&ct.values, &i_delta_hat),
                delta_hat_mass: gather(&ct.values, &i_delta_hat_mass),
                chi_hat: law.weights().to_vec(),
                basis: law.basis_at(&y_xi),
            });
            // The FMU's anti-windup: the channels it reports frozen do not drive the update
            // (which channels, from the limits' cut and how long it lasts, is the control
            // crate's `anti_windup_frozen`, tested there).
            if i_cut.iter().any(|&j| ct.values[j] != 0.0) {
                saturated += 1;
            }
            if controller.adaptive_enabled {
                let frozen: [bool; 11] = std::array::from_fn(|j| ct.values[i_frozen[j]] != 0.0);
                let (e, e_dot) =
                    aerial_arm_control::anti_windup_errors(&frozen, &meas.into(), &meas_dot.into());
                law.update(&y_xi, &e, &e_dot, controller.period);
            }
        }
        if record {
            columns[0].push(t);
            let mut c = 1;
            for pr in &probes {
                for &x in &pr.values {
                    columns[c].push(x);
                    c += 1;
                }
            }
        }
        if i_thrust.iter().any(|&i| ct.values[i] < 0.0) {
            negative += 1;
        }
        let (theta, phi) = (pl.values[i_xi[1][1]], pl.values[i_xi[1][2]]);
        if let Some(reason) = s.checks.divergence().exceeded(norms.e_p, theta, phi) {
            outcome = Outcome::Stopped { time: t, reason };
            break;
        }
        if k == steps {
            break;
        }
        if k % 2500 == 0 {
            progress(t);
        }
        if let Err(err) = lp.do_step() {
            lp.mark_failed(&err);
            outcome = Outcome::Stopped {
                time: t,
                reason: err.to_string(),
            };
            break;
        }
    }
    let wall_time = wall.elapsed().as_secs_f64();
    lp.terminate();
    let n = errors.time.len().max(1);
    Ok(RunRecord {
        adaptive: controller.adaptive_enabled,
        names,
        columns,
        errors,
        outcome,
        wall_time,
        negative_thrust_fraction: negative as f64 / n as f64,
        saturated_fraction: saturated as f64 / n as f64,
        controller,
        plant,
        trajectory,
        inner,
    })
}
