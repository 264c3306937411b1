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
    let (t, c, p) = (traj.instantiate(), ctrl.instantiate(), plant.instantiate());
    configure(&t, &c, &p);
    let (r, m, u, xi) = (
        reference_names(),
        measurement_names(),
        command_names(),
        true_xi_names(),
    );
    let (r, m, u, xi) = (strs(&r), strs(&m), strs(&u), strs(&xi));
    // Initialization Mode: the initial outputs are propagated to the inputs before
    // fmi2ExitInitializationMode, where the controller starts at its first measurement.
    for i in [&t, &c, &p] {
        assert_eq!(
            (i.setup(0.0, None), i.enter()),
            (Status::Ok, Status::Ok),
            "{:?}",
            i.errors()
        );
    }
    // The controller's inputs: the reference and the measurements, as the master connects them.
    let feed_controller = || {
        for (names, from) in [(&r, &t), (&m, &p)] {
            assert_eq!(
                c.set_reals(names, &from.get_reals(names)),
                Status::Ok,
                "{:?}",
                c.errors()
            );
        }
    };
    feed_controller();
    assert_eq!(
        p.set_reals(&u, &c.get_reals(&u)),
        Status::Ok,
        "{:?}",
        p.errors()
    );
    for i in [&t, &c, &p] {
        assert_eq!(i.exit(), Status::Ok, "{}: {:?}", i.kit.id(), i.errors());
    }
    let h = c.get_real("period");
    let mut time = 0.0;
    let mut rows = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        feed_controller();
        let cmd = c.get_reals(&u);
        let mut row = cmd.clone();
        row.extend(p.get_reals(&xi));
        rows.push(row);
        if k == steps {
            break;
        }
        assert_eq!(p.set_reals(&u, &cmd), Status::Ok, "{:?}", p.errors());
        for i in [&c, &p, &t] {
            assert_eq!(
                i.step(time, h),
                Status::Ok,
                "{} at t = {time}: {:?}",
                i.kit.id(),
                i.errors()
            );
        }
        time += h;
    }
    rows
}
