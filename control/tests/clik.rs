//! The top layer: the second-order CLIK (13)-(14) with the corrected orientation error and
//! null-space damping, on its own kinematic loop (perfect tracking: the CLIK's own state only).

mod common;

use aerial_arm_control::{CaseStudy, Clik, ClikOutput, Reference, TiltInput, Zeta};
use aerial_arm_model::{Model, NZETA, split_jacobian, xi_from_zeta_sigma};
use nalgebra::{SMatrix, SVector, Unit, UnitQuaternion, Vector3, Vector6};
use proptest::prelude::*;

/// The controller period of the case study (s).
const H: f64 = 0.004;

fn pose_at(model: &Model, zeta: &Zeta) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let kin = model
        .kinematics(&xi_from_zeta_sigma(zeta, &SVector::zeros()))
        .unwrap();
    let p = kin.end_effector_pose();
    (p.translation, p.quaternion())
}

fn error6(o: &ClikOutput) -> Vector6<f64> {
    let mut e = Vector6::zeros();
    e.fixed_rows_mut::<3>(0).copy_from(&o.e_p);
    e.fixed_rows_mut::<3>(3).copy_from(&o.e_o);
    e
}

/// Runs the kinematic loop (evaluate, then advance by `H`) for `steps` samples against
/// `reference(t)`; returns every evaluation.
fn run(clik: &mut Clik, steps: usize, reference: impl Fn(f64) -> Reference) -> Vec<ClikOutput> {
    (0..steps)
        .map(|k| {
            let o = clik
                .evaluate(&reference(k as f64 * H), &TiltInput::default())
                .expect("CLIK evaluation");
            clik.advance(&o.zeta_ddot, H);
            o
        })
        .collect()
}

/// A held pose (the case study's initial end-effector pose) and a CLIK started at rest `dz` away
/// in `zeta`: returns the `||[e_p; e_o]||` history over 10 s.
fn decay_from(dz: &Zeta) -> Vec<f64> {
    let model = common::default_model();
    let zeta_ref = common::initial_zeta(&model);
    let (p, q) = pose_at(&model, &zeta_ref);
    let r = Reference::hold(p, q);
    let mut clik = Clik::new(model, common::default_clik_gains(), zeta_ref + dz);
    run(&mut clik, 2500, |_| r)
        .iter()
        .map(|o| error6(o).norm())
        .collect()
}

