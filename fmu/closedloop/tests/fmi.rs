//! In-process tests of the AerialArmClosedLoop FMU through its exported C functions: the
//! generic FMI checks of the testkit; the loop it runs against the three FMUs co-simulated by
//! the testkit's master (bit for bit at the controller's period, at any communication step);
//! its error outputs against errors computed here from the three FMUs' outputs; the preset;
//! errors of a component named and returned.

use aerial_arm_fmi2::Slave;
use aerial_arm_fmu_testkit::closed_loop::{
    Pattern, closed_loop_with, command_names, reference_names, true_xi_names,
};
use aerial_arm_fmu_testkit::{self as testkit, Instance, Kit, Status};
use aerial_arm_fmus::{ClosedLoop, Controller, Plant, Trajectory};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

fn kit() -> Kit {
    Kit::new(
        testkit::api!(aerial_arm_closed_loop),
        ClosedLoop::described(),
    )
}

fn plant() -> Kit {
    Kit::generic::<Plant>()
}

testkit::generic_tests!(kit(), plant());

/// The names of the closed loop's copies of a component's variables.
fn prefixed(component: &str, names: &[String]) -> Vec<String> {
    names.iter().map(|n| format!("{component}.{n}")).collect()
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// The closed loop's rows as the testkit's master records them (the commands, then the true
/// `xi`), at every communication point of `h` for `steps` steps.
fn run_closed_loop(i: &Instance<'_>, h: f64, steps: usize) -> Vec<(f64, Vec<f64>)> {
    run_closed_loop_from(i, 0.0, h, steps, &[])
}

/// [`run_closed_loop`] from the start time `t0` (s), each row followed by the closed loop's
/// `extra` outputs.
fn run_closed_loop_from(
    i: &Instance<'_>,
    t0: f64,
    h: f64,
    steps: usize,
    extra: &[&str],
) -> Vec<(f64, Vec<f64>)> {
    let names = [
        prefixed("controller", &command_names()),
        prefixed("plant", &true_xi_names()),
    ]
    .concat();
    let names = [strs(&names), extra.to_vec()].concat();
    let mut t = t0;
    let mut rows = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        rows.push((t, i.get_reals(&names)));
        if k == steps {
            break;
        }
        assert_eq!(i.step(t, h), Status::Ok, "t = {t}: {:?}", i.errors());
        t += h;
    }
    rows
}

fn three_fmus(steps: usize) -> Vec<(f64, Vec<f64>)> {
    let (t, c, p) = (
        Kit::generic::<Trajectory>(),
        Kit::generic::<Controller>(),
        Kit::generic::<Plant>(),
    );
    closed_loop_with(&t, &c, &p, Pattern::FEEDTHROUGH, steps, |_, _, _| {})
}

fn bits(rows: &[(f64, Vec<f64>)]) -> Vec<Vec<u64>> {
    rows.iter()
        .map(|(_, r)| r.iter().map(|x| x.to_bits()).collect())
        .collect()
}

/// The closed-loop FMU at the controller's period is the three FMUs co-simulated by a
/// feedthrough-aware master, bit for bit (same code, same calls, same order): 2 s of the case
/// study, noise on. A wrong wire, a missing exchange or a step in another order breaks it.
#[test]
fn equals_the_three_fmus_under_a_feedthrough_master() {
    let steps = 500;
    let k = kit();
    let i = k.initialized();
    let got = run_closed_loop(&i, 0.004, steps);
    let want = three_fmus(steps);
    assert_eq!(bits(&got), bits(&want));
    // The rows move (the comparison is not between two constant vectors).
    assert_ne!(bits(&got)[1], bits(&got)[steps]);
}

/// The largest difference between two runs' rows, commands (N, N.m) and true `xi` (m, rad).
fn largest_difference<'a>(
    a: impl Iterator<Item = &'a (f64, Vec<f64>)>,
    b: impl Iterator<Item = &'a (f64, Vec<f64>)>,
) -> (f64, f64) {
    let (mut u, mut xi) = (0.0_f64, 0.0_f64);
    let mut n = 0;
    for (g, w) in a.zip(b) {
        assert!((g.0 - w.0).abs() < 1e-9, "rows at {} and {}", g.0, w.0);
        for (k, (x, y)) in g.1.iter().zip(&w.1).enumerate() {
            let d = (x - y).abs();
            if k < 9 { u = u.max(d) } else { xi = xi.max(d) }
        }
        n += 1;
    }
    assert!(n > 100, "only {n} rows compared");
    (u, xi)
}

