//! The whole controller: the hover trim of the first step, the force and torque laws (21),
//! (30)-(32) and the rotor allocation, error handling (the state is untouched on error), and
//! state save/restore/reset.

mod common;

use aerial_arm_control::{
    CaseStudy, Clik, ClikTilt, ControlError, Controller, ControllerConfig, ControllerState,
    Measurement, Output, Preset, Sigma, TiltInput, Zeta, thrust_and_tilt,
};
use aerial_arm_model::{MASS_PARAMETERS, Q0, RotorAllocation, Vector11, generalised_input, index};
use approx::assert_relative_eq;
use nalgebra::{SVector, UnitQuaternion, Vector3};
use proptest::prelude::*;

/// The controller period (s).
const H: f64 = 0.004;

/// A deterministic, smoothly varying measurement around `xi0`: every coordinate oscillates with
/// amplitude `amp` (m or rad) at its own frequency; the Euler-angle rates are the exact ones.
fn measurement(xi0: &Vector11, k: usize, amp: f64) -> Measurement {
    let t = k as f64 * H;
    let mut xi = *xi0;
    let mut xi_dot = Vector11::zeros();
    for i in 0..11 {
        let w = 0.5 + 0.3 * i as f64;
        xi[i] += amp * (w * t + i as f64).sin();
        xi_dot[i] = amp * w * (w * t + i as f64).cos();
    }
    Measurement::exact(&xi, &xi_dot)
}

/// Runs `n` steps from sample `k0` on the case-study reference and the oscillating measurement.
fn run(c: &mut Controller, k0: usize, n: usize) -> Vec<Output> {
    let model = common::default_model();
    let xi0 = common::initial_xi(&model);
    let traj = CaseStudy::default();
    (k0..k0 + n)
        .map(|k| {
            c.step(&traj.at(k as f64 * H), &measurement(&xi0, k, 0.01))
                .expect("controller step")
        })
        .collect()
}

fn config(preset: Preset) -> ControllerConfig {
    ControllerConfig::preset(preset)
}

fn level_config() -> ControllerConfig {
    ControllerConfig {
        clik_tilt: ClikTilt::Level,
        ..config(Preset::Default)
    }
}

/// The first step at the case study's initial state at rest (docs/SPEC.md §3): the reference is at
/// rest on the measured pose, so alpha = 0 and the thrust is the weight computed with the true
/// parameters (2.3 kg * 9.81 m/s^2), vertical: the rotor forces sum to it (1e-6 relative) and
/// the roll/pitch references are 0. Both presets.
#[test]
fn first_step_thrust_is_the_weight() {
    let model = common::default_model();
    let xi = common::initial_xi(&model);
    assert_relative_eq!(
        xi.fixed_rows::<3>(0).into_owned(),
        Vector3::new(0.904_436_508_138_959_5, 0.0, 0.134_142_135_623_730_9),
        epsilon = 1e-12
    );
    let y = Measurement::exact(&xi, &Vector11::zeros());
    let weight = 2.3 * 9.81;
    assert_relative_eq!(
        model.params().total_mass() * model.params().gravity,
        weight,
        max_relative = 1e-15
    );
    for preset in [Preset::Default, Preset::Paper] {
        let mut c = Controller::new(config(preset)).unwrap();
        let out = c.step(&CaseStudy::default().at(0.0), &y).unwrap();
        let d = &out.diagnostics;
        assert_relative_eq!(out.command.rotor_thrust.sum(), weight, max_relative = 1e-6);
        assert_relative_eq!(d.thrust, weight, max_relative = 1e-6);
        assert!(d.xi_r[index::THETA].abs() < 1e-9 && d.xi_r[index::PHI].abs() < 1e-9);
        assert!(d.clik.e_p.norm() < 1e-12 && d.clik.e_o.norm() < 1e-12);
        assert!(d.alpha.norm() < 1e-9, "{:?}", d.alpha);
        assert_eq!(d.delta_hat, Vector11::zeros());
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// At every step of a run with varying measurements (at any yaw; a non-zero adaptive
    /// estimate after the first step), checked against the model independently:
    /// - the auxiliary inputs (17)-(19) and the PD attitude law (28)-(29) from the reported
    ///   references, errors and filtered rates, with the CLIK's `zeta_r''` as feed-forward;
    /// - the rotor forces reproduce the diagnostics' thrust and body torques through (12);
    /// - the generalised input they make, `[R_b f; T^T R_b mu; tau]` (11), equals
    ///   `M_hat (alpha + delta_hat) + C xi' + g` in the attitude and joint rows (30)-(32)
    ///   (`M_hat = 0.9 M`; the joint rows hold the corrected `M_pq^T alpha_p`);
    /// - the thrust is `||u_f||` with `u_f` of (21): `M-bar` drops the theta and phi columns;
    /// - without the reference low-pass, the roll/pitch references (24)-(25) at the measured yaw
    ///   point the thrust along `u_f`.
    #[test]
    fn commands_realise_the_control_laws(
        amp in 0.001..0.05f64,
        k0 in 0usize..2000,
        psi0 in -3.0..3.0f64,
        lowpass in any::<bool>(),
    ) {
        let model = common::default_model();
        let mut xi0 = common::initial_xi(&model);
        xi0[index::PSI] = psi0;
        let traj = CaseStudy::default();
        let mut cfg = config(Preset::Default);
        if !lowpass {
            cfg.reference_lowpass_time_constant = 0.0;
        }
        let g = cfg.gains.clone();
        let alloc = RotorAllocation::from_params(&cfg.params);
        let mut c = Controller::new(cfg.clone()).unwrap();
        for k in k0..k0 + 25 {
            let y = measurement(&xi0, k, amp);
            let out = c.step(&traj.at(k as f64 * H), &y).unwrap();
            let d = &out.diagnostics;

            // (17)-(19), (28)-(29).
            let zr = &d.clik.zeta;
            let zr_ddot = &d.clik.zeta_ddot;
            for i in 0..3 {
                prop_assert_eq!(d.xi_r[i], zr[i]);
                let a = zr_ddot[i] + g.position_v[i] * (d.xi_r_dot[i] - d.xi_dot[i])
                    + g.position_p[i] * (d.xi_r[i] - y.p_b[i]);
                prop_assert!((d.alpha[i] - a).abs() <= 1e-12 * a.abs().max(1.0), "alpha_p[{i}]");
            }
            for j in 0..5 {
                prop_assert_eq!(d.xi_r[6 + j], zr[4 + j]);
                let a = zr_ddot[4 + j] + g.joint_v[j] * (d.xi_r_dot[6 + j] - d.xi_dot[6 + j])
                    + g.joint_p[j] * (d.xi_r[6 + j] - y.q[j]);
                prop_assert!((d.alpha[6 + j] - a).abs() <= 1e-12 * a.abs().max(1.0), "alpha_q[{j}]");
            }
            let a_psi = zr_ddot[3] + g.yaw_v * (d.xi_r_dot[index::PSI] - y.dphi_b[0])
                + g.yaw_p * aerial_arm_control::wrap_angle(zr[3] - y.phi_b[0]);
            prop_assert!((d.alpha[index::PSI] - a_psi).abs() <= 1e-12 * a_psi.abs().max(1.0));
            for (i, kp, kv) in [(index::THETA, g.pitch_p, g.pitch_v), (index::PHI, g.roll_p, g.roll_v)] {
                let a = kv * (d.xi_r_dot[i] - y.dphi_b[i - 3]) + kp * (d.xi_r[i] - y.phi_b[i - 3]);
                prop_assert!((d.alpha[i] - a).abs() <= 1e-12 * a.abs().max(1.0), "alpha[{i}]");
            }

            // (12), (11), (30)-(32), (21).
            let w = alloc.wrench(&out.command.rotor_thrust);
            prop_assert!(((w.thrust - d.thrust) / d.thrust).abs() < 1e-12);
            prop_assert!(common::close(&w.torque, &d.body_torque, 1e-9, 1e-12 * d.thrust));
            let mut xi = Vector11::zeros();
            xi.fixed_rows_mut::<3>(0).copy_from(&y.p_b);
            xi.fixed_rows_mut::<3>(3).copy_from(&y.phi_b);
            xi.fixed_rows_mut::<5>(6).copy_from(&y.q);
            prop_assert_eq!(d.xi_dot.fixed_rows::<3>(3).into_owned(), y.dphi_b);
            let kin = model.kinematics(&xi).unwrap();
            let m_hat = kin.mass_matrix() * cfg.nominal_factor;
            let bias = kin.bias_forces(&d.xi_dot).unwrap();
            let u_expected = m_hat * (d.alpha + d.delta_hat) + bias;
            let u = generalised_input(&y.phi_b, &w, &out.command.joint_torque).unwrap();
            let scale = u_expected.norm();
            for i in 3..11 {
                prop_assert!((u[i] - u_expected[i]).abs() <= 1e-9 * scale, "row {i}: {} vs {}", u[i], u_expected[i]);
            }
            let mut alpha_bar = d.alpha;
            alpha_bar[index::THETA] = 0.0;
            alpha_bar[index::PHI] = 0.0;
            let u_f = (m_hat * (alpha_bar + d.delta_hat) + bias).fixed_rows::<3>(0).into_owned();
            prop_assert!(((u_f.norm() - d.thrust) / d.thrust).abs() < 1e-12);
            if !lowpass {
                let along = aerial_arm_control::thrust_vector(
                    d.thrust, y.phi_b[0], d.xi_r[index::THETA], d.xi_r[index::PHI],
                );
                prop_assert!(common::close(&along, &u_f, 1e-12, 0.0), "{along:?} vs {u_f:?}");
            }
            if k > k0 {
                prop_assert!(d.delta_hat.norm() > 0.0);
            }
        }
    }
}

fn assert_non_finite(r: Result<Output, ControlError>, name: &str, index: usize, value: f64) {
    match r {
        Err(ControlError::NonFiniteInput {
            name: n,
            index: i,
            value: v,
        }) => {
            assert_eq!((n, i), (name, index));
            assert!(v.is_nan() && value.is_nan() || v == value, "{v} vs {value}");
        }
        other => panic!("{name}[{index}] = {value}: expected NonFiniteInput, got {other:?}"),
    }
}

/// A NaN or infinity in any measured element gives `NonFiniteInput` naming the signal and the
/// element, and changes nothing: the state is the same, and the next good step gives exactly
/// what a twin that never saw the bad sample gives. Before and after the start.
#[test]
fn non_finite_measurement_is_rejected() {
    let model = common::default_model();
    let xi0 = common::initial_xi(&model);
    let traj = CaseStudy::default();
    for warm in [0usize, 20] {
        let mut twin = Controller::new(config(Preset::Default)).unwrap();
        run(&mut twin, 0, warm);
        let r = traj.at(warm as f64 * H);
        let good = measurement(&xi0, warm, 0.01);
        let expected = twin.clone().step(&r, &good).unwrap();
        for (name, len) in [("p_b", 3), ("phi_b", 3), ("dphi_b", 3), ("q", 5)] {
            for i in 0..len {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut c = twin.clone();
                    let before = c.state();
                    let mut y = good;
                    match name {
                        "p_b" => y.p_b[i] = bad,
                        "phi_b" => y.phi_b[i] = bad,
                        "dphi_b" => y.dphi_b[i] = bad,
                        _ => y.q[i] = bad,
                    }
                    assert_non_finite(c.step(&r, &y), name, i, bad);
                    assert_eq!(c.state(), before, "{name}[{i}] changed the state");
                    assert_eq!(c.step(&r, &good).unwrap(), expected, "{name}[{i}]");
                }
            }
        }
    }
}

