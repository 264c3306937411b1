//! The inner Lyapunov decision (docs/SPEC.md §4.4, `checks::inner_decision`) on in-process runs of the
//! case study: the default controller passes it with noise and without; the update law with its
//! sign reversed (a test-only configuration) fails it, also where the run still tracks within
//! every limit of the harness; a run without adaptation is decided on its residual alone.

use aerial_arm_control::Controller;
use aerial_arm_sim::{Run, Scenario, simulate};
use aerial_arm_verification::checks::{InnerDecision, Verdict, inner_decision};
use aerial_arm_verification::scenario::ChecksSection;

fn run(f: impl FnOnce(&mut Scenario)) -> (Scenario, Run) {
    let mut s = Scenario::default();
    f(&mut s);
    let r = simulate(&s).expect("a valid scenario");
    (s, r)
}

fn decide(s: &Scenario, r: &Run) -> InnerDecision {
    let c = Controller::new(s.controller.clone()).expect("valid controller");
    let samples: Vec<_> = r.samples.iter().map(|x| x.inner.clone()).collect();
    inner_decision(
        &samples,
        c.channels(),
        c.adaptive().beta(),
        s.controller.adaptive_enabled,
        s.controller.projection_radius,
        s.transient,
    )
    .expect("enough samples")
}

fn summary(d: &InnerDecision) -> String {
    d.channels
        .iter()
        .map(|c| {
            format!(
                "{}: {:?}, eps max {:.3e}, bound {:.3e}, max |z| {:.3e}, {} of {} tested violate",
                c.name, c.verdict, c.eps_max, c.bound, c.max_z, c.violations, c.tested
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Passed, with the weights' law matching the estimate, and at least `tested` channels tested
/// somewhere (a decision on no tested interval decides nothing).
fn passes_with(d: &InnerDecision, tested: usize) {
    assert_eq!(d.verdict, Verdict::Passed, "{}", summary(d));
    // The estimate the controller applied is its weights times the regressor used here (plus
    // the mass regressor's part, which the decision takes as applied control).
    assert!(d.estimate_mismatch < 1e-12, "{}", d.estimate_mismatch);
    let n = d.channels.iter().filter(|c| c.tested > 0).count();
    assert!(n >= tested, "{n} channels tested:\n{}", summary(d));
}

fn passes(d: &InnerDecision) {
    passes_with(d, d.channels.len());
}

/// The update law (37) reversed, in a controller that adapts slowly enough (every channel at
/// `beta`, no mass regressor) that the wrong push stays small: the `default` preset reversed
/// (joints and vertical position 100 times faster) diverges within seconds, which any check
/// sees.
fn slowly_reversed(s: &mut Scenario) {
    s.controller.reversed_update_law = true;
    s.controller.beta_factors = [1.0; 11];
    s.controller.mass_adaptation = None;
}

fn fails_in_most_tested_intervals(d: &InnerDecision) {
    assert!(
        matches!(d.verdict, Verdict::Failed(_)),
        "the decision must fail: {}",
        summary(d)
    );
    // Not a marginal failure: the reversed law's V_i' is positive in most intervals where the
    // theory promises a decrease, in the position channels at least.
    for c in &d.channels[..3] {
        assert!(
            c.violations * 2 > c.tested && c.tested > 100,
            "{}",
            summary(d)
        );
    }
}

/// The second joint's errors (a 24.5 rad/s loop) stay where the terms of sampling and
/// measuring match the promised decrease, with noise and without: that channel goes untested
/// (never violated); every other channel is tested.
#[test]
fn the_default_case_study_passes_with_and_without_noise() {
    let (s, r) = run(|_| {});
    passes_with(&decide(&s, &r), 10);
    let (s, r) = run(|s| s.plant.noise.enabled = false);
    passes_with(&decide(&s, &r), 10);
}

#[test]
fn the_exact_model_passes() {
    let (s, r) = run(|s| {
        s.plant.noise.enabled = false;
        s.controller.nominal_factor = 1.0;
    });
    passes(&decide(&s, &r));
}

/// Negative control: the adaptation pushes the wrong way. Noise off, the run still tracks
/// within every limit the harness applies, and the decision says no.
#[test]
fn a_reversed_update_law_fails_while_it_still_tracks() {
    let (s, r) = run(|s| {
        s.plant.noise.enabled = false;
        slowly_reversed(s);
    });
    let limits = ChecksSection::default();
    let a = &r.after_transient;
    let tracked = [
        (a.e_p.max, limits.e_p_max),
        (a.e_o.max, limits.e_o_max),
        (a.vehicle_position.max, limits.vehicle_position_max),
        (a.vehicle_orientation.max, limits.vehicle_orientation_max),
        (a.joints.max, limits.joint_max),
    ];
    assert!(
        tracked.iter().all(|(x, lim)| x <= lim),
        "the negative control must still track: {tracked:?}"
    );
    fails_in_most_tested_intervals(&decide(&s, &r));
}

#[test]
fn a_reversed_update_law_fails_with_noise() {
    let (s, r) = run(slowly_reversed);
    fails_in_most_tested_intervals(&decide(&s, &r));
}

/// Without adaptation the regressor is absent: eps is the whole uncertainty and V_i has no
/// weight term. The decision must not fail such a run for the law it does not run (taking
/// the update law as active, V_i' keeps the uncancelled term and fails in every channel).
#[test]
fn a_run_without_adaptation_is_decided_on_its_residual() {
    let (s, r) = run(|s| s.controller.adaptive_enabled = false);
    let d = decide(&s, &r);
    passes(&d);
    // Taken as adaptive (weights frozen at zero: a law that does not cancel), it fails.
    let mut as_if = s.clone();
    as_if.controller.adaptive_enabled = true;
    assert!(matches!(decide(&as_if, &r).verdict, Verdict::Failed(_)));
    // ... and its residual is the uncertainty itself: no less than with adaptation.
    let (s1, r1) = run(|_| {});
    let on = decide(&s1, &r1);
    for (a, b) in d.channels.iter().zip(&on.channels) {
        assert!(
            a.eps_rms >= 0.5 * b.eps_rms,
            "{}: {} vs {}",
            a.name,
            a.eps_rms,
            b.eps_rms
        );
    }
}
