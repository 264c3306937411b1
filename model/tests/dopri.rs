//! The Dormand-Prince 5(4) integrator against closed-form solutions: it lands exactly on the
//! end of the interval, its global error follows the tolerance (halving the tolerance's exponent
//! shrinks the error in proportion), it is fifth order with a fixed step, and it reports a
//! failing right-hand side or an unreachable tolerance instead of returning a wrong state.

use aerial_arm_model::{Dopri5, IntegrationError, Tolerance};
use nalgebra::{SVector, Vector2};

/// y'' = -w^2 y as a first-order system: y(t) = (cos wt, -w sin wt) from (1, 0).
fn oscillator(w: f64) -> impl FnMut(f64, &Vector2<f64>) -> Result<Vector2<f64>, ()> {
    move |_, y| Ok(Vector2::new(y[1], -w * w * y[0]))
}

fn tol<const N: usize>(relative: f64) -> Tolerance<N> {
    Tolerance {
        relative,
        floor: SVector::repeat(1.0),
    }
}

/// Global error at t = 10 s over 50 calls of 0.2 s each (as a master's communication steps).
fn error_at(relative: f64) -> (f64, usize) {
    let w = 3.0;
    let mut y = Vector2::new(1.0, 0.0);
    let mut integrator = Dopri5::new(1.0, 10_000);
    let mut t = 0.0;
    for k in 1..=50 {
        let t1 = 0.2 * k as f64;
        integrator
            .integrate(t, t1, &mut y, &tol(relative), oscillator(w))
            .unwrap();
        t = t1;
    }
    let exact = Vector2::new((w * t).cos(), -w * (w * t).sin());
    ((y - exact).amax(), integrator.stats.evaluations)
}

#[test]
fn global_error_follows_the_tolerance() {
    let (e6, n6) = error_at(1e-6);
    let (e9, n9) = error_at(1e-9);
    // The global error is a modest multiple of the tolerance (30 periods: error accumulates).
    assert!(e6 < 1e-6 * 100.0, "tol 1e-6: error {e6:e}");
    assert!(e9 < 1e-9 * 100.0, "tol 1e-9: error {e9:e}");
    // Tolerance proportionality: 1000 times tighter gives at least 100 times smaller errors,
    // and costs more evaluations (a step controller that ignores the tolerance fails both).
    assert!(e9 < e6 / 100.0, "errors {e6:e} -> {e9:e}");
    assert!(n9 > n6, "evaluations {n6} -> {n9}");
}

#[test]
fn lands_exactly_on_the_end_point() {
    let mut y = Vector2::new(1.0, 0.0);
    let mut integrator = Dopri5::new(1.0, 10_000);
    let mut seen = Vec::new();
    let t1 = 0.3;
    integrator
        .integrate(0.0, t1, &mut y, &tol(1e-8), |t, y| {
            seen.push(t);
            oscillator(2.0)(t, y)
        })
        .unwrap();
    assert!(seen.iter().all(|&t| (0.0..=t1).contains(&t)), "{seen:?}");
    assert_eq!(seen.iter().cloned().fold(0.0, f64::max), t1);
}

/// The order observed with fixed steps: the global errors `error(h)` at h = 0.02 and 0.01.
fn observed_order(error: impl Fn(f64) -> f64) -> (f64, f64, f64) {
    let (e1, e2) = (error(0.02), error(0.01));
    ((e1 / e2).log2(), e1, e2)
}

/// With the error control made inactive (huge tolerance) and a fixed maximum step, halving the
/// step divides the error by ~2^5: the pair's propagated solution is fifth order.
#[test]
fn fifth_order_with_fixed_steps() {
    let run = |h: f64| {
        let mut y = Vector2::new(1.0, 0.0);
        let mut integrator = Dopri5::new(h, 1_000_000);
        integrator.next_step = h;
        integrator
            .integrate(0.0, 2.0, &mut y, &tol(1e3), oscillator(3.0))
            .unwrap();
        (y - Vector2::new(6.0f64.cos(), -3.0 * 6.0f64.sin())).amax()
    };
    let (order, e1, e2) = observed_order(run);
    assert!(
        (4.6..5.6).contains(&order),
        "observed order {order} ({e1:e}, {e2:e})"
    );
}