/// Any communication step gives the loop of the controller's period: an 8 ms or a 12 ms master
/// sees, at its points, the 4 ms loop (the closed loop steps its components at the sample
/// instants inside each step; they differ from the 4 ms master's `t += h` in the last bits of
/// the time only); a 1 ms or 2 ms master differs by the plant's integration over shorter
/// pieces, within its tolerance; a 6 ms master straddles the sample grid.
#[test]
fn any_communication_step_gives_the_loop_of_the_period() {
    let want = three_fmus(600);
    for (h, per_sample, per_step) in [
        (0.008, 1, 2),
        (0.012, 1, 3),
        (0.001, 4, 1),
        (0.002, 2, 1),
        (0.006, 2, 3),
    ] {
        let k = kit();
        let i = k.initialized();
        let got = run_closed_loop(&i, h, 600 * per_sample / per_step);
        let (u, xi) = largest_difference(
            got.iter().step_by(per_sample),
            want.iter().step_by(per_step),
        );
        println!(
            "step {h} s: largest difference from the 4 ms loop: commands {u:.3e}, xi {xi:.3e}"
        );
        // Same sub-steps: rounding of the time only. Shorter sub-steps: the plant's integration
        // error (tolerance 1e-8), carried through the loop for 2.4 s.
        let (tu, txi) = if per_sample == 1 {
            (1e-9, 1e-12)
        } else {
            (1e-3, 1e-6)
        };
        assert!(
            u < tu && xi < txi,
            "step {h} s: commands differ by {u}, xi by {xi}"
        );
    }
}

