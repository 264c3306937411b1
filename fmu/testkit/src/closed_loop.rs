//! The case study's closed loop as an FMI master would run it: trajectory -> controller,
//! plant -> controller, controller -> plant, every FMU stepped by the controller's period.

use crate::Status;
use crate::kit::{Instance, Kit};

/// The names of an array variable's elements `name[1..=n]`.
fn elements(name: &str, n: usize) -> Vec<String> {
    (1..=n).map(|k| format!("{name}[{k}]")).collect()
}

fn names(list: &[(&str, usize)]) -> Vec<String> {
    list.iter().flat_map(|(n, k)| elements(n, *k)).collect()
}

/// The reference signals (trajectory outputs = controller inputs).
pub fn reference_names() -> Vec<String> {
    names(&[
        ("p_ed", 3),
        ("v_ed", 3),
        ("a_ed", 3),
        ("q_ed", 4),
        ("w_ed", 3),
        ("dw_ed", 3),
    ])
}

/// The measurements (plant outputs = controller inputs).
pub fn measurement_names() -> Vec<String> {
    names(&[("p_b", 3), ("phi_b", 3), ("dphi_b", 3), ("q", 5)])
}

/// The commands (controller outputs = plant inputs).
pub fn command_names() -> Vec<String> {
    names(&[("rotor_thrust", 4), ("joint_torque", 5)])
}

/// The plant's true generalised coordinates `xi`.
pub fn true_xi_names() -> Vec<String> {
    names(&[("true_p_b", 3), ("true_phi_b", 3), ("true_q", 5)])
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// How a master calls the three FMUs (docs/SPEC.md §5, "Sampled-data semantics").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pattern {
    /// Reads the controller's outputs after its `fmi2DoStep` (a plain sequential master)
    /// instead of before (a feedthrough-aware one).
    pub read_after_step: bool,
    /// Propagates the initial outputs to the inputs in Initialization Mode.
    pub exchange_in_init: bool,
    /// The communication step (s).
    pub step: f64,
}

impl Pattern {
    /// The feedthrough-aware master of `tests/fmpy/master.py` at the 4 ms period.
    pub const FEEDTHROUGH: Pattern = Pattern {
        read_after_step: false,
        exchange_in_init: true,
        step: 0.004,
    };
}

/// Runs the closed loop for `steps` controller periods from t = 0. `configure` sets
/// parameters of the (trajectory, controller, plant) instances before initialisation; in
/// Initialization Mode the initial outputs are propagated to the inputs. At each
/// of the `steps + 1` communication points records the commands (rotor_thrust[1..4],
/// joint_torque[1..5]) and the plant's true `xi` (11 values) before the step, as
/// `aerial_arm_sim::simulate` records its samples.
pub fn closed_loop(
    traj: &Kit,
    ctrl: &Kit,
    plant: &Kit,
    steps: usize,
    configure: impl Fn(&Instance<'_>, &Instance<'_>, &Instance<'_>),
) -> Vec<Vec<f64>> {
    closed_loop_with(traj, ctrl, plant, Pattern::FEEDTHROUGH, steps, configure)
        .into_iter()
        .map(|(_, row)| row)
        .collect()
}

/// [`closed_loop`] for `steps` communication steps of a master calling as `pattern` says.
/// Each row is recorded at a communication point, before the plant's step: the commands the
/// plant is given for the step, then its true `xi`; with the time (s).
pub fn closed_loop_with(
    traj: &Kit,
    ctrl: &Kit,
    plant: &Kit,
    pattern: Pattern,
    steps: usize,
    configure: impl Fn(&Instance<'_>, &Instance<'_>, &Instance<'_>),
) -> Vec<(f64, Vec<f64>)> {
    let (t, c, p) = (traj.instantiate(), ctrl.instantiate(), plant.instantiate());
    configure(&t, &c, &p);
    let (r, m, u, xi) = (
        reference_names(),
        measurement_names(),
        command_names(),
        true_xi_names(),
    );
    let (r, m, u, xi) = (strs(&r), strs(&m), strs(&u), strs(&xi));
    let ok = |i: &Instance<'_>, s: Status| {
        assert!(
            matches!(s, Status::Ok | Status::Warning),
            "{} at t = {}: {s:?} {:?}",
            i.kit.id(),
            i.time(),
            i.errors()
        )
    };
    for i in [&t, &c, &p] {
        ok(i, i.setup(0.0, None));
        ok(i, i.enter());
    }
    // The controller's inputs: the reference and the measurements, as the master connects them.
    let feed_controller = || {
        for (names, from) in [(&r, &t), (&m, &p)] {
            ok(&c, c.set_reals(names, &from.get_reals(names)));
        }
    };
    if pattern.exchange_in_init {
        // Initialization Mode: the initial outputs are propagated to the inputs before
        // fmi2ExitInitializationMode.
        feed_controller();
        ok(&p, p.set_reals(&u, &c.get_reals(&u)));
    }
    for i in [&t, &c, &p] {
        ok(i, i.exit());
    }
    let h = pattern.step;
    let mut time = 0.0;
    let mut rows = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        feed_controller();
        let cmd = if pattern.read_after_step {
            if k < steps {
                ok(&c, c.step(time, h));
            }
            c.get_reals(&u)
        } else {
            c.get_reals(&u)
        };
        let mut row = cmd.clone();
        row.extend(p.get_reals(&xi));
        rows.push((time, row));
        if k == steps {
            break;
        }
        ok(&p, p.set_reals(&u, &cmd));
        if !pattern.read_after_step {
            ok(&c, c.step(time, h));
        }
        for i in [&p, &t] {
            ok(i, i.step(time, h));
        }
        time += h;
    }
    rows
}
