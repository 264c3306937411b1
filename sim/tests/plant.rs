//! The plant: seeded noise with the case study's statistics, exact measurements without noise,
//! save/restore that replays bit for bit, and input validation.

use aerial_arm_model::Vector11;
use aerial_arm_model::{ModelError, Params};
use aerial_arm_sim::{Plant, PlantConfig};
use nalgebra::{SVector, Vector4};

/// Rotor forces and joint torques that hold the initial configuration (hover, arm still),
/// from the exact gravity vector.
fn hover_inputs(plant: &Plant) -> (Vector4<f64>, SVector<f64, 5>) {
    let k = plant.model().kinematics(&plant.state().xi).unwrap();
    let g = k.gravity_forces();
    let weight = Params::default().total_mass() * Params::default().gravity;
    assert!((g[2] - weight).abs() < 1e-9);
    // The arm's weight also pulls on the attitude coordinates; that torque is what the rotors
    // must give: mu_b = R_b^T T^-T g_phi, level vehicle: T^-T g_phi is the world torque.
    let t = aerial_arm_model::euler_rate_matrix(&plant.state().xi.fixed_rows::<3>(3).into_owned());
    let world = t
        .transpose()
        .lu()
        .solve(&g.fixed_rows::<3>(3).into_owned())
        .unwrap();
    let a = aerial_arm_model::RotorAllocation::from_params(&Params::default());
    let f = a.rotor_forces(&aerial_arm_model::Wrench {
        thrust: weight,
        torque: world,
    });
    (f, g.fixed_rows::<5>(6).into_owned())
}

#[test]
fn noise_has_the_configured_statistics() {
    let plant = Plant::new(PlantConfig::default()).unwrap();
    let (f, tau) = hover_inputs(&plant);
    let mut p = plant.clone();
    let start = p.save();
    let n = 20_000;
    let (mut sum, mut sum2) = ([0.0; 4], [0.0; 4]);
    for k in 0..n {
        if k % 100 == 0 {
            // The open-loop hover is unstable over minutes: put the body back at the start
            // but keep the noise generator running.
            let mut s = p.save();
            s.floating = start.floating.clone();
            p.restore(&s).unwrap();
        }
        p.step(&f, &tau, 0.004).unwrap();
        let m = p.measurement();
        let x = p.state();
        // One channel of each kind: position x, pitch, yaw rate, joint 3.
        let e = [
            m.p_b[0] - x.xi[0],
            m.phi_b[1] - x.xi[4],
            m.dphi_b[0] - x.xi_dot[3],
            m.q[2] - x.xi[8],
        ];
        for k in 0..4 {
            sum[k] += e[k];
            sum2[k] += e[k] * e[k];
        }
    }
    let expected = [(1e-3, 5e-3), (1e-3, 1e-3), (5e-3, 5e-3), (1e-4, 5e-4)];
    for k in 0..4 {
        let mean = sum[k] / n as f64;
        let std = (sum2[k] / n as f64 - mean * mean).sqrt();
        let (m0, s0) = expected[k];
        // 20000 samples: the standard error of the mean is std/141, of the std about std/200.
        assert!(
            (mean - m0).abs() < 5.0 * s0 / 141.0,
            "channel {k}: mean {mean} vs {m0}"
        );
        assert!(
            (std - s0).abs() < 0.03 * s0,
            "channel {k}: std {std} vs {s0}"
        );
    }
}

#[test]
fn hover_inputs_hold_the_plant_still_and_noise_off_measures_exactly() {
    let mut cfg = PlantConfig::default();
    cfg.noise.enabled = false;
    let mut p = Plant::new(cfg).unwrap();
    let (f, tau) = hover_inputs(&p);
    let x0 = p.state().xi;
    for _ in 0..250 {
        p.step(&f, &tau, 0.004).unwrap();
    }
    assert!(
        (p.state().xi - x0).norm() < 1e-9,
        "drift {}",
        (p.state().xi - x0).norm()
    );
    assert!((p.time() - 1.0).abs() < 1e-12);
    let m = p.measurement();
    assert_eq!(m.p_b, p.state().xi.fixed_rows::<3>(0));
    assert_eq!(m.q, p.state().xi.fixed_rows::<5>(6));
}