fn quaternion(q: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// `e_p`, `e_o`, their norms and their maxima after `transient` are the errors computed here
/// from the trajectory's and the plant's outputs at every point (the harness's definition,
/// `aerial_arm_sim::orientation_error`).
#[test]
fn error_outputs_are_the_end_effector_errors() {
    let k = kit();
    let i = k.instantiate();
    i.setup(0.0, None);
    assert_eq!(i.set_real("transient", 0.5), Status::Ok);
    i.enter();
    assert_eq!(i.exit(), Status::Ok, "{:?}", i.errors());
    let pose = [
        prefixed(
            "trajectory",
            &["p_ed[1]", "p_ed[2]", "p_ed[3]"].map(String::from),
        ),
        prefixed(
            "trajectory",
            &["q_ed[1]", "q_ed[2]", "q_ed[3]", "q_ed[4]"].map(String::from),
        ),
        prefixed("plant", &["p_e[1]", "p_e[2]", "p_e[3]"].map(String::from)),
        prefixed(
            "plant",
            &["q_e[1]", "q_e[2]", "q_e[3]", "q_e[4]"].map(String::from),
        ),
    ]
    .concat();
    let errors = [
        "e_p[1]", "e_p[2]", "e_p[3]", "e_o[1]", "e_o[2]", "e_o[3]", "e_p_norm", "e_o_norm",
        "max_e_p", "max_e_o",
    ];
    let (mut max_p, mut max_o) = (0.0_f64, 0.0_f64);
    let mut t = 0.0;
    for _ in 0..=300 {
        let x = i.get_reals(&strs(&pose));
        let got = i.get_reals(&errors);
        let e_p = Vector3::new(x[0] - x[7], x[1] - x[8], x[2] - x[9]);
        let e_o = aerial_arm_sim::orientation_error(&quaternion(&x[3..7]), &quaternion(&x[10..14]));
        if t >= 0.5 - 1e-9 {
            max_p = max_p.max(e_p.norm());
            max_o = max_o.max(e_o.norm());
        }
        let want = [
            e_p[0],
            e_p[1],
            e_p[2],
            e_o[0],
            e_o[1],
            e_o[2],
            e_p.norm(),
            e_o.norm(),
            max_p,
            max_o,
        ];
        assert_eq!(got, want, "t = {t}");
        assert_eq!(i.step(t, 0.004), Status::Ok);
        t += 0.004;
    }
    assert!(
        max_p > 1e-4 && max_o > 1e-4,
        "the errors move: {max_p} {max_o}"
    );
}

/// `controller.preset` rewrites the controller parameters that were not set, as the Controller
/// FMU's does; one set explicitly keeps its value, and the components run with those values.
#[test]
fn the_controller_preset_applies_to_unset_gains() {
    let paper = aerial_arm_params::preset_config(2);
    let default = aerial_arm_params::preset_config(1);
    assert_ne!(paper.gains.pitch_p, default.gains.pitch_p);
    let k = kit();
    let i = k.instantiate();
    i.setup(0.0, None);
    assert_eq!(i.set_real("controller.k_phiP", 123.0), Status::Ok);
    assert_eq!(i.set_integer("controller.preset", 2), Status::Ok);
    i.enter();
    assert_eq!(i.get_real("controller.k_thetaP"), paper.gains.pitch_p);
    assert_eq!(i.get_real("controller.k_phiP"), 123.0);
    // The same configuration through the three FMUs gives the same loop.
    assert_eq!(i.exit(), Status::Ok, "{:?}", i.errors());
    let got = run_closed_loop(&i, 0.004, 20);
    let (t, c, p) = (
        Kit::generic::<Trajectory>(),
        Kit::generic::<Controller>(),
        Kit::generic::<Plant>(),
    );
    let want = closed_loop_with(&t, &c, &p, Pattern::FEEDTHROUGH, 20, |_, c, _| {
        assert_eq!(c.set_real("k_phiP", 123.0), Status::Ok);
        assert_eq!(c.set_integer("preset", 2), Status::Ok);
    });
    assert_eq!(bits(&got), bits(&want));
    assert_ne!(
        bits(&got),
        bits(&three_fmus(20)),
        "the preset changes the loop"
    );
}

/// An error of a component is the closed loop's error, with the component's name and the
/// reason; the instance is then in its error state and still safe to free.
#[test]
fn a_component_error_is_named() {
    let k = kit();
    let i = k.instantiate();
    i.setup(0.0, None);
    // A thrust floor above the hover thrust: the controller refuses its first sample.
    assert_eq!(i.set_real("controller.min_thrust", 1e4), Status::Ok);
    i.enter();
    let s = i.exit();
    assert_eq!(s, Status::Error);
    i.assert_error(Status::Error, &["controller", "thrust"]);
    i.free();
}

/// The reference the closed loop's trajectory gives is the Trajectory FMU's (the parameters
/// reach the component): changing `trajectory.turns` changes `trajectory.p_ed`.
#[test]
fn component_parameters_reach_the_components() {
    let names = prefixed("trajectory", &reference_names());
    let names = strs(&names);
    let at = |turns: Option<f64>| {
        let k = kit();
        let i = k.instantiate();
        i.setup(0.0, None);
        if let Some(n) = turns {
            assert_eq!(i.set_real("trajectory.turns", n), Status::Ok);
        }
        i.enter();
        assert_eq!(i.exit(), Status::Ok);
        let mut t = 0.0;
        for _ in 0..250 {
            assert_eq!(i.step(t, 0.004), Status::Ok);
            t += 0.004;
        }
        i.get_reals(&names)
    };
    let traj = Kit::generic::<Trajectory>();
    let j = traj.instantiate();
    j.setup(0.0, None);
    assert_eq!(j.set_real("turns", 3.0), Status::Ok);
    j.enter();
    assert_eq!(j.exit(), Status::Ok);
    let mut t = 0.0;
    for _ in 0..250 {
        assert_eq!(j.step(t, 0.004), Status::Ok);
        t += 0.004;
    }
    let want = j.get_reals(&strs(&reference_names()));
    assert_eq!(at(Some(3.0)), want);
    assert_ne!(at(None), want);
}

/// The components are driven under the FMI calling sequence: a step before initialisation is
/// refused with the instance's name, as behind the C ABI, and leaves the instance in its error
/// state; a warning of a component is kept for the driver.
#[test]
fn embedded_instances_keep_the_calling_sequence_and_their_messages() {
    use aerial_arm_fmi2::{Embedded, State};
    let mut p = Embedded::<Plant>::new("plant");
    let e = p
        .do_step(0.0, 0.004)
        .expect_err("a step before initialisation");
    assert!(
        e.message
            .starts_with("plant: fmi2DoStep: illegal call sequence"),
        "{}",
        e.message
    );
    assert_eq!(p.state(), State::Error);

    let mut p = Embedded::<Plant>::new("plant");
    p.setup_experiment(None, 0.0, None).unwrap();
    p.enter_initialization_mode().unwrap();
    let theta = p
        .described()
        .declaration
        .variable("initial_phi_b[2]")
        .expect("the plant's initial pitch")
        .value_reference;
    p.set_real(&[theta], &[std::f64::consts::FRAC_PI_2])
        .unwrap();
    p.exit_initialization_mode().unwrap();
    let warnings: Vec<_> = p
        .messages()
        .into_iter()
        .filter(|(s, _)| *s == Status::Warning)
        .collect();
    assert!(
        warnings
            .iter()
            .any(|(_, m)| m.starts_with("plant: ") && m.contains("pitch")),
        "{warnings:?}"
    );
}

/// A tunable gain of the controller set on the closed loop between steps reaches its controller
/// at the next point: the loop is the untouched one, bit for bit, before that sample and
/// another one from it on; the controller's event is the closed loop's, with its name.
#[test]
fn a_tuned_controller_gain_reaches_the_controller_at_the_next_sample() {
    let k = kit();
    let untouched = {
        let i = k.initialized();
        run_closed_loop(&i, 0.004, 100)
    };
    let ktheta = aerial_arm_params::preset_config(1).gains.pitch_p;
    let i = k.instantiate_logging(false);
    assert_eq!(i.set_debug_logging(true, &["logEvents"]), Status::Ok);
    i.init();
    let first = run_closed_loop(&i, 0.004, 50);
    assert_eq!(i.set_real("controller.k_thetaP", 2.0 * ktheta), Status::Ok);
    assert_eq!(i.get_real("controller.k_thetaP"), 2.0 * ktheta);
    let names = [
        prefixed("controller", &command_names()),
        prefixed("plant", &true_xi_names()),
    ]
    .concat();
    let names = strs(&names);
    let mut t = first.last().expect("rows").0;
    let mut rows = first[..50].to_vec();
    for _ in 50..=100 {
        rows.push((t, i.get_reals(&names)));
        assert_eq!(i.step(t, 0.004), Status::Ok, "{:?}", i.errors());
        t += 0.004;
    }
    assert_eq!(bits(&rows[..50]), bits(&untouched[..50]));
    assert_ne!(
        bits(&rows[50..51]),
        bits(&untouched[50..51]),
        "applied at the 50th sample"
    );
    let events: Vec<String> = i
        .records()
        .into_iter()
        .filter_map(|r| r.message)
        .filter(|m| m.contains("gains applied"))
        .collect();
    assert_eq!(events.len(), 1, "{events:?}");
    assert!(
        events[0].starts_with("controller: t = 0.2") && events[0].contains("k_thetaP"),
        "{events:?}"
    );
}

/// Regression (found by the closed_loop_state fuzzer, input in
/// fuzz/regressions/closed_loop_state-components-missing): a closed-loop state whose
/// `components` key is gone (one bit flipped, checksum recomputed) reads as "never started";
/// the next step then indexed the tunable parameters it had never forwarded and panicked
/// (fmi2Fatal). Components not started would start at the start time, and this state is at
/// 4 ms: it is refused. (Before, it was accepted and the next step from the FMU's own time
/// was refused for its time, which the closed_loop_state fuzzer found once it checked such
/// steps: fuzz/regressions/closed_loop_state-components-behind.)
#[test]
fn a_state_without_components_past_the_start_is_refused() {
    let k = kit();
    let i = k.initialized();
    assert_eq!(i.step(0.0, 0.004), Status::Ok);
    let blob = i.state_bytes();
    i.free();
    let forged = testkit::blob::forge(&blob, r#"\"components\":"#, r#"\"componentz\":"#);
    let j = k.initialized();
    let s = j.try_restore_bytes(&forged);
    j.assert_error(
        s,
        &["its components are at 0 s, the closed loop at 0.004 s"],
    );
    j.free();
}

/// The closed loop's time and its components': a state whose components are behind by less
/// than the resolution and more than a step's time check allows (saved after a 3 ns step)
/// restores and steps on as the original does,
/// bit for bit, and so does one left behind by a step of one resolution; one in Step Complete
/// whose closed-loop time is forged a period ahead of its components, or whose trajectory is
/// forged a period behind the other two, is refused, naming the times (in the error state it
/// restores).
#[test]
fn a_state_is_refused_when_its_components_are_not_at_its_time() {
    let k = kit();
    let i = k.initialized();
    assert_eq!(i.step(0.0, 0.004), Status::Ok);
    assert_eq!(i.step(0.004, 3e-9), Status::Ok);
    let blob = i.state_bytes();
    let t = 0.004 + 3e-9;
    let names = prefixed("plant", &true_xi_names());
    let restored = k.initialized();
    assert_eq!(
        restored.try_restore_bytes(&blob),
        Status::Ok,
        "{:?}",
        restored.errors()
    );
    for j in [&i, &restored] {
        assert_eq!(j.step(t, 0.004), Status::Ok, "{:?}", j.errors());
    }
    let bits = |j: &Instance<'_>| -> Vec<u64> {
        j.get_reals(&strs(&names))
            .iter()
            .map(|x| x.to_bits())
            .collect()
    };
    assert_eq!(bits(&i), bits(&restored));

    // Four periods, then a step of one resolution: the components stay behind by its rounded
    // value (4.0000000014e-9 s, more than the resolution), which the state must accept.
    let i = k.initialized();
    for n in 0..4 {
        assert_eq!(i.step(f64::from(n) * 0.004, 0.004), Status::Ok);
    }
    assert_eq!(i.step(0.016, 4e-9), Status::Ok);
    let edge = i.state_bytes();
    let j = k.initialized();
    assert_eq!(j.try_restore_bytes(&edge), Status::Ok, "{:?}", j.errors());
    assert_eq!(j.step(0.016 + 4e-9, 0.004), Status::Ok, "{:?}", j.errors());

    let ahead = testkit::blob::edit(&blob, |v| v["time"] = 0.008.into());
    let j = k.initialized();
    let s = j.try_restore_bytes(&ahead);
    j.assert_error(
        s,
        &["its components are at 0.004 s, the closed loop at 0.008 s"],
    );
    // In the error state (a step failed after the components moved on), the same restores:
    // it cannot step.
    let failed = testkit::blob::edit(&ahead, |v| v["state"] = "Error".into());
    let j = k.initialized();
    assert_eq!(j.try_restore_bytes(&failed), Status::Ok, "{:?}", j.errors());
    let behind = testkit::blob::edit_model(&blob, |m| {
        m["components"][0]["time"] = 0.0.into();
    });
    let j = k.initialized();
    let s = j.try_restore_bytes(&behind);
    j.assert_error(
        s,
        &["components are at different times (trajectory 0 s, controller 0.004 s, plant 0.004 s)"],
    );
}

/// The components' Boolean outputs reach the closed loop's copies: the plant's
/// `payload_held` is false before the pick-up (at 0.102 s, inside a step) and true after it, and with the
/// controller's actuator limits on (4.5 N per rotor, below the 5.6 N of hover) the
/// controller's `saturated` is true at every sample.
#[test]
fn component_boolean_outputs_reach_the_closed_loop() {
    let k = kit();
    let i = k.instantiate();
    i.setup(0.0, None);
    for (name, x) in [
        ("plant.payload_mass", 0.05),
        ("plant.payload_pick_time", 0.102),
        ("controller.thrust_max", 4.5),
    ] {
        assert_eq!(i.set_real(name, x), Status::Ok, "{name}");
    }
    assert_eq!(
        i.set_boolean("controller.actuator_limits_enabled", true),
        Status::Ok
    );
    i.enter();
    assert_eq!(i.exit(), Status::Ok);
    let mut t = 0.0;
    for _ in 0..50 {
        assert_eq!(i.step(t, 0.004), Status::Ok, "t = {t}: {:?}", i.errors());
        t += 0.004;
        let held = i.get_boolean("plant.payload_held");
        assert_eq!(held, t > 0.102, "payload_held at t = {t}");
        assert!(
            i.get_boolean("controller.saturated"),
            "saturated at t = {t}"
        );
    }
}

/// A communication step that ends just past a sample instant (1 µs, 250 times the closed
/// loop's resolution of 1e-6 periods) is split at that instant: one step of 4.001 ms is the
/// same calls to the components as a step to the instant and a step of 1 µs, bit for bit, and
/// so is the loop after it. Taken as one step, the plant would hold the commands of sample 0
/// through 1 µs of sample 1.
#[test]
fn a_step_ending_just_past_a_sample_instant_is_split_there() {
    let (p, d) = (0.004, 1e-6);
    let k = kit();
    let run = |split: bool| {
        let i = k.initialized();
        if split {
            assert_eq!(i.step(0.0, p), Status::Ok, "{:?}", i.errors());
            assert_eq!(i.step(p, d), Status::Ok, "{:?}", i.errors());
        } else {
            assert_eq!(i.step(0.0, p + d), Status::Ok, "{:?}", i.errors());
        }
        run_closed_loop_from(&i, p + d, p, 20, &[])
    };
    let (one, two) = (run(false), run(true));
    assert_eq!(bits(&one), bits(&two));
    assert_ne!(bits(&one)[0], bits(&one)[20], "the rows move");
}

/// Communication steps shorter than the closed loop's resolution (1e-6 periods, 4 ns) add up:
/// the components wait until the steps since their last one exceed it, and then step from their
/// own time (the FMI time check of each component allows 1e-9 (1 + |t|) s, less than 4 ns near
/// t = 0). Three steps of 1 ns and then 4 ms steps, or 3 000 of 1 ns (3 µs) and then 4 ms
/// steps, each status OK, give the loop of plain 4 ms steps, shifted by those 3 ns or 3 µs.
#[test]
fn steps_shorter_than_the_resolution_add_up() {
    let (p, tiny) = (0.004, 1e-9);
    let k = kit();
    let plain = run_closed_loop(&k.initialized(), p, 20);
    for n in [3_usize, 3_000] {
        let i = k.initialized();
        let mut t = 0.0;
        for _ in 0..n {
            assert_eq!(i.step(t, tiny), Status::Ok, "t = {t}: {:?}", i.errors());
            t += tiny;
        }
        let shifted = run_closed_loop_from(&i, t, p, 20, &[]);
        let n_u = command_names().len();
        let (mut u, mut xi) = (0.0_f64, 0.0_f64);
        for ((_, a), (_, b)) in shifted.iter().zip(&plain) {
            for (k, (x, y)) in a.iter().zip(b).enumerate() {
                let d = (x - y).abs();
                if k < n_u {
                    u = u.max(d)
                } else {
                    xi = xi.max(d)
                }
            }
        }
        // The commands are the same samples (1.9e-9 and 2.8e-12 measured); xi moved on by the
        // shift at the loop's speeds, below 2 m/s and rad/s (5e-11 and 1.7e-6 measured).
        assert!(
            u < 1e-6 && xi < 2.0 * t,
            "{n} steps of 1 ns: commands differ by {u}, xi by {xi}"
        );
        assert_ne!(shifted[0].1, shifted[20].1, "the rows move");
    }
}

/// A run that starts at t0 = 2.8 ms keeps the sample grid t0 + k 4 ms (t0 is 0.7 periods, so
/// that `t - t0` and `t + t0` land on different instants): 8 ms communication steps are split
/// at the instant inside each and give the 4 ms loop at their points (to the rounding of the
/// time, as in `any_communication_step_gives_the_loop_of_the_period`), and `max_e_p`, `max_e_o`
/// are the maxima of `e_p_norm`, `e_o_norm` over the instants from `transient` on.
#[test]
fn a_run_from_a_non_zero_start_keeps_its_sample_grid() {
    let (t0, transient) = (0.0028, 0.1);
    let k = kit();
    let errors = ["e_p_norm", "e_o_norm", "max_e_p", "max_e_o"];
    let run = |h: f64, steps: usize| {
        let i = initialized_with(&k, t0, &[("transient", transient)]);
        run_closed_loop_from(&i, t0, h, steps, &errors)
    };
    // Each row: the loop's commands and true xi, then `errors`.
    let n = command_names().len() + true_xi_names().len();
    let fine = run(0.004, 200);
    let coarse = run(0.008, 100);
    let loop_part = |rows: &[(f64, Vec<f64>)]| -> Vec<(f64, Vec<f64>)> {
        rows.iter().map(|(t, r)| (*t, r[..n].to_vec())).collect()
    };
    let (u, xi) = largest_difference(
        loop_part(&coarse).iter(),
        loop_part(&fine).iter().step_by(2),
    );
    assert!(u < 1e-9 && xi < 1e-12, "commands differ by {u}, xi by {xi}");
    let (mut max_p, mut max_o) = (0.0_f64, 0.0_f64);
    for (t, r) in &fine {
        if *t >= transient {
            max_p = max_p.max(r[n]);
            max_o = max_o.max(r[n + 1]);
        }
        assert_eq!((r[n + 2], r[n + 3]), (max_p, max_o), "t = {t}");
    }
    assert!(
        max_p > 1e-4 && max_o > 1e-4,
        "the errors move: {max_p} {max_o}"
    );
}

/// Setting an Integer or Enumeration other than `controller.preset` (`trajectory.shape`,
/// `plant.noise_seed`, to the paper preset's value 2) leaves the controller parameters that
/// follow the preset at the default preset's values.
#[test]
fn only_the_preset_moves_the_preset_followers() {
    let default = aerial_arm_params::preset_config(1);
    let paper = aerial_arm_params::preset_config(2);
    assert_ne!(paper.gains.pitch_p, default.gains.pitch_p);
    let k = kit();
    let i = k.instantiate();
    i.setup(0.0, None);
    for name in ["trajectory.shape", "plant.noise_seed"] {
        assert_eq!(
            i.set_integer(name, 2),
            Status::Ok,
            "{name}: {:?}",
            i.errors()
        );
    }
    i.enter();
    assert_eq!(i.get_integer("trajectory.shape"), 2);
    assert_eq!(i.get_integer("plant.noise_seed"), 2);
    assert_eq!(i.get_real("controller.k_thetaP"), default.gains.pitch_p);
    // The preset itself does move them (the test can tell).
    assert_eq!(i.set_integer("controller.preset", 2), Status::Ok);
    assert_eq!(i.get_real("controller.k_thetaP"), paper.gains.pitch_p);
}

/// A controller period of 0 s (the parameter's declared minimum, so the FMI layer lets it
/// through) is refused by the closed loop itself, in its own name, before any component runs.
#[test]
fn a_zero_controller_period_is_refused_by_name() {
    let k = kit();
    let i = k.instantiate();
    i.setup(0.0, None);
    assert_eq!(i.set_real("controller.period", 0.0), Status::Ok);
    let s = match i.enter() {
        Status::Ok => i.exit(),
        s => s,
    };
    i.assert_error(s, &["controller.period = 0 s must be finite and > 0"]);
    i.free();
}

/// The master's tolerance (fmi2SetupExperiment) reaches the plant: a closed loop given 1e-12
/// is, bit for bit, one given none whose plant's `default_tolerance` is 1e-12, and not the
/// loop at the default tolerance of 1e-8. (At 1e-4 the plant's integrator takes the same
/// steps as at 1e-8 over these 0.2 s: that pair would not tell.)
#[test]
fn the_masters_tolerance_reaches_the_plant() {
    let k = kit();
    let run = |tolerance: Option<f64>, default: Option<f64>| {
        let i = k.instantiate();
        assert_eq!(i.setup_with(tolerance, 0.0, None), Status::Ok);
        if let Some(x) = default {
            assert_eq!(i.set_real("plant.default_tolerance", x), Status::Ok);
        }
        assert_eq!(
            (i.enter(), i.exit()),
            (Status::Ok, Status::Ok),
            "{:?}",
            i.errors()
        );
        bits(&run_closed_loop(&i, 0.004, 50))
    };
    let given = run(Some(1e-12), None);
    assert_eq!(given, run(None, Some(1e-12)));
    assert_ne!(given, run(None, None));
}

/// A component's warning is the closed loop's: the plant started at pitch 90 degrees warns
/// that its Euler rates are undefined, and the closed loop returns fmi2Warning and logs the
/// plant's message, in the plant's name (warnings are logged with logging on).
#[test]
fn a_component_warning_is_the_closed_loops() {
    let k = kit();
    let i = k.instantiate_logging(true);
    i.setup(0.0, None);
    assert_eq!(
        i.set_real("plant.initial_phi_b[2]", std::f64::consts::FRAC_PI_2),
        Status::Ok
    );
    let statuses = [i.enter(), i.exit(), i.step(0.0, 0.004)];
    assert!(
        statuses
            .iter()
            .all(|s| matches!(s, Status::Ok | Status::Warning)),
        "{statuses:?}: {:?}",
        i.errors()
    );
    assert!(statuses.contains(&Status::Warning), "{statuses:?}");
    let warned: Vec<String> = i
        .records()
        .into_iter()
        .filter(|r| testkit::status(r.status) == Status::Warning)
        .filter_map(|r| r.message)
        .collect();
    assert!(
        warned
            .iter()
            .any(|m| m.contains("plant: ") && m.contains("pitch")),
        "{warned:?}"
    );
}

/// A forged closed-loop state whose kept exchange does not fit the components (the
/// trajectory's outputs one short, its Booleans and the time intact) is refused.
#[test]
fn a_state_whose_exchange_does_not_fit_is_refused() {
    let k = kit();
    let i = k.initialized();
    assert_eq!(i.step(0.0, 0.004), Status::Ok);
    // A get after the step makes the exchange at 4 ms, which the state keeps.
    let _ = i.get_real("e_p_norm");
    let forged = testkit::blob::edit_model(&i.state_bytes(), |m| {
        let e = &mut m["exchanged"];
        assert!(e["time"].is_f64(), "an exchange is kept: {e}");
        e["reals"][0]
            .as_array_mut()
            .expect("the trajectory's outputs")
            .pop();
    });
    let s = i.try_restore_bytes(&forged);
    i.assert_error(s, &["exchanged outputs do not fit the components"]);
    i.free();
}

/// A state is restored with the values it holds, whatever the instance ran before: a state of a
/// closed loop whose controller has a 30 % heavier link (another mass scale), restored into a
/// running closed loop of the default parameters (its components are built like the running
/// ones, `Slave::restore_like`, which may reuse only what the parameters determine), continues
/// the heavier run bit for bit, and the other way round. The two runs differ, or the check
/// could not fail.
#[test]
fn a_state_of_other_parameters_restored_in_place_continues_its_run() {
    let k = kit();
    let name = "controller.model.link[3].mass";
    let heavier = || {
        let i = k.instantiate();
        let m = testkit::checks::start_f64(k.var(name));
        assert_eq!(i.set_real(name, 1.3 * m), Status::Ok);
        i.init();
        i
    };
    let h = 0.004;
    let bits = |rows: Vec<(f64, Vec<f64>)>| -> Vec<Vec<u64>> {
        rows.into_iter()
            .map(|(_, r)| r.iter().map(|x| x.to_bits()).collect())
            .collect()
    };
    let plain = bits(run_closed_loop(&k.initialized(), h, 24));
    let heavy = bits(run_closed_loop(&heavier(), h, 24));
    assert_ne!(plain[12..], heavy[12..], "the heavier link changes the run");
    for (from, into, expected) in [
        (heavier(), k.initialized(), &heavy),
        (k.initialized(), heavier(), &plain),
    ] {
        run_closed_loop(&from, h, 12);
        run_closed_loop(&into, h, 5);
        into.restore_bytes(&from.state_bytes());
        let rows = bits(run_closed_loop_from(&into, into.time(), h, 12, &[]));
        assert_eq!(rows[..], expected[12..]);
        // fmi2GetFMUstate / fmi2SetFMUstate (no serialisation) alike.
        let mut s = from.get_state();
        let other = k.initialized();
        run_closed_loop(&other, h, 3);
        assert_eq!(other.set_state(s), Status::Ok, "{:?}", other.errors());
        let rows = bits(run_closed_loop_from(&other, other.time(), h, 12, &[]));
        assert_eq!(rows[..], expected[12..]);
        assert_eq!(from.free_state(&mut s), Status::Ok);
    }
    // A state refused at its last component (the plant's state forged to another GUID, after
    // the trajectory and the controller restored) leaves nothing of itself: the running loop,
    // restarted from a state it saved before (as FMI prescribes after fmi2Error), goes on as if
    // the call had not been made.
    let from = heavier();
    run_closed_loop(&from, h, 12);
    let forged = testkit::blob::edit_model(&from.state_bytes(), |m| {
        m["components"][2]["guid"] = "{forged}".into();
    });
    let into = k.initialized();
    run_closed_loop(&into, h, 12);
    let mut s = into.get_state();
    let (st, mut d) = into.deserialize(&forged);
    into.assert_error(st, &["plant", "another FMU"]);
    assert!(d.is_null());
    assert_eq!(into.free_state(&mut d), Status::Ok);
    assert_eq!(into.set_state(s), Status::Ok, "{:?}", into.errors());
    let rows = bits(run_closed_loop_from(&into, into.time(), h, 12, &[]));
    assert_eq!(rows[..], plain[12..]);
    assert_eq!(into.free_state(&mut s), Status::Ok);
}

/// A closed loop initialised at `start` (s) with the Real parameters `reals` set first.
fn initialized_with<'k>(k: &'k Kit, start: f64, reals: &[(&str, f64)]) -> Instance<'k> {
    let i = k.instantiate();
    assert_eq!(i.setup(start, None), Status::Ok);
    for (name, x) in reals {
        assert_eq!(i.set_real(name, *x), Status::Ok, "{name}");
    }
    assert_eq!(
        (i.enter(), i.exit()),
        (Status::Ok, Status::Ok),
        "{:?}",
        i.errors()
    );
    i
}

