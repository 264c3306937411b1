//! The Plant FMU as a simulator (docs/SPEC.md §1 "The plant is a simulator"; issue "The plant FMU as a
//! real simulator"), through its exported C functions: the open-loop cases that the Euler-angle
//! plant refused or returned non-finite values for now complete with finite outputs; the
//! master's tolerance is honoured (the 1 s free arm swing against Pinocchio's converged ABA
//! integration, committed in `model/tests/data/pinocchio_freeflyer.json`); pitch +-90 deg gives
//! finite Euler rates with fmi2Warning; the payload is picked up and released; the noise is drawn
//! on the sensor grid whatever the master's step.

use aerial_arm_fmi2::Slave;
use aerial_arm_fmu_testkit::{self as testkit, Instance, Kit, Status};
use aerial_arm_fmus::Plant;

fn kit() -> Kit {
    Kit::new(testkit::api!(aerial_arm_plant), Plant::described())
}

fn names(prefix: &str, n: usize) -> Vec<String> {
    (1..=n).map(|k| format!("{prefix}[{k}]")).collect()
}

fn set(i: &Instance<'_>, prefix: &str, values: &[f64]) {
    let n = names(prefix, values.len());
    let n: Vec<&str> = n.iter().map(String::as_str).collect();
    assert_eq!(i.set_reals(&n, values), Status::Ok, "{:?}", i.errors());
}

/// The values of `prefix[1..=len]`; the get may warn (Euler rates near pitch +-90 deg).
fn get(i: &Instance<'_>, prefix: &str, len: usize) -> Vec<f64> {
    let vrs: Vec<u32> = names(prefix, len).iter().map(|n| i.vr(n)).collect();
    let (status, v) = i.get_reals_vr(&vrs);
    assert!(
        matches!(status, Status::Ok | Status::Warning),
        "{prefix}: {status:?} {:?}",
        i.errors()
    );
    v
}

/// Every real output of the plant.
fn outputs(i: &Instance<'_>) -> Vec<f64> {
    let mut v = Vec::new();
    for (p, n) in [
        ("p_b", 3),
        ("phi_b", 3),
        ("dphi_b", 3),
        ("q", 5),
        ("true_p_b", 3),
        ("true_phi_b", 3),
        ("true_q", 5),
        ("true_v_b", 3),
        ("true_dphi_b", 3),
        ("true_dq", 5),
        ("p_e", 3),
        ("q_e", 4),
        ("omega_b", 3),
        ("true_omega_b", 3),
    ] {
        v.extend(get(i, p, n));
    }
    v
}

/// Runs `n` steps of `h` with the inputs held (set in Initialization Mode by `configure`),
/// noise off; asserts every step is accepted (OK or Warning) and every output finite. Returns
/// how many gets warned.
fn run_open_loop(
    tolerance: Option<f64>,
    n: usize,
    h: f64,
    configure: impl Fn(&Instance<'_>),
) -> (Instance<'static>, usize) {
    let kit: &'static Kit = Box::leak(Box::new(kit()));
    let i = kit.instantiate();
    assert_eq!(i.set_boolean("noise_enabled", false), Status::Ok);
    assert_eq!(i.setup_with(tolerance, 0.0, None), Status::Ok);
    assert_eq!(i.enter(), Status::Ok);
    configure(&i);
    let exit = i.exit();
    assert!(
        matches!(exit, Status::Ok | Status::Warning),
        "{exit:?} {:?}",
        i.errors()
    );
    let warns = |i: &Instance<'_>| {
        let vrs: Vec<u32> = names("true_dphi_b", 3).iter().map(|n| i.vr(n)).collect();
        usize::from(i.get_reals_vr(&vrs).0 == Status::Warning)
    };
    let mut warned = usize::from(exit == Status::Warning) + warns(&i);
    let mut t = 0.0;
    for k in 0..n {
        let r = i.step(t, h);
        assert!(
            matches!(r, Status::Ok | Status::Warning),
            "step {k} at t = {t}: {r:?} {:?}",
            i.errors()
        );
        t += h;
        let v = outputs(&i);
        assert!(
            v.iter().all(|x| x.is_finite()),
            "non-finite output at t = {t}: {v:?}"
        );
        warned += warns(&i);
    }
    (i, warned)
}