/// The same for the reference signals (docs/SPEC.md §5 names).
#[test]
fn non_finite_reference_is_rejected() {
    let model = common::default_model();
    let xi0 = common::initial_xi(&model);
    let mut c = Controller::new(config(Preset::Default)).unwrap();
    run(&mut c, 0, 5);
    let before = c.state();
    let good = CaseStudy::default().at(5.0 * H);
    let y = measurement(&xi0, 5, 0.01);
    for i in 0..3 {
        let mut r = good;
        r.position[i] = f64::NAN;
        assert_non_finite(c.step(&r, &y), "p_ed", i, f64::NAN);
        let mut r = good;
        r.velocity[i] = f64::INFINITY;
        assert_non_finite(c.step(&r, &y), "v_ed", i, f64::INFINITY);
        let mut r = good;
        r.acceleration[i] = f64::NAN;
        assert_non_finite(c.step(&r, &y), "a_ed", i, f64::NAN);
        let mut r = good;
        r.angular_velocity[i] = f64::NAN;
        assert_non_finite(c.step(&r, &y), "w_ed", i, f64::NAN);
        let mut r = good;
        r.angular_acceleration[i] = f64::NEG_INFINITY;
        assert_non_finite(c.step(&r, &y), "dw_ed", i, f64::NEG_INFINITY);
    }
    let mut q = good.orientation.into_inner();
    q.coords[1] = f64::NAN;
    let r = aerial_arm_control::Reference {
        orientation: UnitQuaternion::new_unchecked(q),
        ..good
    };
    assert!(matches!(
        c.step(&r, &y),
        Err(ControlError::NonFiniteInput { name: "q_ed", .. })
    ));
    assert_eq!(c.state(), before);
}

/// `||u_f||` below `min_thrust` gives `VanishingThrust` (Remark 1) and leaves the state as it
/// was. A running controller's state is moved into one whose `min_thrust` (1000 N) exceeds any
/// thrust the hover asks (~22.6 N).
#[test]
fn vanishing_thrust_is_an_error_and_changes_nothing() {
    let mut a = Controller::new(config(Preset::Default)).unwrap();
    run(&mut a, 0, 20);
    let mut cfg = config(Preset::Default);
    cfg.min_thrust = 1000.0;
    let mut b = Controller::new(cfg).unwrap();
    assert!(b.restore(&a.state()));
    let before = b.state();
    let model = common::default_model();
    let y = measurement(&common::initial_xi(&model), 20, 0.01);
    match b.step(&CaseStudy::default().at(20.0 * H), &y) {
        Err(ControlError::VanishingThrust { thrust, min }) => {
            assert_eq!(min, 1000.0);
            assert!(thrust > 15.0 && thrust < 30.0, "{thrust}");
        }
        other => panic!("expected VanishingThrust, got {other:?}"),
    }
    assert_eq!(b.state(), before);
}

/// The same on the very first step of a fresh controller. The step starts the controller (CLIK
/// at the measured configuration, filters primed, `started = true`) before computing the thrust,
/// and does not undo it on the error: contrary to `ControlError`'s and `Controller::step`'s
/// "on error nothing changes".
#[test]
// Regression: a failed first step used to leave the controller started.
fn vanishing_thrust_on_first_step_changes_nothing() {
    let mut cfg = config(Preset::Default);
    cfg.min_thrust = 1000.0;
    let mut c = Controller::new(cfg).unwrap();
    let before = c.state();
    let model = common::default_model();
    let y = Measurement::exact(&common::initial_xi(&model), &Vector11::zeros());
    let r = c.step(&CaseStudy::default().at(0.0), &y);
    assert!(
        matches!(r, Err(ControlError::VanishingThrust { .. })),
        "{r:?}"
    );
    assert_eq!(c.state(), before);
}

