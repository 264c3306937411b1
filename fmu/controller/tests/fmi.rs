//! In-process tests of the AerialArmController FMU through its exported C functions: the
//! generic FMI checks of the testkit, then direct feedthrough, the period, the presets, tunable
//! gains, the closed loop against the in-process simulation, and threads.

use aerial_arm_fmi2::Slave;
use aerial_arm_fmu_testkit::closed_loop::{Pattern, closed_loop, closed_loop_with, command_names};
use aerial_arm_fmu_testkit::{self as testkit, Instance, Kit, Status, checks};
use aerial_arm_fmus::{Controller, Plant, Trajectory};
use aerial_arm_sim::{Outcome, Scenario, simulate};

/// Moves some measurements a little at each communication point, so that runs exercise the
/// inputs (and a replay must feed the same inputs to match).
fn drive(i: &Instance<'_>, k: usize) {
    let x = 1e-3 * (0.7 * k as f64).sin();
    let names = ["p_b[1]", "phi_b[2]", "q[3]", "dphi_b[1]"];
    let start: Vec<f64> = names
        .iter()
        .map(|n| checks::start_f64(i.kit.var(n)))
        .collect();
    let v = [
        start[0] + x,
        start[1] + 0.1 * x,
        start[2] - x,
        start[3] + 2.0 * x,
    ];
    assert_eq!(i.set_reals(&names, &v), Status::Ok, "{:?}", i.errors());
}

fn kit() -> Kit {
    Kit::new(
        testkit::api!(aerial_arm_controller),
        Controller::described(),
    )
    .with_drive(drive)
}

fn plant() -> Kit {
    Kit::generic::<Plant>()
}

fn trajectory() -> Kit {
    Kit::generic::<Trajectory>()
}

testkit::generic_tests!(kit(), plant());

#[test]
fn reset_equals_fresh() {
    checks::reset_equals_fresh(
        &kit(),
        &[
            ("K_pP[1]", 20.0),
            ("nominal_factor", 1.0),
            ("preset", 2.0),
            ("adaptive_enabled", 0.0),
        ],
        30,
    );
}

/// Outputs have direct feedthrough: they follow the inputs at the same communication point,
/// without a step, and reading them does not advance the controller; fmi2DoStep commits the
/// computation for the inputs set last.
#[test]
fn direct_feedthrough() {
    let k = kit();
    let u = command_names();
    let u: Vec<&str> = u.iter().map(String::as_str).collect();
    let h = k.step_size();
    // Outputs are computed in Initialization Mode already, and equal those after it.
    let i = k.instantiate();
    assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
    let in_init = i.get_reals(&u);
    assert_eq!(i.exit(), Status::Ok);
    let y0 = i.get_reals(&u);
    assert_eq!(in_init, y0);
    // Change an input: the outputs change at once; change it back: the same outputs again.
    let z = i.get_real("p_b[3]");
    assert_eq!(i.set_real("p_b[3]", z + 0.05), Status::Ok);
    let y1 = i.get_reals(&u);
    assert_ne!(
        y0, y1,
        "rotor thrusts must respond to p_b[3] without a step"
    );
    assert_eq!(i.get_reals(&u), y1, "reading twice gives the same values");
    assert_eq!(i.set_real("p_b[3]", z), Status::Ok);
    assert_eq!(
        i.get_reals(&u),
        y0,
        "evaluation is pure: same inputs, same outputs"
    );
    // fmi2DoStep commits what the last inputs give, whether or not the outputs were read.
    let a = k.initialized();
    let b = k.initialized();
    assert_eq!(a.set_real("p_b[3]", z + 0.05), Status::Ok);
    let _ = a.get_reals(&u);
    assert_eq!(a.set_real("p_b[3]", z + 0.02), Status::Ok);
    let _ = a.get_reals(&u);
    assert_eq!(b.set_real("p_b[3]", z + 0.02), Status::Ok);
    assert_eq!((a.step(0.0, h), b.step(0.0, h)), (Status::Ok, Status::Ok));
    assert_eq!(a.outputs(), b.outputs());
    assert_eq!(a.run_from(1, 10, h), b.run_from(1, 10, h));
    // And the step matters: the next outputs differ from those of an instance stepped with
    // other inputs.
    let c = k.initialized();
    assert_eq!(c.step(0.0, h), Status::Ok);
    assert_eq!(c.set_real("p_b[3]", z + 0.02), Status::Ok);
    assert_ne!(c.outputs(), a.outputs());
}

/// A step spanning more than MAX_SAMPLES_PER_STEP samples is refused with a message (no
/// hang); a long step within the limit runs every sample, up to exactly the limit: a step of
/// 100000 periods from the start (its samples t_0 .. t_99999) runs, one period more is refused.
#[test]
fn a_step_spanning_too_many_samples_is_refused() {
    let k = kit();
    let i = k.initialized();
    let s = i.step(0.0, 1000.0);
    i.assert_error(
        s,
        &["spans 250000 samples", "take shorter communication steps"],
    );
    let i = k.initialized();
    assert_eq!(i.step(0.0, 1.0), Status::Ok, "{:?}", i.errors());
    // MAX_SAMPLES_PER_STEP, as the documentation gives it ("at most 100000 samples per step").
    let limit = 100_000.0;
    // From a start time of 1 s, so that the count is of samples after the start.
    let from_one = || {
        let i = k.instantiate();
        i.init_with(1.0, None);
        i
    };
    let i = from_one();
    let s = i.step(1.0, (limit + 1.0) * 0.004);
    i.assert_error(s, &["spans 100001 samples"]);
    let i = from_one();
    assert_eq!(i.step(1.0, limit * 0.004), Status::Ok, "{:?}", i.errors());
}