#[test]
fn save_and_restore_replay_bit_for_bit() {
    let mut p = Plant::new(PlantConfig::default()).unwrap();
    let (f, tau) = hover_inputs(&p);
    let f = f + Vector4::new(0.1, -0.05, 0.02, 0.0);
    for _ in 0..10 {
        p.step(&f, &tau, 0.004).unwrap();
    }
    let saved = p.save();
    let run = |p: &mut Plant| {
        (0..50)
            .map(|_| {
                p.step(&f, &tau, 0.004).unwrap();
                (p.state().xi, *p.measurement())
            })
            .collect::<Vec<_>>()
    };
    let first = run(&mut p);
    p.restore(&saved).unwrap();
    let second = run(&mut p);
    assert_eq!(first, second);
    // A state with a NaN is refused and leaves the plant as it was.
    let mut bad = saved.clone();
    bad.floating[15] = f64::NAN;
    let before = p.save();
    assert!(p.restore(&bad).is_err());
    assert_eq!(p.save(), before);
}

/// Regression (found by the closed-loop FMU's error-state check once the joint loop got stiffer):
/// `restore` normalised the saved attitude quaternion again, which moves its last bits for some
/// quaternions, so a restored run drifted from the original by round-off. Along a tumble, every
/// saved state reads back as itself: `save(restore(s)) == s`, bit for bit.
#[test]
fn every_saved_state_reads_back_as_itself() {
    let mut p = Plant::new(PlantConfig::default()).unwrap();
    let (f, tau) = hover_inputs(&p);
    let f = f + Vector4::new(0.8, -0.5, 0.3, -0.2);
    let tau = tau + SVector::<f64, 5>::from([0.01, -0.02, 0.01, 0.005, -0.003]);
    let mut fresh = Plant::new(PlantConfig::default()).unwrap();
    for k in 0..300 {
        p.step(&f, &tau, 0.004).unwrap();
        let saved = p.save();
        fresh.restore(&saved).unwrap();
        assert_eq!(
            fresh.save(),
            saved,
            "state {k} does not read back as itself"
        );
    }
}

/// Regression (found by the `fmu_state` fuzzer: a plant FMU state with one bit of `time` flipped
/// and its checksum recomputed made the next step loop forever): a state whose sensor clock does
/// not follow its time is refused, and nothing changes.
#[test]
fn a_state_whose_sensor_clock_disagrees_with_its_time_is_refused() {
    let mut p = Plant::new(PlantConfig::default()).unwrap();
    let (f, tau) = hover_inputs(&p);
    for _ in 0..7 {
        p.step(&f, &tau, 0.004).unwrap();
    }
    let saved = p.save();
    assert_eq!(saved.next_sensor, 8, "instants 0..=7 (0 to 28 ms) taken");
    let before = p.save();
    let mut cases = Vec::new();
    for next in [0, 7, 9, 1000] {
        let mut s = saved.clone();
        s.next_sensor = next;
        cases.push((format!("next_sensor = {next}"), s));
    }
    for time in [1.0, 1e6, -0.004, saved.time + 0.0041] {
        let mut s = saved.clone();
        s.time = time;
        cases.push((format!("time = {time}"), s));
    }
    for (what, s) in cases {
        let e = p.restore(&s).expect_err(&what);
        assert!(e.to_string().contains("sensor clock"), "{what}: {e}");
        assert_eq!(p.save(), before, "{what}: the plant changed");
    }
    // Consistent: between two instants, and a whole second later with its clock.
    let mut s = saved.clone();
    s.time += 0.002;
    p.restore(&s).unwrap();
    p.step(&f, &tau, 0.004).unwrap();
    let mut s = saved.clone();
    s.time += 1.0;
    s.next_sensor += 250;
    p.restore(&s).unwrap();
    p.step(&f, &tau, 0.004).unwrap();
}