/// A sample whose update would leave the state non-finite fails with `NonFiniteState` and
/// leaves the state as it was, on a fresh controller's first step and on a running one's.
/// With `beta` = 1e-310 the update law's gain `s_i / beta_i` overflows. Regression: the update
/// ran in `commit`, after the checks, so the step succeeded with NaN weights, a state that
/// JSON writes as null and `restore` refuses (found by the closed-loop fuzzer through a tiny
/// projection radius: `projection_keeps_weights_in_ball`).
#[test]
fn a_sample_whose_state_would_not_be_finite_fails_and_changes_nothing() {
    let mut cfg = config(Preset::Default);
    cfg.gains.beta = 1e-310;
    let model = common::default_model();
    let xi0 = common::initial_xi(&model);
    let traj = CaseStudy::default();
    let fails_unchanged = |c: &mut Controller, k: usize| {
        let before = c.state();
        let r = c.step(&traj.at(k as f64 * H), &measurement(&xi0, k, 0.01));
        assert!(
            matches!(r, Err(ControlError::NonFiniteState { name: "chi_hat" })),
            "{r:?}"
        );
        assert_eq!(c.state(), before);
    };
    let mut fresh = Controller::new(cfg.clone()).unwrap();
    fails_unchanged(&mut fresh, 0);
    assert!(!fresh.started());
    let mut running = Controller::new(config(Preset::Default)).unwrap();
    run(&mut running, 0, 20);
    let mut c = Controller::new(cfg).unwrap();
    assert!(c.restore(&running.state()));
    fails_unchanged(&mut c, 20);
}

/// Save after 40 steps, run 40 more; restoring the saved state (into a fresh controller, and
/// back into the same one) replays those 40 outputs bit for bit. With the CLIK on a level
/// vehicle, the whole dynamic state is in `ControllerState`.
#[test]
fn state_restore_round_trip_level_clik() {
    round_trip(level_config());
}

/// The same with the `default` preset, whose `ClikTilt::Predicted` reads the previous sample's
/// `zeta_r''` (`Controller::last_zeta_ddot`), which `ControllerState` does not hold: after a
/// restore the first step predicts the tilt from a stale (or zero) acceleration.
#[test]
// Regression: the saved state used to omit last_zeta_ddot (read by ClikTilt::Predicted).
fn state_restore_round_trip_default_preset() {
    round_trip(config(Preset::Default));
}

fn round_trip(cfg: ControllerConfig) {
    let mut a = Controller::new(cfg.clone()).unwrap();
    run(&mut a, 0, 40);
    let saved = a.state();
    assert!(saved.started && saved.chi.iter().any(|x| *x != 0.0));
    let original = run(&mut a, 40, 40);
    let mut b = Controller::new(cfg).unwrap();
    assert!(b.restore(&saved));
    assert_eq!(b.state(), saved);
    let replay = run(&mut b, 40, 40);
    for (k, (o, r)) in original.iter().zip(&replay).enumerate() {
        assert!(
            o == r,
            "fresh controller, step {k} after restore: rotor forces {:?} vs {:?}",
            o.command.rotor_thrust,
            r.command.rotor_thrust
        );
    }
    assert!(a.restore(&saved));
    let rewind = run(&mut a, 40, 40);
    for (k, (o, r)) in original.iter().zip(&rewind).enumerate() {
        assert!(
            o == r,
            "rewound controller, step {k} after restore: rotor forces {:?} vs {:?}",
            o.command.rotor_thrust,
            r.command.rotor_thrust
        );
    }
}

/// `restore` refuses a state that does not fit (wrong number of weights), holds a NaN or an
/// infinity in the CLIK state, the posture or the weights, or an anti-windup share outside
/// [0, 1]: it returns false and changes nothing.
#[test]
fn restore_rejects_bad_states() {
    let mut c = Controller::new(config(Preset::Default)).unwrap();
    run(&mut c, 0, 10);
    let good = c.state();
    let mut bad: Vec<ControllerState> = Vec::new();
    let mut s = good.clone();
    s.chi.push(0.0);
    bad.push(s);
    let mut s = good.clone();
    s.chi.pop();
    bad.push(s);
    for i in 0..9 {
        for v in [f64::NAN, f64::INFINITY] {
            let mut s = good.clone();
            s.zeta[i] = v;
            bad.push(s);
            let mut s = good.clone();
            s.zeta_dot[i] = v;
            bad.push(s);
            let mut s = good.clone();
            s.posture[i] = v;
            bad.push(s);
        }
    }
    for i in [0, good.chi.len() / 2, good.chi.len() - 1] {
        let mut s = good.clone();
        s.chi[i] = f64::NAN;
        bad.push(s);
    }
    // An anti-windup share is a fraction of samples: outside [0, 1] (or NaN) it is refused.
    for v in [-1e-9, 1.0 + 1e-9, f64::NAN] {
        let mut s = good.clone();
        s.withheld_share[4] = v;
        bad.push(s);
    }
    // A state that differs only in a finite value is accepted (the test is not vacuous), and
    // a share at either end of its range too.
    let mut other = good.clone();
    other.zeta[2] += 0.1;
    other.withheld_share[0] = 1.0;
    other.withheld_share[10] = 0.25;
    for s in &bad {
        assert!(!c.restore(s), "accepted {s:?}");
        assert_eq!(c.state(), good);
    }
    assert!(c.restore(&other));
    assert_eq!(c.state(), other);
}

/// A NaN in the saved filter states is accepted by `restore`, and poisons the next step.
#[test]
// Regression: restore used to accept non-finite filter states.
fn restore_rejects_non_finite_filters() {
    let mut c = Controller::new(config(Preset::Default)).unwrap();
    run(&mut c, 0, 10);
    let good = c.state();
    let mut s = good.clone();
    s.filters
        .p_dot
        .reset_to(&Vector3::new(f64::NAN, 0.0, 0.0), &Vector3::zeros());
    assert!(!c.restore(&s), "NaN filter state accepted");
    assert_eq!(c.state(), good);
    let mut s = good.clone();
    s.filters
        .q_dot
        .reset_to(&SVector::<f64, 5>::zeros(), &SVector::repeat(f64::INFINITY));
    assert!(!c.restore(&s), "infinite filter state accepted");
}

/// `reset` returns to the just-constructed state: equal `state()`, and the same outputs as a
/// fresh controller for the same inputs. Both presets (the default's predicted tilt included).
#[test]
fn reset_equals_fresh() {
    for cfg in [
        config(Preset::Default),
        config(Preset::Paper),
        level_config(),
    ] {
        let mut a = Controller::new(cfg.clone()).unwrap();
        let fresh_state = a.state();
        assert!(!fresh_state.started);
        run(&mut a, 0, 30);
        assert_ne!(a.state(), fresh_state);
        a.reset();
        let mut b = Controller::new(cfg).unwrap();
        assert_eq!(a.state(), b.state());
        assert_eq!(a.state(), fresh_state);
        let oa = run(&mut a, 100, 30);
        let ob = run(&mut b, 100, 30);
        assert_eq!(oa, ob);
    }
}