/// The same for a right-hand side that depends on the time as well as on the state,
/// y' = t y (y(t) = exp(t^2 / 2) from y(0) = 1): the nodes c_i of the tableau matter only
/// there (the plant's own right-hand side holds its inputs over a step and ignores t).
#[test]
fn fifth_order_for_a_time_dependent_right_hand_side() {
    let run = |h: f64| {
        let mut y = SVector::<f64, 1>::new(1.0);
        let mut integrator = Dopri5::new(h, 1_000_000);
        integrator.next_step = h;
        integrator
            .integrate(0.0, 2.0, &mut y, &tol(1e3), |t, y| {
                Ok::<_, ()>(SVector::<f64, 1>::new(t * y[0]))
            })
            .unwrap();
        (y[0] - 2.0f64.exp()).abs()
    };
    let (order, e1, e2) = observed_order(run);
    assert!(
        (4.6..5.6).contains(&order),
        "observed order {order} ({e1:e}, {e2:e})"
    );
}

/// A call starts with the step size the previous one ended with: it costs one evaluation at its
/// start (the inputs may have changed) and six per step. After `restart`, and in the first
/// call, Hairer's starting-step estimate costs one more.
#[test]
fn the_step_size_carries_over_between_calls_until_restart() {
    let mut integrator = Dopri5::new(1.0, 10_000);
    let mut y = Vector2::new(1.0, 0.0);
    let mut call = |integrator: &mut Dopri5<2>, t0: f64| {
        let before = integrator.stats;
        integrator
            .integrate(t0, t0 + 0.2, &mut y, &tol(1e-8), oscillator(3.0))
            .unwrap();
        let steps = integrator.stats.accepted + integrator.stats.rejected
            - before.accepted
            - before.rejected;
        assert!(integrator.next_step > 0.0);
        (integrator.stats.evaluations - before.evaluations, steps)
    };
    let (evaluations, steps) = call(&mut integrator, 0.0);
    assert_eq!(evaluations, 2 + 6 * steps, "first call");
    for k in 1..4 {
        let (evaluations, steps) = call(&mut integrator, 0.2 * k as f64);
        assert_eq!(
            evaluations,
            1 + 6 * steps,
            "call {k}: the step size carried over"
        );
    }
    integrator.restart();
    assert_eq!(integrator.next_step, 0.0);
    let (evaluations, steps) = call(&mut integrator, 0.8);
    assert_eq!(evaluations, 2 + 6 * steps, "after restart");
}

/// A call that runs out of steps still counts what it evaluated: 2 + 6 per step (the first
/// call, with its starting-step estimate), and says where it stopped.
#[test]
fn too_many_steps_is_an_error_that_keeps_the_counts() {
    let mut y = Vector2::new(1.0, 0.0);
    let mut integrator = Dopri5::new(0.01, 3);
    let r = integrator.integrate(0.0, 1.0, &mut y, &tol(1e-6), oscillator(3.0));
    match r {
        Err(IntegrationError::TooManySteps {
            max_steps,
            start,
            end,
            time,
        }) => {
            assert_eq!((max_steps, start, end), (3, 0.0, 1.0));
            assert!(time > 0.0 && time <= 0.03 + 1e-12, "{time}");
        }
        other => panic!("expected TooManySteps, got {other:?}"),
    }
    let s = integrator.stats;
    assert_eq!(s.accepted + s.rejected, 3, "{s:?}");
    assert_eq!(s.evaluations, 2 + 6 * 3, "{s:?}");
}

/// A step that fails the tolerance is rejected, retried shorter and counted: a first step of
/// 1 s on the oscillator (period 2.1 s) at 1e-10 cannot pass.
#[test]
fn rejected_steps_are_retried_and_counted() {
    let mut y = Vector2::new(1.0, 0.0);
    let mut integrator = Dopri5::new(1.0, 10_000);
    integrator.next_step = 1.0;
    integrator
        .integrate(0.0, 1.0, &mut y, &tol(1e-10), oscillator(3.0))
        .unwrap();
    let s = integrator.stats;
    assert!(s.rejected >= 1 && s.accepted > s.rejected, "{s:?}");
    // No starting-step estimate (a step size was given): 1 + 6 evaluations a step.
    assert_eq!(s.evaluations, 1 + 6 * (s.accepted + s.rejected), "{s:?}");
    assert!((y - Vector2::new(3.0f64.cos(), -3.0 * 3.0f64.sin())).amax() < 1e-8);
}

