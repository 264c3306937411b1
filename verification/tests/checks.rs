//! The stability checks of docs/SPEC.md §4 on the presets and on deliberately bad gain sets.

use aerial_arm_control::{ControllerConfig, Preset};
use aerial_arm_sim::PlantConfig;
use aerial_arm_verification::checks::{
    self, CheckResult, Linearization, LinearizationOptions, hover_reference, linearize,
};

fn default_cfg() -> ControllerConfig {
    ControllerConfig::preset(Preset::Default)
}

fn paper_cfg() -> ControllerConfig {
    ControllerConfig::preset(Preset::Paper)
}

/// The default preset with Table 1's roll/pitch gains `k_P = 2`, `k_V = 1`: an attitude loop
/// slower than the position loop it serves.
fn slow_attitude_cfg() -> ControllerConfig {
    let mut c = default_cfg();
    c.gains.pitch_p = 2.0;
    c.gains.pitch_v = 1.0;
    c.gains.roll_p = 2.0;
    c.gains.roll_v = 1.0;
    c
}

fn lin(cfg: &ControllerConfig) -> Linearization {
    let plant = PlantConfig::default();
    let r = hover_reference(&plant, &cfg.params);
    linearize(cfg, &plant, &r, &LinearizationOptions::default()).expect("linearisation")
}

fn check_lin(cfg: &ControllerConfig) -> CheckResult {
    let plant = PlantConfig::default();
    let r = hover_reference(&plant, &cfg.params);
    checks::linearization(cfg, &plant, &r)
}

/// Prints the result, and asserts its criteria are the verdict: a decided check has at least
/// one, and passes exactly when every one holds (so every test of a gain set that passes or
/// fails also tests that the report's numbers say why).
fn show(r: &CheckResult) {
    println!("[{}] passed = {}: {}", r.id, r.passed, r.summary);
    for (k, v) in &r.rows {
        println!("    {k}: {v}");
    }
    for c in &r.criteria {
        println!(
            "    criterion {}: {} ({})",
            c.quantity,
            c.comparison(),
            c.holds
        );
    }
    assert!(
        r.verdict_is_its_criteria(),
        "{}: the verdict ({}) is not its criteria's: {:?}",
        r.id,
        r.verdict(),
        r.criteria
    );
}

#[test]
fn default_passes_the_matrix_checks() {
    let cfg = default_cfg();
    for r in [
        checks::hurwitz(&cfg),
        checks::condition_48(&cfg),
        checks::lyapunov_matrices(&cfg),
    ] {
        show(&r);
        assert!(r.passed, "{}: {}", r.id, r.summary);
    }
    let h = checks::hurwitz(&cfg);
    assert_eq!(h.id, "hurwitz");
    assert!(h.details["max_re"].as_f64().unwrap() < 0.0);
    // The slowest inner channel of the default preset: the CLIK orientation,
    // s^2 + 5.5 s + 3.75, roots -0.5 * (5.5 - sqrt(5.5^2 - 15)).
    let expected = -0.5 * (5.5 - (5.5f64 * 5.5 - 15.0).sqrt());
    let got = h.details["max_re"].as_f64().unwrap();
    assert!((got - expected).abs() < 1e-12, "{got} vs {expected}");
    assert_eq!(h.details["max_re_group"], "clik_orientation");
}

#[test]
fn table1_fails_condition_48() {
    let r = checks::condition_48(&paper_cfg());
    show(&r);
    assert!(!r.passed);
    assert_eq!(
        r.failing(),
        ["lambda_min(K_v,O) (left side of (48))"],
        "{:?}",
        r.criteria
    );
    assert_eq!(
        r.criteria[1].comparison(),
        "0.6 <= 3.75 (lambda_max(K_p,O)^2 / (2 lambda_min(K_p,O)))"
    );
    assert_eq!(r.details["lhs"].as_f64().unwrap(), 0.6);
    assert!((r.details["rhs"].as_f64().unwrap() - 3.75).abs() < 1e-12);
    assert!(
        r.notes
            .iter()
            .any(|n| n.contains("Sufficient, not necessary"))
    );
    // The paper preset is still Hurwitz: (48) is sufficient, not necessary.
    assert!(checks::hurwitz(&paper_cfg()).passed);
}