/// `new_like` makes the controller `new` makes, whatever it is given to build like: a
/// controller of the same configuration (the mass scale reused), of other gains (reused), of
/// other model parameters, nominal factor or mass adaptation (recomputed), without the mass
/// regressor (nothing to reuse), and a configuration without it given one with it. Equal
/// adaptation gains `Gamma_p` (the scale's image), and the same outputs over 30 samples.
#[test]
fn new_like_makes_what_new_makes() {
    let base = config(Preset::Default);
    assert!(
        base.mass_adaptation.is_some(),
        "the default preset adapts the masses"
    );
    let mut gains = base.clone();
    gains.gains.pitch_p *= 1.5;
    let mut heavier = base.clone();
    heavier.params.links[2].mass *= 1.3;
    let mut nominal = base.clone();
    nominal.nominal_factor = 0.8;
    let mut payload_point = base.clone();
    if let Some(m) = &mut payload_point.mass_adaptation {
        m.payload_point[0] += 0.05;
    }
    let paper = config(Preset::Paper);
    assert!(paper.mass_adaptation.is_none());
    let likes = [&base, &gains, &heavier, &nominal, &payload_point, &paper];
    for target in likes {
        let mut fresh = Controller::new(target.clone()).unwrap();
        let expected = run(&mut fresh, 0, 30);
        for like in likes {
            let mut used = Controller::new(like.clone()).unwrap();
            run(&mut used, 0, 5);
            let mut c = Controller::new_like(target.clone(), &used).unwrap();
            assert_eq!(
                c.adaptive().gamma(),
                fresh.adaptive().gamma(),
                "Gamma_p of a controller built like another"
            );
            assert_eq!(run(&mut c, 0, 30), expected);
            // Built like one built like another: the scale it reused (or computed) is kept.
            for then in likes {
                let twice = Controller::new_like(then.clone(), &c).unwrap();
                assert_eq!(
                    twice.adaptive().gamma(),
                    Controller::new(then.clone()).unwrap().adaptive().gamma()
                );
            }
        }
    }
    // The scales differ where the parameters do, or the checks above could not fail.
    let gamma = |c: &ControllerConfig| *Controller::new(c.clone()).unwrap().adaptive().gamma();
    for other in [&heavier, &nominal, &payload_point] {
        assert_ne!(gamma(other), gamma(&base));
    }
    assert_eq!(gamma(&gains), gamma(&base));
}

/// `evaluate` changes nothing and gives what `step` gives; `step` is `evaluate` then `commit`.
/// Before the start too (evaluated as if started at the measurement). The diagnostics' `V_i` is
/// `inner_lyapunov` of the step's errors with the weights before the update, plus the mass
/// regressor's `1/2 theta_hat^T Gamma^-1 theta_hat`.
#[test]
fn evaluate_is_pure_and_step_is_evaluate_then_commit() {
    let model = common::default_model();
    let xi0 = common::initial_xi(&model);
    let traj = CaseStudy::default();
    let mut a = Controller::new(config(Preset::Default)).unwrap();
    let mut b = a.clone();
    for k in 0..60 {
        let r = traj.at(k as f64 * H);
        let y = measurement(&xi0, k, 0.01);
        let before = a.state();
        let chi_before = a.adaptive().norm();
        let norms_before = a.adaptive().channel_norms2();
        let mass_before = a.adaptive().mass_energy();
        let (out, pending) = a.evaluate(&r, &y).unwrap();
        assert_eq!(a.state(), before, "evaluate changed the state at step {k}");
        assert_eq!(a.evaluate(&r, &y).unwrap().0, out);
        let stepped = b.step(&r, &y).unwrap();
        assert_eq!(stepped, out, "step {k}");
        if k == 0 {
            a.start(&y).unwrap();
        }
        a.commit(pending);
        assert_eq!(a.state(), b.state(), "step {k}");
        let d = &out.diagnostics;
        assert_eq!(d.chi_norm, chi_before);
        let v_i = aerial_arm_control::inner_lyapunov(
            a.channels(),
            &d.xi_err,
            &d.xi_err_dot,
            a.adaptive().beta(),
            &norms_before,
        ) + mass_before;
        assert_relative_eq!(d.v_i, v_i, max_relative = 1e-14);
    }
}

/// Regression (found running the baselines through the harness: `rbf_radial = false` with
/// `rbf_bias_term = false` left no basis function, and the update law's per-channel chunks of
/// size 0 panicked): a controller whose regressor is empty steps, its RBF estimate is zero,
/// and the mass regressor alone adapts.
#[test]
fn an_empty_regressor_steps_with_the_mass_regressor_alone() {
    let model = common::default_model();
    let xi0 = common::initial_xi(&model);
    let traj = CaseStudy::default();
    let mut cfg = config(Preset::Default);
    cfg.rbf.radial = false;
    cfg.rbf.bias_term = false;
    let mut c = Controller::new(cfg).unwrap();
    assert_eq!(c.adaptive().rbf().basis_len(), 0);
    for k in 0..50 {
        let out = c
            .step(&traj.at(k as f64 * H), &measurement(&xi0, k, 0.01))
            .unwrap();
        assert!(out.diagnostics.delta_hat_mass == out.diagnostics.delta_hat);
    }
    assert!(c.adaptive().theta().iter().any(|t| *t != 0.0));
}