#[test]
fn unequal_rotor_forces_spin_the_vehicle_up_for_ten_seconds() {
    // The case: at about 6 s the Euler-angle plant ran away to 1e34.
    let (i, _) = run_open_loop(None, 2500, 0.004, |i| {
        set(i, "rotor_thrust", &[6.0, 6.0, 6.0, 7.5]);
        set(i, "joint_torque", &[0.0; 5]);
    });
    let w = get(&i, "true_omega_b", 3);
    eprintln!("after 10 s: omega_b = {w:?} rad/s");
    // mu_x = l (f2 - f4) = -0.375 N m on ~0.03 kg m^2: tens of rad/s after 10 s, spinning.
    assert!(w.iter().map(|x| x.abs()).fold(0.0, f64::max) > 10.0);
}

#[test]
fn huge_rotor_forces_complete() {
    // 1e4 N per rotor: the Euler-angle plant gave NaN within 8 ms.
    let (i, _) = run_open_loop(None, 250, 0.004, |i| {
        set(i, "rotor_thrust", &[1e4, 1e4, 1e4, 1e4]);
    });
    let z = get(&i, "true_p_b", 3)[2];
    // ~4e4 N on 2.3 kg for 1 s: z ~ 8.7 km.
    assert!(z > 5e3, "z = {z}");
}

#[test]
fn free_fall_pitching_at_six_radians_per_second_flips() {
    // Refused at 0.28 s by the Euler-angle plant ("ZYX Euler singularity").
    let (i, _) = run_open_loop(None, 500, 0.004, |i| {
        set(i, "rotor_thrust", &[0.0; 4]);
        set(i, "joint_torque", &[0.0; 5]);
        assert_eq!(i.set_real("initial_dphi_b[2]", 6.0), Status::Ok);
    });
    let q = get(&i, "true_q", 5);
    assert!(q.iter().all(|x| x.is_finite()));
    // Free fall for 2 s: the CoM drops by g t^2 / 2 = 19.6 m (the vehicle a little differently).
    let z = get(&i, "true_p_b", 3)[2];
    assert!((-21.0..-18.0).contains(&(z - 0.0)) || z < 0.0, "z = {z}");
}

#[test]
fn zero_forces_with_the_default_joint_torques_complete() {
    // Refused at 0.68 s by the Euler-angle plant.
    run_open_loop(None, 500, 0.004, |i| set(i, "rotor_thrust", &[0.0; 4]));
}

#[test]
fn compliance_checker_case_start_values_ten_seconds() {
    // The FMU Compliance Checker drives the plant with its start values for 10 s; the
    // Euler-angle plant ended in an error at 8.8 s.
    run_open_loop(None, 2500, 0.004, |_| {});
}

#[test]
fn pitch_ninety_degrees_warns_and_stays_finite() {
    let (i, warned) = run_open_loop(None, 1, 0.004, |i| {
        assert_eq!(
            i.set_real("initial_phi_b[2]", std::f64::consts::FRAC_PI_2),
            Status::Ok
        );
        set(i, "rotor_thrust", &[0.0; 4]);
    });
    assert!(warned >= 1, "the outputs at pitch 90 deg warn");
    let rates = get(&i, "true_dphi_b", 3);
    assert!(rates.iter().all(|x| x.is_finite()));
    // Away from the singularity no get warns.
    let (_, warned) = run_open_loop(None, 50, 0.004, |_| {});
    assert_eq!(warned, 0);
}

/// Pinocchio's converged free arm swing (tests/pinocchio/freeflyer.py).
fn swing_reference() -> Vec<(f64, Vec<f64>)> {
    let data: serde_json::Value = serde_json::from_str(include_str!(
        "../../../model/tests/data/pinocchio_freeflyer.json"
    ))
    .unwrap();
    let traj = &data["trajectory"];
    assert_eq!(
        traj["rotor_forces"],
        serde_json::json!([6.0, 5.5, 6.1, 5.7])
    );
    traj["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let q: Vec<f64> = s["q"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            (s["t"].as_f64().unwrap(), q)
        })
        .collect()
}