#[test]
fn negative_gain_fails_hurwitz() {
    let mut cfg = default_cfg();
    cfg.gains.position_p[1] = -1.0;
    let r = checks::hurwitz(&cfg);
    show(&r);
    assert!(!r.passed);
    assert_eq!(
        r.failing(),
        ["max Re(lambda), vehicle position (p_x, p_y, p_z) (p_y)"]
    );
    assert_eq!(r.details["max_re_channel"], "p_y");
    assert_eq!(r.details["max_re_group"], "position");
    // s^2 + 5 s - 1: the positive root.
    let expected = 0.5 * (-5.0 + (25.0f64 + 4.0).sqrt());
    assert!((r.details["max_re"].as_f64().unwrap() - expected).abs() < 1e-12);
    // ... and P_z = blockdiag(diag(2 b k_P, 2 (k_V - b))) is then indefinite.
    let l = checks::lyapunov_matrices(&cfg);
    show(&l);
    assert!(!l.passed);
    assert_eq!(l.failing(), ["lambda_min(P_z) (Cholesky; channel p_y)"]);
}

#[test]
fn clik_orientation_polynomial() {
    // [[0, 1/2], [-Kp, -Kv]] has characteristic polynomial s^2 + Kv s + Kp/2.
    let (kp, kv) = (7.5, 0.6);
    let a = checks::clik_orientation_matrix(kp, kv);
    assert!((a.trace() + kv).abs() < 1e-15);
    assert!((a.determinant() - kp / 2.0).abs() < 1e-15);
}

#[test]
fn default_linearization_is_stable_with_margin_and_an_exact_equilibrium() {
    let cfg = default_cfg();
    let l = lin(&cfg);
    println!(
        "default: n = {}, rho = {:.6}, rate = {:.4} 1/s, residual = {:.3e} (max {:.3e} at {}), \
         thrust - weight = {:.3e} N, tilt refs = {:?}, {:.1} ms",
        l.state_labels.len(),
        l.spectral_radius,
        l.max_rate,
        l.equilibrium_residual,
        l.equilibrium_residual_max.0,
        l.equilibrium_residual_max.1,
        l.hover_thrust - l.weight,
        l.hover_tilt_reference,
        l.elapsed * 1e3
    );
    show(&check_lin(&cfg));
    assert!(
        l.clik_linearised(),
        "the CLIK is part of the loop in every mode"
    );
    assert!(
        l.state_labels
            .iter()
            .any(|n| n.starts_with("zeta_r''(k-1)")),
        "the predicted tilt's feedback (the last zeta_r'') is part of the state"
    );
    assert!(
        l.equilibrium_residual < 1e-10,
        "residual {}",
        l.equilibrium_residual
    );
    assert!((l.hover_thrust - l.weight).abs() < 1e-10 * l.weight);
    assert!(l.hover_tilt_reference.0.abs() < 1e-12 && l.hover_tilt_reference.1.abs() < 1e-12);
    assert!(l.stable());
    assert_eq!(l.structural_count(), 0);
    // Margin: every mode decays faster than 0.2 1/s (measured -0.293 1/s, the CLIK's slowest
    // internal mode; the bottom layer's slowest is -0.61 1/s): a regression bound.
    assert!(l.max_rate < -0.2, "max rate {}", l.max_rate);
    let r = check_lin(&cfg);
    assert!(r.passed, "{}", r.summary);
    assert_eq!(r.id, "linearization");
}

#[test]
fn slow_attitude_fails_the_linearization() {
    let cfg = slow_attitude_cfg();
    let l = lin(&cfg);
    println!(
        "slow attitude: rho = {:.6}, rate = {:.4} 1/s, residual = {:.3e}",
        l.spectral_radius, l.max_rate, l.equilibrium_residual
    );
    show(&check_lin(&cfg));
    assert!(l.equilibrium_residual < 1e-10);
    assert!(!l.stable(), "rho = {}", l.spectral_radius);
    assert!(!check_lin(&cfg).passed);
    // Still Hurwitz channel by channel: only the cascade is unstable.
    assert!(checks::hurwitz(&cfg).passed);
}