/// Zero-order hold: a get after fmi2DoStep returns the output of the sample just taken (it is
/// not recomputed from the inputs of the step's start), and a get without new inputs never
/// changes the output; new inputs at the next sample instant give a new sample.
#[test]
fn a_get_after_the_step_returns_the_held_sample() {
    let k = kit();
    let h = 0.004;
    let i = k.initialized();
    let u0 = i.outputs();
    assert_eq!(i.step(0.0, h), Status::Ok);
    assert_eq!(i.outputs(), u0, "held after the step");
    assert_eq!(i.outputs(), u0, "held on a second get");
    let z = i.get_real("p_b[3]");
    assert_eq!(i.set_real("p_b[3]", z + 0.01), Status::Ok);
    assert_ne!(i.outputs(), u0, "fresh inputs at t_1 give sample 1");
    // Between sample instants fresh inputs are held until the next instant.
    let j = k.initialized();
    assert_eq!(j.step(0.0, 0.002), Status::Ok);
    let held = j.outputs();
    assert_eq!(j.set_real("p_b[3]", z + 0.01), Status::Ok);
    assert_eq!(j.outputs(), held, "no sample instant at 2 ms");
}

/// A step that ends 1 µs past a sample instant (250 times the resolution of 1e-6 periods, far
/// less than the period) takes that sample inside the step: a get at its end, with fresh
/// inputs, returns the held sample 1 and does not evaluate a sample there (the next is 4 ms on).
#[test]
fn a_get_just_past_a_sample_instant_returns_the_held_sample() {
    let k = kit();
    let (p, d) = (0.004, 1e-6);
    let i = k.initialized();
    assert_eq!(i.step(0.0, p + d), Status::Ok, "{:?}", i.errors());
    let held = i.outputs();
    let z = i.get_real("p_b[3]");
    assert_eq!(i.set_real("p_b[3]", z + 0.01), Status::Ok);
    assert_eq!(i.outputs(), held, "no sample instant at 4.001 ms");
    // At the sample instant itself the same fresh inputs do give a new sample (the test can
    // tell a sample from a hold).
    let j = k.initialized();
    assert_eq!(j.step(0.0, p), Status::Ok);
    let before = j.outputs();
    assert_eq!(j.set_real("p_b[3]", z + 0.01), Status::Ok);
    assert_ne!(j.outputs(), before, "sample 1 at 4 ms");
}

/// Row `k` of a run: the commands and the true xi, bitwise.
fn row_bits(rows: &[(f64, Vec<f64>)]) -> Vec<Vec<u64>> {
    rows.iter()
        .map(|(_, r)| r.iter().map(|x| x.to_bits()).collect())
        .collect()
}

/// The four calling patterns (outputs read before or after fmi2DoStep, values exchanged in
/// Initialization Mode or not) give the same closed loop bit for bit (the feedthrough pattern
/// equals the in-process simulation: `closed_loop_matches_in_process_simulation`).
#[test]
fn every_calling_pattern_gives_the_same_closed_loop() {
    let (t, c, p) = (trajectory(), kit(), plant());
    let steps = 500;
    let reference = row_bits(&closed_loop_with(
        &t,
        &c,
        &p,
        Pattern::FEEDTHROUGH,
        steps,
        |_, _, _| {},
    ));
    for read_after_step in [false, true] {
        for exchange_in_init in [false, true] {
            let pattern = Pattern {
                read_after_step,
                exchange_in_init,
                step: 0.004,
            };
            let rows = row_bits(&closed_loop_with(&t, &c, &p, pattern, steps, |_, _, _| {}));
            assert_eq!(rows.len(), reference.len());
            for (k, (a, b)) in rows.iter().zip(&reference).enumerate() {
                assert_eq!(a, b, "{pattern:?}: communication point {k}");
            }
        }
    }
}

/// A 2 ms master reproduces the 4 ms loop (noise on: the plant draws its noise on its own
/// 4 ms sensor grid) to the plant's integration tolerance; steps that straddle the sample grid
/// (3 ms, 5 ms) and an 8 ms master complete, every value finite, and stay near the 4 ms loop.
#[test]
fn any_communication_step_works() {
    let (t, c, p) = (trajectory(), kit(), plant());
    let seconds = 2.0;
    let run = |step: f64| {
        let pattern = Pattern {
            step,
            ..Pattern::FEEDTHROUGH
        };
        closed_loop_with(
            &t,
            &c,
            &p,
            pattern,
            (seconds / step).round() as usize,
            |_, _, _| {},
        )
    };
    let four = run(0.004);
    let two = run(0.002);
    let mut worst: f64 = 0.0;
    for (k, (time, row)) in four.iter().enumerate() {
        let (t2, r2) = &two[2 * k];
        assert!((time - t2).abs() < 1e-12);
        for (a, b) in row.iter().zip(r2) {
            worst = worst.max((a - b).abs());
        }
    }
    eprintln!("2 ms master against the 4 ms loop: max difference {worst:.2e}");
    assert!(worst < 1e-6, "2 ms master: {worst:e}");
    for step in [0.003, 0.005, 0.008] {
        let rows = run(step);
        assert!(rows.iter().all(|(_, r)| r.iter().all(|x| x.is_finite())));
        // The true xi at the common instants (multiples of 4 ms and of the step) stays within
        // 5 cm / 0.05 rad of the 4 ms loop over 2 s (the commands are the same samples, seen
        // by the plant up to one master step late).
        let mut dev: f64 = 0.0;
        for (time, row) in &rows {
            let k = (time / 0.004).round() as usize;
            if ((time / 0.004) - k as f64).abs() < 1e-6 && k < four.len() {
                for (a, b) in row[9..20].iter().zip(&four[k].1[9..20]) {
                    dev = dev.max((a - b).abs());
                }
            }
        }
        eprintln!(
            "{} ms master: max |xi - xi(4 ms loop)| at common instants {dev:.2e}",
            step * 1e3
        );
        assert!(dev < 0.05, "{step}: {dev}");
    }
}