/// A closed loop with the controller's `period` at `period` (s), initialised at `start` (s).
fn with_period(k: &Kit, start: f64, period: f64) -> Instance<'_> {
    initialized_with(k, start, &[("controller.period", period)])
}

/// The closed loop takes at most the controller's MAX_SAMPLES_PER_STEP (100000) samples a step,
/// as the controller alone does, and says so: a 5 ns step at a period of 1e-300 s (allowed by
/// the declaration; the fuzzer's input, `fuzz/regressions/closed_loop_calls-tiny-period`) ran
/// 5e291 samples, for ever. At the default 4 ms, a step of 100001 periods is refused and one of
/// 100000 (400 s, about 2 s here) runs. A period below the time's resolution (5e-11 s at
/// t = 1e6 s, whose ulp is 1.2e-10 s) puts the next instant at t itself: refused with that
/// reason (before, the components were stepped by 0 s, and the trajectory refused that).
#[test]
fn a_step_spanning_too_many_samples_is_refused() {
    let k = kit();
    let i = with_period(&k, 0.0, 1e-300);
    i.assert_error(
        i.step(0.0, 5e-9),
        &[
            "spans 5",
            "more than 100000",
            "take shorter communication steps",
        ],
    );
    let i = with_period(&k, 1.0, 0.004);
    i.assert_error(i.step(1.0, 100_001.0 * 0.004), &["spans 100001 samples"]);
    let i = with_period(&k, 1.0, 0.004);
    assert_eq!(
        i.step(1.0, 100_000.0 * 0.004),
        Status::Ok,
        "{:?}",
        i.errors()
    );
    let i = with_period(&k, 1e6, 5e-11);
    i.assert_error(
        i.step(1e6, 1e-9),
        &["period 0.00000000005 s is below the time's resolution at t = 1000000 s"],
    );
}