#[test]
fn paper_preset_fails_the_linearization() {
    let cfg = paper_cfg();
    let l = lin(&cfg);
    println!(
        "paper: n = {}, rho = {:.6}, rate = {:.4} 1/s, structural = {}, residual = {:.3e}",
        l.state_labels.len(),
        l.spectral_radius,
        l.max_rate,
        l.structural_count(),
        l.equilibrium_residual
    );
    show(&check_lin(&cfg));
    assert!(
        l.clik_linearised(),
        "Measured tilt: the CLIK is part of the loop"
    );
    assert!(l.equilibrium_residual < 1e-10);
    assert!(!l.stable());
    assert!(!check_lin(&cfg).passed);
}

/// The CLIK fed a slowly low-passed measured tilt (1 s) with no posture term: the top layer is
/// part of the loop and the redundancy's null space (dimension 9 - 6 = 3) is a set of
/// equilibria. The loop is stable only once those three modes at `lambda = 1` are recognised as
/// marginal by structure; with the posture term they are gone.
#[test]
fn null_space_equilibria_are_marginal_by_structure() {
    let mut cfg = default_cfg();
    cfg.clik_tilt = aerial_arm_control::ClikTilt::Filtered { time_constant: 1.0 };
    cfg.gains.null_space_posture = 0.0;
    let l = lin(&cfg);
    println!(
        "filtered tilt, no posture: rho = {:.6} (all {:.9}), structural = {}",
        l.spectral_radius,
        l.spectral_radius_all,
        l.structural_count()
    );
    assert!(l.clik_linearised());
    assert_eq!(l.structural_count(), 3);
    assert!(l.equilibrium_directions.iter().all(|d| d.equilibrium));
    assert!((l.spectral_radius_all - 1.0).abs() < 1e-6);
    assert!(l.stable(), "rho = {}", l.spectral_radius);
    assert!(check_lin(&cfg).passed);

    cfg.gains.null_space_posture = 1.0;
    let l = lin(&cfg);
    assert_eq!(l.structural_count(), 0);
    assert!(l.stable());
}

/// A tilted initial configuration is not a hover equilibrium: the equilibrium search finds the
/// loop's equilibrium nearby (the vehicle levels itself), linearises there and reports how far it
/// moved.
#[test]
fn tilted_start_moves_to_the_nearby_equilibrium() {
    let cfg = default_cfg();
    let mut plant = PlantConfig::default();
    plant.initial_xi[4] = 0.1;
    let r = hover_reference(&plant, &cfg.params);
    let l = linearize(&cfg, &plant, &r, &LinearizationOptions::default()).expect("linearisation");
    assert!(
        l.hover_residual > 1e-6,
        "the tilted start looked like an equilibrium"
    );
    assert!(l.newton_iterations > 0);
    assert!(l.is_equilibrium(), "residual {}", l.equilibrium_residual);
    let pitch = l
        .equilibrium_offset
        .iter()
        .find(|(k, _)| k == "xi.theta")
        .map(|(_, d)| *d)
        .expect("pitch moved");
    assert!(
        (pitch + 0.1).abs() < 0.02,
        "pitch offset {pitch}: the vehicle levels itself"
    );
    assert!(l.stable());
}

#[test]
fn reports_serialise_to_json() {
    let cfg = paper_cfg();
    for r in [
        checks::hurwitz(&cfg),
        checks::condition_48(&cfg),
        check_lin(&cfg),
        checks::lyapunov_matrices(&cfg),
    ] {
        show(&r);
        let v = serde_json::to_value(&r).expect("serialises");
        assert_eq!(v["id"], r.id);
        // The verdict and the comparisons are fields, not only words.
        assert_eq!(v["verdict"], r.verdict());
        let criteria = v["criteria"].as_array().expect("criteria");
        assert_eq!(criteria.len(), r.criteria.len());
        for (c, k) in criteria.iter().zip(&r.criteria) {
            assert!(["<", "<=", ">", ">=", "="].contains(&c["relation"].as_str().unwrap()));
            assert_eq!(c["holds"], k.holds);
            assert!(c["value"].is_number() || k.value.is_nan(), "{c}");
            assert!(c["bound"].is_number(), "{c}");
        }
    }
}