/// y' = y^2 from y(0) = 1/100 blows up at t = 100 s, where one ulp of the time is 1.4e-14 s:
/// the step size must be refused as too small at the threshold 16 eps |t| (3.6e-13 s), close
/// to the singularity, and not at a smaller one (where steps no longer advance the time).
#[test]
fn a_blow_up_far_from_t_0_ends_on_a_step_too_small() {
    let mut y = SVector::<f64, 1>::new(0.01);
    let mut integrator = Dopri5::new(1.0, 1_000_000);
    let mut calls = 0;
    let r = integrator.integrate(0.0, 200.0, &mut y, &tol(1e-8), |_, y| {
        calls += 1;
        Ok::<_, ()>(SVector::<f64, 1>::new(y[0] * y[0]))
    });
    // The failed call's evaluations count.
    assert_eq!(integrator.stats.evaluations, calls);
    match r {
        Err(IntegrationError::StepTooSmall { time, step }) => {
            // The numerical solution's singularity lies within the tolerance's reach of 100 s.
            assert!((99.9..100.001).contains(&time), "{time}");
            // Refused at the first step below the threshold: a step shrinks by at most 5 times
            // (facmin 0.2), so it is within 5 times the threshold.
            let threshold = 16.0 * f64::EPSILON * time;
            assert!(
                step > 0.2 * threshold * (1.0 - 1e-9) && step <= threshold,
                "{step:e} against {threshold:e}"
            );
        }
        other => panic!("expected StepTooSmall, got {other:?}"),
    }
}

/// A right-hand side that fails ends the call with its error and the time it failed at; the
/// evaluations up to it, the failed one too, count.
#[test]
fn a_failing_right_hand_side_ends_the_call_and_its_evaluations_count() {
    let mut y = Vector2::new(1.0, 0.0);
    let mut integrator = Dopri5::new(0.01, 10_000);
    let mut calls = 0;
    let mut last = 0.0;
    let r = integrator.integrate(0.0, 1.0, &mut y, &tol(1e-6), |t, y| {
        calls += 1;
        last = t;
        if calls == 40 {
            Err("no")
        } else {
            Ok(Vector2::new(y[1], -9.0 * y[0]))
        }
    });
    match r {
        Err(IntegrationError::Rhs { time, source }) => {
            assert_eq!((time, source), (last, "no"));
        }
        other => panic!("expected Rhs, got {other:?}"),
    }
    assert_eq!(integrator.stats.evaluations, 40);
}

/// The error norm is a root mean square over the components (Hairer's (II.4.11)): N identical
/// copies of one equation take exactly the steps that one copy takes.
#[test]
fn identical_components_take_the_steps_of_one() {
    fn run<const N: usize>() -> (usize, usize, usize, f64) {
        let mut y = SVector::<f64, N>::repeat(1.0);
        let mut integrator = Dopri5::new(1.0, 10_000);
        integrator
            .integrate(0.0, 3.0, &mut y, &tol(1e-9), |_, y| {
                Ok::<_, ()>(y.map(|x| -x * (1.0 + x * x)))
            })
            .unwrap();
        let s = integrator.stats;
        (s.accepted, s.rejected, s.evaluations, y[N - 1])
    }
    // The same steps; the state to rounding (the mean of N equal squares is not always
    // bit-equal to one square).
    let one = run::<1>();
    for many in [run::<4>(), run::<7>()] {
        assert_eq!((many.0, many.1, many.2), (one.0, one.1, one.2));
        assert!(
            (many.3 - one.3).abs() <= 1e-14 * one.3.abs(),
            "{many:?} {one:?}"
        );
    }
}

/// A step whose result overflows (y' = 1e308 from 1.7e308: after 0.1 s the state is past
/// f64::MAX) is rejected like any failing step, whatever its error estimate (here finite: the
/// stages are all equal): the call ends in an error, never with an infinite state.
#[test]
fn a_step_that_overflows_the_state_is_never_accepted() {
    let mut y = SVector::<f64, 1>::new(1.7e308);
    let mut integrator = Dopri5::new(1.0, 100_000);
    let r = integrator.integrate(0.0, 1.0, &mut y, &tol(1e-6), |_, _| {
        Ok::<_, ()>(SVector::<f64, 1>::new(1e308))
    });
    assert!(r.is_err(), "{r:?}, y = {y:?}");
    assert!(y[0].is_finite(), "{y:?}");
}