/// `preset` = 2 (paper) rewrites the gains and choices not set explicitly; those set before or
/// after keep their values; back to 1 (default) restores the default preset's.
#[test]
fn preset_rewrites_unset_gains() {
    let k = kit();
    let i = k.instantiate();
    let default_kv1 = checks::start_f64(k.var("K_v[1]"));
    assert_eq!(default_kv1, 5.5);
    assert_eq!(
        i.set_real("K_v[2]", 1.23),
        Status::Ok,
        "set before the preset"
    );
    assert_eq!(i.set_integer("preset", 2), Status::Ok);
    assert_eq!(
        i.set_real("k_phiP", 7.7),
        Status::Ok,
        "set after the preset"
    );
    assert_eq!(
        i.set_integer("clik_tilt", 3),
        Status::Ok,
        "a choice set after the preset"
    );
    assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
    assert_eq!(i.get_real("K_v[1]"), 0.6);
    assert_eq!(i.get_real("k_thetaP"), 2.0);
    assert_eq!(i.get_real("k_thetaV"), 1.0);
    assert_eq!(i.get_real("reference_lowpass_time_constant"), 0.0);
    assert_eq!(i.get_integer("attitude_law"), 1, "paper: feed-forward law");
    assert_eq!(i.get_real("K_v[2]"), 1.23);
    assert_eq!(i.get_real("k_phiP"), 7.7);
    assert_eq!(i.get_integer("clik_tilt"), 3);
    // Back to the default preset in Initialization Mode.
    assert_eq!(i.set_integer("preset", 1), Status::Ok);
    assert_eq!(i.get_real("K_v[1]"), default_kv1);
    assert_eq!(i.get_real("k_thetaP"), checks::start_f64(k.var("k_thetaP")));
    assert_eq!(i.get_integer("attitude_law"), 2);
    assert_eq!(i.get_real("K_v[2]"), 1.23);
    assert_eq!(i.get_real("k_phiP"), 7.7);
    // An invalid preset is rejected by its range.
    let s = i.set_integer("preset", 3);
    i.assert_error(s, &["`preset` = 3 is outside [1, 2]"]);
    // The preset is fixed after initialisation.
    let j = k.initialized();
    let s = j.set_integer("preset", 2);
    j.assert_error(s, &["`preset` is a fixed parameter"]);
}

/// The adaptive switch reaches the controller: off, the weights stay zero.
#[test]
fn adaptive_switch() {
    let k = kit();
    let run = |on: bool| {
        let i = k.instantiate();
        assert_eq!(i.set_boolean("adaptive_enabled", on), Status::Ok);
        i.init();
        i.run(50);
        i.get_real("chi_norm")
    };
    assert_eq!(run(false), 0.0);
    assert!(run(true) > 0.0);
}

fn bits(rows: &[Vec<f64>]) -> Vec<Vec<u64>> {
    rows.iter()
        .map(|r| r.iter().map(|x| x.to_bits()).collect())
        .collect()
}

/// The closed loop of the three FMUs reproduces the in-process simulation bit for bit:
/// rotor forces, joint torques and the true state at every communication point (noise on).
#[test]
fn closed_loop_matches_in_process_simulation() {
    let (t, c, p) = (trajectory(), kit(), plant());
    for (preset, seconds) in [(1, 2.0), (2, 0.4)] {
        let steps = (seconds / 0.004_f64).round() as usize;
        let fmus = closed_loop(&t, &c, &p, steps, |_, ctrl, _| {
            assert_eq!(ctrl.set_integer("preset", preset), Status::Ok);
        });
        // The paper preset diverges (docs/SPEC.md §2.5): compare its first 0.4 s without the divergence
        // stop of the in-process run.
        let mut scenario = Scenario {
            stop_time: seconds,
            divergence_position: f64::INFINITY,
            divergence_tilt: f64::INFINITY,
            ..Scenario::default()
        };
        if preset == 2 {
            scenario.controller =
                aerial_arm_control::ControllerConfig::preset(aerial_arm_control::Preset::Paper);
        }
        let run = simulate(&scenario).expect("valid scenario");
        assert_eq!(run.outcome, Outcome::Completed, "preset {preset}");
        let sim: Vec<Vec<f64>> = run
            .samples
            .iter()
            .map(|s| {
                s.rotor_thrust
                    .iter()
                    .chain(&s.joint_torque)
                    .chain(&s.xi)
                    .copied()
                    .collect()
            })
            .collect();
        assert_eq!(fmus.len(), sim.len());
        for (k, (a, b)) in bits(&fmus).iter().zip(bits(&sim)).enumerate() {
            assert_eq!(
                a,
                &b,
                "preset {preset}: communication point {k} (t = {} s)",
                k as f64 * 0.004
            );
        }
    }
}

