//! The RBF network's input (issue 13): the configuration input reads the joints and the tilt
//! and nothing else, its centres cover the operating region, and it can represent the
//! uncertainty the adaptive term exists for, where the vehicle-position input cannot.

mod common;

use aerial_arm_control::{
    CONFIGURATION_INPUTS, ConfigurationRbf, ControllerConfig, RbfConfig, RbfInput,
};
use aerial_arm_model::{Model, NDOF, Params, Q0, Vector11};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

fn basis(rbf: &RbfConfig, xi: &Vector11) -> Vec<f64> {
    let mut out = vec![f64::NAN; rbf.basis_len()];
    rbf.evaluate(xi, &mut out);
    out
}

/// The default preset's RBF set with the given input, radial functions and bias term on.
fn network(input: RbfInput) -> RbfConfig {
    let mut rbf = ControllerConfig::default().rbf;
    rbf.input = input;
    rbf.radial = true;
    rbf.bias_term = true;
    rbf
}

/// A deterministic point of the unit cube (a Halton point in bases 19, 23, ...; not the bases of
/// the centres).
fn unit_point(k: usize, dims: usize) -> Vec<f64> {
    const BASES: [usize; 11] = [19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61];
    (0..dims)
        .map(|d| {
            let (mut i, mut f, mut x) = (k + 1, 1.0, 0.0);
            while i > 0 {
                f /= BASES[d] as f64;
                x += f * (i % BASES[d]) as f64;
                i /= BASES[d];
            }
            x
        })
        .collect()
}

/// A configuration inside the default region: joints within 0.5 rad of `q0`, tilt within 0.25
/// rad, yaw within 1 rad, the vehicle anywhere in a 6 m box.
fn in_region(k: usize) -> Vector11 {
    let u = unit_point(k, 11);
    let s = |i: usize| 2.0 * u[i] - 1.0;
    let mut xi = Vector11::zeros();
    for i in 0..3 {
        xi[i] = 3.0 * s(i);
    }
    xi[3] = s(3);
    xi[4] = 0.25 * s(4);
    xi[5] = 0.25 * s(5);
    for j in 0..5 {
        xi[6 + j] = Q0[j] + 0.5 * s(6 + j);
    }
    xi
}

