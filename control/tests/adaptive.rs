//! The adaptive term (33)-(37): the RBF regressor (36), the update law (37) with its projection,
//! and the inner-loop Lyapunov function (40)-(42) with the identity of docs/SPEC.md §2/§4.

mod common;

use aerial_arm_control::{
    Adaptive, ChannelGains, MassAdaptation, MassRegressor, MassVector, RbfConfig, RbfInput,
    inner_lyapunov, vehicle_offset,
};
use aerial_arm_model::{MASS_PARAMETERS, NDOF, Vector11};
use approx::{assert_relative_eq, relative_eq};
use nalgebra::{Matrix2, Vector2, Vector3};
use proptest::prelude::*;

fn basis(rbf: &RbfConfig, xi: &Vector11) -> Vec<f64> {
    let mut out = vec![f64::NAN; rbf.basis_len()];
    rbf.evaluate(xi, &mut out);
    out
}

/// The configuration with vehicle position `p` (m), level, the joints at `q0`.
fn at(p: &Vector3<f64>) -> Vector11 {
    let mut xi = Vector11::zeros();
    xi.fixed_rows_mut::<3>(0).copy_from(p);
    xi.fixed_rows_mut::<5>(6)
        .copy_from(&nalgebra::SVector::<f64, 5>::from(aerial_arm_model::Q0));
    xi
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

// ------------------------------------------------------------------------------------------
// RBF regressor (36)
// ------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Every basis function is 1 at its own centre; the bias term (if on) is the last element,
    /// equals 1, and is counted by `basis_len`; every value is
    /// `exp(-||x - c_h||^2 / (2 width^2))`, with `x` the vehicle position or the normalised
    /// configuration (joints, then theta and phi, each minus the region's centre over its
    /// half-range; written out here element by element).
    #[test]
    fn rbf_values(rbf in common::rbf_config(), xi in common::configuration(), pick in any::<prop::sample::Index>()) {
        let configuration = rbf.input == RbfInput::Configuration;
        let n = if configuration { rbf.configuration.centres.len() } else { rbf.centres.len() };
        prop_assert_eq!(rbf.basis_len(), n + usize::from(rbf.bias_term));
        let h = pick.index(n);
        let centre_xi = if configuration {
            let c = &rbf.configuration;
            let mut x = xi;
            for d in 0..5 {
                x[6 + d] = c.region_centre[d] + c.half_range[d] * c.centres[h][d];
            }
            x[4] = c.region_centre[5] + c.half_range[5] * c.centres[h][5];
            x[5] = c.region_centre[6] + c.half_range[6] * c.centres[h][6];
            x
        } else {
            at(&Vector3::from(rbf.centres[h]))
        };
        let at_centre = basis(&rbf, &centre_xi);
        prop_assert!(relative_eq!(at_centre[h], 1.0, max_relative = 1e-12));
        let out = basis(&rbf, &xi);
        let (d2s, width): (Vec<f64>, f64) = if configuration {
            let c = &rbf.configuration;
            let x: Vec<f64> = [xi[6], xi[7], xi[8], xi[9], xi[10], xi[4], xi[5]]
                .iter()
                .enumerate()
                .map(|(d, v)| (v - c.region_centre[d]) / c.half_range[d])
                .collect();
            (c.centres.iter().map(|cc| x.iter().zip(cc).map(|(a, b)| (a - b).powi(2)).sum()).collect(), c.width)
        } else {
            let p = Vector3::new(xi[0], xi[1], xi[2]);
            (rbf.centres.iter().map(|c| (p - Vector3::from(*c)).norm_squared()).collect(), rbf.width)
        };
        for (k, d2) in d2s.iter().enumerate() {
            let x = d2 / (2.0 * width * width);
            let expected = (-x).exp();
            // exp amplifies the exponent's relative rounding by |x|.
            let tol = 1e-13 * x.max(1.0);
            prop_assert!(relative_eq!(out[k], expected, epsilon = 1e-300, max_relative = tol));
            prop_assert!(out[k] > 0.0 || expected < 1e-300);
            prop_assert!(out[k] <= 1.0);
        }
        if rbf.bias_term {
            prop_assert_eq!(out[n], 1.0);
        }
    }

    /// A single centre at distance `d`: `exp(-d^2 / (2 width^2))`.
    #[test]
    fn rbf_single_centre_gaussian(
        c in common::vec3(5.0),
        dir in common::unit_vector(),
        d in 0.0..5.0f64,
        width in 0.1..3.0f64,
    ) {
        let rbf = RbfConfig { centres: vec![[c.x, c.y, c.z]], width, bias_term: false, ..RbfConfig::along_case_study(1, Vector3::zeros()) };
        prop_assert_eq!(rbf.basis_len(), 1);
        let v = basis(&rbf, &at(&(c + dir * d)))[0];
        let x = d * d / (2.0 * width * width);
        let expected = (-x).exp();
        let tol = 1e-13 * x.max(1.0);
        prop_assert!(relative_eq!(v, expected, epsilon = 1e-300, max_relative = tol), "{v} vs {expected}");
    }
}