/// No global mutable state: the plant with noise (open loop) and the controller in closed
/// loop, each in its own thread, give bit-identical results to running one after the other;
/// so do two closed loops with different seeds.
#[test]
fn parallel_equals_sequential() {
    let (t, c, p) = (trajectory(), kit(), plant());
    let (t, c, p) = (&t, &c, &p);
    let open_plant = move || {
        let i = p.instantiate();
        assert_eq!(i.set_integer("noise_seed", 11), Status::Ok);
        i.init();
        i.run(400)
            .into_iter()
            .map(|r| r.into_iter().map(f64::from_bits).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    let loop_with = move |seed: i32| {
        move || {
            closed_loop(t, c, p, 400, |_, _, plant| {
                assert_eq!(plant.set_integer("noise_seed", seed), Status::Ok);
            })
        }
    };
    let bits_of = |f: &dyn Fn() -> Vec<Vec<f64>>| bits(&f());
    let scenarios: [Box<dyn Fn() -> Vec<Vec<u64>> + Sync>; 3] = [
        Box::new(move || bits_of(&open_plant)),
        Box::new(move || bits_of(&loop_with(1))),
        Box::new(move || bits_of(&loop_with(2))),
    ];
    checks::parallel_equals_sequential(&scenarios, 2);
}

/// Regression: a forged serialized state (header and checksum valid) with an enumeration out of
/// its declared range used to be accepted; every settable value is now checked on restore.
#[test]
fn forged_state_with_out_of_range_values_is_rejected() {
    let k = kit();
    let i = k.instantiate();
    i.init();
    let mut s = i.get_state();
    let bytes = i.serialize(s);
    let text = std::str::from_utf8(testkit::blob::payload(&bytes)).unwrap();
    let integers = "\"integer\":[1,2,3,1,32]";
    assert!(
        text.contains(integers),
        "preset, attitude_law, clik_tilt, rbf_input, rbf_configuration_centres"
    );
    for (forged_integers, name) in [
        ("\"integer\":[1,2,99,1,32]", "clik_tilt"),
        ("\"integer\":[1,2,3,3,32]", "rbf_input"),
        ("\"integer\":[1,2,3,1,0]", "rbf_configuration_centres"),
    ] {
        let forged = testkit::blob::forge(&bytes, integers, forged_integers);
        let (st, p) = i.deserialize(&forged);
        assert!(p.is_null());
        i.assert_error(st, &[name, "outside"]);
    }
    assert_eq!(i.free_state(&mut s), Status::Ok);
}

/// A forged state whose controller holds one tunable gain fewer than the FMU has (checksum
/// valid, values in range) is refused with the count, not restored.
#[test]
fn forged_state_with_too_few_gains_is_rejected() {
    let k = kit();
    let i = k.initialized();
    assert_eq!(i.step(0.0, 0.004), Status::Ok);
    let forged = testkit::blob::edit_model(&i.state_bytes(), |m| {
        let gains = m["gains"]
            .as_array_mut()
            .expect("the gains of the last sample");
        assert!(gains.len() > 1, "{gains:?}");
        gains.pop();
    });
    let st = i.try_restore_bytes(&forged);
    i.assert_error(st, &["controller state rejected", "finite gains"]);
}

/// Regression: reading a parameter used to rebuild the model, so in Initialization Mode with an
/// invalid input (a zero quaternion) `fmi2GetInteger(preset)` failed the instance.
#[test]
fn reading_a_parameter_never_fails_on_the_inputs() {
    let k = kit();
    let i = k.instantiate();
    assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
    for n in 1..=4 {
        assert_eq!(i.set_real(&format!("q_ed[{n}]"), 0.0), Status::Ok);
    }
    assert_eq!(i.get_integer("preset"), 1);
    assert!(i.errors().is_empty(), "{:?}", i.errors());
    // Reading an output does need the model, and says why it cannot be computed.
    let (s, _) = i.get_reals_vr(&[i.vr("rotor_thrust[1]")]);
    i.assert_error(s, &["q_ed"]);
}

// ---- tunable gains ------------------------------------------------------------------------

/// Points `points` of a run of the controller alone with communication step `h` (s), from the
/// instance's current time: at each point `tune(i, p)` (between the last step and this point's
/// inputs), the kit's drive sets the inputs, the outputs are recorded, the FMU steps.
fn run_points(
    i: &Instance<'_>,
    h: f64,
    points: std::ops::Range<usize>,
    tune: impl Fn(&Instance<'_>, usize),
) -> Vec<Vec<u64>> {
    let mut rows = Vec::new();
    for p in points {
        tune(i, p);
        (i.kit.drive)(i, p);
        rows.push(i.outputs());
        let t = i.time();
        assert_eq!(i.step(t, h), Status::Ok, "step at {t} s: {:?}", i.errors());
    }
    rows
}

/// Sets `name` to `x` at point `at` (asserting OK).
fn set_at(at: usize, name: &'static str, x: f64) -> impl Fn(&Instance<'_>, usize) {
    move |i, p| {
        if p == at {
            assert_eq!(i.set_real(name, x), Status::Ok, "{:?}", i.errors());
        }
    }
}

fn start(k: &Kit, name: &str) -> f64 {
    checks::start_f64(k.var(name))
}

/// A gain changed mid-run takes effect at the next sample and not before: the outputs are
/// bit-identical to an untouched run up to that sample, different from it at that sample.
/// With a 1 ms master (samples at points 0, 4, 8, ...) `k_thetaP` set at 10 ms applies at the
/// sample of 12 ms; with a 4 ms master `K_pP[1]` set at the sample instant 20 ms, before the
/// get, applies at that sample.
#[test]
fn a_tuned_gain_applies_at_the_next_sample_and_not_before() {
    let k = kit();
    let untouched = |h: f64, n| run_points(&k.initialized(), h, 0..n, |_, _| {});
    let a = untouched(0.001, 20);
    let tuned = set_at(10, "k_thetaP", 1.5 * start(&k, "k_thetaP"));
    let b = run_points(&k.initialized(), 0.001, 0..20, tuned);
    for p in 0..12 {
        assert_eq!(
            a[p], b[p],
            "1 ms master, point {p}: changed before the sample"
        );
    }
    assert_ne!(
        a[12], b[12],
        "1 ms master: not applied at the sample of 12 ms"
    );
    assert_eq!(b[13], b[12], "held until the next sample");
    let a = untouched(0.004, 10);
    let tuned = |i: &Instance<'_>, p| {
        if p == 5 {
            // After this point's inputs, before the get.
            (i.kit.drive)(i, p);
            assert_eq!(
                i.set_real("K_pP[1]", 1.5 * start(&k, "K_pP[1]")),
                Status::Ok
            );
        }
    };
    let b = run_points(&k.initialized(), 0.004, 0..10, tuned);
    for p in 0..5 {
        assert_eq!(
            a[p], b[p],
            "4 ms master, point {p}: changed before the sample"
        );
    }
    for p in 5..10 {
        assert_ne!(
            a[p], b[p],
            "4 ms master, point {p}: not applied at sample 5"
        );
    }
}

/// The `logEvents` records whose message reports applied gains.
fn gain_events(i: &Instance<'_>) -> Vec<String> {
    i.records()
        .into_iter()
        .filter(|r| r.category.as_deref() == Some("logEvents") && r.text().contains("gains"))
        .map(|r| {
            assert_eq!(r.status(), Status::Ok, "{r:?}");
            r.text().to_owned()
        })
        .collect()
}

/// An applied change is logged under `logEvents` with fmi2OK when the sample that applies it is
/// committed (not when it is set), once, naming each gain with its old and new value; with
/// `logEvents` off nothing is logged and nothing piles up for later.
#[test]
fn an_applied_gain_change_is_logged() {
    let k = kit();
    let (kp, ktheta) = (start(&k, "K_pP[1]"), start(&k, "k_thetaP"));
    let i = k.instantiate_logging(false);
    assert_eq!(i.set_debug_logging(true, &["logEvents"]), Status::Ok);
    i.init();
    let mut logged_at = Vec::new();
    for p in 0..20 {
        if p == 10 {
            assert_eq!(i.set_real("k_thetaP", 2.0 * ktheta), Status::Ok);
            assert_eq!(i.set_real("K_pP[1]", 1.5 * kp), Status::Ok);
        }
        run_points(&i, 0.001, p..p + 1, |_, _| {});
        logged_at.extend(gain_events(&i).into_iter().map(|m| (p, m)));
        i.clear_log();
    }
    let want = format!(
        "t = 0.012 s: gains applied: K_pP[1] {kp} -> {}, k_thetaP {ktheta} -> {}",
        1.5 * kp,
        2.0 * ktheta
    );
    assert_eq!(logged_at, [(12, want)], "logged by the step of 12 ms only");
    // logEvents off: nothing is logged; switched on later, only later changes are.
    let i = k.instantiate_logging(false);
    i.init();
    run_points(&i, 0.001, 0..20, set_at(10, "k_thetaP", 2.0 * ktheta));
    assert_eq!(gain_events(&i), Vec::<String>::new());
    assert_eq!(i.set_debug_logging(true, &["logEvents"]), Status::Ok);
    run_points(&i, 0.001, 20..30, set_at(25, "k_thetaP", 3.0 * ktheta));
    assert_eq!(
        gain_events(&i),
        [format!(
            "t = 0.028 s: gains applied: k_thetaP {} -> {}",
            2.0 * ktheta,
            3.0 * ktheta
        )]
    );
}

/// Only the gains are tunable: setting `period`, the RBF layout, `preset` or another fixed
/// parameter after initialisation is still refused (and changes nothing); a tunable gain set
/// to a value that the controller rejects (`beta` = 0, within its declared range) is an
/// fmi2Error at the sample that would use it, naming the gain, not before.
#[test]
fn only_the_gains_are_tunable_and_invalid_gains_fail_at_the_sample() {
    let k = kit();
    for name in [
        "period",
        "rbf_width",
        "rbf_centre[1,1]",
        "rbf_configuration_width",
        "rbf_region_half_range[6]",
        "nominal_factor",
        "filter_time_constant",
        "lyapunov_b_ratio",
    ] {
        let i = k.initialized();
        let s = i.set_real(name, 2.0 * start(&k, name));
        i.assert_error(s, &[&format!("`{name}` is a fixed parameter")]);
    }
    let i = k.initialized();
    let s = i.set_integer("preset", 2);
    i.assert_error(s, &["`preset` is a fixed parameter"]);
    let i = k.initialized();
    let s = i.set_integer("rbf_input", 2);
    i.assert_error(s, &["`rbf_input` is a fixed parameter"]);
    let i = k.initialized();
    let s = i.set_boolean("adaptive_enabled", false);
    i.assert_error(s, &["`adaptive_enabled` is a fixed parameter"]);
    // beta = 0 is in beta's range [0, ...) but the update law (37) needs beta > 0.
    let i = k.initialized();
    run_points(&i, 0.001, 0..10, |_, _| {});
    assert_eq!(i.set_real("beta", 0.0), Status::Ok, "{:?}", i.errors());
    run_points(&i, 0.001, 10..12, |_, _| {});
    (k.drive)(&i, 12);
    let (s, _) = i.get_reals_vr(&[i.vr("rotor_thrust[1]")]);
    i.assert_error(s, &["t = 0.012 s", "tuned gains", "beta"]);
}

/// FMU state save/restore of a tuned run reproduces the continuation: a state saved with a
/// change set but not yet applied applies it (and logs it) at the next sample after restore; a
/// state saved after the change replays it; and a pending change reverted after restore leaves
/// the run untouched (the restored controller runs with the gains of its last sample, not with
/// those of the restored parameter values).
#[test]
fn a_tuned_run_restores_from_its_fmu_state() {
    let k = kit();
    let ktheta = start(&k, "k_thetaP");
    let untouched = run_points(&k.initialized(), 0.001, 0..30, |_, _| {});
    let i = k.instantiate_logging(false);
    assert_eq!(i.set_debug_logging(true, &["logEvents"]), Status::Ok);
    i.init();
    run_points(&i, 0.001, 0..10, |_, _| {});
    assert_eq!(i.set_real("k_thetaP", 1.5 * ktheta), Status::Ok);
    let pending = i.state_bytes();
    let a = run_points(&i, 0.001, 10..30, |_, _| {});
    let applied = i.state_bytes();
    assert_eq!(gain_events(&i).len(), 1);
    let tail = run_points(&i, 0.001, 30..40, |_, _| {});
    assert_ne!(a[2], untouched[12], "the change applies at 12 ms");
    // Restored with the change pending: the same continuation, the change logged again.
    i.clear_log();
    i.restore_bytes(&pending);
    assert_eq!(run_points(&i, 0.001, 10..30, |_, _| {}), a);
    assert_eq!(gain_events(&i).len(), 1);
    // Restored after the change: the same continuation, nothing applied again.
    i.clear_log();
    i.restore_bytes(&applied);
    assert_eq!(run_points(&i, 0.001, 30..40, |_, _| {}), tail);
    assert_eq!(gain_events(&i), Vec::<String>::new());
    // Restored with the change pending, then reverted before the sample: as untouched.
    i.restore_bytes(&pending);
    assert_eq!(i.set_real("k_thetaP", ktheta), Status::Ok);
    assert_eq!(run_points(&i, 0.001, 10..30, |_, _| {}), untouched[10..30]);
    // The same through a fresh instance (fmi2SetFMUstate on another instance of the FMU).
    let j = k.initialized();
    j.restore_bytes(&pending);
    assert_eq!(run_points(&j, 0.001, 10..30, |_, _| {}), a);
}

/// The controller's inputs as the FMU holds them, as the in-process types.
fn inputs_of(
    i: &Instance<'_>,
) -> (
    aerial_arm_control::Reference,
    aerial_arm_control::Measurement,
) {
    use nalgebra::{Quaternion, SVector, UnitQuaternion, Vector3};
    let names = |v: Vec<String>| i.get_reals(&v.iter().map(String::as_str).collect::<Vec<_>>());
    let r = names(testkit::closed_loop::reference_names());
    let m = names(testkit::closed_loop::measurement_names());
    let v3 = |x: &[f64], k: usize| Vector3::new(x[k], x[k + 1], x[k + 2]);
    let q = Quaternion::new(r[9], r[10], r[11], r[12]);
    (
        aerial_arm_control::Reference {
            position: v3(&r, 0),
            velocity: v3(&r, 3),
            acceleration: v3(&r, 6),
            orientation: UnitQuaternion::new_unchecked(q),
            angular_velocity: v3(&r, 13),
            angular_acceleration: v3(&r, 16),
        },
        aerial_arm_control::Measurement {
            p_b: v3(&m, 0),
            phi_b: v3(&m, 3),
            dphi_b: v3(&m, 6),
            q: SVector::from_column_slice(&m[9..14]),
        },
    )
}

/// The FMU's retune equals the in-process controller rebuilt at that sample: a controller run
/// in process on the FMU's inputs at each sample instant, its configuration replaced at the
/// sample of 12 ms by a new controller with the tuned gains and the old one's state
/// (`Controller::new` then `restore`), gives the FMU's commands at every point of a 1 ms
/// master to 1e-12 N (N.m).
#[test]
fn a_tuned_run_equals_the_in_process_controller_retuned_at_that_sample() {
    use aerial_arm_control::{Controller as Ctrl, ControllerConfig};
    let k = kit();
    let i = k.initialized();
    let u = command_names();
    let u: Vec<&str> = u.iter().map(String::as_str).collect();
    let mut config = ControllerConfig::default();
    let mut ctrl = Ctrl::new(config.clone()).expect("default configuration");
    // The same inputs without the retune (the inputs do not depend on the outputs: open loop).
    let mut plain = ctrl.clone();
    let commands = |c: aerial_arm_control::Command| -> Vec<f64> {
        c.rotor_thrust
            .iter()
            .chain(&c.joint_torque)
            .copied()
            .collect()
    };
    let mut held = Vec::new();
    let mut worst: f64 = 0.0;
    for p in 0..40 {
        if p == 10 {
            assert_eq!(
                i.set_real("k_thetaP", 1.7 * config.gains.pitch_p),
                Status::Ok
            );
            assert_eq!(
                i.set_real("K_qV[2]", 0.8 * config.gains.joint_v[1]),
                Status::Ok
            );
        }
        (k.drive)(&i, p);
        if p % 4 == 0 {
            if p == 12 {
                config.gains.pitch_p *= 1.7;
                config.gains.joint_v[1] *= 0.8;
                let mut retuned = Ctrl::new(config.clone()).expect("tuned configuration");
                assert!(retuned.restore(&ctrl.state()));
                ctrl = retuned;
            }
            let (r, y) = inputs_of(&i);
            held = commands(ctrl.step(&r, &y).expect("a sample").command);
            let untuned = commands(plain.step(&r, &y).expect("a sample").command);
            assert_eq!(
                held == untuned,
                p < 12,
                "the retune changes the commands from 12 ms"
            );
        }
        let fmu = i.get_reals(&u);
        for (a, b) in fmu.iter().zip(&held) {
            worst = worst.max((a - b).abs());
        }
        let t = i.time();
        assert_eq!(i.step(t, 0.001), Status::Ok, "{:?}", i.errors());
    }
    eprintln!("tuned FMU run against the in-process controller: max difference {worst:.1e}");
    assert!(worst <= 1e-12, "{worst:e}");
}

/// A serialized state restored into ANOTHER instance continues the run exactly (the instance
/// rebuilds its controller from the restored parameter values: the mass regressor must come
/// back with them).
#[test]
fn a_state_restored_into_a_fresh_instance_continues_the_run() {
    let k = kit();
    let h = k.step_size();
    let reference = k.initialized().run(8);
    let a = k.initialized();
    a.run(4);
    let bytes = a.serialize(a.get_state());
    let b = k.initialized();
    let (st, s) = b.deserialize(&bytes);
    assert_eq!(st, Status::Ok);
    assert_eq!(b.set_state(s), Status::Ok, "{:?}", b.errors());
    assert_eq!(&b.run_from(4, 4, h)[..], &reference[4..]);
}

/// A state saved between the set of the inputs and the step restores the outputs of those
/// inputs: saved before any get (the sample not evaluated yet) or after one (evaluated, not
/// committed), a get of the restored instance returns the new sample's outputs, not the held
/// ones of the sample before, and its step continues the run.
#[test]
fn a_state_saved_between_the_inputs_and_the_step_gives_the_outputs_of_those_inputs() {
    let k = kit();
    let h = k.step_size();
    let reference = k.initialized().run(6);
    assert_ne!(
        reference[3], reference[4],
        "the held outputs and the new sample's must differ for this test to tell them apart"
    );
    for read_before_save in [false, true] {
        let a = k.initialized();
        // Points 0 to 3 as in the reference (run_from sets the inputs of point 3 and reads the
        // outputs there), then the step that commits sample 3 and the inputs of point 4.
        a.run(3);
        assert_eq!(a.step(a.time(), h), Status::Ok, "{:?}", a.errors());
        drive(&a, 4);
        if read_before_save {
            assert_eq!(a.outputs(), reference[4]);
        }
        let bytes = a.state_bytes();
        let b = k.initialized();
        b.restore_bytes(&bytes);
        assert_eq!(
            b.outputs(),
            reference[4],
            "saved {} a get: the restored instance returns other outputs",
            if read_before_save { "after" } else { "before" }
        );
        assert_eq!(b.step(b.time(), h), Status::Ok, "{:?}", b.errors());
        assert_eq!(&b.run_from(5, 1, h)[..], &reference[5..]);
    }
}

/// A link 30 % heavier in the controller's model: another mass scale of the mass regressor.
const HEAVIER: (&str, f64) = ("model.link[3].mass", 1.3);

/// An instance whose controller model has the heavier link, initialised.
fn heavier(k: &Kit) -> Instance<'_> {
    let i = k.instantiate();
    let (name, factor) = HEAVIER;
    assert_eq!(i.set_real(name, factor * start(k, name)), Status::Ok);
    i.init();
    i
}

/// A state is restored with the values it holds, whatever the instance ran before: a state of
/// an instance with a heavier link, restored into a running instance of the default parameters
/// (the glue builds the restored controller like the running one's, `Slave::build_like`, which
/// may reuse only what the parameters determine: the mass scale), continues the heavier run bit
/// for bit; and the default state, restored into the heavier instance, the default run. The two
/// runs differ, or the check could not fail.
#[test]
fn a_state_of_other_parameters_restored_in_place_continues_its_run() {
    let k = kit();
    let h = k.step_size();
    let plain = k.initialized().run(24);
    let heavy = heavier(&k).run(24);
    assert_ne!(plain[12..], heavy[12..], "the heavier link changes the run");
    for (from, into, expected) in [
        (heavier(&k), k.initialized(), &heavy),
        (k.initialized(), heavier(&k), &plain),
    ] {
        from.run(12);
        into.run(5);
        into.restore_bytes(&from.state_bytes());
        assert_eq!(&into.run_from(12, 12, h)[..], &expected[12..]);
        // fmi2GetFMUstate / fmi2SetFMUstate (no serialisation) alike.
        let mut s = from.get_state();
        let other = k.initialized();
        other.run(3);
        assert_eq!(other.set_state(s), Status::Ok, "{:?}", other.errors());
        assert_eq!(&other.run_from(12, 12, h)[..], &expected[12..]);
        assert_eq!(from.free_state(&mut s), Status::Ok);
    }
}

/// Parameters set in Initialization Mode after an output was computed there (which built the
/// controller from the values then, and the next build is made like it): the run is the run of
/// the parameters set before initialisation.
#[test]
fn parameters_set_after_a_get_in_initialization_mode_take_effect() {
    let k = kit();
    let expected = heavier(&k).run(24);
    let i = k.instantiate();
    assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
    let before = i.outputs();
    let (name, factor) = HEAVIER;
    assert_eq!(i.set_real(name, factor * start(&k, name)), Status::Ok);
    assert_ne!(i.outputs(), before, "the heavier link's hover thrust");
    assert_eq!(i.exit(), Status::Ok, "{:?}", i.errors());
    assert_eq!(i.run(24), expected);
}

/// The desired orientation `q_ed` (docs: "within rounding of a unit quaternion the value is used
/// as given ... otherwise it is normalised; far from unit norm it is an error"): 1.1 times a
/// unit quaternion gives that unit quaternion's outputs (to the rounding of the division); a
/// norm of 0.5, 1.5 (the window's edges, exact in binary) or 2 is an error naming `q_ed`.
#[test]
fn q_ed_off_unit_norm_is_normalised_and_far_off_refused() {
    let k = kit();
    let q = nalgebra::UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
    let q = [q.w, q.i, q.j, q.k];
    let names = ["q_ed[1]", "q_ed[2]", "q_ed[3]", "q_ed[4]"];
    let commands = command_names();
    let commands: Vec<&str> = commands.iter().map(String::as_str).collect();
    let outputs_at = |x: [f64; 4]| {
        let i = k.instantiate();
        assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
        assert_eq!(i.set_reals(&names, &x), Status::Ok);
        i.get_reals(&commands)
    };
    let differ = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs() / x.abs().max(1.0))
            .fold(0.0, f64::max)
    };
    let unit = outputs_at(q);
    let scaled = outputs_at(q.map(|c| 1.1 * c));
    assert!(differ(&unit, &scaled) <= 1e-9, "{unit:?} {scaled:?}");
    // The commands do depend on q_ed: the identity gives others.
    assert!(differ(&unit, &outputs_at([1.0, 0.0, 0.0, 0.0])) > 1e-6);
    for w in [0.5, 1.5, 2.0] {
        let i = k.instantiate();
        assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
        assert_eq!(i.set_reals(&names, &[w, 0.0, 0.0, 0.0]), Status::Ok);
        let (s, _) = i.get_reals_vr(&[i.vr("rotor_thrust[1]")]);
        i.assert_error(s, &["q_ed", "is not a unit quaternion"]);
    }
}

