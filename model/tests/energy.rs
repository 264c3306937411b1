//! Energy conservation of the unforced system (u = 0, d = 0): the RK4 drift of the total energy
//! must shrink as dt^4. Testing the order, not a fixed threshold, catches both a wrong model
//! (M, C, g inconsistent: the drift does not vanish with dt) and a wrong integrator.

use aerial_arm_model::{Model, Params, Q0, State, Vector11};

/// |E(T) - E(0)| (J) after integrating for `horizon` seconds with step `dt`.
fn energy_drift(model: &Model, x0: &State, horizon: f64, dt: f64) -> f64 {
    let zero = Vector11::zeros();
    let e0 = model.energy(&x0.xi, &x0.xi_dot).unwrap();
    let steps = (horizon / dt).round() as usize;
    let mut x = *x0;
    for _ in 0..steps {
        x = model.rk4_step(&x, &zero, &zero, dt).unwrap();
    }
    (model.energy(&x.xi, &x.xi_dot).unwrap() - e0).abs()
}

/// A tumbling, falling system with every joint moving: all Coriolis couplings are excited.
fn tumbling_state(seed: u64) -> State {
    // A small deterministic generator is enough to vary the start between cases.
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let mut xi = Vector11::zeros();
    let mut v = Vector11::zeros();
    for k in 0..3 {
        xi[k] = next();
        v[k] = next();
    }
    for k in 3..6 {
        xi[k] = 0.3 * next();
        v[k] = 1.5 * next();
    }
    for k in 0..5 {
        xi[6 + k] = Q0[k] + 0.5 * next();
        v[6 + k] = 3.0 * next();
    }
    State { xi, xi_dot: v }
}

#[test]
fn rk4_energy_drift_is_fourth_order() {
    let model = Model::new(Params::default()).unwrap();
    for seed in 0..4 {
        let x0 = tumbling_state(seed);
        let dts = [4e-3, 2e-3, 1e-3];
        let drift: Vec<f64> = dts
            .iter()
            .map(|&dt| energy_drift(&model, &x0, 0.4, dt))
            .collect();
        let orders: Vec<f64> = drift.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        eprintln!("seed {seed}: drift {drift:?} J, observed orders {orders:.2?}");
        // The drift must be well above round-off for the order to mean anything.
        assert!(
            drift[2] > 1e-13,
            "drift {drift:?} at round-off: excite the system more"
        );
        for p in &orders {
            assert!(
                (3.5..=4.6).contains(p),
                "seed {seed}: energy drift order {p:.2} is not 4 (drifts {drift:?})"
            );
        }
    }
}
