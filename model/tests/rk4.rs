//! The classical fourth-order Runge-Kutta step (`aerial_arm_model::rk4`, Hairer, Norsett &
//! Wanner, Solving ODEs I, Table II.1.2) against a closed-form solution whose right-hand side
//! depends on the time as well as on the state, y' = t y (y(t) = exp(t^2 / 2) from y(0) = 1):
//! the stage times t + h/2 and t + h matter only there (the plant holds its inputs over a step).

use aerial_arm_model::rk4;
use nalgebra::SVector;

/// Global error at t = 2 s with fixed steps of `h`.
fn error(h: f64) -> f64 {
    let n = (2.0 / h).round() as usize;
    let mut y = SVector::<f64, 1>::new(1.0);
    for k in 0..n {
        y = rk4(k as f64 * h, &y, h, |t, y| {
            Ok::<_, ()>(SVector::<f64, 1>::new(t * y[0]))
        })
        .unwrap();
    }
    (y[0] - 2.0f64.exp()).abs()
}

#[test]
fn fourth_order_for_a_time_dependent_right_hand_side() {
    let (e1, e2) = (error(0.02), error(0.01));
    let order = (e1 / e2).log2();
    assert!(
        (3.6..4.4).contains(&order),
        "observed order {order} ({e1:e}, {e2:e})"
    );
    assert!(e2 < 1e-7, "{e2:e}");
}