#[test]
fn default_centres_cover_the_region() {
    let cfg = ConfigurationRbf::default();
    assert_eq!(cfg.centres.len(), 32);
    assert_eq!(cfg.centres[0], [0.0; CONFIGURATION_INPUTS]);
    for (h, c) in cfg.centres.iter().enumerate() {
        assert!(
            c.iter().all(|x| (-1.0..1.0).contains(x)),
            "centre {h} outside the cube"
        );
        for d in &cfg.centres[..h] {
            assert_ne!(c, d, "centre {h} repeated");
        }
    }
    // Every point of the region is near some centre: the largest basis value at 2000 points of
    // the region is at least 0.05 (measured minimum 0.070: 32 points leave gaps in a 7-cube). Just outside (each coordinate 3
    // half-ranges from the centre) no function reaches 1e-3: the region is what is covered.
    let rbf = network(RbfInput::Configuration);
    let n = rbf.radial_len();
    let worst = (0..2000)
        .map(|k| {
            basis(&rbf, &in_region(k))[..n]
                .iter()
                .copied()
                .fold(0.0, f64::max)
        })
        .fold(f64::INFINITY, f64::min);
    assert!(
        worst >= 0.05,
        "a point of the region has largest basis value {worst}"
    );
    let mut far = in_region(0);
    for j in 0..5 {
        far[6 + j] = Q0[j] + 1.5;
    }
    far[4] = 0.75;
    far[5] = -0.75;
    let best_far = basis(&rbf, &far)[..n].iter().copied().fold(0.0, f64::max);
    assert!(
        best_far < 1e-3,
        "far outside the region a basis value is {best_far}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The configuration input reads `q` and the tilt only: moving the vehicle or turning it in
    /// yaw leaves every basis value unchanged, and moving any one joint or tilt angle by 0.2
    /// rad changes some value. The vehicle-position input is the opposite (its negative
    /// control): the vehicle's move changes it, a joint's does not.
    #[test]
    fn configuration_input_reads_joints_and_tilt(
        xi in common::configuration(),
        dp in common::vec3(3.0),
        dpsi in -1.0..1.0f64,
        which in 0..CONFIGURATION_INPUTS,
    ) {
        prop_assume!(dp.norm() > 0.5);
        let q = network(RbfInput::Configuration);
        let p = network(RbfInput::VehiclePosition);
        let mut moved = xi;
        moved[0] += dp.x;
        moved[1] += dp.y;
        moved[2] += dp.z;
        moved[3] += dpsi;
        prop_assert_eq!(basis(&q, &xi), basis(&q, &moved));
        let mut bent = xi;
        let row = if which < 5 { 6 + which } else { which - 1 };
        bent[row] += 0.2;
        let (a, b) = (basis(&q, &xi), basis(&q, &bent));
        let change = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        // Within the region the change is at least 1e-6 for a 0.2 rad move; far outside every
        // value underflows toward zero and the move changes nothing visible.
        let inside = q.configuration.normalised(&xi).iter().all(|x| x.abs() <= 1.5);
        prop_assert!(!inside || change > 1e-6, "moving coordinate {which} changed nothing ({change})");
        prop_assert_eq!(basis(&p, &xi), basis(&p, &bent));
    }
}

/// The least-squares residual (RMS over the held-out points and the joint channels) of fitting
/// `delta(xi)` with the basis `lambda(xi)` per channel: fitted on points 0..train, tested on the
/// next `test`.
fn fit_residual(
    rbf: &RbfConfig,
    delta: &dyn Fn(&Vector11) -> Vector11,
    train: usize,
    test: usize,
) -> f64 {
    let n = rbf.basis_len();
    let rows: Vec<(Vec<f64>, Vector11)> = (0..train + test)
        .map(|k| {
            let xi = in_region(k);
            (basis(rbf, &xi), delta(&xi))
        })
        .collect();
    let a = DMatrix::from_fn(train, n, |r, c| rows[r].0[c]);
    // nalgebra's SVD iterates without end on a NaN; a basis that is not finite fails here.
    assert!(
        a.iter().all(|x| x.is_finite()),
        "the RBF basis is not finite on the sample points"
    );
    let svd = a.svd(true, true);
    let mut sum2 = 0.0;
    let mut count = 0.0;
    for ch in 6..NDOF {
        let b = DVector::from_fn(train, |r, _| rows[r].1[ch]);
        let w = svd.solve(&b, 1e-9).expect("the SVD has U and V");
        for (l, d) in &rows[train..] {
            let fit: f64 = l.iter().zip(w.iter()).map(|(x, y)| x * y).sum();
            sum2 += (fit - d[ch]).powi(2);
            count += 1.0;
        }
    }
    (sum2 / count).sqrt()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// What the adaptive term must cancel: with the link masses off by up to +-20 %, the
    /// static part of the joints' uncertainty `delta = M_hat^-1 (g - g_n)` (the controller's
    /// inertia is its nominal one times the preset's factor) varies over the operating region.
    /// Fitted on 600 points of the region and tested on 300 others, the configuration network
    /// (the default 32 centres, width 0.8, + bias) leaves at most 95 % of the residual of the
    /// bias term alone (a constant) (measured 50-87 % over 64 draws: a modest gain, 32 centres
    /// are few for 7 coordinates; 64 centres of width 2.5 reach 11-18 %); the vehicle-position
    /// network along the case study (25 centres + bias) does worse than the constant on points
    /// it was not fitted on (measured 139-254 %): its inputs do not carry the dependence, it fits
    /// the samples' spread in `q` and tilt as if it were a function of `p_b`.
    #[test]
    fn configuration_network_represents_the_uncertainty(
        factors in prop::array::uniform5(0.8..1.2f64),
    ) {
        let nominal = Params::default();
        let mut truth = nominal.clone();
        for (l, f) in truth.links.iter_mut().zip(factors) {
            l.mass *= f;
        }
        prop_assume!(factors.iter().any(|f| (f - 1.0).abs() > 0.05));
        let (mt, mn) = (Model::new(truth).unwrap(), Model::new(nominal).unwrap());
        let nominal_factor = ControllerConfig::default().nominal_factor;
        let delta = |xi: &Vector11| {
            let g = mt.gravity_forces(xi).unwrap() - mn.gravity_forces(xi).unwrap();
            (mn.mass_matrix(xi).unwrap() * nominal_factor).lu().solve(&g).unwrap()
        };
        let mut bias = network(RbfInput::Configuration);
        bias.radial = false;
        let r_bias = fit_residual(&bias, &delta, 600, 300);
        let r_q = fit_residual(&network(RbfInput::Configuration), &delta, 600, 300);
        let r_p = fit_residual(&network(RbfInput::VehiclePosition), &delta, 600, 300);
        prop_assert!(r_q <= 0.95 * r_bias, "configuration network: {r_q} vs bias {r_bias}");
        prop_assert!(r_p >= r_bias, "vehicle-position network: {r_p} vs bias {r_bias}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The normalised network: its radial values are the plain ones over their sum, so they sum
    /// to 1; the bias term stays 1. For either input.
    #[test]
    fn normalised_values_sum_to_one(rbf in common::rbf_config(), xi in common::configuration()) {
        let plain = basis(&rbf, &xi);
        let mut norm = rbf.clone();
        norm.normalised = true;
        let values = basis(&norm, &xi);
        let n = rbf.radial_len();
        let sum: f64 = plain[..n].iter().sum();
        prop_assume!(sum > 1e-200);
        for h in 0..n {
            prop_assert!((values[h] - plain[h] / sum).abs() <= 1e-12);
        }
        prop_assert!((values[..n].iter().sum::<f64>() - 1.0).abs() <= 1e-12);
        if rbf.bias_term {
            prop_assert_eq!(values[n], 1.0);
        }
    }
}

/// `estimate` is `Lambda chi_hat` for networks of any size: 100 configuration centres (more than
/// the 64 the estimate keeps on the stack) give the same as the basis times the weights.
#[test]
fn estimate_of_a_large_network() {
    use aerial_arm_control::Adaptive;
    let mut rbf = network(RbfInput::Configuration);
    let c = &rbf.configuration;
    rbf.configuration = ConfigurationRbf::covering(c.region_centre, c.half_range, 100, 1.0);
    let n = rbf.basis_len();
    assert_eq!(n, 101);
    let mut a = Adaptive::new(rbf.clone(), [4.0; NDOF], [1.0; NDOF], None);
    let chi: Vec<f64> = (0..NDOF * n)
        .map(|k| ((k * 37) % 11) as f64 - 5.0)
        .collect();
    a.set_weights(&chi).unwrap();
    for k in 0..20 {
        let xi = in_region(k);
        let l = basis(&rbf, &xi);
        let est = a.estimate(&xi);
        for i in 0..NDOF {
            let direct: f64 = l
                .iter()
                .zip(&chi[i * n..(i + 1) * n])
                .map(|(x, y)| x * y)
                .sum();
            assert!(
                (est[i] - direct).abs() <= 1e-12 * (1.0 + direct.abs()),
                "{} vs {direct}",
                est[i]
            );
        }
    }
}
