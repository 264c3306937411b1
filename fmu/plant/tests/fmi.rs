//! In-process tests of the AerialArmPlant FMU through its exported C functions: the generic
//! FMI checks of the testkit (with the measurement noise on, its default), then the noise
//! generator in the FMU state, seeds, the noise switch, the in-process plant, and threads.

use aerial_arm_fmi2::Slave;
use aerial_arm_fmu_testkit::{self as testkit, Instance, Kit, Status, checks};
use aerial_arm_fmus::{Controller, Plant};
use aerial_arm_sim::{Plant as SimPlant, PlantConfig};
use nalgebra::{SVector, Vector4};

/// Varies the rotor forces a little at each communication point.
fn drive(i: &Instance<'_>, k: usize) {
    let x = 1e-2 * (0.3 * k as f64).sin();
    let names = ["rotor_thrust[1]", "rotor_thrust[3]", "joint_torque[2]"];
    let v: Vec<f64> = names
        .iter()
        .map(|n| checks::start_f64(i.kit.var(n)) * (1.0 + x))
        .collect();
    assert_eq!(i.set_reals(&names, &v), Status::Ok, "{:?}", i.errors());
}

fn kit() -> Kit {
    Kit::new(testkit::api!(aerial_arm_plant), Plant::described()).with_drive(drive)
}

fn controller() -> Kit {
    Kit::generic::<Controller>()
}

testkit::generic_tests!(kit(), controller());

const MEASURED: [&str; 14] = [
    "p_b[1]",
    "p_b[2]",
    "p_b[3]",
    "phi_b[1]",
    "phi_b[2]",
    "phi_b[3]",
    "dphi_b[1]",
    "dphi_b[2]",
    "dphi_b[3]",
    "q[1]",
    "q[2]",
    "q[3]",
    "q[4]",
    "q[5]",
];
const TRUE: [&str; 14] = [
    "true_p_b[1]",
    "true_p_b[2]",
    "true_p_b[3]",
    "true_phi_b[1]",
    "true_phi_b[2]",
    "true_phi_b[3]",
    "true_dphi_b[1]",
    "true_dphi_b[2]",
    "true_dphi_b[3]",
    "true_q[1]",
    "true_q[2]",
    "true_q[3]",
    "true_q[4]",
    "true_q[5]",
];

fn measured_run(i: &Instance<'_>, k0: usize, n: usize) -> Vec<Vec<u64>> {
    let h = i.kit.step_size();
    let mut t = i.time();
    let mut rows = Vec::new();
    for k in 0..n {
        drive(i, k0 + k);
        rows.push(i.get_reals(&MEASURED).iter().map(|x| x.to_bits()).collect());
        assert_eq!(i.step(t, h), Status::Ok);
        t += h;
    }
    rows
}

#[test]
fn reset_equals_fresh() {
    checks::reset_equals_fresh(
        &kit(),
        &[
            ("noise_seed", 7.0),
            ("vehicle_mass", 2.5),
            ("noise_enabled", 0.0),
            ("initial_p_b[3]", 0.5),
        ],
        30,
    );
}

/// The noise generator's state is part of the FMU state: a restored plant (in the same or a
/// fresh instance, also through serialization) replays the same noisy measurements.
#[test]
fn noise_generator_is_part_of_the_state() {
    let k = kit();
    let i = k.initialized();
    assert!(i.get_boolean("noise_enabled"));
    measured_run(&i, 0, 40);
    let mut s = i.get_state();
    let bytes = i.serialize(s);
    let first = measured_run(&i, 40, 30);
    // The measurements are noisy: they differ from the true values.
    assert_ne!(i.get_reals(&MEASURED), i.get_reals(&TRUE));
    assert_eq!(i.set_state(s), Status::Ok);
    assert_eq!(
        measured_run(&i, 40, 30),
        first,
        "replay after fmi2SetFMUstate"
    );
    let j = k.instantiate();
    j.restore_bytes(&bytes);
    assert_eq!(
        measured_run(&j, 40, 30),
        first,
        "replay after deserialization"
    );
    assert_eq!(i.free_state(&mut s), Status::Ok);
    // Restoring only the dynamic state would not do: a fresh instance with the same seed that
    // has not drawn the first 40 samples gives other noise.
    let fresh = k.initialized();
    assert_ne!(measured_run(&fresh, 40, 30), first);
}

/// Same seed: same noise in two instances; another seed: other noise; noise off: the measured
/// outputs are the true ones, bit for bit.
#[test]
fn seeds_and_noise_switch() {
    let k = kit();
    let run = |seed: i32, noise: bool| {
        let i = k.instantiate();
        assert_eq!(i.set_integer("noise_seed", seed), Status::Ok);
        assert_eq!(i.set_boolean("noise_enabled", noise), Status::Ok);
        i.init();
        measured_run(&i, 0, 30)
    };
    assert_eq!(run(5, true), run(5, true));
    assert_ne!(run(5, true), run(6, true));
    assert_eq!(run(5, false), run(6, false));
    let i = k.instantiate();
    assert_eq!(i.set_boolean("noise_enabled", false), Status::Ok);
    i.init();
    for _ in 0..20 {
        assert_eq!(i.get_reals(&MEASURED), i.get_reals(&TRUE));
        let t = i.time();
        assert_eq!(i.step(t, k.step_size()), Status::Ok);
    }
    // A negative seed is outside its range.
    let i = k.instantiate();
    let s = i.set_integer("noise_seed", -1);
    i.assert_error(s, &["`noise_seed` = -1 is outside [0, 2147483647]"]);
}