#[test]
fn a_lyapunov_series_too_short_for_its_window_is_not_evaluated() {
    // 5 samples after a 1 s transient: too few to split into thirds, so the boundedness is
    // not decided (the whole run's figures are kept only for information).
    let time: Vec<f64> = (0..=104).map(|k| k as f64 * 0.01).collect();
    let v: Vec<f64> = time.iter().map(|t| (-t).exp()).collect();
    let s = checks::lyapunov_series(&time, &v, &v, false, 1.0, None, None);
    assert!(!s.decided() && !s.v_o.decided && s.v_o.samples_after_transient == 5);
    assert!(!s.v_o.bounded && !s.passed());
    let r = checks::lyapunov(&default_cfg(), Some(&s));
    assert_eq!(r.verdict(), "NOT EVALUATED", "{}", r.summary);
    let why = r.not_evaluated.as_deref().unwrap();
    assert!(
        why.contains("after the 1 s transient (5 of the run's 105)"),
        "{why}"
    );
    assert!(!r.summary.contains(" bounded"), "{}", r.summary);
    // With the matrices failing too, the check is decided: it fails on them.
    let mut bad = default_cfg();
    bad.gains.position_p[1] = -1.0;
    let r = checks::lyapunov(&bad, Some(&s));
    assert_eq!(r.verdict(), "FAIL");
    show(&r);
    // One more sample decides.
    let time: Vec<f64> = (0..=105).map(|k| k as f64 * 0.01).collect();
    let v: Vec<f64> = time.iter().map(|t| (-t).exp()).collect();
    let s = checks::lyapunov_series(&time, &v, &v, false, 1.0, None, None);
    assert!(s.decided() && s.passed());
}

#[test]
fn lyapunov_series_decreasing_exponential() {
    let time: Vec<f64> = (0..=1000).map(|k| k as f64 * 0.01).collect();
    let v: Vec<f64> = time.iter().map(|t| (-t).exp()).collect();
    let s = checks::lyapunov_series(&time, &v, &v, true, 1.0, None, None);
    assert_eq!(s.v_o.decrease_fraction, 1.0);
    assert_eq!(s.v_i.decrease_fraction, 1.0);
    assert_eq!(s.v_i.largest_increase, 0.0);
    assert!(s.v_o.bounded && s.v_i.bounded && s.passed());
    assert!((s.v_i.max - 1.0).abs() < 1e-15);
    assert!((s.v_i.final_value - (-10.0f64).exp()).abs() < 1e-15);
    let r = checks::lyapunov(&default_cfg(), Some(&s));
    show(&r);
    assert!(r.passed);
}

#[test]
fn lyapunov_series_growth_is_not_bounded() {
    let time: Vec<f64> = (0..=1000).map(|k| k as f64 * 0.01).collect();
    let decaying: Vec<f64> = time.iter().map(|t| (-t).exp()).collect();
    let growing: Vec<f64> = time.iter().map(|t| 1e-3 * (0.5 * t).exp()).collect();
    let s = checks::lyapunov_series(&time, &decaying, &growing, false, 1.0, None, None);
    assert!(s.v_o.bounded);
    assert!(!s.v_i.bounded);
    assert_eq!(s.v_i.decrease_fraction, 0.0);
    assert!(s.v_i.largest_increase > 0.0);
    assert!(!s.passed());
    let r = checks::lyapunov(&default_cfg(), Some(&s));
    show(&r);
    assert!(!r.passed);
    assert_eq!(
        r.failing(),
        ["V_i: max over the last third of the window"],
        "{:?}",
        r.criteria
    );
    // A non-finite sample is not bounded either.
    let mut nan = decaying.clone();
    nan[500] = f64::NAN;
    assert!(!checks::lyapunov_series(&time, &nan, &decaying, false, 1.0, None, None).passed());
}