#[test]
fn bad_configuration_and_steps_are_rejected() {
    let cfg = PlantConfig {
        max_internal_step: 0.0,
        ..PlantConfig::default()
    };
    assert!(matches!(
        Plant::new(cfg),
        Err(ModelError::InvalidParameter { .. })
    ));
    // Pitch +-90 deg is no longer refused (the plant integrates a floating base): it is
    // simulated, and the Euler rates are reported as undefined there.
    let mut cfg = PlantConfig::default();
    cfg.initial_xi[4] = std::f64::consts::FRAC_PI_2;
    let upright = Plant::new(cfg).unwrap();
    assert!(!upright.euler_rates_defined());
    assert!(upright.state().xi_dot.iter().all(|v| v.is_finite()));
    for (name, cfg) in [
        (
            "tolerance",
            PlantConfig {
                tolerance: 0.0,
                ..PlantConfig::default()
            },
        ),
        (
            "sensor_period",
            PlantConfig {
                sensor_period: -1.0,
                ..PlantConfig::default()
            },
        ),
        (
            "rotor_time_constant",
            PlantConfig {
                rotor_time_constant: f64::NAN,
                ..PlantConfig::default()
            },
        ),
    ] {
        match Plant::new(cfg) {
            Err(ModelError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: {other:?}"),
        }
    }
    let mut p = Plant::new(PlantConfig::default()).unwrap();
    let before = p.save();
    let tau = SVector::<f64, 5>::zeros();
    assert!(p.step(&Vector4::repeat(5.0), &tau, 0.0).is_err());
    assert!(
        p.step(&Vector4::new(f64::NAN, 0.0, 0.0, 0.0), &tau, 0.004)
            .is_err()
    );
    assert_eq!(
        p.save(),
        before,
        "a failed step must leave the plant unchanged"
    );
}

#[test]
fn thrust_limits_clip_when_enabled() {
    let cfg = PlantConfig {
        thrust_limits_enabled: true,
        thrust_min: 0.0,
        thrust_max: 6.0,
        ..PlantConfig::default()
    };
    let mut p = Plant::new(cfg).unwrap();
    let tau = SVector::<f64, 5>::zeros();
    p.step(&Vector4::new(-1.0, 5.0, 5.0, 5.0), &tau, 0.004)
        .unwrap();
    assert!(p.limited());
    p.step(&Vector4::new(5.0, 5.0, 5.0, 5.0), &tau, 0.004)
        .unwrap();
    assert!(!p.limited());
}

/// The internal integration is converged: at the default tolerance the state after one second
/// of aggressive open-loop inputs (the vehicle tumbles) is within a relative 1e-6 of a
/// 1e-12-tolerance integration, and the error shrinks with the tolerance.
#[test]
fn internal_integration_is_converged() {
    let mut cfg = PlantConfig::default();
    cfg.noise.enabled = false;
    let run = |tolerance: f64| {
        let mut p = Plant::new(PlantConfig {
            tolerance,
            ..cfg.clone()
        })
        .unwrap();
        let (f, tau) = hover_inputs(&p);
        for k in 0..250 {
            let wobble = 0.5 * (k as f64 * 0.1).sin();
            let fk = f + Vector4::new(wobble, -wobble, 0.3 * wobble, 0.0);
            let tk = tau + SVector::<f64, 5>::repeat(0.002 * wobble);
            p.step(&fk, &tk, 0.004).unwrap();
        }
        p.state().xi
    };
    let reference = run(1e-12);
    let moved = (reference - Vector11::from(PlantConfig::default().initial_xi)).norm();
    let d8 = (run(1e-8) - reference).norm();
    let d6 = (run(1e-6) - reference).norm();
    eprintln!("|d xi| against tolerance 1e-12: {d6:e} (1e-6), {d8:e} (1e-8); motion {moved:.3}");
    assert!(d8 < 1e-6 * moved, "{d8} vs motion {moved}");
    assert!(d8 < d6 / 10.0, "tolerance 1e-6 -> 1e-8: {d6:e} -> {d8:e}");
}

/// The rotor lag is a first-order lag: after a thrust step `dF` the vertical momentum of the
/// whole system grows by `dF (T - tau (1 - exp(-T/tau)))` instead of `dF T` (the arm's motion
/// is internal and the vehicle stays level: the hover inputs hold it). The lag starts at the
/// first command, so hover holds from the start.
#[test]
fn rotor_lag_is_a_first_order_lag() {
    let tau = 0.05;
    let run = |lag: f64| {
        let mut cfg = PlantConfig::default();
        cfg.noise.enabled = false;
        cfg.rotor_time_constant = lag;
        let mut p = Plant::new(cfg).unwrap();
        let (f, t) = hover_inputs(&p);
        for _ in 0..25 {
            p.step(&f, &t, 0.004).unwrap();
        }
        let momentum = |p: &Plant| {
            let k = p.model().free_flyer_kinematics(p.floating()).unwrap();
            k.momentum(&p.floating().nu).unwrap().0.z
        };
        let still = momentum(&p);
        let p0 = momentum(&p);
        for _ in 0..50 {
            p.step(&(f * 1.2), &t, 0.004).unwrap();
        }
        (still, momentum(&p) - p0, f.sum() * 0.2)
    };
    let horizon = 0.2;
    let (still, with_lag, df) = run(tau);
    let (_, without, _) = run(0.0);
    assert!(
        still.abs() < 1e-9,
        "hover holds from the start: p_z = {still}"
    );
    let expected = df * (horizon - tau * (1.0 - (-horizon / tau).exp()));
    eprintln!(
        "momentum gain {with_lag} (lag), {without} (none); first-order lag predicts {expected}, no lag {}",
        df * horizon
    );
    assert!(
        (with_lag - expected).abs() < 1e-3 * expected,
        "{with_lag} vs {expected}"
    );
    assert!(
        (without - df * horizon).abs() < 1e-3 * df * horizon,
        "{without}"
    );
}

/// Joint torque limits clamp each torque: a command beyond the limit gives exactly the run of
/// the limit itself, and is reported.
#[test]
fn joint_torque_limits_clamp_when_enabled() {
    let cfg = PlantConfig {
        joint_torque_limits_enabled: true,
        joint_torque_max: 0.05,
        ..PlantConfig::default()
    };
    let run = |tau: f64| {
        let mut p = Plant::new(cfg.clone()).unwrap();
        let (f, _) = hover_inputs(&p);
        let t = SVector::<f64, 5>::repeat(tau);
        for _ in 0..25 {
            p.step(&f, &t, 0.004).unwrap();
        }
        (p.state().xi, p.limited())
    };
    let (over, limited) = run(10.0);
    let (at, at_limit) = run(0.05);
    let (free, _) = run(0.01);
    assert!(limited && !at_limit);
    assert_eq!(over, at);
    assert_ne!(over, free);
}

/// Regression: sensor instants were matched to 1e-9 periods, but a master's `t += h` drifts
/// ~4e-12 s from `k h` after 32 s, so from then on a measurement was drawn one step late (the
/// controller saw the previous one). Every 4 ms step of a minute must draw exactly one.
#[test]
fn sensor_instants_survive_a_minute_of_repeated_addition() {
    let mut p = Plant::new(PlantConfig::default()).unwrap();
    let (f, tau) = hover_inputs(&p);
    let start = p.save();
    for k in 0..15_000u64 {
        if k % 100 == 0 {
            // Keep the open-loop vehicle near hover; the clock and the noise run on.
            let mut s = p.save();
            s.floating = start.floating.clone();
            p.restore(&s).unwrap();
        }
        p.step(&f, &tau, 0.004).unwrap();
        assert_eq!(
            p.save().next_sensor,
            k + 2,
            "step {k} (t = {} s) did not draw its measurement",
            p.time()
        );
    }
}

/// Inputs that make the dynamics too fast to follow (the fuzzer's: a closed-loop state whose
/// controller model had a 300 m first link, so the joint torques it commanded were huge) are
/// refused within the call's step allowance, 1 us of mean step (4 000 internal steps for a
/// 4 ms call), with the time and the reason; such a call used to run to 200 000 steps (7 s of
/// CPU). Counted in steps, not timed. Sane inputs at a tolerance near round-off stay far inside
/// the allowance.
#[test]
fn a_call_too_stiff_to_integrate_is_refused_within_its_step_allowance() {
    let mut cfg = PlantConfig::default();
    cfg.noise.enabled = false;
    let allowed = aerial_arm_sim::steps_allowed(0.004);
    assert_eq!(allowed, 4_000);
    let mut p = Plant::new(cfg.clone()).unwrap();
    let (f, _) = hover_inputs(&p);
    let tau = SVector::<f64, 5>::new(1e9, -1e9, 1e9, -1e9, 1e9);
    // A refused step leaves the plant as it was (its counters too): the message says where the
    // integration stopped and which allowance it ran out of.
    let why = p.step(&f, &tau, 0.004).expect_err("refused").to_string();
    eprintln!("{why}");
    assert!(
        why.contains("more than 4000 steps needed between t = 0 s and 0.004 s"),
        "{why}"
    );
    assert_eq!(p.time(), 0.0);
    // A sane model at a tolerance near round-off needs a few dozen steps per call.
    cfg.tolerance = 1e-13;
    let mut p = Plant::new(cfg).unwrap();
    let (f, tau) = hover_inputs(&p);
    for k in 0..250 {
        let wobble = 0.5 * (k as f64 * 0.1).sin();
        let fk = f + Vector4::new(wobble, -wobble, 0.3 * wobble, 0.0);
        let before = p.integration_stats();
        p.step(&fk, &tau, 0.004).unwrap();
        let after = p.integration_stats();
        let steps = (after.accepted + after.rejected) - (before.accepted + before.rejected);
        assert!(steps < allowed / 20, "call {k}: {steps} internal steps");
    }
}

/// A communication step spanning more than `MAX_SENSOR_INSTANTS_PER_CALL` sensor instants is
/// refused at once, with the count and the period, and leaves the plant as it was; one of
/// exactly that many instants is taken. (A step of 1e308 s looped over its sensor instants
/// without end: the FMU's fmi2DoStep never returned.)
#[test]
fn a_step_spanning_too_many_sensor_instants_is_refused() {
    let max = aerial_arm_sim::MAX_SENSOR_INSTANTS_PER_CALL;
    assert_eq!(max, 100_000);
    let mut cfg = PlantConfig::default();
    cfg.noise.enabled = false;
    let mut p = Plant::new(cfg.clone()).unwrap();
    let (f, tau) = hover_inputs(&p);
    for dt in [1e308, 1e6, 400.004] {
        let before = p.save();
        let why = p.step(&f, &tau, dt).expect_err("refused").to_string();
        assert!(
            why.contains(&format!("a communication step of {dt} s spans"))
                && why.contains("sensor instants of the period 0.004 s, more than 100000"),
            "{why}"
        );
        assert_eq!(
            p.save(),
            before,
            "a refused step leaves the plant unchanged"
        );
    }
    // At the limit, with a sensor period of 1 us (short steps, integrated fast): from t = 0,
    // 0.099999 s spans instants 0 to 99 999 (the one at the start counts); the next 0.1 s
    // spans 100 000 to 199 999 (the instant at its end counts), and 0.100001 s one more.
    cfg.sensor_period = 1e-6;
    let mut p = Plant::new(cfg).unwrap();
    p.step(&f, &tau, 0.099_999).unwrap();
    assert_eq!(p.save().next_sensor, 100_000);
    let mut q = p.clone();
    q.step(&f, &tau, 0.1).unwrap();
    assert_eq!(q.save().next_sensor, 200_000);
    let why = p
        .step(&f, &tau, 0.100_001)
        .expect_err("refused")
        .to_string();
    assert!(why.contains("spans 100001 sensor instants"), "{why}");
}