/// The FMU is the in-process plant: the same inputs give the same true and measured outputs,
/// bit for bit, with a variable communication step.
#[test]
fn matches_in_process_plant() {
    let k = kit();
    let i = k.initialized();
    let mut sim = SimPlant::new(PlantConfig::default()).expect("default plant");
    let f_names = [
        "rotor_thrust[1]",
        "rotor_thrust[2]",
        "rotor_thrust[3]",
        "rotor_thrust[4]",
    ];
    let tau_names = [
        "joint_torque[1]",
        "joint_torque[2]",
        "joint_torque[3]",
        "joint_torque[4]",
        "joint_torque[5]",
    ];
    let mut t = 0.0;
    for step in 0..100 {
        let x = 0.05 * (0.2 * f64::from(step)).sin();
        let f: Vec<f64> = f_names
            .iter()
            .map(|n| checks::start_f64(k.var(n)) * (1.0 + x))
            .collect();
        let tau: Vec<f64> = tau_names
            .iter()
            .map(|n| checks::start_f64(k.var(n)) + x)
            .collect();
        let h = if step % 3 == 0 { 0.004 } else { 0.0025 };
        let m = sim.measurement();
        let want: Vec<f64> = m
            .p_b
            .iter()
            .chain(m.phi_b.iter())
            .chain(m.dphi_b.iter())
            .chain(m.q.iter())
            .copied()
            .collect();
        assert_eq!(i.get_reals(&MEASURED), want, "measurement at step {step}");
        assert_eq!(
            i.get_reals(&["true_p_b[1]", "true_p_b[2]", "true_p_b[3]"]),
            sim.state().xi.as_slice()[0..3]
        );
        assert_eq!(
            (i.set_reals(&f_names, &f), i.set_reals(&tau_names, &tau)),
            (Status::Ok, Status::Ok)
        );
        assert_eq!(i.step(t, h), Status::Ok, "{:?}", i.errors());
        sim.step(
            &Vector4::from_column_slice(&f),
            &SVector::<f64, 5>::from_column_slice(&tau),
            h,
        )
        .expect("the in-process plant advances");
        t += h;
    }
    let pose = sim.end_effector_pose();
    assert_eq!(
        i.get_reals(&["p_e[1]", "p_e[2]", "p_e[3]"]),
        pose.translation.as_slice()
    );
}

/// Physical parameters and the initial state reach the model; invalid ones fail at
/// initialisation with a message naming them.
#[test]
fn parameters_reach_the_model() {
    let k = kit();
    let i = k.instantiate();
    assert_eq!(i.set_real("initial_p_b[3]", 2.0), Status::Ok);
    assert_eq!(i.set_boolean("noise_enabled", false), Status::Ok);
    i.init();
    assert_eq!(i.get_real("true_p_b[3]"), 2.0);
    assert_eq!(i.get_real("p_b[3]"), 2.0);
    // Thrust limits clamp and say so.
    let i = k.instantiate();
    assert_eq!(i.set_boolean("thrust_limits_enabled", true), Status::Ok);
    assert_eq!(i.set_real("thrust_max", 1.0), Status::Ok);
    i.init();
    assert!(!i.get_boolean("thrust_limited"));
    assert_eq!(i.step(0.0, 0.004), Status::Ok);
    assert!(i.get_boolean("thrust_limited"));
    // thrust_min >= thrust_max with limits on: rejected at fmi2ExitInitializationMode.
    let i = k.instantiate();
    assert_eq!(i.set_boolean("thrust_limits_enabled", true), Status::Ok);
    assert_eq!(i.set_real("thrust_min", 20.0), Status::Ok);
    assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
    i.clear_log();
    let s = i.exit();
    i.assert_error(s, &["thrust_min"]);
}

/// No global mutable state: plants with noise and different seeds in parallel threads give
/// the same measurements as one after the other.
#[test]
fn parallel_equals_sequential() {
    let k = kit();
    let run = |seed: i32| {
        let k = &k;
        move || {
            let i = k.instantiate();
            assert_eq!(i.set_integer("noise_seed", seed), Status::Ok);
            i.init();
            i.run(300)
        }
    };
    checks::parallel_equals_sequential(&[run(1), run(2), run(1), run(3)], 2);
}

/// Its model reports no events: steps log none.
#[test]
fn steps_log_no_events() {
    checks::quiet_steps(&kit());
}
