//! The thrust and roll/pitch references (22)-(25) and the yaw-error wrap.

mod common;

use std::f64::consts::{FRAC_PI_4, PI, TAU};

use aerial_arm_control::{thrust_and_tilt, thrust_vector, wrap_angle};
use approx::relative_eq;
use nalgebra::Vector3;
use proptest::prelude::*;

/// Any finite `f64`, both signs, from subnormal to `f64::MAX`.
fn finite() -> impl Strategy<Value = f64> {
    use prop::num::f64::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Eqs. (23)-(25) invert (22): `f_z` to 1e-12 relative, the angles to 1e-12 relative to
    /// `max(|angle|, 1 rad)` (an angle's absolute rounding does not shrink with the angle).
    #[test]
    fn tilt_inverts_thrust_vector(
        psi in -PI..PI,
        theta in -1.4..1.4f64,
        phi in -1.4..1.4f64,
        fz in 0.1..100.0f64,
    ) {
        let u = thrust_vector(fz, psi, theta, phi);
        let (f, th, ph) = thrust_and_tilt(&u, psi);
        prop_assert!(relative_eq!(f, fz, epsilon = 0.0, max_relative = 1e-12), "{f} vs {fz}");
        prop_assert!(relative_eq!(th, theta, epsilon = 1e-12, max_relative = 1e-12), "{th} vs {theta}");
        prop_assert!(relative_eq!(ph, phi, epsilon = 1e-12, max_relative = 1e-12), "{ph} vs {phi}");
    }

    /// For any yaw and any non-zero force (even pointing down), the references point the thrust
    /// exactly along `u_f`: `thrust_vector(thrust_and_tilt(u_f, psi), psi) = u_f`.
    #[test]
    fn tilt_points_thrust_along_any_force(u in common::vec3(100.0), psi in -PI..PI) {
        prop_assume!(u.norm() > 1e-3);
        let (f, th, ph) = thrust_and_tilt(&u, psi);
        let back = thrust_vector(f, psi, th, ph);
        prop_assert!(common::close(&back, &u, 1e-12, 0.0), "{back:?} vs {u:?}");
        prop_assert!(th.abs() <= PI && ph.abs() <= PI / 2.0);
    }

    /// The zero force gives the documented zeros (Remark 1: the caller flags the vanishing
    /// thrust), at any yaw and for both signed zeros.
    #[test]
    fn zero_force_gives_zeros(psi in -PI..PI, signs in prop::array::uniform3(any::<bool>())) {
        let z = |s: bool| if s { -0.0 } else { 0.0 };
        let u = Vector3::new(z(signs[0]), z(signs[1]), z(signs[2]));
        prop_assert_eq!(thrust_and_tilt(&u, psi), (0.0, 0.0, 0.0));
    }

    /// The arcsin clamp: no NaN for any finite force of physical size (|u_f| up to 1e150 N,
    /// down to subnormal elements) at any yaw. (Beyond ~1e154 N see the ignored test below.)
    #[test]
    fn tilt_never_nan_physical_range(
        e in prop::array::uniform3(-150.0..150.0f64),
        m in prop::array::uniform3(-1.0..1.0f64),
        psi in -10.0..10.0f64,
    ) {
        let u = Vector3::new(m[0] * 10f64.powf(e[0]), m[1] * 10f64.powf(e[1]), m[2] * 10f64.powf(e[2]));
        let (f, th, ph) = thrust_and_tilt(&u, psi);
        prop_assert!(!f.is_nan() && !th.is_nan() && !ph.is_nan(), "{u:?} -> {f} {th} {ph}");
        prop_assert!(ph.abs() <= PI / 2.0);
    }

    /// `wrap_angle` lands in (-pi, pi] and differs from its input by a whole number of turns.
    #[test]
    fn wrap_angle_range_and_turns(a in -100.0..100.0f64) {
        let w = wrap_angle(a);
        prop_assert!(w > -PI && w <= PI, "{w}");
        let turns = (a - w) / TAU;
        prop_assert!((turns - turns.round()).abs() < 1e-12, "{a} -> {w}");
    }
}

/// The sign conventions of (22) with `R_b = Rz Ry Rx`: at zero yaw a positive pitch tilts the
/// thrust toward +x, a positive roll toward -y; a yaw of pi/2 turns the pitch direction to +y.
#[test]
fn thrust_vector_conventions() {
    let t = 0.3f64;
    let u = thrust_vector(2.0, 0.0, t, 0.0);
    assert!(common::close(
        &u,
        &(Vector3::new(t.sin(), 0.0, t.cos()) * 2.0),
        1e-15,
        0.0
    ));
    let u = thrust_vector(2.0, 0.0, 0.0, t);
    assert!(common::close(
        &u,
        &(Vector3::new(0.0, -t.sin(), t.cos()) * 2.0),
        1e-15,
        0.0
    ));
    let u = thrust_vector(2.0, PI / 2.0, t, 0.0);
    assert!(common::close(
        &u,
        &(Vector3::new(0.0, t.sin(), t.cos()) * 2.0),
        1e-15,
        1e-16
    ));
    assert_eq!(wrap_angle(-PI), PI);
    assert_eq!(wrap_angle(PI), PI);
}

/// The arcsin argument of (25) is `(u_x s_psi - u_y c_psi) / ||u_f||`; for finite forces near
/// `f64::MAX` both the numerator and `||u_f||` overflow to infinity and `inf / inf` is NaN,
/// which the clamp passes through. (For |u_f| > ~1e154 N the norm alone overflows and phi comes
/// out 0 instead of the right angle.)
#[test]
// Regression: huge finite forces used to overflow to NaN.
fn tilt_never_nan_for_any_finite_force() {
    let (f, th, ph) = thrust_and_tilt(&Vector3::new(f64::MAX, -f64::MAX, 0.0), FRAC_PI_4);
    assert!(!f.is_nan() && !th.is_nan() && !ph.is_nan(), "{f} {th} {ph}");
    // Also over random finite forces of any magnitude.
    let mut runner = proptest::test_runner::TestRunner::default();
    runner
        .run(&(prop::array::uniform3(finite()), -PI..PI), |(u, psi)| {
            let (f, th, ph) = thrust_and_tilt(&Vector3::from(u), psi);
            prop_assert!(!f.is_nan() && !th.is_nan() && !ph.is_nan());
            Ok(())
        })
        .unwrap();
}