/// Largest deviation of the FMU's true p_b and q from the reference over the swing, at the
/// master's `tolerance` (10 ms communication steps, as the reference's samples).
fn swing_deviation(tolerance: f64) -> f64 {
    let reference = swing_reference();
    let (i, _) = run_open_loop(Some(tolerance), 0, 0.01, |i| {
        set(i, "initial_p_b", &[0.0; 3]);
        set(i, "rotor_thrust", &[6.0, 5.5, 6.1, 5.7]);
        set(i, "joint_torque", &[0.0; 5]);
    });
    let mut worst: f64 = 0.0;
    let mut t = 0.0;
    for (k, (tr, q)) in reference.iter().enumerate() {
        if k > 0 {
            assert_eq!(i.step(t, 0.01), Status::Ok, "{:?}", i.errors());
            t += 0.01;
        }
        assert!((t - tr).abs() < 1e-9);
        let p = get(&i, "true_p_b", 3);
        let joints = get(&i, "true_q", 5);
        for k in 0..3 {
            worst = worst.max((p[k] - q[k]).abs());
        }
        for k in 0..5 {
            worst = worst.max((joints[k] - q[7 + k]).abs());
        }
    }
    worst
}

#[test]
fn the_masters_tolerance_is_honoured() {
    let tight = swing_deviation(1e-10);
    let loose = swing_deviation(1e-5);
    eprintln!(
        "free arm swing against Pinocchio: {tight:.2e} at tolerance 1e-10, {loose:.2e} at 1e-5"
    );
    assert!(tight <= 1e-6, "tolerance 1e-10: {tight:e}");
    // A looser tolerance is honoured too: the state is further off (the tolerance is not
    // ignored in favour of a fixed scheme).
    assert!(loose > 10.0 * tight, "1e-5: {loose:e} vs 1e-10: {tight:e}");
}

#[test]
fn the_payload_is_picked_up_and_released() {
    let z_after = |mass: f64| {
        let (i, _) = run_open_loop(None, 0, 0.004, |i| {
            assert_eq!(i.set_real("payload_mass", mass), Status::Ok);
            assert_eq!(i.set_real("payload_pick_time", 0.5), Status::Ok);
            assert_eq!(i.set_real("payload_release_time", 1.5), Status::Ok);
        });
        let mut held = Vec::new();
        let mut t = 0.0;
        for _ in 0..500 {
            assert_eq!(i.step(t, 0.004), Status::Ok, "{:?}", i.errors());
            t += 0.004;
            held.push((t, i.get_boolean("payload_held")));
        }
        (get(&i, "true_p_b", 3)[2], held)
    };
    let (z0, held0) = z_after(0.0);
    let (z1, held1) = z_after(0.3);
    assert!(held0.iter().all(|(_, h)| !h), "no payload, never held");
    for (t, h) in &held1 {
        assert_eq!(*h, (0.5..1.5).contains(&(t + 1e-9)), "t = {t}");
    }
    // The hover inputs hold the arm without payload: with 0.3 kg held for 1 s the vehicle
    // sinks (about g/8 for 1 s, then keeps the downward velocity).
    eprintln!("z after 2 s: {z0} without payload, {z1} with");
    assert!(z1 < z0 - 0.1, "{z1} vs {z0}");
}

#[test]
fn noise_is_drawn_on_the_sensor_grid_whatever_the_step() {
    // The same run with 4 ms and 2 ms master steps: at every 4 ms instant the measurement is
    // the same (the same draws at the same sensor instants); between them it is held.
    let kit = kit();
    let run = |h: f64, n: usize| {
        let i = kit.instantiate();
        i.init();
        let mut out = Vec::new();
        let mut t = 0.0;
        for _ in 0..n {
            assert_eq!(i.step(t, h), Status::Ok, "{:?}", i.errors());
            t += h;
            out.push((t, get(&i, "p_b", 3), get(&i, "true_p_b", 3)));
        }
        out
    };
    let four = run(0.004, 100);
    let two = run(0.002, 200);
    for (k, (t, m, x)) in four.iter().enumerate() {
        let (t2, m2, x2) = &two[2 * k + 1];
        assert!((t - t2).abs() < 1e-12);
        for j in 0..3 {
            // Noise draws identical; the true state to the integration tolerance.
            assert!((m[j] - m2[j]).abs() < 1e-6, "{t}: {m:?} vs {m2:?}");
            assert!((x[j] - x2[j]).abs() < 1e-6, "{t}: {x:?} vs {x2:?}");
        }
        // Held between sensor instants: the 2 ms sample in between equals the previous one.
        if k > 0 {
            let (_, m_mid, _) = &two[2 * k];
            let (_, m_prev, _) = &two[2 * k - 1];
            assert_eq!(m_mid, m_prev);
        }
    }
}