/// At `d = width` the value is `exp(-1/2)` for any width. The paper's (36) without the square,
/// `exp(-d / (2 width^2))`, gives `exp(-1 / (2 width))` there: different unless width = 1, so a
/// width of 0.3 m tells the two apart.
#[test]
fn rbf_at_one_width_is_exp_minus_half() {
    for width in [0.3, 0.46, 2.5] {
        let rbf = RbfConfig {
            centres: vec![[1.0, -2.0, 0.5]],
            width,
            bias_term: true,
            ..RbfConfig::along_case_study(1, Vector3::zeros())
        };
        let out = basis(&rbf, &at(&Vector3::new(1.0, -2.0 + width, 0.5)));
        assert_relative_eq!(out[0], (-0.5f64).exp(), max_relative = 1e-14);
        assert_eq!(out[1], 1.0);
        assert!((out[0] - (-1.0 / (2.0 * width)).exp()).abs() > 1e-3 || width == 1.0);
    }
}

/// The reversed update law (a negative control of the Lyapunov decision): its rate, its
/// update direction and its Euler step are those of (37) negated, from the same weights.
#[test]
fn reversed_update_law_negates_the_rate() {
    let rbf = RbfConfig::along_case_study(4, Vector3::zeros());
    let beta = std::array::from_fn(|i| 2.0 + i as f64);
    let b = std::array::from_fn(|i| 0.5 + 0.1 * i as f64);
    let mut plain = Adaptive::new(rbf.clone(), beta, b, None);
    let mut reversed = Adaptive::new(rbf, beta, b, None);
    reversed.reverse_update_law();
    let xi = at(&Vector3::new(0.3, -0.2, 1.0));
    let err = Vector11::from_fn(|i, _| 0.1 * (i as f64 - 5.0));
    let err_dot = Vector11::from_fn(|i, _| 0.05 * (3.0 - i as f64));
    let (r, q) = (
        plain.rate(&xi, &err, &err_dot),
        reversed.rate(&xi, &err, &err_dot),
    );
    assert!(r.iter().any(|x| x.abs() > 1e-3));
    assert!(r.iter().zip(&q).all(|(x, y)| *y == -*x));
    assert_eq!(
        reversed.update_direction(&err, &err_dot),
        -plain.update_direction(&err, &err_dot)
    );
    assert_eq!(
        plain.update_direction(&err, &err_dot),
        plain.sliding(&err, &err_dot)
    );
    plain.update(&xi, &err, &err_dot, 0.004);
    reversed.update(&xi, &err, &err_dot, 0.004);
    assert!(plain.weights().iter().any(|x| x.abs() > 1e-6));
    assert!(
        plain
            .weights()
            .iter()
            .zip(reversed.weights())
            .all(|(x, y)| *y == -*x)
    );
}

/// `RbfConfig::validate` refuses a width or half-range that is not finite and positive and a
/// centre or region centre that is not finite, naming the field; the case-study network passes.
#[test]
fn rbf_validate_names_the_bad_field() {
    let ok = RbfConfig::along_case_study(3, Vector3::zeros());
    assert!(ok.validate().is_ok());
    type Edit = fn(&mut RbfConfig);
    let cases: [(&str, Edit); 9] = [
        ("rbf.width", |r| r.width = 0.0),
        ("rbf.width", |r| r.width = f64::NAN),
        ("rbf.centres", |r| r.centres[2][2] = f64::INFINITY),
        ("rbf.configuration.width", |r| r.configuration.width = -1.0),
        ("rbf.configuration.width", |r| {
            r.configuration.width = f64::INFINITY
        }),
        ("rbf.configuration.half_range", |r| {
            r.configuration.half_range[0] = 0.0
        }),
        ("rbf.configuration.half_range", |r| {
            r.configuration.half_range[6] = f64::NAN
        }),
        ("rbf.configuration.region_centre", |r| {
            r.configuration.region_centre[3] = f64::NAN
        }),
        ("rbf.configuration.centres", |r| {
            let last = r.configuration.centres.len() - 1;
            r.configuration.centres[last][6] = f64::NEG_INFINITY
        }),
    ];
    for (name, edit) in cases {
        let mut bad = ok.clone();
        edit(&mut bad);
        assert_eq!(bad.validate().expect_err(name).name, name);
    }
}