/// Actuator limits: every command respects them; the anti-windup stops the update of a
/// channel only where a limit cut it, and a stopped channel's weights do not move at that
/// step, while the channels not stopped still adapt. Negative control: with anti-windup off
/// no channel is stopped and the cut channels' weights move. (Which cut samples stop a
/// channel, by direction and over the window: `anti_windup_*` tests below.)
#[test]
fn actuator_limits_bound_the_command_and_stop_wind_up() {
    use aerial_arm_control::ActuatorLimits;
    let limited = |anti_windup: bool, thrust_max: f64, joint_torque_max: f64, window: f64| {
        let mut cfg = config(Preset::Default);
        cfg.actuator_limits = Some(ActuatorLimits {
            thrust_min: 0.5,
            thrust_max,
            joint_torque_max,
            anti_windup,
            anti_windup_window: window,
        });
        Controller::new(cfg).unwrap()
    };
    let n = 200;
    // One step at a time: each sample's output and each channel's weights after its update.
    let stepped = |c: &mut Controller| -> Vec<(Output, Vec<Vec<f64>>)> {
        let per = c.adaptive().weights().len() / 11;
        (0..n)
            .map(|k| {
                let o = run(c, k, 1).remove(0);
                let w = c.adaptive().weights().chunks(per).map(<[f64]>::to_vec);
                (o, w.collect())
            })
            .collect()
    };
    // Per channel: at how many samples the step moved its weights, and at how many it was
    // stopped yet moved them (which must be none).
    let moves = |steps: &[(Output, Vec<Vec<f64>>)], i: usize| -> (usize, usize) {
        let mut moved = 0;
        let mut stopped_moved = 0;
        for k in 1..steps.len() {
            let m = steps[k].1[i] != steps[k - 1].1[i];
            moved += usize::from(m);
            stopped_moved += usize::from(m && steps[k].0.diagnostics.frozen_channels[i]);
        }
        (moved, stopped_moved)
    };
    // Hover needs 2.3 kg * 9.81 / 4 = 5.6 N per rotor: 5 N cuts the collective at every
    // sample, which marks the three position channels.
    for window in [0.0, 0.2] {
        let mut c = limited(true, 5.0, 1e3, window);
        let steps = stepped(&mut c);
        for (o, _) in &steps {
            let d = &o.diagnostics;
            let f = o.command.rotor_thrust;
            assert!(f.iter().all(|x| (0.5..=5.0).contains(x)), "{f:?}");
            assert!(d.saturated && d.cut_channels[..3].iter().all(|c| *c));
            for i in 0..11 {
                assert!(
                    !d.frozen_channels[i] || d.cut_channels[i],
                    "{i} stopped uncut"
                );
            }
        }
        let stopped = |i: usize| {
            steps
                .iter()
                .filter(|(o, _)| o.diagnostics.frozen_channels[i])
                .count()
        };
        // The vertical channel is stopped at a lasting share of the samples, and not at all
        // of them: its update runs where it would move the collective back down (the
        // oscillating measurement makes its error change sign).
        assert!(
            stopped(2) > 20 && stopped(2) < n - 1,
            "window {window}: {}",
            stopped(2)
        );
        for i in 0..11 {
            let (moved, stopped_moved) = moves(&steps, i);
            assert_eq!(stopped_moved, 0, "window {window}: channel {i} wound up");
            if i >= 6 {
                // The joints were not cut: they adapt at every step.
                assert_eq!(stopped(i), 0);
                assert_eq!(moved, n - 1, "window {window}: joint {i}");
            }
        }
        assert!(moves(&steps, 2).0 > 0, "the vertical channel never adapted");
    }
    // The default window stops the vertical channel later than window 0 at the start of the
    // cut: the first 0.2 ln 2 / 0.004 = 35 samples at least are its to adapt in.
    let first_stop = |window: f64| {
        let mut c = limited(true, 5.0, 1e3, window);
        stepped(&mut c)
            .iter()
            .position(|(o, _)| o.diagnostics.frozen_channels[2])
            .unwrap()
    };
    assert!(
        first_stop(0.2) >= first_stop(0.0) + 34,
        "{}",
        first_stop(0.2)
    );
    let mut winding = limited(false, 5.0, 1e3, 0.0);
    let steps = stepped(&mut winding);
    assert!(
        steps
            .iter()
            .all(|(o, _)| !o.diagnostics.frozen_channels.iter().any(|f| *f))
    );
    for i in 0..3 {
        assert_eq!(
            moves(&steps, i).0,
            n - 1,
            "no wind-up of {i} without anti-windup"
        );
    }
    // Joint torques clipped at 0.05 N m: every command within it, only clipped joints stopped.
    let mut joints = limited(true, 1e3, 0.05, 0.0);
    let steps = stepped(&mut joints);
    assert!(steps.iter().all(|(o, _)| {
        o.command.joint_torque.iter().all(|t| t.abs() <= 0.05)
            && (0..6).all(|i| !o.diagnostics.cut_channels[i])
    }));
    let stopped_joints: usize = steps
        .iter()
        .map(|(o, _)| {
            o.diagnostics.frozen_channels[6..]
                .iter()
                .filter(|f| **f)
                .count()
        })
        .sum();
    assert!(stopped_joints > 0);
    assert!((6..11).all(|i| moves(&steps, i).1 == 0));
    // Generous limits that no sample reaches: the same commands as no limits at all.
    let mut free = Controller::new(config(Preset::Default)).unwrap();
    let mut wide = limited(true, 1e3, 1e3, 0.2);
    let a = run(&mut free, 0, 200);
    let b = run(&mut wide, 0, 200);
    for (x, y) in a.iter().zip(&b) {
        assert!(!y.diagnostics.saturated);
        assert_eq!(x.command, y.command);
    }
}

/// What the limits withheld, for the `anti_windup_*` tests: channel `i` cut, with the update
/// pushing `push` and the deficit `deficit` there (every other channel uncut).
fn withheld_one(i: usize, tilt_cut: bool, push: f64, deficit: f64) -> aerial_arm_control::Withheld {
    let mut cut = [false; 11];
    cut[i] = true;
    aerial_arm_control::Withheld {
        cut,
        tilt_cut,
        push: Vector11::from_fn(|j, _| if j == i { push } else { 1.0 }),
        deficit: Vector11::from_fn(|j, _| if j == i { deficit } else { 1.0 }),
    }
}

/// Clamping, per channel: with window 0 a cut channel stops exactly when its update would ask
/// for more of what the limit withheld (push and deficit of one sign); an update out of the
/// limit runs; an uncut channel never stops, whatever its push and deficit; under a roll/pitch
/// cut the position channels stop whatever their direction, the others keep theirs.
#[test]
fn anti_windup_stops_only_the_update_that_deepens_a_cut() {
    use aerial_arm_control::anti_windup_frozen;
    let zero = [0.0; 11];
    for i in 0..11 {
        for (push, deficit, stops) in [
            (1.0, 0.5, true),
            (-1.0, -0.5, true),
            (-1.0, 0.5, false),
            (1.0, -0.5, false),
            (1.0, 0.0, false),
        ] {
            let (frozen, share) =
                anti_windup_frozen(&withheld_one(i, false, push, deficit), &zero, H, 0.0);
            assert_eq!(
                frozen[i], stops,
                "channel {i}, push {push}, deficit {deficit}"
            );
            assert_eq!(share[i], if stops { 1.0 } else { 0.0 });
            // The other channels, uncut with push and deficit of one sign: never stopped.
            assert!(
                (0..11)
                    .filter(|&j| j != i)
                    .all(|j| !frozen[j] && share[j] == 0.0)
            );
            let (frozen, _) =
                anti_windup_frozen(&withheld_one(i, true, push, deficit), &zero, H, 0.0);
            assert_eq!(frozen[i], stops || i < 3, "tilt cut, channel {i}");
        }
    }
}

/// The window, against the continuous-time first-order low-pass it discretises: a channel
/// withheld from share 0 at every sample stops once its share passes 1/2, after its half-life
/// `window ln 2` (within two samples); withheld at 3 samples in 4 its share settles near 3/4
/// and it stops; at 1 in 4, near 1/4, and it never stops; the share stays in [0, 1].
#[test]
fn anti_windup_window_stops_a_lasting_cut_and_not_an_intermittent_one() {
    use aerial_arm_control::anti_windup_frozen;
    let window = 0.2;
    let run = |pattern: &dyn Fn(usize) -> bool, n: usize| -> (Vec<bool>, f64) {
        let mut share = [0.0; 11];
        let mut stops = Vec::new();
        for k in 0..n {
            let w = withheld_one(2, false, 1.0, if pattern(k) { 1.0 } else { -1.0 });
            let (frozen, next) = anti_windup_frozen(&w, &share, H, window);
            assert!(next.iter().all(|s| (0.0..=1.0).contains(s)), "{next:?}");
            share = next;
            stops.push(frozen[2]);
        }
        (stops, share[2])
    };
    let (stops, share) = run(&|_| true, 400);
    let first = stops.iter().position(|s| *s).unwrap() as f64;
    let half_life = window * std::f64::consts::LN_2 / H;
    assert!(
        first >= half_life - 1.0 && first <= half_life + 2.0,
        "{first} vs {half_life}"
    );
    assert!(stops[first as usize..].iter().all(|s| *s));
    assert!(share > 0.99);
    let (stops, share) = run(&|k| k % 4 != 0, 400);
    assert!((share - 0.75).abs() < 0.05, "{share}");
    assert!(
        stops[300..]
            .iter()
            .zip(300..)
            .all(|(s, k)| *s == (k % 4 != 0))
    );
    let (stops, share) = run(&|k| k % 4 == 0, 400);
    assert!((share - 0.25).abs() < 0.05, "{share}");
    assert!(stops.iter().all(|s| !*s));
}