#[test]
fn lyapunov_series_noise_is_bounded() {
    // A stationary oscillation around a floor is bounded, and not monotone.
    let time: Vec<f64> = (0..=6000).map(|k| k as f64 * 0.01).collect();
    let v: Vec<f64> = time
        .iter()
        .map(|t| 1e-3 * (1.0 + 0.5 * (7.0 * t).sin() * (1.3 * t).cos()))
        .collect();
    let s = checks::lyapunov_series(&time, &v, &v, false, 2.0, None, None);
    assert!(s.passed());
    assert!(s.v_o.decrease_fraction > 0.3 && s.v_o.decrease_fraction < 0.7);
}

#[test]
fn lyapunov_series_growth_below_the_limit_level_is_bounded() {
    // A V_o that rises with the reference (its last third's maximum 4 times the first two thirds') but stays
    // below its limit level is bounded; the same growth past the level is not.
    let time: Vec<f64> = (0..=3000).map(|k| k as f64 * 0.01).collect();
    let rising: Vec<f64> = time.iter().map(|t| 1e-7 * (t / 6.5).exp()).collect();
    let top = rising.iter().copied().fold(0.0, f64::max);
    let flat = vec![1.0; time.len()];
    let below = checks::lyapunov_series(&time, &rising, &flat, false, 2.0, Some(2.0 * top), None);
    assert!(below.v_o.growing, "the test series must grow");
    assert!(below.v_o.within_level && below.v_o.bounded && below.passed());
    // The criterion that decides is the level, and it is named.
    let level = below.v_o.criteria();
    assert_eq!(level[1].bound_name.as_deref(), Some("its limit level c_o"));
    assert!(level.iter().all(|c| c.holds));
    let above = checks::lyapunov_series(&time, &rising, &flat, false, 2.0, Some(0.5 * top), None);
    assert!(above.v_o.growing && !above.v_o.within_level);
    assert!(!above.v_o.bounded && !above.passed());
    let growth = above.v_o.criteria();
    assert!(
        !growth[1].holds && growth[1].quantity.contains("last third"),
        "{growth:?}"
    );
    // Without a level the growth decides.
    assert!(!checks::lyapunov_series(&time, &rising, &flat, false, 2.0, None, None).passed());
    // A non-finite sample is not bounded, whatever the level.
    let mut nan = rising.clone();
    nan[10] = f64::NAN;
    assert!(!checks::lyapunov_series(&time, &nan, &flat, false, 2.0, Some(1e9), None).passed());
}

#[test]
fn v_o_level_is_the_divergence_limits_level_set() {
    // c_o = min(2 (1 - cos(angle / 2)), lambda_min(Q_P) position^2): with a generous position
    // the angle decides, with a tight one the position, and it scales with its square.
    let cfg = default_cfg();
    let l = checks::v_o_level(&cfg, 1e3, 1.2).expect("a level");
    assert!((l - 2.0 * (1.0 - 0.6f64.cos())).abs() < 1e-15, "{l}");
    let tight = checks::v_o_level(&cfg, 1e-3, 1.2).expect("a level");
    assert!(tight < l);
    let half = checks::v_o_level(&cfg, 0.5e-3, 1.2).expect("a level");
    assert!((tight / half - 4.0).abs() < 1e-9, "{tight} {half}");
    // An error angle of pi is the whole sphere: 2 (1 - cos(pi/2)) = 2.
    let sphere = checks::v_o_level(&cfg, 1e3, 10.0).expect("a level");
    assert!((sphere - 2.0).abs() < 1e-12, "{sphere}");
}