/// A state saved in Initialization Mode after parameters changed the controller's layout
/// (its model was computed before the change: the radial basis functions added to the bias
/// term, or the bias term taken away) is the instance's own and restores, through fmi2SetFMUstate and serialised;
/// initialisation then ends as with those parameters set before it. (Found by the fmi_calls
/// fuzzer, 2026-12-24: the state was refused, and could not be serialised, "controller state
/// rejected: wrong number of adaptive weights ...", as the glue rebuilt the model from the new
/// values and restored into it the state of the model of the old ones; before initialisation
/// ends that model is never used, the next computation builds it afresh.)
#[test]
fn a_state_saved_in_initialization_mode_after_a_layout_change_restores() {
    let k = kit();
    for (name, x) in [("rbf_radial", true), ("rbf_bias_term", false)] {
        assert_ne!(
            checks::start_f64(k.var(name)) != 0.0,
            x,
            "{name} changes from its default"
        );
        let expected = {
            let i = k.instantiate();
            assert_eq!(i.set_boolean(name, x), Status::Ok);
            i.init();
            i.run(12)
        };
        let i = k.instantiate();
        assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
        let _ = i.outputs();
        assert_eq!(i.set_boolean(name, x), Status::Ok);
        let mut s = i.get_state();
        assert_eq!(i.set_state(s), Status::Ok, "{name}: {:?}", i.errors());
        let (st, size) = i.serialized_size(s);
        assert_eq!(st, Status::Ok, "{name}: {:?}", i.errors());
        assert!(size > 0);
        i.restore_bytes(&i.serialize(s));
        assert_eq!(i.free_state(&mut s), Status::Ok);
        assert_eq!(i.exit(), Status::Ok, "{name}: {:?}", i.errors());
        assert_eq!(i.run(12), expected, "{name}");
    }
}