/// The normalised network far from every centre, where every radial value underflows to 0:
/// the values stay 0 (their sum is not divided by), the bias term 1.
#[test]
fn normalised_network_far_from_every_centre() {
    let mut rbf = RbfConfig::along_case_study(5, Vector3::zeros());
    rbf.normalised = true;
    let far = basis(&rbf, &at(&Vector3::new(1e3, -1e3, 1e3)));
    assert_eq!(far, vec![0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    // Near the path they are normalised (the sum of the radial values is 1).
    let c = Vector3::from(rbf.centres[2]);
    let near = basis(&rbf, &at(&c));
    assert_relative_eq!(near[..5].iter().sum::<f64>(), 1.0, epsilon = 1e-12);
}

/// `along_case_study(n, 0)` for every n from 1 to 300: n finite centres, the first at the path's
/// start and the last at its end (the walk along the samples stops on the path's last segment
/// even where `spacing * (n - 1)` rounds above the total arc length), width the spacing
/// `total / (n - 1)`, and for one centre the whole path length (not `total / 0`).
#[test]
fn rbf_along_case_study_any_count() {
    let traj = aerial_arm_control::CaseStudy::default();
    let duration = traj.params().move_duration;
    let (start, end) = (traj.at(0.0).position, traj.at(duration).position);
    // The path length (m), from 20 000 chords (the construction uses 2000).
    let fine: Vec<Vector3<f64>> = (0..=20_000)
        .map(|k| traj.at(duration * k as f64 / 20_000.0).position)
        .collect();
    let fine_total: f64 = fine.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    let total = RbfConfig::along_case_study(2, Vector3::zeros()).width;
    assert_relative_eq!(total, fine_total, max_relative = 1e-4);
    for n in 1..=300 {
        let rbf = RbfConfig::along_case_study(n, Vector3::zeros());
        assert_eq!(rbf.centres.len(), n);
        assert!(
            rbf.centres.iter().flatten().all(|x| x.is_finite()),
            "n = {n}"
        );
        assert_relative_eq!(Vector3::from(rbf.centres[0]), start, epsilon = 1e-9);
        let spacing = if n == 1 {
            total
        } else {
            total / (n - 1) as f64
        };
        assert_relative_eq!(rbf.width, spacing, max_relative = 1e-12);
        if n > 1 {
            assert_relative_eq!(Vector3::from(rbf.centres[n - 1]), end, epsilon = 1e-9);
        }
    }
}

/// A configuration file that omits `radial` gets the paper's network (`true`), one that omits
/// `normalised` gets the paper's (36) (`false`).
#[test]
fn rbf_config_defaults_of_a_file() {
    let mut rbf = RbfConfig::along_case_study(3, Vector3::zeros());
    rbf.radial = false;
    rbf.normalised = true;
    let mut json = serde_json::to_value(&rbf).unwrap();
    let back: RbfConfig = serde_json::from_value(json.clone()).unwrap();
    assert!(!back.radial && back.normalised);
    let map = json.as_object_mut().unwrap();
    map.remove("radial");
    map.remove("normalised");
    let back: RbfConfig = serde_json::from_value(json).unwrap();
    assert!(back.radial && !back.normalised);
    assert_eq!(back.centres, rbf.centres);
}

/// `along_case_study(25, offset)`: 25 centres on the vehicle's path (the case-study
/// end-effector path shifted by `offset`), from its start to its end, equally spaced by arc length
/// (consecutive chord ratio max/min < 1.1, measured 1.028; arc ratio < 1.01), width equal to the
/// arc-length spacing, bias term on (26 basis functions).
#[test]
fn rbf_along_case_study() {
    let model = common::default_model();
    let offset = vehicle_offset(&model);
    let rbf = RbfConfig::along_case_study(25, offset);
    assert_eq!(rbf.centres.len(), 25);
    assert!(rbf.bias_term);
    assert_eq!(rbf.basis_len(), 26);

    // The path, finely sampled, and its arc length.
    let traj = aerial_arm_control::CaseStudy::default();
    let samples = 200_000;
    let pts: Vec<Vector3<f64>> = (0..=samples)
        .map(|k| traj.at(55.0 * k as f64 / samples as f64).position + offset)
        .collect();
    let mut arc = vec![0.0; pts.len()];
    for k in 1..pts.len() {
        arc[k] = arc[k - 1] + (pts[k] - pts[k - 1]).norm();
    }
    let total = arc[samples];
    let spacing = total / 24.0;
    assert_relative_eq!(rbf.width, spacing, max_relative = 1e-3);

    let centres: Vec<Vector3<f64>> = rbf.centres.iter().map(|c| Vector3::from(*c)).collect();
    assert_relative_eq!(centres[0], pts[0], max_relative = 1e-12);
    assert_relative_eq!(centres[24], pts[samples], max_relative = 1e-6);
    // Arc-length position of each centre: its nearest fine sample, which must be close (the
    // centre lies on the path).
    let s: Vec<f64> = centres
        .iter()
        .map(|c| {
            let (k, d) = pts
                .iter()
                .map(|p| (p - c).norm())
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            assert!(d < 1e-3 * spacing, "centre {c:?} is {d} m off the path");
            arc[k]
        })
        .collect();
    let arc_gaps: Vec<f64> = s.windows(2).map(|w| w[1] - w[0]).collect();
    let chord_gaps: Vec<f64> = centres.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let ratio = |g: &[f64]| {
        g.iter().cloned().fold(0.0, f64::max) / g.iter().cloned().fold(f64::INFINITY, f64::min)
    };
    assert!(
        ratio(&chord_gaps) < 1.1,
        "chord ratio {}",
        ratio(&chord_gaps)
    );
    assert!(ratio(&arc_gaps) < 1.01, "arc ratio {}", ratio(&arc_gaps));
    for g in &arc_gaps {
        assert_relative_eq!(*g, spacing, max_relative = 5e-3);
    }
}

// ------------------------------------------------------------------------------------------
// Inner-loop Lyapunov function
// ------------------------------------------------------------------------------------------

fn is_hurwitz(m: &Matrix2<f64>) -> bool {
    m.complex_eigenvalues().iter().all(|l| l.re < 0.0)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    /// For `k_P, k_V > 0`, `0 < b < k_V`: Q and P_z are positive definite, Omega is Hurwitz,
    /// and `P_z = -(Q Omega + Omega^T Q) = diag(2 b k_P, 2 (k_V - b))`.
    #[test]
    fn channel_matrices(c in common::channel_gains()) {
        prop_assert!(c.q().cholesky().is_some(), "Q {:?}", c.q());
        prop_assert!(c.p_z().cholesky().is_some(), "P_z {:?}", c.p_z());
        prop_assert!(is_hurwitz(&c.omega()));
        prop_assert_eq!(c.omega(), Matrix2::new(0.0, 1.0, -c.kp, -c.kv));
        prop_assert_eq!(c.q(), Matrix2::new(c.kp + c.b * c.kv, c.b, c.b, 1.0));
        let expected = Matrix2::new(2.0 * c.b * c.kp, 0.0, 0.0, 2.0 * (c.kv - c.b));
        let pz = c.p_z();
        prop_assert!((pz - expected).norm() <= 1e-12 * expected.norm(), "{pz:?} vs {expected:?}");
        let q = c.q();
        let o = c.omega();
        prop_assert!((q * o + o.transpose() * q + pz).norm() <= 1e-12 * pz.norm());
    }

    /// The identity of docs/SPEC.md §2/§4 under the update law (37). Per channel
    /// `z_i' = Omega_i z_i + [0; lambda . chi~_i]` (the corrected (38)-(39) with
    /// `delta~_i = lambda . chi~_i`), `chi~' = -chi_hat'` (true chi constant) with `chi_hat'` from
    /// `Adaptive::rate`. Then `V_i = sum_i (1/2 z_i^T Q_i z_i + beta_i/2 |chi~_i|^2)` has
    /// `V_i' = -1/2 sum z^T P_z z` exactly.
    ///
    /// NOTE: docs/SPEC.md §2 writes `V_i' = -z^T P_z z`; with `V = 1/2 z^T Q z` and
    /// `Q Omega + Omega^T Q = -P_z`, `d/dt (1/2 z^T Q z) = 1/2 z^T (Q Omega + Omega^T Q) z + ... =
    /// -1/2 z^T P_z z + ...`: the correct identity carries the factor 1/2, tested here.
    ///
    /// `V_i'` is computed twice: from the gradient (`sum z^T Q z' + beta chi~ . chi~'`), and as the
    /// central difference of `inner_lyapunov` along `(z', chi~')` with unit step, which is exact
    /// for a quadratic (so it also checks `inner_lyapunov`'s weights).
    #[test]
    fn lyapunov_identity(
        channels in common::channels(),
        (rbf, chi_tilde) in common::rbf_with_weights(10.0),
        xi in common::configuration(),
        err in common::vec11(10.0),
        err_dot in common::vec11(10.0),
        beta in prop::array::uniform11(0.1..10.0f64),
    ) {
        let b: [f64; NDOF] = std::array::from_fn(|i| channels[i].b);
        let adaptive = Adaptive::new(rbf.clone(), beta, b, None);
        let n = rbf.basis_len();
        let lambda = basis(&rbf, &xi);
        let rate = adaptive.rate(&xi, &err, &err_dot);
        prop_assert_eq!(rate.len(), NDOF * n);
        let chi_tilde_dot: Vec<f64> = rate.iter().map(|r| -r).collect();

        let mut vdot = 0.0;
        let mut expected = 0.0;
        let mut scale = 0.0;
        let mut zdot_all = (Vector11::zeros(), Vector11::zeros());
        for (i, c) in channels.iter().enumerate() {
            let z = Vector2::new(err[i], err_dot[i]);
            let delta_tilde = dot(&lambda, &chi_tilde[i * n..(i + 1) * n]);
            let zdot = c.omega() * z + Vector2::new(0.0, delta_tilde);
            zdot_all.0[i] = zdot[0];
            zdot_all.1[i] = zdot[1];
            vdot += z.dot(&(c.q() * zdot));
            expected += -0.5 * z.dot(&(c.p_z() * z));
            scale += z.dot(&(c.q() * c.omega() * z)).abs() + (z.dot(&(c.q() * Vector2::y())) * delta_tilde).abs();
        }
        let param: f64 = (0..NDOF)
            .map(|i| beta[i] * dot(&chi_tilde[i * n..(i + 1) * n], &chi_tilde_dot[i * n..(i + 1) * n]))
            .sum();
        vdot += param;
        scale += param.abs();
        prop_assert!(
            (vdot - expected).abs() <= 1e-12 * scale,
            "V' {vdot} vs -1/2 z^T P_z z {expected} (scale {scale})"
        );

        // The same derivative through inner_lyapunov: V(x + v) - V(x - v) = 2 grad V . v.
        let v_at = |s: f64| {
            let e = err + zdot_all.0 * s;
            let ed = err_dot + zdot_all.1 * s;
            let ct2: [f64; NDOF] = std::array::from_fn(|i| {
                (i * n..(i + 1) * n).map(|k| (chi_tilde[k] + s * chi_tilde_dot[k]).powi(2)).sum()
            });
            inner_lyapunov(&channels, &e, &ed, &beta, &ct2)
        };
        let (vp, vm) = (v_at(1.0), v_at(-1.0));
        let fd = (vp - vm) / 2.0;
        prop_assert!(
            (fd - expected).abs() <= 1e-12 * (vp.abs() + vm.abs() + scale),
            "central difference of inner_lyapunov {fd} vs {expected}"
        );
    }

    /// `inner_lyapunov` is `sum_i (1/2 z_i^T Q_i z_i + beta_i/2 |chi~_i|^2)`, by a direct sum
    /// written out element by element.
    #[test]
    fn inner_lyapunov_definition(
        channels in common::channels(),
        err in common::vec11(10.0),
        err_dot in common::vec11(10.0),
        beta in prop::array::uniform11(0.1..10.0f64),
        chi2 in prop::array::uniform11(0.0..100.0f64),
    ) {
        let mut direct = 0.0;
        for (i, c) in channels.iter().enumerate() {
            let (e, ed) = (err[i], err_dot[i]);
            direct += 0.5 * ((c.kp + c.b * c.kv) * e * e + 2.0 * c.b * e * ed + ed * ed);
            direct += 0.5 * beta[i] * chi2[i];
        }
        let v = inner_lyapunov(&channels, &err, &err_dot, &beta, &chi2);
        prop_assert!(relative_eq!(v, direct, epsilon = 0.0, max_relative = 1e-12), "{v} vs {direct}");
        prop_assert!(v >= 0.0);
    }

    /// The update law's rate (37): `chi_hat'_{i,h} = (1/beta_i) lambda_h (B^T Q_i z_i)` with
    /// `B^T Q z = b_i e_i + e_i'`; `sliding` is `B^T Q z`; without projection, `update` is one
    /// forward-Euler step of the rate; `estimate` is `Lambda chi_hat` and `norm` is `|chi_hat|`.
    #[test]
    fn update_law_structure(
        channels in common::channels(),
        (rbf, chi0) in common::rbf_with_weights(3.0),
        xi in common::configuration(),
        err in common::vec11(10.0),
        err_dot in common::vec11(10.0),
        beta in prop::array::uniform11(0.1..10.0f64),
        dt in 1e-4..1e-2f64,
    ) {
        let b: [f64; NDOF] = std::array::from_fn(|i| channels[i].b);
        let n = rbf.basis_len();
        let mut a = Adaptive::new(rbf.clone(), beta, b, None);
        prop_assert!(a.weights().iter().all(|w| *w == 0.0));
        prop_assert_eq!(a.weights().len(), NDOF * n);
        prop_assert!(a.set_weights(&chi0[1..]).is_none());
        prop_assert!(a.set_weights(&chi0).is_some());
        prop_assert_eq!(a.weights(), &chi0[..]);
        prop_assert!(relative_eq!(a.norm(), dot(&chi0, &chi0).sqrt(), epsilon = 0.0, max_relative = 1e-14));
        for (i, n2) in a.channel_norms2().iter().enumerate() {
            let c = &chi0[i * n..(i + 1) * n];
            prop_assert!(relative_eq!(*n2, dot(c, c), epsilon = 0.0, max_relative = 1e-14));
        }

        let lambda = basis(&rbf, &xi);
        let s = a.sliding(&err, &err_dot);
        let rate = a.rate(&xi, &err, &err_dot);
        let est = a.estimate(&xi);
        for (i, c) in channels.iter().enumerate() {
            let qz = c.q() * Vector2::new(err[i], err_dot[i]);
            prop_assert!(relative_eq!(s[i], qz[1], epsilon = 1e-12, max_relative = 1e-12));
            for h in 0..n {
                let expected = qz[1] * lambda[h] / beta[i];
                prop_assert!(relative_eq!(rate[i * n + h], expected, epsilon = 1e-300, max_relative = 1e-12));
            }
            let direct = dot(&lambda, &chi0[i * n..(i + 1) * n]);
            let mag: f64 = lambda.iter().zip(&chi0[i * n..(i + 1) * n]).map(|(l, c)| (l * c).abs()).sum();
            prop_assert!((est[i] - direct).abs() <= 1e-13 * mag);
        }
        a.update(&xi, &err, &err_dot, dt);
        for k in 0..NDOF * n {
            let expected = chi0[k] + dt * rate[k];
            prop_assert!(relative_eq!(a.weights()[k], expected, epsilon = 1e-15, max_relative = 1e-13));
        }
    }

    /// Projection: driven by large constant errors (so every channel's rate points one way) for
    /// 3000 steps along a moving `p_b`, each channel's weight norm stays within the radius
    /// (+1e-12) at every step; the same run without projection leaves every channel outside the
    /// radius (so the bound is the projection's doing), and the projected weights end on the
    /// sphere (the bound is attained, not kept by a weak rate).
    ///
    /// At any scale: with the radius and the errors scaled by `2^k` (k in [-1000, 990], radii
    /// from 5e-302 to 1e299), every step's weights are `2^k` times those at scale 1 (to 1e-12
    /// of the channel's norm), finite, and within the radius. The law is homogeneous of degree
    /// 1 in these, and a power of 2 scales without rounding. Regression: at a radius of
    /// 3.8e-258 (found by the closed-loop fuzzer) `||chi||^2` underflowed to 0, the radial rate
    /// was 0/0, and the weights NaN.
    #[test]
    fn projection_keeps_weights_in_ball(
        channels in common::channels(),
        rbf in common::rbf_config_with_bias(),
        p0 in common::vec3(5.0),
        v in common::vec3(1.0),
        mag in prop::array::uniform11(10.0..100.0f64),
        signs in prop::array::uniform11(any::<bool>()),
        beta in prop::array::uniform11(1.0..10.0f64),
        radius in 0.5..10.0f64,
        k in -1000i32..=990,
    ) {
        let scale = 2f64.powi(k);
        let b: [f64; NDOF] = std::array::from_fn(|i| channels[i].b);
        let n = rbf.basis_len();
        let err = Vector11::from_fn(|i, _| if signs[i] { mag[i] } else { -mag[i] });
        let err_dot = err * 2.0;
        let mut with = Adaptive::new(rbf.clone(), beta, b, Some(radius));
        let mut without = Adaptive::new(rbf.clone(), beta, b, None);
        let mut scaled = Adaptive::new(rbf.clone(), beta, b, Some(radius * scale));
        let dt = 0.004;
        let channel_norm = |a: &Adaptive, i: usize| {
            a.weights()[i * n..(i + 1) * n].iter().map(|x| x * x).sum::<f64>().sqrt()
        };
        for step in 0..3000 {
            let p = p0 + v * (step as f64 * dt);
            with.update(&at(&p), &err, &err_dot, dt);
            without.update(&at(&p), &err, &err_dot, dt);
            scaled.update(&at(&p), &(err * scale), &(err_dot * scale), dt);
            for i in 0..NDOF {
                let nrm = channel_norm(&with, i);
                prop_assert!(nrm <= radius + 1e-12, "step {step} channel {i}: {nrm} > {radius}");
                let u = &with.weights()[i * n..(i + 1) * n];
                let s = &scaled.weights()[i * n..(i + 1) * n];
                prop_assert!(s.iter().all(|x| x.is_finite()), "step {step} channel {i}: {s:?}");
                prop_assert!(
                    aerial_arm_control::euclidean_norm(s) <= radius * scale * (1.0 + 1e-12)
                );
                for (x, y) in u.iter().zip(s) {
                    prop_assert!(
                        (y / scale - x).abs() <= 1e-12 * nrm,
                        "step {step} channel {i}: {y} / 2^{k} against {x}"
                    );
                }
            }
        }
        for i in 0..NDOF {
            prop_assert!(channel_norm(&without, i) > radius, "channel {i} never reached the radius");
            // Saturated: on the sphere.
            prop_assert!(channel_norm(&with, i) > radius * (1.0 - 1e-6));
        }
    }
}

/// `euclidean_norm` against the plain sum of squares where that is exact enough, and where its
/// squares would underflow (1e-200: the plain norm is 0) or overflow (1e200: inf); 0 for zeros,
/// NaN with a NaN anywhere, inf with an infinity.
#[test]
fn the_norm_neither_underflows_nor_overflows() {
    use aerial_arm_control::euclidean_norm;
    let x = [3.0, -4.0, 12.0];
    assert_eq!(euclidean_norm(&x), 13.0);
    for scale in [1e-200, 1e200, 2f64.powi(-1070)] {
        let y = x.map(|v| v * scale);
        // epsilon = 0: approx's default absolute epsilon (2.2e-16) would pass any norm of
        // these tiny vectors, 0 included.
        assert_relative_eq!(
            euclidean_norm(&y),
            13.0 * scale,
            epsilon = 0.0,
            max_relative = 1e-15
        );
    }
    let plain = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert_eq!(plain(&x.map(|v| v * 1e-200)), 0.0);
    assert!(plain(&x.map(|v| v * 1e200)).is_infinite());
    assert_eq!(euclidean_norm(&[0.0, -0.0]), 0.0);
    assert_eq!(euclidean_norm(&[]), 0.0);
    assert!(euclidean_norm(&[1.0, f64::NAN, 2.0]).is_nan());
    assert!(euclidean_norm(&[f64::NAN, f64::INFINITY]).is_nan());
    assert_eq!(euclidean_norm(&[1.0, f64::NEG_INFINITY]), f64::INFINITY);
    assert_eq!(euclidean_norm(&[f64::MAX, f64::MAX]), f64::INFINITY);
}

/// `ChannelGains` of a hand-worked channel: `k_P = 12, k_V = 5, b = 2.5` gives
/// `Q = [[24.5, 2.5], [2.5, 1]]`, `P_z = diag(60, 5)`.
#[test]
fn channel_by_hand() {
    let c = ChannelGains {
        kp: 12.0,
        kv: 5.0,
        b: 2.5,
    };
    assert_eq!(c.q(), Matrix2::new(24.5, 2.5, 2.5, 1.0));
    assert_relative_eq!(c.p_z(), Matrix2::new(60.0, 0.0, 0.0, 5.0), epsilon = 1e-12);
    // b outside (0, k_V): P_z is indefinite, the check can fail.
    let bad = ChannelGains { b: 6.0, ..c };
    assert!(bad.p_z().cholesky().is_none());
}

/// A mass-regressor estimator with random bounds wide enough not to bind, the payload at
/// three times the bodies' rate (as the default preset's).
fn mass_adaptive(b: [f64; NDOF], rate: f64) -> Adaptive {
    let params = aerial_arm_model::Params::default();
    let mass = MassAdaptation {
        payload_rate: 3.0 * rate,
        ..MassAdaptation::new(&params, rate, 0.5, 0.2)
    };
    let scale = [1.0, 2.0, 10.0, 50.0, 100.0, 1e3, 1e4];
    Adaptive::new(
        RbfConfig::along_case_study(3, Vector3::zeros()),
        [4.0; NDOF],
        b,
        None,
    )
    .with_mass(mass, &scale)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The mass regressor's law cancels its cross term: with the error dynamics
    /// `z_i' = Omega_i z_i + [0; (W theta~)_i]` and `theta~' = -theta_hat'` from
    /// `Adaptive::mass_rate`, `V = sum_i 1/2 z_i^T Q_i z_i + 1/2 theta~^T Gamma^-1 theta~` has
    /// `V' = -1/2 sum z^T P_z z` exactly, for any regressor `W` and errors. A wrong sign, gain or
    /// transpose in the law leaves the cross term and fails it.
    #[test]
    fn mass_law_lyapunov_identity(
        channels in common::channels(),
        w in prop::collection::vec(-100.0..100.0f64, NDOF * MASS_PARAMETERS),
        theta_tilde in prop::array::uniform7(-0.1..0.1f64),
        err in common::vec11(1.0),
        err_dot in common::vec11(1.0),
        rate in 0.1..100.0f64,
    ) {
        let b: [f64; NDOF] = std::array::from_fn(|i| channels[i].b);
        let a = mass_adaptive(b, rate);
        let w = MassRegressor::from_column_slice(&w);
        let theta_tilde = MassVector::from(theta_tilde);
        let theta_hat_dot = a.mass_rate(&w, &err, &err_dot);
        let gamma = a.gamma();
        let delta_tilde = w * theta_tilde;
        let (mut vdot, mut expected, mut scale) = (0.0, 0.0, 0.0);
        for (i, c) in channels.iter().enumerate() {
            let z = Vector2::new(err[i], err_dot[i]);
            let zdot = c.omega() * z + Vector2::new(0.0, delta_tilde[i]);
            vdot += z.dot(&(c.q() * zdot));
            expected += -0.5 * z.dot(&(c.p_z() * z));
            scale += z.dot(&(c.q() * c.omega() * z)).abs() + (z.dot(&(c.q() * Vector2::y())) * delta_tilde[i]).abs();
        }
        for p in 0..MASS_PARAMETERS {
            let term = theta_tilde[p] * (-theta_hat_dot[p]) / gamma[p];
            vdot += term;
            scale += term.abs();
        }
        prop_assert!((vdot - expected).abs() <= 1e-10 * scale, "V' {vdot} vs {expected} (scale {scale})");
    }

    /// `update_mass` is one forward-Euler step of `mass_rate` clipped to the bounds, the
    /// estimate `W theta_hat`, and the gains `rate / scale`.
    #[test]
    fn mass_update_structure(
        w in prop::collection::vec(-100.0..100.0f64, NDOF * MASS_PARAMETERS),
        err in common::vec11(10.0),
        err_dot in common::vec11(10.0),
        rate in 0.1..100.0f64,
        dt in 1e-4..1e-1f64,
    ) {
        let mut a = mass_adaptive([2.0; NDOF], rate);
        let w = MassRegressor::from_column_slice(&w);
        let m = a.mass().unwrap().clone();
        prop_assert!(relative_eq!(a.gamma()[3] * 50.0, rate, max_relative = 1e-14));
        for _ in 0..3 {
            let before = *a.theta();
            let r = a.mass_rate(&w, &err, &err_dot);
            a.update_mass(&w, &err, &err_dot, dt);
            for p in 0..MASS_PARAMETERS {
                let expected = (before[p] + dt * r[p]).clamp(m.lower[p], m.upper[p]);
                prop_assert!(relative_eq!(a.theta()[p], expected, epsilon = 1e-15, max_relative = 1e-14));
                prop_assert!(a.theta()[p] >= m.lower[p] && a.theta()[p] <= m.upper[p]);
            }
            let est = a.mass_estimate(&w);
            let direct = w * MassVector::from(*a.theta());
            prop_assert!((est - direct).amax() <= 1e-12 * (1.0 + direct.amax()));
        }
    }
}

/// The payload's bounds are [0, payload_max] and each body's +-relative of its nominal mass.
#[test]
fn mass_adaptation_bounds() {
    let p = aerial_arm_model::Params::default();
    let m = MassAdaptation::new(&p, 25.0, 0.5, 0.2);
    assert_eq!((m.lower[0], m.upper[0]), (-1.0, 1.0));
    assert_relative_eq!(m.upper[3], 0.5 * p.links[2].mass);
    assert_eq!((m.lower[6], m.upper[6]), (0.0, 0.2));
    assert!(m.validate().is_ok());
    let mut bad = m.clone();
    bad.lower[2] = bad.upper[2] + 1.0;
    assert!(bad.validate().unwrap_err().contains("bounds[3]"));
    bad = m.clone();
    bad.rate = 0.0;
    assert!(bad.validate().is_err());
    for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        bad = m.clone();
        bad.payload_rate = r;
        assert!(bad.validate().unwrap_err().contains("payload_rate"), "{r}");
    }
}

/// `Gamma_p = rate / scale_p` for the bodies' masses and `payload_rate / scale_p` for the
/// payload's; `new` gives every mass one rate, the preset the payload three times the
/// bodies' 25 1/s^3.
#[test]
fn mass_adaptation_gains_use_the_payloads_own_rate() {
    let p = aerial_arm_model::Params::default();
    let scale = [1.0, 2.0, 10.0, 50.0, 100.0, 1e3, 1e4];
    let mass = MassAdaptation {
        payload_rate: 60.0,
        ..MassAdaptation::new(&p, 20.0, 0.5, 0.2)
    };
    let a = Adaptive::new(
        RbfConfig::along_case_study(3, Vector3::zeros()),
        [4.0; NDOF],
        [1.0; NDOF],
        None,
    )
    .with_mass(mass, &scale);
    for (k, g) in a.gamma().iter().enumerate() {
        let rate = if k == 6 { 60.0 } else { 20.0 };
        assert_relative_eq!(*g, rate / scale[k]);
    }
    let uniform = MassAdaptation::new(&p, 20.0, 0.5, 0.2);
    assert_eq!(uniform.payload_rate, uniform.rate);
    let preset = MassAdaptation::preset(&p);
    assert_eq!((preset.rate, preset.payload_rate), (25.0, 75.0));
}

/// `mass_energy` is `1/2 theta_hat^T Gamma^-1 theta_hat` (kg^2 over the gains), term by term;
/// zero when the mass regressor is off, whatever the weights.
#[test]
fn mass_energy_is_the_weighted_square() {
    let mut a = mass_adaptive([1.0; NDOF], 2.0);
    assert_eq!(a.mass_energy(), 0.0);
    let theta = [0.1, -0.05, 0.02, 0.3, -0.2, 0.01, 0.15];
    a.set_theta(&theta);
    let by_hand: f64 = (0..MASS_PARAMETERS)
        .map(|p| 0.5 * theta[p] * theta[p] / a.gamma()[p])
        .sum();
    assert!(by_hand > 1e-3);
    assert_relative_eq!(a.mass_energy(), by_hand, max_relative = 1e-14);
    let mut off = Adaptive::new(
        RbfConfig::along_case_study(3, Vector3::zeros()),
        [4.0; NDOF],
        [1.0; NDOF],
        None,
    );
    off.set_weights(&vec![1.0; off.weights().len()]).unwrap();
    assert_eq!(off.mass_energy(), 0.0);
}

/// `basis_at` is the network's basis (36) at `xi` (the RBF values, then the bias term), and an
/// estimator read back from its serialised form (the basis scratch is not serialised) updates
/// exactly as the original.
#[test]
fn basis_at_and_a_deserialised_estimator() {
    let rbf = RbfConfig::along_case_study(4, Vector3::zeros());
    let a = Adaptive::new(rbf.clone(), [4.0; NDOF], [1.0; NDOF], Some(50.0));
    let xi = at(&Vector3::new(0.5, 0.1, 2.0));
    let b = a.basis_at(&xi);
    assert_eq!(b, basis(&rbf, &xi));
    assert_eq!(b.len(), 5);
    assert!(b[..4].iter().all(|v| *v > 0.0 && *v < 1.0) && b[4] == 1.0);

    let mut a = a;
    let (err, err_dot) = (Vector11::repeat(0.2), Vector11::repeat(-0.05));
    a.update(&xi, &err, &err_dot, 0.004);
    let mut back: Adaptive = serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
    assert_eq!(back.weights(), a.weights());
    assert_eq!(back.rate(&xi, &err, &err_dot), a.rate(&xi, &err, &err_dot));
    back.update(&xi, &err, &err_dot, 0.004);
    a.update(&xi, &err, &err_dot, 0.004);
    assert_eq!(back.weights(), a.weights());
}

/// One projected step by hand, channel by channel: the plain step `chi + dt g lambda`
/// (`g = s_i / beta_i`), scaled back to the radius where it leaves the ball. On the sphere
/// pushed outward it ends on the sphere; pushed inward, and inside the ball, it is the plain
/// step. The projection is non-expansive: the projected step is no farther than the plain one
/// from any point of the ball (12 points: the centre, points on the sphere and inside). (The
/// bound alone, at every step of long runs, is `projection_keeps_weights_in_ball`.)
#[test]
fn a_projected_step_by_hand() {
    let rbf = RbfConfig::along_case_study(3, Vector3::zeros());
    let n = rbf.basis_len();
    let (r, dt) = (1.5, 0.5);
    let beta = std::array::from_fn(|i| 3.0 + i as f64);
    let mut a = Adaptive::new(rbf, beta, [1.0; NDOF], Some(r));
    assert_eq!(a.beta(), &beta);
    let mut chi = vec![0.0; NDOF * n];
    chi[0] = r; // channel 0 on the sphere, pushed outward
    chi[n] = -r; // channel 1 on the sphere, pushed inward
    chi[2 * n + 1] = 0.5; // channel 2 inside
    a.set_weights(&chi).unwrap();
    let xi = at(&Vector3::new(0.2, 0.0, 0.5));
    let l = a.basis_at(&xi);
    assert!(l.iter().all(|v| *v > 0.05), "{l:?}");
    let (err, err_dot) = (Vector11::repeat(0.3), Vector11::repeat(0.1));
    let s = a.sliding(&err, &err_dot);
    a.update(&xi, &err, &err_dot, dt);
    let norm = |c: &[f64]| dot(c, c).sqrt();
    let distance = |x: &[f64], y: &[f64]| {
        x.iter()
            .zip(y)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let points: Vec<Vec<f64>> = (0..12)
        .map(|k| {
            let p: Vec<f64> = (0..n)
                .map(|h| ((k * 7 + h * 3) % 11) as f64 - 5.0)
                .collect();
            let length = r * [0.0, 0.3, 0.7, 1.0][k % 4] / norm(&p).max(1e-12);
            p.iter().map(|x| x * length).collect()
        })
        .collect();
    for i in 0..NDOF {
        let c = &chi[i * n..(i + 1) * n];
        let g = s[i] / beta[i];
        assert!(g > 0.0);
        let plain: Vec<f64> = (0..n).map(|h| c[h] + dt * g * l[h]).collect();
        let expected: Vec<f64> = if norm(&plain) > r {
            plain.iter().map(|x| x * r / norm(&plain)).collect()
        } else {
            plain.clone()
        };
        let got = &a.weights()[i * n..(i + 1) * n];
        for h in 0..n {
            assert_relative_eq!(got[h], expected[h], epsilon = 1e-14, max_relative = 1e-12);
        }
        for y in &points {
            assert!(norm(y) <= r * (1.0 + 1e-12));
            assert!(
                distance(got, y) <= distance(&plain, y) * (1.0 + 1e-12),
                "channel {i}"
            );
        }
    }
    // The outward channel ends on the sphere, moved from where it was; the plain step left it.
    let got0 = &a.weights()[..n];
    assert_relative_eq!(norm(got0), r, max_relative = 1e-12);
    assert!(distance(got0, &chi[..n]) > 1e-3);
    // The inward channel is not clipped: its step leaves the sphere inward.
    let got1 = &a.weights()[n..2 * n];
    assert!(norm(got1) < r);
}