#[test]
fn v_i_level_is_the_divergence_level_plus_the_constrained_estimates() {
    // Adaptive term off: the estimate part is 0 and c_i = c_z, the error part at which a
    // position or tilt error reaches its limit; with a tight position it scales with its square.
    let mut off = default_cfg();
    off.adaptive_enabled = false;
    let c_z = checks::v_i_level(&off, 1e-3, 1.2).expect("a level");
    let half = checks::v_i_level(&off, 0.5e-3, 1.2).expect("a level");
    assert!((c_z / half - 4.0).abs() < 1e-9, "{c_z} {half}");
    let channels = off.gains.channels(off.lyapunov_b_ratio);
    let lambda_p = (0..3)
        .map(|i| channels[i].q().symmetric_eigen().eigenvalues.min())
        .fold(f64::INFINITY, f64::min);
    assert!((c_z - 0.5 * lambda_p * 1e-6).abs() < 1e-15, "{c_z}");
    // On: the projection bounds the weights' part by sum beta_i/2 R^2, which scales with R^2;
    // the clipped mass estimate adds a part independent of R.
    let on = default_cfg();
    let r = on.projection_radius.expect("the default preset projects");
    let at = |radius: f64| {
        let mut c = on.clone();
        c.projection_radius = Some(radius);
        checks::v_i_level(&c, 1.0, 1.2).expect("a level")
    };
    let beta: f64 = on.channel_beta().iter().sum();
    let (full, halved) = (at(r), at(0.5 * r));
    assert!(
        ((full - halved) - 0.75 * 0.5 * beta * r * r).abs() < 1e-9 * full,
        "{full} {halved}"
    );
    let mut no_mass = on.clone();
    no_mass.mass_adaptation = None;
    let without = checks::v_i_level(&no_mass, 1.0, 1.2).expect("a level");
    assert!(
        full > without,
        "the mass estimate adds its part: {full} {without}"
    );
    // Adaptive without projection: the estimate is not bounded by construction, no level.
    let mut drift = on.clone();
    drift.projection_radius = None;
    assert_eq!(checks::v_i_level(&drift, 1.0, 1.2), None);
}