/// From an initial error of 6 cm and 4 degrees (`||e_o|| = 0.036`; `zeta` off by 3-5 cm and
/// 0.03-0.06 rad) the error norm decays below 1% of its initial value within 10 s (measured: 0.35 at 1 s, 1.1e-2 at 5 s,
/// 2.1e-4 at 10 s; the slowest mode is the orientation's, s^2 + 5.5 s + 7.5/2: -0.80 1/s) and does
/// so monotonically after the first second (every step ratio <= 1; measured <= 0.9968).
#[test]
fn clik_error_decays() {
    let dz = Zeta::from([0.03, -0.02, 0.04, 0.05, 0.05, -0.04, 0.03, 0.05, -0.06]);
    let e = decay_from(&dz);
    let e0 = e[0];
    println!(
        "CLIK decay: ||e(0)|| = {e0:.4e}, ratios at 1 s {:.3e}, 5 s {:.3e}, 10 s {:.3e}",
        e[250] / e0,
        e[1250] / e0,
        e[2499] / e0
    );
    assert!(e0 > 0.03 && e0 < 0.2, "initial error {e0}");
    assert!(e[2499] < 1e-2 * e0, "{} after 10 s", e[2499] / e0);
    assert!(
        e[2499] < 1e-3 * e0,
        "{} after 10 s (measured 2.1e-4)",
        e[2499] / e0
    );
    let worst = (250..2499).map(|k| e[k + 1] / e[k]).fold(0.0, f64::max);
    println!("CLIK decay: worst step ratio after 1 s {worst:.6}");
    assert!(worst <= 1.0, "not monotone after 1 s: step ratio {worst}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// The same decay from random offsets of up to 5 cm / 0.06 rad in every element of `zeta`.
    #[test]
    fn clik_error_decays_from_random_offsets(dz in prop::array::uniform9(-0.06..0.06f64)) {
        let e = decay_from(&Zeta::from(dz));
        prop_assume!(e[0] > 1e-3);
        prop_assert!(e[2499] < 1e-2 * e[0], "{} after 10 s", e[2499] / e[0]);
        for k in 250..2499 {
            prop_assert!(e[k + 1] <= e[k] * (1.0 + 1e-9), "step {k}: {} -> {}", e[k], e[k + 1]);
        }
    }
}

/// Tracking the case study from its initial pose (the CLIK starts exactly on the reference):
/// only the sampling errs. A regression test, not a derived bound: measured over 60 s (commit
/// 26b7a71 and after) max ||e_p|| = 1.93e-5 m, max ||e_o|| = 7.45e-8; the limits 1e-4 m and
/// 5e-7 are about 5x and 7x those figures.
#[test]
fn clik_tracks_case_study() {
    let model = common::default_model();
    let zeta0 = common::initial_zeta(&model);
    let traj = CaseStudy::default();
    let mut clik = Clik::new(model, common::default_clik_gains(), zeta0);
    let out = run(&mut clik, 15_000, |t| traj.at(t));
    let ep = out.iter().map(|o| o.e_p.norm()).fold(0.0, f64::max);
    let eo = out.iter().map(|o| o.e_o.norm()).fold(0.0, f64::max);
    let smin = out
        .iter()
        .map(|o| o.sigma_min)
        .fold(f64::INFINITY, f64::min);
    println!(
        "CLIK tracking over 60 s: max ||e_p|| {ep:.3e} m, max ||e_o|| {eo:.3e}, min sigma {smin:.3}"
    );
    assert!(ep < 1e-4, "max ||e_p|| {ep}");
    assert!(eo < 5e-7, "max ||e_o|| {eo}");
    // The reference moved 6 m up and the vehicle followed (the arm's share of the climb depends
    // on the redundancy resolution: measured 6.015 m for the vehicle).
    let (z, _) = clik.state();
    assert!((z[2] - zeta0[2] - 6.0).abs() < 0.1, "{z:?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The sign of e_O (docs/SPEC.md §2): with the desired orientation rotated by `delta` about a world
    /// axis `a` from the actual, `e_O = sin(delta/2) a` (~ (delta/2) a): the vector part of
    /// `Q_d Q_e^-1`. The paper's (15) gives `-sin(delta/2) a`. The quaternion's sign does not
    /// matter (double cover), and e_P = 0.
    #[test]
    fn orientation_error_sign(
        zeta in common::zeta_regular(),
        axis in common::unit_vector(),
        delta in -1.0..1.0f64,
        flip in any::<bool>(),
    ) {
        let model = common::default_model();
        let (p, qe) = pose_at(&model, &zeta);
        let mut qd = UnitQuaternion::from_axis_angle(&Unit::new_unchecked(axis), delta) * qe;
        if flip {
            qd = UnitQuaternion::new_unchecked(-qd.into_inner());
        }
        let clik = Clik::new(model, common::default_clik_gains(), zeta);
        let o = clik.evaluate(&Reference::hold(p, qd), &TiltInput::default()).unwrap();
        let expected = axis * (delta / 2.0).sin();
        prop_assert!(common::close(&o.e_o, &expected, 1e-10, 1e-14), "e_o {:?} vs {expected:?}", o.e_o);
        prop_assert!(o.e_p.norm() <= 1e-14 * p.norm().max(1.0), "e_p {:?}", o.e_p);
        // The reported orientation is the actual one, sign-aligned with the desired.
        prop_assert!(o.orientation.angle_to(&qe) < 1e-10);
        prop_assert!(o.orientation.coords.dot(&qd.coords) >= 0.0);
    }

    /// Eq. (14) in task space: `v_e = J_zeta zeta' + J_sigma sigma'` and
    /// `J_zeta zeta'' + J_zeta' zeta' + J_sigma sigma'' + J_sigma' sigma' =
    /// v_d' + K_v (v_d - v_e) + K_p e` (the null-space term is invisible in task space), with J and
    /// J' from the model; and the null-space part of `zeta''` is
    /// `(I - J+ J)(-k_N zeta' - k_NP (q - q_posture))`, J+ from an SVD.
    #[test]
    fn clik_acceleration_solves_eq_14(
        zeta in common::zeta_regular(),
        zeta_dot in prop::array::uniform9(-1.0..1.0f64),
        posture_dq in prop::array::uniform5(-0.2..0.2f64),
        sigma in prop::array::uniform2(-0.3..0.3f64),
        sigma_dot in prop::array::uniform2(-1.0..1.0f64),
        sigma_ddot in prop::array::uniform2(-3.0..3.0f64),
        dp in common::vec3(0.1),
        axis in common::unit_vector(),
        angle in -0.3..0.3f64,
        vd in prop::array::uniform6(-1.0..1.0f64),
        ad in prop::array::uniform6(-3.0..3.0f64),
    ) {
        let model = common::default_model();
        let gains = common::default_clik_gains();
        let zeta_dot = Zeta::from(zeta_dot);
        let mut posture = zeta;
        for k in 0..5 {
            posture[4 + k] += posture_dq[k];
        }
        let tilt = TiltInput {
            sigma: sigma.into(),
            sigma_dot: sigma_dot.into(),
            sigma_ddot: sigma_ddot.into(),
        };
        let xi = xi_from_zeta_sigma(&zeta, &tilt.sigma);
        let xi_dot = xi_from_zeta_sigma(&zeta_dot, &tilt.sigma_dot);
        let kin = model.kinematics(&xi).unwrap();
        let (jz, js) = split_jacobian(&kin.jacobian());
        let (jzd, jsd) = split_jacobian(&kin.jacobian_dot(&xi_dot).unwrap());
        let pose = kin.end_effector_pose();
        let r = Reference {
            position: pose.translation + dp,
            velocity: Vector3::new(vd[0], vd[1], vd[2]),
            acceleration: Vector3::new(ad[0], ad[1], ad[2]),
            orientation: UnitQuaternion::from_axis_angle(&Unit::new_unchecked(axis), angle)
                * pose.quaternion(),
            angular_velocity: Vector3::new(vd[3], vd[4], vd[5]),
            angular_acceleration: Vector3::new(ad[3], ad[4], ad[5]),
        };
        let mut clik = Clik::new(model, gains, zeta);
        clik.set_state(zeta, zeta_dot, posture);
        prop_assert_eq!(clik.state(), (zeta, zeta_dot));
        prop_assert_eq!(clik.posture(), posture);
        let o = clik.evaluate(&r, &tilt).unwrap();
        prop_assert!(o.sigma_min > gains.dls_threshold, "unexpectedly near-singular");

        let v_e = jz * zeta_dot + js * tilt.sigma_dot;
        let v_d = Vector6::from(vd);
        prop_assert!(common::close(&o.v_err, &(v_d - v_e), 1e-12, 1e-14));
        let e = error6(&o);
        prop_assert!(common::close(&o.e_p, &dp, 1e-12, 1e-14));
        let rhs = Vector6::from(ad)
            + Vector6::from(gains.kv).component_mul(&(v_d - v_e))
            + Vector6::from(gains.kp).component_mul(&e);
        let lhs = jz * o.zeta_ddot + jzd * zeta_dot + js * tilt.sigma_ddot + jsd * tilt.sigma_dot;
        prop_assert!(common::close(&lhs, &rhs, 1e-9, 1e-12), "{lhs:?} vs {rhs:?}");

        // nalgebra's SVD never returns for a matrix with a NaN: fail instead of hanging.
        prop_assert!(jz.iter().all(|x| x.is_finite()), "J_zeta {jz:?}");
        let pinv: SMatrix<f64, NZETA, 6> = jz.pseudo_inverse(1e-12).unwrap();
        let mut y = -zeta_dot * gains.k_n;
        for k in 4..NZETA {
            y[k] -= gains.k_np * (zeta[k] - posture[k]);
        }
        let null = (SMatrix::<f64, NZETA, NZETA>::identity() - pinv * jz) * y;
        let a_cmd = rhs - jzd * zeta_dot - js * tilt.sigma_ddot - jsd * tilt.sigma_dot;
        let expected = pinv * a_cmd + null;
        prop_assert!(common::close(&o.zeta_ddot, &expected, 1e-9, 1e-12), "{:?} vs {expected:?}", o.zeta_ddot);
    }

    /// `sigma_min` never under-estimates the smallest singular value of `J_zeta` (it is an
    /// inverse-power estimate, an upper bound, so the damping decision errs only where `J_zeta`
    /// is far from singular: up to 39% high over 50 000 random well-conditioned configurations),
    /// and it is accurate near the singularity (see `near_singular_configuration_is_finite`).
    #[test]
    fn sigma_min_bounds_true_value(zeta in common::zeta_regular()) {
        let model = common::default_model();
        let kin = model.kinematics(&xi_from_zeta_sigma(&zeta, &SVector::zeros())).unwrap();
        let (jz, _) = split_jacobian(&kin.jacobian());
        // nalgebra's SVD never returns for a matrix with a NaN: fail instead of hanging.
        prop_assert!(jz.iter().all(|x| x.is_finite()), "J_zeta {jz:?}");
        let s = jz.singular_values().min();
        let (p, q) = pose_at(&model, &zeta);
        let clik = Clik::new(model, common::default_clik_gains(), zeta);
        let o = clik.evaluate(&Reference::hold(p, q), &TiltInput::default()).unwrap();
        prop_assert!(o.sigma_min >= s * (1.0 - 1e-9), "{} < {s}", o.sigma_min);
        prop_assert!(o.sigma_min <= s * 2.0, "{} vs {s}", o.sigma_min);
    }
}

/// Advancing under a constant `zeta''` is exact: from rest, after n steps,
/// `zeta = zeta0 + a (n h)^2 / 2`, `zeta' = a n h`.
#[test]
fn advance_is_exact_for_constant_acceleration() {
    let model = common::default_model();
    let zeta0 = common::initial_zeta(&model);
    let mut clik = Clik::new(model, common::default_clik_gains(), zeta0);
    let a = Zeta::from([0.3, -0.2, 1.0, 0.1, -0.5, 0.4, 0.2, -0.1, 0.7]);
    for _ in 0..100 {
        clik.advance(&a, H);
    }
    let t = 100.0 * H;
    let (z, zd) = clik.state();
    assert!(common::close(&z, &(zeta0 + a * (t * t / 2.0)), 1e-13, 0.0));
    assert!(common::close(&zd, &(a * t), 1e-13, 0.0));
    assert_eq!(clik.posture(), zeta0);
    clik.reset(zeta0 * 2.0);
    assert_eq!(clik.state(), (zeta0 * 2.0, Zeta::zeros()));
    assert_eq!(clik.posture(), zeta0 * 2.0);
}

/// At the wrist singularity (wrist-roll axis vertical: `q = 0`, where `J_zeta` loses rank,
/// `sigma_min` = 0) and next to it, `evaluate` returns finite output (damped least squares),
/// reports the small `sigma_min` (< 1e-2, matching the SVD near the singularity), and does not
/// blow up: `||zeta''||` stays of the order of the commanded task acceleration.
#[test]
fn near_singular_configuration_is_finite() {
    let model = common::default_model();
    let gains = common::default_clik_gains();
    for (q, expect_damped) in [
        ([0.0; 5], true),
        ([0.0, 0.0, 0.0, 1e-3, 0.0], true),
        ([0.0, 0.3, -0.3, 0.01, 0.0], false),
        ([0.2, 0.0, 0.0, 0.0, 0.5], true),
    ] {
        let mut zeta = common::initial_zeta(&model);
        for k in 0..5 {
            zeta[4 + k] = q[k];
        }
        let kin = model
            .kinematics(&xi_from_zeta_sigma(&zeta, &SVector::zeros()))
            .unwrap();
        let (jz, _) = split_jacobian(&kin.jacobian());
        // nalgebra's SVD never returns for a matrix with a NaN: fail instead of hanging.
        assert!(jz.iter().all(|x| x.is_finite()), "J_zeta {jz:?}");
        let s = jz.singular_values().min();
        let (p, qe) = pose_at(&model, &zeta);
        let r = Reference {
            position: p + Vector3::new(0.05, -0.03, 0.02),
            velocity: Vector3::new(0.2, 0.1, -0.1),
            acceleration: Vector3::new(0.5, 0.0, 0.3),
            orientation: UnitQuaternion::from_euler_angles(0.1, -0.05, 0.2) * qe,
            angular_velocity: Vector3::new(0.1, 0.2, 0.3),
            angular_acceleration: Vector3::new(0.3, -0.2, 0.1),
        };
        let mut clik = Clik::new(model.clone(), gains, zeta);
        clik.set_state(zeta, Zeta::repeat(0.1), zeta);
        let o = clik.evaluate(&r, &TiltInput::default()).unwrap();
        println!(
            "q {q:?}: sigma_min {:.3e} (SVD {s:.3e}), ||zeta''|| {:.3e}",
            o.sigma_min,
            o.zeta_ddot.norm()
        );
        assert!(o.sigma_min < 1e-2, "{q:?}: sigma_min {}", o.sigma_min);
        assert!(
            (o.sigma_min - s).abs() <= 1e-6 * s + 1e-7,
            "{} vs SVD {s}",
            o.sigma_min
        );
        assert!(o.zeta_ddot.iter().all(|x| x.is_finite()));
        assert!(o.e_o.iter().chain(o.e_p.iter()).all(|x| x.is_finite()));
        if expect_damped {
            assert!(s < gains.dls_threshold);
            // DLS: ||J+_damped|| <= 1 / (2 lambda) with lambda ~ the threshold.
            assert!(o.zeta_ddot.norm() < 1e4, "{:?}", o.zeta_ddot);
        }
        // A few steps of the loop stay finite too.
        for _ in 0..50 {
            let o = clik.evaluate(&r, &TiltInput::default()).unwrap();
            assert!(o.zeta_ddot.iter().all(|x| x.is_finite()));
            clik.advance(&o.zeta_ddot, H);
        }
    }
}