/// The actuator limits' validation: a negative or non-finite anti-windup window is refused by
/// `Controller::new`, as limits out of order are; window 0 and the default are accepted.
#[test]
fn actuator_limits_refuse_a_negative_or_non_finite_window() {
    use aerial_arm_control::ActuatorLimits;
    let with = |l: ActuatorLimits| {
        let mut cfg = config(Preset::Default);
        cfg.actuator_limits = Some(l);
        Controller::new(cfg)
    };
    for w in [-0.1, f64::NAN, f64::INFINITY] {
        let l = ActuatorLimits {
            anti_windup_window: w,
            ..Default::default()
        };
        let e = with(l).expect_err("a bad window is refused");
        assert!(
            e.to_string().contains("anti-windup window")
                || e.to_string().contains("anti_windup_window"),
            "{e}"
        );
    }
    let reversed = ActuatorLimits {
        thrust_min: 10.0,
        thrust_max: 5.0,
        ..Default::default()
    };
    assert!(with(reversed).is_err());
    for w in [0.0, ActuatorLimits::default().anti_windup_window] {
        assert!(
            with(ActuatorLimits {
                anti_windup_window: w,
                ..Default::default()
            })
            .is_ok()
        );
    }
    assert_eq!(ActuatorLimits::default().anti_windup_window, 0.2);
}

/// `v_o_position_forms`: per axis the `Q_P` of `V_o` (45), the solution of `Q A + A^T Q = -I`
/// for the CLIK's `A = [[0, 1], [-K_p,k, -K_v,k]]` (checked by substitution), positive
/// definite; for both presets and a gain set with different axes.
#[test]
fn v_o_position_forms_solve_the_lyapunov_equation() {
    let mut odd = config(Preset::Default);
    odd.gains.clik_p = [2.0, 7.5, 0.3, 1.0, 1.0, 1.0];
    odd.gains.clik_v = [3.0, 0.8, 9.0, 2.0, 2.0, 2.0];
    for cfg in [config(Preset::Default), config(Preset::Paper), odd] {
        let c = Controller::new(cfg.clone()).unwrap();
        for (k, q) in c.v_o_position_forms().iter().enumerate() {
            let a = nalgebra::Matrix2::new(0.0, 1.0, -cfg.gains.clik_p[k], -cfg.gains.clik_v[k]);
            let residual = q * a + a.transpose() * q + nalgebra::Matrix2::identity();
            assert!(residual.norm() < 1e-12, "axis {k}: {residual}");
            assert_eq!(q[(0, 1)], q[(1, 0)]);
            assert!(q.cholesky().is_some(), "axis {k}: {q}");
        }
    }
}

/// `reversed_update_law` in the configuration reaches the estimator: on the same measurements
/// the first update's weights are those of the plain controller negated (the errors that drive
/// them do not depend on the estimate at the first step).
#[test]
fn reversed_update_law_reaches_the_estimator() {
    let mut plain = Controller::new(config(Preset::Default)).unwrap();
    let mut reversed = Controller::new(ControllerConfig {
        reversed_update_law: true,
        ..config(Preset::Default)
    })
    .unwrap();
    run(&mut plain, 0, 1);
    run(&mut reversed, 0, 1);
    let (w, v) = (plain.adaptive().weights(), reversed.adaptive().weights());
    assert!(w.iter().any(|x| x.abs() > 1e-9), "no adaptation to compare");
    assert!(w.iter().zip(v).all(|(x, y)| *y == -*x));
}

/// Runs `config` for 25 steps on the case-study reference and an oscillating measurement
/// (amplitude 0.05 m or rad, so the tilt moves), beside a CLIK of the same gains started at the
/// first measurement and advanced by the same `zeta_r''`. At each step `tilt(k, y, previous
/// zeta_r'', clik psi)` gives the tilt the controller's CLIK must see (docs/SPEC.md §2,
/// `ClikTilt`); the controller's CLIK output must equal that CLIK's for it (1e-12 relative).
fn assert_clik_sees(
    config: ControllerConfig,
    mut tilt: impl FnMut(usize, &Measurement, &Zeta, f64) -> TiltInput,
) {
    let model = common::default_model();
    let xi0 = common::initial_xi(&model);
    let traj = CaseStudy::default();
    let mut mirror = Clik::new(model.clone(), config.clik_gains(), Zeta::zeros());
    let mut c = Controller::new(config).unwrap();
    let mut previous = Zeta::zeros();
    for k in 0..25 {
        let y = measurement(&xi0, k, 0.05);
        if k == 0 {
            mirror.reset(aerial_arm_model::zeta_sigma_from_xi(&y.xi()).0);
        }
        let r = traj.at(k as f64 * H);
        let out = c.step(&r, &y).unwrap().diagnostics.clik;
        let input = tilt(k, &y, &previous, mirror.state().0[3]);
        let expected = mirror.evaluate(&r, &input).unwrap();
        for (name, a, b) in [
            ("zeta_r", out.zeta, expected.zeta),
            ("zeta_r'", out.zeta_dot, expected.zeta_dot),
            ("zeta_r''", out.zeta_ddot, expected.zeta_ddot),
        ] {
            assert!(
                common::close(&a, &b, 1e-12, 1e-12),
                "step {k}: {name} {a:?}, expected {b:?} for {input:?}"
            );
        }
        mirror.advance(&expected.zeta_ddot, H);
        previous = expected.zeta_ddot;
    }
}

/// `ClikTilt::Filtered { tau }`: the CLIK sees the measured tilt through the backward-Euler
/// low-pass `y_k = (tau y_{k-1} + h x_k) / (tau + h)` (first output = first input) with its own
/// time constant (0.15 s here, not the 1 s the other modes give the unused filter), the lag
/// `(sigma - y) / tau` as the tilt rate, and no tilt acceleration.
#[test]
fn filtered_tilt_is_the_low_pass_and_its_lag_rate() {
    let tau = 0.15;
    let config = ControllerConfig {
        clik_tilt: ClikTilt::Filtered { time_constant: tau },
        ..config(Preset::Default)
    };
    let mut low: Option<Sigma> = None;
    assert_clik_sees(config, |_, y, _, _| {
        let sigma = Sigma::new(y.phi_b[1], y.phi_b[2]);
        let lp = low.map_or(sigma, |l| (l * tau + sigma * H) / (tau + H));
        low = Some(lp);
        TiltInput {
            sigma: lp,
            sigma_dot: (sigma - lp) / tau,
            sigma_ddot: Sigma::zeros(),
        }
    });
}

/// `ClikTilt::Predicted` with the test-only `predicted_tilt_scale` at 0.5: the tilt (23)-(25)
/// of the thrust direction `a + g0 e_z` of the previous sample's `zeta_r''` at the CLIK's yaw,
/// halved, with no tilt rate or acceleration (0 at the first sample, where `zeta_r''` is 0).
#[test]
fn predicted_tilt_is_the_previous_thrust_direction_times_the_scale() {
    let scale = 0.5;
    let config = ControllerConfig {
        predicted_tilt_scale: scale,
        ..config(Preset::Default)
    };
    assert!(matches!(config.clik_tilt, ClikTilt::Predicted));
    let g0 = config.params.gravity;
    let mut tilted = 0;
    assert_clik_sees(config, |_, _, previous, psi| {
        let f = Vector3::new(previous[0], previous[1], previous[2] + g0);
        let (_, theta, phi) = thrust_and_tilt(&f, psi);
        if theta.abs().max(phi.abs()) > 1e-6 {
            tilted += 1;
        }
        TiltInput {
            sigma: Sigma::new(theta, phi) * scale,
            ..TiltInput::default()
        }
    });
    // The reference must tilt the thrust for the scale to matter.
    assert!(tilted >= 20, "only {tilted} of 25 steps predicted a tilt");
}