/// The tilt factor `k` (test-only `predicted_tilt_scale`) at which the linearisation of the
/// default loop, with the CLIK and its predicted-tilt feedback part of the state, turns unstable
/// (bisection, to 1e-3 relative).
fn destabilising_tilt_factor() -> f64 {
    let stable = |k: f64| {
        let mut c = default_cfg();
        c.predicted_tilt_scale = k;
        lin(&c).stable()
    };
    let (mut lo, mut hi) = (1.0, 20.0);
    assert!(stable(lo) && !stable(hi));
    while hi - lo > 1e-3 * lo {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A case the linearisation must get right: scaling the tilt that the CLIK predicts from its
/// own acceleration reference closes a loop through the arm's lever (a tilt moves the end
/// effector 0.13 m below the centre of mass, the CLIK answers with an acceleration, which
/// predicts more tilt): large enough, it must destabilise. The linearisation finds the factor
/// k* (the predicted-tilt gain margin of the default loop), and the nonlinear simulation at
/// hover (noise off, adaptation off, the plant's own integrator, started 2 cm off the
/// reference) agrees: 10 % below k* the error dies out, 10 % above it grows.
#[test]
fn the_linearisation_finds_the_tilt_factor_that_destabilises_the_simulation() {
    let k = destabilising_tilt_factor();
    println!("the linearised loop turns unstable at predicted_tilt_scale = {k:.4}");
    assert!(
        k > 2.0,
        "the default loop has little predicted-tilt margin: {k}"
    );
    // Hover (the reference held at its start), the vehicle started 2 cm off it: the CLIK starts
    // on the measured configuration, so its own loop (the one the factor scales) is excited.
    let sim = |factor: f64| {
        let mut s = aerial_arm_sim::Scenario {
            stop_time: 20.0,
            ..aerial_arm_sim::Scenario::default()
        };
        s.trajectory.turns = 0.0;
        s.trajectory.amplitude_x = 0.0;
        s.trajectory.amplitude_y = 0.0;
        s.trajectory.climb = 0.0;
        s.trajectory.rotation = 0.0;
        s.plant.initial_xi[0] += 0.02;
        s.plant.noise.enabled = false;
        s.controller.adaptive_enabled = false;
        s.controller.predicted_tilt_scale = factor;
        let run = aerial_arm_sim::simulate(&s).expect("valid scenario");
        // The largest ||e_p|| over the last 5 s.
        let late = run
            .samples
            .iter()
            .filter(|x| x.time >= 15.0)
            .map(|x| x.errors.e_p)
            .fold(0.0, f64::max);
        (run, late)
    };
    let ((below, late_below), (above, late_above)) = (sim(0.9 * k), sim(1.1 * k));
    println!(
        "0.9 k*: {:?}, max e_p over the last 5 s {late_below:.3e}; 1.1 k*: {:?}, {late_above:.3e}",
        below.outcome, above.outcome
    );
    assert_eq!(
        below.outcome,
        aerial_arm_sim::Outcome::Completed,
        "{:?}",
        below.outcome
    );
    // Below k* the error dies out; above, it grows into divergence or a large limit cycle.
    assert!(late_below < 1e-4, "{late_below}");
    let diverged =
        matches!(above.outcome, aerial_arm_sim::Outcome::Stopped { .. }) || late_above > 1e-2;
    assert!(
        diverged,
        "10 % above k* = {k}: {:?}, max e_p over the last 5 s {late_above}",
        above.outcome
    );
}

/// The linearisation about the configurations along the reference: the default loop is stable
/// at each of the four (and they differ from hover: the CLIK moved the vehicle 6 m up); the slow
/// attitude loop fails at each.
#[test]
fn the_linearisation_along_the_reference_decides_every_point() {
    let plant = PlantConfig::default();
    let traj = aerial_arm_control::CaseStudyParams::default();
    let times = aerial_arm_verification::LINEARISATION_TIMES;
    let points = checks::points_along_reference(&default_cfg(), &plant, &traj, &times)
        .expect("the CLIK runs along the reference");
    assert_eq!(points.len(), times.len());
    let last = points.last().unwrap().1;
    assert!(
        (last[2] - plant.initial_xi[2] - 6.0).abs() < 0.1,
        "the CLIK followed the climb: {last:?}"
    );
    let along = |cfg: &ControllerConfig| {
        checks::linearization_along(cfg, &plant, &plant.params, &traj, &times)
    };
    let good = along(&default_cfg());
    show(&good);
    assert!(good.passed, "{}", good.summary);
    let rows = |r: &CheckResult, needle: &str| {
        r.rows
            .iter()
            .filter(|(k, v)| k.starts_with("along the reference") && v.starts_with(needle))
            .count()
    };
    assert_eq!(rows(&good, "stable"), times.len());
    let bad = along(&slow_attitude_cfg());
    assert!(!bad.passed, "{}", bad.summary);
    assert_eq!(rows(&bad, "NOT stable"), times.len());
}

/// A campaign's runs share the points along the reference: with one cache, a run whose plant
/// masses are perturbed gets the same points and the same verdict, numbers and rows as without
/// the cache, and the CLIK is run once; a plant that starts elsewhere gets points of its own.
#[test]
fn the_points_along_the_reference_are_shared_only_where_they_are_the_same() {
    let traj = aerial_arm_control::CaseStudyParams::default();
    let times = aerial_arm_verification::LINEARISATION_TIMES;
    let cfg = default_cfg();
    let cache = checks::PointsCache::default();
    let nominal = PlantConfig::default();
    let mut heavier = PlantConfig::default();
    heavier.params.vehicle_mass *= 1.02;
    heavier.params.links[2].mass *= 0.95;
    for plant in [&nominal, &heavier] {
        let cached =
            checks::linearization_along_cached(&cfg, plant, &plant.params, &traj, &times, &cache);
        let fresh = checks::linearization_along(&cfg, plant, &plant.params, &traj, &times);
        show(&cached);
        assert_eq!(cached.passed, fresh.passed);
        assert_eq!(cached.criteria, fresh.criteria);
        // Every row but the time the linearisation took.
        let untimed = |r: &CheckResult| {
            r.rows
                .iter()
                .filter(|(k, _)| k != "time")
                .cloned()
                .collect::<Vec<_>>()
        };
        assert_eq!(untimed(&cached), untimed(&fresh));
    }
    assert_eq!(cache.len(), 1, "the CLIK ran once for both plants");
    // Another initial configuration is another CLIK run: not served from the cache.
    let mut moved = PlantConfig::default();
    moved.initial_xi[0] += 0.5;
    let p = cache.points(&cfg, &moved, &traj, &times).unwrap();
    let q = checks::points_along_reference(&cfg, &moved, &traj, &times).unwrap();
    assert_eq!(p, q);
    assert_ne!(
        p,
        cache.points(&cfg, &nominal, &traj, &times).unwrap(),
        "the moved start gives other points"
    );
    assert_eq!(cache.len(), 2);
}
