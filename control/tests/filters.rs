//! The measurement filters (paper §5): the filtered differentiator `s / (tau s + 1)` and the
//! low-pass `1 / (tau s + 1)`, both backward Euler.

use aerial_arm_control::{FilteredDerivative, LowPass};
use approx::{assert_relative_eq, relative_eq};
use nalgebra::Vector3;
use proptest::prelude::*;

mod common;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// A ramp `x = c t`: the output is 0 at the first sample, then its error is exactly
    /// `c rho^k` with `rho = tau / (tau + h)` (the backward-Euler pole), so it converges to `c`:
    /// below 1e-9 relative after 50 time constants (while still e^-1-ish after one).
    #[test]
    fn filtered_derivative_of_ramp_converges_to_slope(
        c in common::vec3(100.0),
        tau in 0.005..0.1f64,
        h in 0.001..0.01f64,
    ) {
        prop_assume!(c.amin() > 1e-3);
        let mut f = FilteredDerivative::<3>::new(tau);
        let rho = tau / (tau + h);
        let n = (50.0 * tau / h).ceil() as usize;
        let mut y = Vector3::zeros();
        for k in 0..=n {
            y = f.update(&(c * (k as f64 * h)), h);
            let expected_err = if k == 0 { c } else { c * rho.powi(k as i32) };
            prop_assert!(
                common::close(&(c - y), &expected_err, 1e-9, 1e-12 * c.norm()),
                "k {k}: error {:?} vs {:?}", c - y, expected_err
            );
            if k as f64 * h <= tau {
                // Not converged yet within one time constant: the test below is not vacuous.
                prop_assert!((c - y).norm() > 0.3 * c.norm());
            }
        }
        prop_assert!(common::close(&y, &c, 1e-9, 0.0), "{y:?} vs {c:?}");
        prop_assert_eq!(f.output(), y);
    }

    /// Backward Euler of `tau y' + y = x'`: `tau (y_k - y_{k-1}) / h_k + y_k = (x_k - x_{k-1}) / h_k`
    /// for any input sequence and any (varying) sample intervals.
    #[test]
    fn filtered_derivative_is_backward_euler(
        xs in prop::collection::vec((common::vec3(10.0), 0.001..0.02f64), 2..40),
        tau in 0.001..0.2f64,
    ) {
        let mut f = FilteredDerivative::<3>::new(tau);
        let mut prev_x = xs[0].0;
        let mut prev_y = f.update(&prev_x, xs[0].1);
        prop_assert_eq!(prev_y, Vector3::zeros());
        for (x, h) in &xs[1..] {
            let y = f.update(x, *h);
            let lhs = (y - prev_y) * (tau / h) + y;
            let rhs = (x - prev_x) / *h;
            let scale = y.norm() * tau / h + prev_y.norm() * tau / h + rhs.norm();
            prop_assert!((lhs - rhs).norm() <= 1e-12 * scale + 1e-300, "{lhs:?} vs {rhs:?}");
            prev_x = *x;
            prev_y = y;
        }
    }

    /// Backward Euler of `tau y' + y = x`: `tau (y_k - y_{k-1}) / h_k + y_k = x_k`; the first
    /// output is the first input.
    #[test]
    fn low_pass_is_backward_euler(
        xs in prop::collection::vec((common::vec3(10.0), 0.001..0.02f64), 2..40),
        tau in 0.001..0.2f64,
    ) {
        let mut f = LowPass::<3>::new(tau);
        let mut prev_y = f.update(&xs[0].0, xs[0].1);
        prop_assert_eq!(prev_y, xs[0].0);
        for (x, h) in &xs[1..] {
            let y = f.update(x, *h);
            let lhs = (y - prev_y) * (tau / h) + y;
            let scale = (y.norm() + prev_y.norm()) * tau / h + x.norm();
            prop_assert!((lhs - x).norm() <= 1e-12 * scale, "{lhs:?} vs {x:?}");
            prev_y = y;
        }
    }

    /// A low-pass started at `x0` and fed a constant `x1` approaches it as
    /// `x1 + (x0 - x1) rho^k`: within 1e-9 relative after 50 time constants.
    #[test]
    fn low_pass_of_constant_converges(
        x0 in common::vec3(10.0),
        x1 in common::vec3(10.0),
        tau in 0.005..0.1f64,
        h in 0.001..0.01f64,
    ) {
        prop_assume!((x1 - x0).norm() > 1e-3 && x1.norm() > 1e-3);
        let mut f = LowPass::<3>::new(tau);
        f.update(&x0, h);
        let rho = tau / (tau + h);
        let n = (50.0 * tau / h).ceil() as usize;
        let mut y = x0;
        for k in 1..=n {
            y = f.update(&x1, h);
            let expected = x1 + (x0 - x1) * rho.powi(k as i32);
            prop_assert!(common::close(&y, &expected, 1e-12, 1e-12 * (x0 - x1).norm()));
        }
        prop_assert!((y - x1).norm() <= 1e-9 * x1.norm().max((x0 - x1).norm()), "{y:?} vs {x1:?}");
    }

    /// After `reset_to(x, r)` a ramp of slope `r` from `x` is differentiated exactly: the
    /// filter's state is the previous sample and the rate.
    #[test]
    fn filtered_derivative_reset_to_continues_ramp(
        x in common::vec3(10.0),
        r in common::vec3(10.0),
        tau in 0.005..0.1f64,
        h in 0.001..0.01f64,
    ) {
        let mut f = FilteredDerivative::<3>::new(tau);
        f.update(&(x * 3.0), h);
        f.update(&(-x), h);
        f.reset_to(&x, &r);
        prop_assert_eq!(f.output(), r);
        for k in 1..20 {
            let y = f.update(&(x + r * (k as f64 * h)), h);
            prop_assert!(common::close(&y, &r, 1e-9, 1e-9), "{y:?} vs {r:?}");
        }
    }
}