/// The controller's state stays one that restores. With a projection radius of 3.8e-258 (the
/// closed-loop fuzzer's), 30 samples run, and the state after them, serialised, restores into
/// a fresh instance and continues bit for bit; its weights were NaN (the norm's squares
/// underflowed), a state that no instance restored. A `beta` of 1e-310, whose update
/// overflows, fails the first step whose errors are not zero, with the controller's message.
#[test]
fn a_tiny_projection_radius_runs_and_its_states_restore() {
    fn tiny(k: &Kit) -> Instance<'_> {
        let i = k.instantiate();
        assert_eq!(i.set_real("projection_radius", 3.8e-258), Status::Ok);
        i.init();
        i
    }
    let k = kit();
    let i = tiny(&k);
    run_points(&i, 0.004, 0..30, |_, _| {});
    let bytes = i.state_bytes();
    let a = run_points(&i, 0.004, 30..40, |_, _| {});
    let j = tiny(&k);
    j.restore_bytes(&bytes);
    assert_eq!(run_points(&j, 0.004, 30..40, |_, _| {}), a);

    let b = k.instantiate();
    assert_eq!(b.set_real("beta", 1e-310), Status::Ok);
    b.init();
    let failed = (0..10).find_map(|p| {
        (k.drive)(&b, p);
        let s = b.step(b.time(), 0.004);
        (s != Status::Ok).then_some((p, s))
    });
    let (p, s) = failed.expect("no step failed");
    assert!(
        p > 0,
        "the first sample's inputs are the start values: no error, no update"
    );
    b.assert_error(s, &["non-finite state chi_hat", "diverged"]);
}

