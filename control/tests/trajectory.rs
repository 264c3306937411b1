//! The case-study reference (docs/SPEC.md §3): exact derivatives against finite differences, the
//! analytic path and timing law, and the boundary conditions.

mod common;

use std::f64::consts::PI;

use aerial_arm_control::{CaseStudy, CaseStudyParams, Shape, default_initial_orientation};
use aerial_arm_model::{Q0, rotation_zyx};
use approx::assert_relative_eq;
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

/// Richardson-extrapolated central difference (error O(h^4)) of `f` at `t`; works for any
/// difference quotient `d(t, h)` that is even in `h`.
fn richardson(d: impl Fn(f64) -> Vector3<f64>, h: f64) -> Vector3<f64> {
    (d(h / 2.0) * 4.0 - d(h)) / 3.0
}

fn central(f: impl Fn(f64) -> Vector3<f64>, t: f64) -> impl Fn(f64) -> Vector3<f64> {
    move |h| (f(t + h) - f(t - h)) / (2.0 * h)
}

fn rot(traj: &CaseStudy, t: f64) -> Matrix3<f64> {
    traj.at(t).orientation.to_rotation_matrix().into_inner()
}

/// `vee` of the skew part of `R(t+h) R(t-h)^T`, over `2h`: the world-frame angular velocity,
/// to O(h^2) and even in `h`.
fn angular_rate(traj: &CaseStudy, t: f64) -> impl Fn(f64) -> Vector3<f64> + '_ {
    move |h| {
        let m = rot(traj, t + h) * rot(traj, t - h).transpose();
        let s = (m - m.transpose()) * 0.5;
        Vector3::new(s[(2, 1)], s[(0, 2)], s[(1, 0)]) / (2.0 * h)
    }
}

/// docs/SPEC.md §3's timing law.
fn timing(t: f64) -> f64 {
    let tau = (t / 55.0).clamp(0.0, 1.0);
    10.0 * tau.powi(3) - 15.0 * tau.powi(4) + 6.0 * tau.powi(5)
}

fn r_e0() -> Matrix3<f64> {
    default_initial_orientation()
        .to_rotation_matrix()
        .into_inner()
}

/// Finite-difference step (s): Richardson's O(h^4) truncation is ~1e-12 here and the rounding
/// ~1e-13; measured worst relative errors 5e-9 (velocity, angular velocity, where they are
/// smallest near t = 0.1 s) and 5e-11 (accelerations).
const H: f64 = 0.01;
/// Relative tolerance of the finite-difference checks (absolute floor 1e-12).
const TOL: f64 = 1e-7;