/// One step by hand, `tau = 0.03 s`, `h = 0.004 s`: the first sample gives 0, the second
/// `(x1 - x0) / (tau + h)`, the third `(tau y1 + x2 - x1) / (tau + h)`.
#[test]
fn filtered_derivative_by_hand() {
    let (tau, h) = (0.03, 0.004);
    let mut f = FilteredDerivative::<3>::new(tau);
    let x0 = Vector3::new(1.0, 2.0, 3.0);
    let x1 = Vector3::new(1.5, 1.0, 3.0);
    let x2 = Vector3::new(2.0, 1.0, 2.0);
    assert_eq!(f.update(&x0, h), Vector3::zeros());
    let y1 = f.update(&x1, h);
    // (0.5, -1, 0) / 0.034
    assert_relative_eq!(
        y1,
        Vector3::new(0.5, -1.0, 0.0) / 0.034,
        max_relative = 1e-15
    );
    assert_relative_eq!(y1.x, 14.705_882_352_941_176, max_relative = 1e-15);
    let y2 = f.update(&x2, h);
    // (tau y1 + (x2 - x1)) / (tau + h), with y1 = (0.5, -1, 0) / 0.034 and x2 - x1 = (0.5, 0, -1).
    let expected = Vector3::new(
        (0.03 * (0.5 / 0.034) + 0.5) / 0.034,
        (0.03 * (-1.0 / 0.034) + 0.0) / 0.034,
        (0.03 * 0.0 - 1.0) / 0.034,
    );
    assert_relative_eq!(y2, expected, max_relative = 1e-14);
    assert!(relative_eq!(
        y2.x,
        27.681_660_899_653_98,
        max_relative = 1e-13
    ));
}

/// The state accessors (used to linearise the closed loop): `previous`/`output` read what
/// `reset_to` wrote, and a filter restored from them continues exactly as the original.
#[test]
fn state_accessors_round_trip() {
    let h = 0.004;
    let mut d = FilteredDerivative::<3>::new(0.03);
    assert_eq!(d.previous(), None);
    d.update(&Vector3::new(1.0, 2.0, 3.0), h);
    d.update(&Vector3::new(1.5, 1.0, 3.0), h);
    let mut copy = FilteredDerivative::<3>::new(0.03);
    copy.reset_to(&d.previous().unwrap(), &d.output());
    let x = Vector3::new(2.0, 0.0, 3.5);
    assert_eq!(copy.update(&x, h), d.update(&x, h));

    let mut lp = LowPass::<3>::new(0.02);
    assert_eq!(lp.output(), None);
    lp.update(&Vector3::new(1.0, -1.0, 0.5), h);
    lp.update(&Vector3::new(2.0, 0.0, 0.5), h);
    let mut copy = LowPass::<3>::new(0.02);
    copy.reset_to(&lp.output().unwrap());
    assert_eq!(copy.output(), lp.output());
    assert_eq!(copy.update(&x, h), lp.update(&x, h));
}

/// `is_finite` of each filter is false when any one part of its state is not finite (the time
/// constant, the output, the previous sample), each alone, and true for a finite state before
/// and after samples.
#[test]
fn is_finite_sees_each_part_of_the_state() {
    let (x, nan) = (
        Vector3::new(1.0, 2.0, 3.0),
        Vector3::new(0.0, f64::NAN, 0.0),
    );
    let mut d = FilteredDerivative::<3>::new(0.03);
    assert!(d.is_finite());
    d.update(&x, 0.004);
    d.update(&(x * 2.0), 0.004);
    assert!(d.is_finite());
    assert!(!FilteredDerivative::<3>::new(f64::NAN).is_finite());
    assert!(!FilteredDerivative::<3>::new(f64::INFINITY).is_finite());
    let mut out_bad = FilteredDerivative::<3>::new(0.03);
    out_bad.reset_to(&x, &nan);
    assert!(!out_bad.is_finite());
    let mut prev_bad = FilteredDerivative::<3>::new(0.03);
    prev_bad.reset_to(&nan, &x);
    assert!(!prev_bad.is_finite());
    let mut fine = FilteredDerivative::<3>::new(0.03);
    fine.reset_to(&x, &x);
    assert!(fine.is_finite());

    let mut lp = LowPass::<3>::new(0.02);
    assert!(lp.is_finite());
    lp.update(&x, 0.004);
    assert!(lp.is_finite());
    assert!(!LowPass::<3>::new(f64::NAN).is_finite());
    let mut lp_bad = LowPass::<3>::new(0.02);
    lp_bad.reset_to(&nan);
    assert!(!lp_bad.is_finite());
}
