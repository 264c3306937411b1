//! In-process tests of the AerialArmController FMU through its exported C functions: the
//! generic FMI checks of the testkit, then direct feedthrough, the period, the presets, the
//! closed loop against the in-process simulation, and threads.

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
/// hang); a long step within the limit runs every sample.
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
        // The paper preset diverges (SPEC): compare its first 0.4 s without the divergence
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
    assert!(
        text.contains("\"integer\":[1,2,3]"),
        "preset, attitude_law, clik_tilt"
    );
    let forged = testkit::blob::forge(&bytes, "\"integer\":[1,2,3]", "\"integer\":[1,2,99]");
    let (st, p) = i.deserialize(&forged);
    assert!(p.is_null());
    i.assert_error(st, &["clik_tilt", "outside"]);
    assert_eq!(i.free_state(&mut s), Status::Ok);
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