/// The mass regressor's gains `Gamma_p = rate / s_p` (`payload_rate` for the payload) with
/// `s_p` the largest `|W_p|^2` of `W = (c M)^-1 Y(xi, 0, 0)` at rest (`c` the nominal factor,
/// 0.8 here so that `c M` and `M / c` differ) over the operating region: `q0` and each joint
/// moved by +0.5 rad or -0.5 rad alone (11 postures), each with roll and pitch in
/// {-0.3, 0, 0.3} rad (9 tilts). Computed here from the model's public mass matrix and
/// regressor, and compared to 1e-12 relative; each gain must also differ by more than 1e-6
/// relative from the same maximum taken over any one posture or tilt fewer (so the whole grid
/// decides it).
#[test]
fn mass_gains_are_the_rates_over_the_largest_regressor_norm_of_the_grid() {
    let base = config(Preset::Default);
    let m = base
        .mass_adaptation
        .clone()
        .expect("default preset adapts masses");
    let config = ControllerConfig {
        nominal_factor: 0.8,
        ..base
    };
    let c = Controller::new(config.clone()).unwrap();
    let model = common::default_model();
    let point = Vector3::from(m.payload_point);
    // norms[posture][tilt][p] = |W_p|^2.
    let mut norms = Vec::new();
    for posture in 0..11 {
        let mut q = SVector::<f64, 5>::from(Q0);
        if posture > 0 {
            q[(posture - 1) / 2] += [0.5, -0.5][(posture - 1) % 2];
        }
        let mut row = Vec::new();
        for theta in [-0.3, 0.0, 0.3] {
            for phi in [-0.3, 0.0, 0.3] {
                let mut xi = Vector11::zeros();
                xi[index::THETA] = theta;
                xi[index::PHI] = phi;
                xi.fixed_rows_mut::<5>(6).copy_from(&q);
                let kin = model.kinematics(&xi).unwrap();
                let y = kin
                    .mass_regressor(&Vector11::zeros(), &Vector11::zeros(), &point)
                    .unwrap();
                let w = (kin.mass_matrix() * 0.8).lu().solve(&y).unwrap();
                row.push(std::array::from_fn::<f64, MASS_PARAMETERS, _>(|p| {
                    w.column(p).norm_squared()
                }));
            }
        }
        norms.push(row);
    }
    let max_over = |skip_posture: Option<usize>, skip_tilt: Option<usize>| {
        let mut s = [1e-6f64; MASS_PARAMETERS];
        for (i, row) in norms.iter().enumerate() {
            for (j, n) in row.iter().enumerate() {
                if Some(i) != skip_posture && Some(j) != skip_tilt {
                    for p in 0..MASS_PARAMETERS {
                        s[p] = s[p].max(n[p]);
                    }
                }
            }
        }
        s
    };
    let rate = |p: usize| {
        if p == MASS_PARAMETERS - 1 {
            m.payload_rate
        } else {
            m.rate
        }
    };
    let scale = max_over(None, None);
    let gamma = c.adaptive().gamma();
    for p in 0..MASS_PARAMETERS {
        assert_relative_eq!(gamma[p], rate(p) / scale[p], max_relative = 1e-12);
    }
    // The grid points that set some maximum: dropping any of them changes a gain.
    let decisive = |s: [f64; MASS_PARAMETERS]| {
        (0..MASS_PARAMETERS).any(|p| (s[p] - scale[p]).abs() > 1e-6 * scale[p])
    };
    let postures: Vec<usize> = (0..11)
        .filter(|&i| decisive(max_over(Some(i), None)))
        .collect();
    let tilts: Vec<usize> = (0..9)
        .filter(|&j| decisive(max_over(None, Some(j))))
        .collect();
    assert!(
        postures.len() >= 3 && tilts.len() >= 2,
        "the maxima are set by postures {postures:?} and tilts {tilts:?} only"
    );
}

/// `Controller::config` gives back the configuration it was built with (not a default), and
/// `Controller::started` follows new (false), step (true), reset (false) and restore (the saved
/// flag).
#[test]
fn config_and_started_report_the_controller() {
    let config = ControllerConfig {
        nominal_factor: 0.8,
        clik_tilt: ClikTilt::Level,
        ..config(Preset::Paper)
    };
    let mut c = Controller::new(config.clone()).unwrap();
    assert_eq!(c.config(), &config);
    assert_ne!(c.config(), &ControllerConfig::default());
    assert!(!c.started());
    let fresh = c.state();
    run(&mut c, 0, 2);
    assert!(c.started());
    let running = c.state();
    c.reset();
    assert!(!c.started());
    assert!(c.restore(&running));
    assert!(c.started());
    assert!(c.restore(&fresh));
    assert!(!c.started());
}

/// The sign, per channel, of what the actuator limits withheld (requested minus delivered, in
/// the rows of eq. (11)), worked out here from the outputs: the collective's deficit
/// `T - sum f` along the requested force `u_f = T R(psi, theta_r, phi_r) e_z` (23)-(25); the body
/// torques' `T(phi)^T R_b (mu_requested - mu_delivered)` (8), (31), with the delivered wrench of
/// the allocation; a clipped joint torque's, the sign of the clip. `plus` gives instead the
/// deficit with `T + sum f` and `mu_requested + mu_delivered`, the sign a wrong deficit would
/// have. Entries within 1e-9 of 0 are `None` (undecided).
fn withheld_signs(y: &Measurement, out: &Output, plus: bool) -> [Option<f64>; 11] {
    use aerial_arm_control::thrust_vector;
    use aerial_arm_model::{Params, euler_rate_matrix, rotation_zyx};
    let d = &out.diagnostics;
    let delivered =
        RotorAllocation::from_params(&Params::default()).wrench(&out.command.rotor_thrust);
    let s = if plus { 1.0 } else { -1.0 };
    let u_f = thrust_vector(
        d.thrust,
        y.phi_b[0],
        d.xi_r[index::THETA],
        d.xi_r[index::PHI],
    );
    let collective = u_f * ((d.thrust + s * delivered.thrust) / d.thrust);
    let torques = euler_rate_matrix(&y.phi_b).transpose()
        * (rotation_zyx(&y.phi_b) * (d.body_torque + s * delivered.torque));
    let mut deficit = [0.0; 11];
    deficit[..3].copy_from_slice(collective.as_slice());
    deficit[3..6].copy_from_slice(torques.as_slice());
    deficit[6..].copy_from_slice(out.command.joint_torque.as_slice());
    deficit.map(|x| (x.abs() > 1e-9).then_some(x.signum()))
}