/// Regression (found by the fmu_state fuzzer, input in
/// fuzz/regressions/fmu_state-controller-sample-clock): a controller state saved at 24 ms whose
/// time was forged to 315 s (checksum recomputed) was accepted with its sample clock at 24 ms,
/// and the next step ran every sample up to 315 s (78 750 of them, 1.1 s) with the inputs held.
/// A state in Step Complete is refused unless its next sample is the first at or after its
/// time; the state as saved, and one whose time is off by less than the resolution, restore.
#[test]
fn a_state_whose_sample_clock_is_not_at_its_time_is_refused() {
    let k = kit();
    let i = k.initialized();
    i.run(6);
    let t = i.time();
    let blob = i.state_bytes();
    i.free();
    let restores = |bytes: &[u8]| {
        let j = k.initialized();
        let s = j.try_restore_bytes(bytes);
        (j, s)
    };
    let (j, s) = restores(&blob);
    assert_eq!(s, Status::Ok, "{:?}", j.errors());
    assert_eq!(j.step(t, 0.004), Status::Ok, "{:?}", j.errors());
    let near = testkit::blob::edit(&blob, |v| v["time"] = (t + 1e-10).into());
    let (j, s) = restores(&near);
    assert_eq!(s, Status::Ok, "{:?}", j.errors());
    for forged in [315.0, t + 0.004, t - 0.004] {
        let bytes = testkit::blob::edit(&blob, |v| v["time"] = forged.into());
        let (j, s) = restores(&bytes);
        j.assert_error(
            s,
            &[
                "controller state rejected: its next sample 6 (at 0.024",
                &format!("its time {forged} s"),
            ],
        );
    }
}