/// Velocity, acceleration, angular velocity and angular acceleration of `traj` at `t` against
/// the finite differences of position, velocity, orientation and angular velocity (relative
/// tolerance [`TOL`], absolute floor `floor`).
fn derivatives_match(traj: &CaseStudy, t: f64, floor: f64) -> Result<(), TestCaseError> {
    let r = traj.at(t);
    let v = richardson(central(|t| traj.at(t).position, t), H);
    prop_assert!(
        common::close(&v, &r.velocity, TOL, floor),
        "v {v:?} vs {:?}",
        r.velocity
    );
    let a = richardson(central(|t| traj.at(t).velocity, t), H);
    prop_assert!(
        common::close(&a, &r.acceleration, TOL, floor),
        "a {a:?} vs {:?}",
        r.acceleration
    );
    let w = richardson(angular_rate(traj, t), H);
    prop_assert!(
        common::close(&w, &r.angular_velocity, TOL, floor),
        "w {w:?} vs {:?}",
        r.angular_velocity
    );
    let dw = richardson(central(|t| traj.at(t).angular_velocity, t), H);
    prop_assert!(
        common::close(&dw, &r.angular_acceleration, TOL, floor),
        "dw {dw:?} vs {:?}",
        r.angular_acceleration
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// Velocity, acceleration, angular velocity and angular acceleration are the exact
    /// derivatives of position, velocity, orientation and angular velocity.
    #[test]
    fn derivatives_match_finite_differences(t in 0.1..54.9f64) {
        derivatives_match(&CaseStudy::default(), t, 1e-12)?;
    }

    /// The path and orientation are docs/SPEC.md §3's formulas: `p_d = p_e0 + [cos(4 pi s) - 1,
    /// 0.4 sin(4 pi s), 6 s]`, `R_d R_e0^T = R_zyx((pi/5) s [1, 1, 1])` (world-frame increment),
    /// `s` the quintic of `t / 55`; the quaternion is unit.
    #[test]
    fn path_is_the_spec_formula(t in -5.0..65.0f64) {
        let traj = CaseStudy::default();
        let r = traj.at(t);
        let s = timing(t);
        let w = 4.0 * PI * s;
        let p = Vector3::new(1.0 + w.cos() - 1.0, 0.4 * w.sin(), 6.0 * s);
        prop_assert!(common::close(&r.position, &p, 1e-12, 1e-12), "{:?} vs {p:?}", r.position);
        let inc = rot(&traj, t) * r_e0().transpose();
        let expected = rotation_zyx(&Vector3::repeat(PI / 5.0 * s));
        prop_assert!((inc - expected).norm() < 1e-12, "{inc} vs {expected}");
        prop_assert!((r.orientation.into_inner().norm() - 1.0).abs() < 1e-14);
    }
}

/// A member of the figure-eight family.
fn lemniscate(ax: f64, ay: f64, turns: f64, climb: f64, rotation: f64) -> CaseStudy {
    CaseStudy::new(CaseStudyParams {
        shape: Shape::Lemniscate,
        amplitude_x: ax,
        amplitude_y: ay,
        turns,
        climb,
        rotation,
        ..CaseStudyParams::default()
    })
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// The figure eight's velocity, acceleration, angular velocity and angular acceleration are
    /// the exact derivatives, for any member of the family.
    #[test]
    fn lemniscate_derivatives_match_finite_differences(
        t in 0.1..54.9f64,
        ax in 0.2..2.0f64,
        ay in 0.2..2.0f64,
        turns in 0.5..3.0f64,
        climb in -2.0..4.0f64,
        rotation in -0.8..0.8f64,
    ) {
        derivatives_match(&lemniscate(ax, ay, turns, climb, rotation), t, 1e-11)?;
    }

    /// The figure eight is its formula: `p_e0 + [A_x sin(w s), A_y sin(2 w s), climb s]`, the
    /// orientation `R_zyx(rotation sin(w s) [1, 1, 1]) R_e0`.
    #[test]
    fn lemniscate_is_its_formula(t in -5.0..65.0f64) {
        let traj = lemniscate(1.5, 0.8, 2.0, 2.0, 0.5);
        let r = traj.at(t);
        let s = timing(t);
        let w = 4.0 * PI * s;
        let p = Vector3::new(1.0 + 1.5 * w.sin(), 0.8 * (2.0 * w).sin(), 2.0 * s);
        prop_assert!(common::close(&r.position, &p, 1e-12, 1e-12), "{:?} vs {p:?}", r.position);
        let inc = rot(&traj, t) * r_e0().transpose();
        let expected = rotation_zyx(&Vector3::repeat(0.5 * w.sin()));
        prop_assert!((inc - expected).norm() < 1e-12, "{inc} vs {expected}");
    }
}

/// The figure eight crosses itself at its start: it passes `p_e0 + [0, 0, climb s]` at every
/// half turn, spans `[-A_x, A_x]` and `[-A_y, A_y]`, and ends where it started but `climb` up,
/// with the orientation back at `R_e0`.
#[test]
fn lemniscate_extent_and_end() {
    let traj = lemniscate(1.5, 0.8, 2.0, 2.0, 0.5);
    let p0 = Vector3::from(traj.params().initial_position);
    let (mut lo, mut hi) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for k in 0..=60_000 {
        let p = traj.at(k as f64 * 1e-3).position - p0;
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    assert_relative_eq!(lo, Vector3::new(-1.5, -0.8, 0.0), epsilon = 1e-5);
    assert_relative_eq!(hi, Vector3::new(1.5, 0.8, 2.0), epsilon = 1e-5);
    let end = traj.at(60.0);
    assert_relative_eq!(
        end.position,
        p0 + Vector3::new(0.0, 0.0, 2.0),
        epsilon = 1e-12
    );
    assert!((rot(&traj, 60.0) - r_e0()).norm() < 1e-12);
    // The helix is the default and differs from the eight.
    assert_eq!(CaseStudyParams::default().shape, Shape::Helix);
    assert!((CaseStudy::default().at(10.0).position - traj.at(10.0).position).norm() > 0.1);
}

/// Start and end: at t <= 0 the initial pose at rest; at t >= 55 (the hover to 60 s)
/// `p_e0 + [0, 0, 6]` at rest with the total rotation `R_zyx(pi/5 [1,1,1]) R_e0`.
#[test]
fn boundary_conditions() {
    let traj = CaseStudy::default();
    let p0 = Vector3::from(traj.params().initial_position);
    assert_eq!(p0, Vector3::new(1.0, 0.0, 0.0));
    assert_eq!(traj.stop_time(), 60.0);
    let r_end = rotation_zyx(&Vector3::repeat(PI / 5.0)) * r_e0();
    for t in [-1.0, 0.0] {
        let r = traj.at(t);
        assert_eq!(r.position, p0);
        assert_eq!(r.velocity, Vector3::zeros());
        assert_eq!(r.acceleration, Vector3::zeros());
        assert_eq!(r.angular_velocity, Vector3::zeros());
        assert_eq!(r.angular_acceleration, Vector3::zeros());
        assert!(r.orientation.angle_to(&default_initial_orientation()) < 1e-12);
    }
    for t in [55.0, 56.0, 57.5, 59.99, 60.0] {
        let r = traj.at(t);
        assert_relative_eq!(
            r.position,
            p0 + Vector3::new(0.0, 0.0, 6.0),
            epsilon = 1e-14,
            max_relative = 1e-14
        );
        assert_eq!(r.velocity, Vector3::zeros());
        assert_eq!(r.acceleration, Vector3::zeros());
        assert_eq!(r.angular_velocity, Vector3::zeros());
        assert_eq!(r.angular_acceleration, Vector3::zeros());
        assert!((rot(&traj, t) - r_end).norm() < 1e-12);
    }
    // Continuity into the boundaries: the quintic's rate vanishes there to second order.
    for t in [1e-3, 55.0 - 1e-3] {
        let r = traj.at(t);
        assert!(r.velocity.norm() < 1e-6, "{:?}", r.velocity);
        assert!(r.angular_velocity.norm() < 1e-7);
    }
}

/// The default `R_e0` is the end effector's orientation at `q0` on a level vehicle with zero
/// yaw (docs/SPEC.md §3's initial state), and the reference starts there.
#[test]
fn initial_orientation_is_the_model_pose() {
    let model = common::default_model();
    let xi = common::initial_xi(&model);
    let pose = model.end_effector_pose(&xi).unwrap();
    assert!((pose.rotation - r_e0()).norm() < 1e-12);
    assert!((pose.translation - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
    let xi0 = aerial_arm_model::Vector11::from_fn(|i, _| if i >= 6 { Q0[i - 6] } else { 0.0 });
    assert!((model.end_effector_pose(&xi0).unwrap().rotation - r_e0()).norm() < 1e-12);
    assert!((rot(&CaseStudy::default(), 0.0) - r_e0()).norm() < 1e-12);
}

/// The extent of the helix: x spans [p0x - 2, p0x] = [-1, 1], y spans [-0.4, 0.4], z [0, 6].
#[test]
fn path_extent() {
    let traj = CaseStudy::default();
    let (mut lo, mut hi) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for k in 0..=60_000 {
        let p = traj.at(k as f64 * 1e-3).position;
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    assert_relative_eq!(lo, Vector3::new(-1.0, -0.4, 0.0), epsilon = 1e-6);
    assert_relative_eq!(hi, Vector3::new(1.0, 0.4, 6.0), epsilon = 1e-6);
}

/// The constructor rejects what would make the reference undefined.
#[test]
fn invalid_parameters_rejected() {
    let ok = CaseStudyParams::default();
    assert!(CaseStudy::new(ok.clone()).is_some());
    let cases: [fn(&mut CaseStudyParams); 5] = [
        |p| p.initial_orientation = [0.0; 4],
        |p| p.move_duration = 0.0,
        |p| p.move_duration = -1.0,
        |p| p.initial_position[1] = f64::NAN,
        |p| p.rotation = f64::INFINITY,
    ];
    for f in cases {
        let mut p = ok.clone();
        f(&mut p);
        assert!(CaseStudy::new(p.clone()).is_none(), "{p:?} accepted");
    }
    // A non-normalised quaternion is normalised.
    let mut p = ok.clone();
    p.initial_orientation = p.initial_orientation.map(|x| 3.0 * x);
    let t = CaseStudy::new(p).unwrap();
    assert!(
        t.at(0.0)
            .orientation
            .angle_to(&default_initial_orientation())
            < 1e-12
    );
}

/// `CaseStudy::params` gives back the parameters it was built with, not the defaults.
#[test]
fn params_are_the_ones_given() {
    let t = lemniscate(0.3, 0.2, 2.0, 0.1, 0.4);
    assert_eq!(t.params().shape, Shape::Lemniscate);
    assert_eq!(
        (
            t.params().amplitude_x,
            t.params().amplitude_y,
            t.params().turns
        ),
        (0.3, 0.2, 2.0)
    );
    assert_ne!(t.params(), &CaseStudyParams::default());
}