/// Anti-windup with a zero window stops a channel's update exactly at the samples where a limit
/// cut it and its update pushes the way the cut withheld (`push_i deficit_i > 0`; every
/// position channel under a roll/pitch cut): checked against [`withheld_signs`] at every
/// sample of three limit sets (the collective cut from above and from below, the yaw torque
/// cut by a narrow thrust band, the joint torques clipped). Each set must decide some
/// channel where the wrong deficit sign would decide it the other way.
#[test]
fn anti_windup_stops_the_channels_the_deficit_signs_say() {
    use aerial_arm_control::ActuatorLimits;
    let model = common::default_model();
    let xi0 = common::initial_xi(&model);
    let traj = CaseStudy::default();
    // Decisions the wrong deficit sign would reverse: [collective rows, torque rows].
    let mut opposite = [0; 2];
    for (name, thrust_min, thrust_max, joint_torque_max) in [
        ("collective cut from above", 0.5, 5.0, 1e3),
        ("collective cut from below", 6.5, 20.0, 1e3),
        ("narrow thrust band", 5.5, 5.9, 1e3),
        ("joint torques clipped", 0.5, 20.0, 0.1),
    ] {
        let mut cfg = config(Preset::Paper);
        assert_eq!(cfg.reference_lowpass_time_constant, 0.0);
        cfg.actuator_limits = Some(ActuatorLimits {
            thrust_min,
            thrust_max,
            joint_torque_max,
            anti_windup: true,
            anti_windup_window: 0.0,
        });
        let mut c = Controller::new(cfg).unwrap();
        let (mut decided, mut cut) = (0, 0);
        for k in 0..150 {
            let y = measurement(&xi0, k, 0.01);
            let out = c.step(&traj.at(k as f64 * H), &y).unwrap();
            let d = &out.diagnostics;
            let push = c.adaptive().update_direction(&d.xi_err, &d.xi_err_dot);
            let signs = withheld_signs(&y, &out, false);
            let wrong = withheld_signs(&y, &out, true);
            let tilt_cut = d.cut_channels[index::THETA];
            for i in 0..11 {
                if !d.cut_channels[i] {
                    assert!(!d.frozen_channels[i], "{name}, step {k}: {i} stopped uncut");
                    continue;
                }
                cut += 1;
                let by =
                    |s: Option<f64>| (tilt_cut && i < 3) || s.is_some_and(|s| push[i] * s > 0.0);
                if signs[i].is_none() || push[i].abs() < 1e-9 {
                    continue;
                }
                decided += 1;
                assert_eq!(
                    d.frozen_channels[i],
                    by(signs[i]),
                    "{name}, step {k}: channel {i}, push {}, deficit sign {:?}",
                    push[i],
                    signs[i]
                );
                opposite[usize::from(i >= 3)] += usize::from(by(wrong[i]) != by(signs[i]));
            }
        }
        eprintln!("{name}: {cut} channel samples cut, {decided} decided");
        assert!(decided > 0, "{name}: {cut} cut, none decided");
    }
    eprintln!("the wrong deficit sign reverses {opposite:?} decisions (collective, torques)");
    assert!(opposite.iter().all(|n| *n > 0), "{opposite:?}");
}

/// `V_o` of eq. (45) in the diagnostics, recomputed from the CLIK's errors at each sample:
/// `(eta_d - eta_e)^2 + |eps_d - eps_e|^2 + |omega_d - omega_e|^2 + sum_k e_k^T Q_P,k e_k` with
/// `e_k = [e_P,k; e_P,k']` (1e-12 relative). It is 0 at the first sample (at rest on the
/// reference), and each of its terms is above 1e-15 at some later sample (so each is checked).
#[test]
fn v_o_is_eq_45_of_the_clik_errors() {
    let model = common::default_model();
    let xi0 = common::initial_xi(&model);
    let traj = CaseStudy::default();
    let mut c = Controller::new(config(Preset::Default)).unwrap();
    let mut largest = [0.0f64; 4];
    for k in 0..100 {
        let r = traj.at(k as f64 * H);
        let y = if k == 0 {
            Measurement::exact(&xi0, &Vector11::zeros())
        } else {
            measurement(&xi0, k, 0.01)
        };
        let d = c.step(&r, &y).unwrap().diagnostics;
        let (qd, qe) = (r.orientation, d.clik.orientation);
        let terms = [
            (qd.w - qe.w).powi(2),
            (qd.imag() - qe.imag()).norm_squared(),
            d.clik.v_err.fixed_rows::<3>(3).norm_squared(),
            (0..3)
                .map(|i| {
                    let e = nalgebra::Vector2::new(d.clik.e_p[i], d.clik.v_err[i]);
                    e.dot(&(c.v_o_position_forms()[i] * e))
                })
                .sum(),
        ];
        let v_o: f64 = terms.iter().sum();
        if k == 0 {
            assert!(
                d.v_o.abs() < 1e-20,
                "V_o {} at rest on the reference",
                d.v_o
            );
        }
        assert_relative_eq!(d.v_o, v_o, max_relative = 1e-12, epsilon = 1e-20);
        for (l, t) in largest.iter_mut().zip(terms) {
            *l = l.max(t);
        }
    }
    // Each term far above the 1e-12 relative tolerance on these V_o (about 2e-9 at most).
    assert!(largest.iter().all(|t| *t > 1e-15), "{largest:?}");
}

/// The roll/pitch rows of `alpha`: the PD form (28)-(29)
/// `K_v (sigma_r' - sigma') + K_p (sigma_r - sigma)` (the `default` preset), plus the
/// feed-forward `sigma_r''` of (26)-(27) (the `paper` preset), with `sigma_r'` and
/// `sigma_r''` the filtered derivatives (time constant `reference_filter_time_constant`) of
/// the diagnostics' `sigma_r`, recomputed here (1e-9 relative). The feed-forward term must
/// exceed 1e-3 rad/s^2 somewhere.
#[test]
fn attitude_law_rows_are_eqs_26_to_29() {
    use aerial_arm_control::FilteredDerivative;
    let model = common::default_model();
    let xi0 = common::initial_xi(&model);
    let traj = CaseStudy::default();
    for preset in [Preset::Paper, Preset::Default] {
        let cfg = config(preset);
        let g = cfg.gains.clone();
        let tau = cfg.reference_filter_time_constant;
        let feed_forward = matches!(preset, Preset::Paper);
        let mut c = Controller::new(cfg).unwrap();
        let mut d1 = FilteredDerivative::<2>::new(tau);
        let mut d2 = FilteredDerivative::<2>::new(tau);
        let mut largest: f64 = 0.0;
        for k in 0..100 {
            let y = measurement(&xi0, k, 0.05);
            let d = c.step(&traj.at(k as f64 * H), &y).unwrap().diagnostics;
            let sigma_r = Sigma::new(d.xi_r[index::THETA], d.xi_r[index::PHI]);
            let sigma_r_dot = d1.update(&sigma_r, H);
            let sigma_r_ddot = d2.update(&sigma_r_dot, H);
            let given = Sigma::new(d.xi_r_dot[index::THETA], d.xi_r_dot[index::PHI]);
            assert!(
                common::close(&sigma_r_dot, &given, 1e-12, 1e-12),
                "step {k}"
            );
            let sigma = Sigma::new(y.phi_b[1], y.phi_b[2]);
            let sigma_dot = Sigma::new(y.dphi_b[1], y.dphi_b[2]);
            let pd = Sigma::new(g.pitch_v, g.roll_v).component_mul(&(sigma_r_dot - sigma_dot))
                + Sigma::new(g.pitch_p, g.roll_p).component_mul(&(sigma_r - sigma));
            let expected = if feed_forward { sigma_r_ddot + pd } else { pd };
            let alpha = Sigma::new(d.alpha[index::THETA], d.alpha[index::PHI]);
            assert!(
                common::close(&alpha, &expected, 1e-9, 1e-12),
                "{preset:?}, step {k}: alpha {alpha:?}, expected {expected:?}"
            );
            largest = largest.max(sigma_r_ddot.norm());
        }
        assert!(largest > 1e-3, "{preset:?}: sigma_r'' at most {largest}");
    }
}

/// "Over most of the window" is strictly more than half: with `window = h` a first withheld
/// sample gives the share `h / (window + h)` = 1/2 exactly, which does not stop the channel;
/// a second gives 3/4, which does.
#[test]
fn anti_windup_share_of_one_half_does_not_stop() {
    use aerial_arm_control::anti_windup_frozen;
    let w = withheld_one(2, false, 1.0, 1.0);
    let (frozen, share) = anti_windup_frozen(&w, &[0.0; 11], H, H);
    assert_eq!(share[2], 0.5);
    assert!(!frozen[2]);
    let (frozen, share) = anti_windup_frozen(&w, &share, H, H);
    assert_eq!(share[2], 0.75);
    assert!(frozen[2]);
}