/// The first call's step size is Hairer's starting step (Hairer, Norsett & Wanner, Solving
/// ODEs I, §II.4, "Starting Step Size", steps a-f), recomputed here from the book with the
/// integrator's scaling `relative * max(|y0_i|, floor_i)`: the evaluation after the one at t0
/// is the probe at t0 + h0, the next the first stage at t0 + h / 5.
#[test]
fn the_first_step_is_hairers_starting_step() {
    fn book(y0: Vector2<f64>, f: impl Fn(&Vector2<f64>) -> Vector2<f64>, rel: f64) -> (f64, f64) {
        let sc = y0.map(|y| rel * y.abs().max(1.0));
        let norm = |v: Vector2<f64>| (v.component_div(&sc).norm_squared() / 2.0).sqrt();
        let f0 = f(&y0);
        let (d0, d1) = (norm(y0), norm(f0));
        // (a), (b)
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        // (c), (d)
        let d2 = norm(f(&(y0 + f0 * h0)) - f0) / h0;
        // (e), with the exponent 1 / 5 of Hairer's dopri5.f (HINIT, IORD = 5)
        let h1 = if d1.max(d2) <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(1.0 / 5.0)
        };
        // (f)
        (h0, (100.0 * h0).min(h1))
    }
    let w = 3.0;
    let osc = move |y: &Vector2<f64>| Vector2::new(y[1], -w * w * y[0]);
    // Nonlinear (Duffing): the probe's direction y0 + h0 f0 matters to d2.
    let duffing = move |y: &Vector2<f64>| Vector2::new(y[1], -w * w * y[0] - y[0].powi(3));
    let forced = move |y: &Vector2<f64>| Vector2::new(y[1] + 1.0, -w * w * y[0]);
    let constant = |_: &Vector2<f64>| Vector2::new(1e-5, 1e-5);
    let still = |_: &Vector2<f64>| Vector2::zeros();
    type Rhs<'a> = &'a dyn Fn(&Vector2<f64>) -> Vector2<f64>;
    // (y0, f, relative tolerance)
    let cases: [(Vector2<f64>, Rhs, f64); 7] = [
        (Vector2::new(1.0, 0.0), &osc, 1e-6),
        (Vector2::new(40.0, -2.0), &osc, 1e-6),
        (Vector2::new(4.0, -2.0), &duffing, 1e-6),
        // y0 = 0 (d0 = 0): h0 = 1e-6 whatever f0 is.
        (Vector2::zeros(), &forced, 1e-6),
        // d0 = 1e-5 exactly (sqrt(x^2) = |x| in IEEE arithmetic): not below the threshold.
        (Vector2::new(1e-5, 1e-5), &osc, 1.0),
        // d1 = 1e-5 exactly: not below the threshold either (h0 = 500 s).
        (Vector2::new(0.5, 0.5), &constant, 1.0),
        // f = 0 (d1 = d2 = 0): h1 = max(1e-6, 1e-3 h0).
        (Vector2::new(1.0, 2.0), &still, 1e-6),
    ];
    for (y0, f, rel) in cases {
        let (h0, h) = book(y0, f, rel);
        let mut y = y0;
        let mut seen = Vec::new();
        Dopri5::new(1e6, 100_000)
            .integrate(0.0, 1e3, &mut y, &tol(rel), |t, y| {
                if seen.len() < 3 {
                    seen.push(t);
                }
                Ok::<_, ()>(f(y))
            })
            .unwrap();
        assert_eq!(seen[0], 0.0);
        assert!(
            (seen[1] - h0).abs() <= 1e-12 * h0,
            "y0 {y0:?}: probe at {} for h0 = {h0}",
            seen[1]
        );
        assert!(
            (seen[2] - h / 5.0).abs() <= 1e-12 * h,
            "y0 {y0:?}: first stage at {} for h = {h}",
            seen[2]
        );
    }
}

#[test]
fn rhs_errors_are_reported_with_the_time() {
    let mut y = Vector2::new(1.0, 0.0);
    let mut integrator = Dopri5::new(1.0, 10_000);
    let r = integrator.integrate(0.0, 1.0, &mut y, &tol(1e-8), |t, y| {
        if t > 0.5 {
            Err("boom")
        } else {
            oscillator(1.0)(t, y).map_err(|_| "no")
        }
    });
    match r {
        Err(IntegrationError::Rhs { time, source }) => {
            assert!(time > 0.5 && time <= 1.0, "{time}");
            assert_eq!(source, "boom");
        }
        other => panic!("expected an Rhs error, got {other:?}"),
    }
}

/// A solution that blows up in finite time (y' = y^2, y(0) = 1, singular at t = 1): the step
/// controller cannot follow it past the singularity and says so, never returning a value.
#[test]
fn finite_time_blow_up_is_an_error() {
    let mut y = SVector::<f64, 1>::new(1.0);
    let mut integrator = Dopri5::new(1.0, 100_000);
    let r = integrator.integrate(0.0, 2.0, &mut y, &tol(1e-8), |_, y| {
        Ok::<_, ()>(SVector::<f64, 1>::new(y[0] * y[0]))
    });
    assert!(
        matches!(r, Err(IntegrationError::StepTooSmall { time, .. } | IntegrationError::TooManySteps { time, .. }) if time < 1.0 + 1e-6),
        "{r:?}"
    );
}
