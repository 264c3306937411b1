//! The tracking check's verdict on run figures built by hand: decided only on data that can
//! decide it, every exceeded limit named with its number, and the report's words on the
//! adaptive term stating what the run measured.

use aerial_arm_verification::checks;
use aerial_arm_verification::report::RunSummary;
use aerial_arm_verification::run::{ErrorNorms, ErrorStats, Outcome};
use aerial_arm_verification::scenario::ChecksSection;

/// The figures of `n` samples with constant norms (max = RMS = the value; NaN when `n = 0`,
/// as the run's own statistics give for an empty window).
fn stats(n: usize, e: ErrorNorms) -> ErrorStats {
    ErrorStats::of(std::iter::repeat_n(e, n))
}

fn norms(e_p: f64, e_o: f64, vehicle_position: f64, orientation: f64, joints: f64) -> ErrorNorms {
    ErrorNorms {
        e_p,
        e_o,
        vehicle_position,
        vehicle_orientation: orientation,
        joints,
    }
}

fn summary(adaptive: bool, outcome: Outcome, after: ErrorStats, simulated: f64) -> RunSummary {
    RunSummary {
        adaptive,
        outcome,
        simulated_time: simulated,
        wall_time: 1.0,
        real_time_factor: simulated,
        whole: after,
        after_transient: after,
        negative_thrust_fraction: 0.0,
        saturated_fraction: 0.0,
        payload: None,
    }
}

fn good() -> ErrorNorms {
    norms(0.010, 0.015, 0.004, 0.02, 0.01)
}

#[test]
fn an_empty_window_has_no_figures_and_is_not_evaluated() {
    let empty = stats(0, good());
    assert_eq!(empty.samples, 0);
    assert!(empty.e_p.max.is_nan() && empty.e_p.rms.is_nan() && empty.joints.max.is_nan());
    let on = summary(true, Outcome::Completed, empty, 1.0);
    let r = checks::tracking(&ChecksSection::default(), 2.0, &on, None);
    assert!(!r.passed);
    assert_eq!(r.verdict(), "NOT EVALUATED");
    let why = r.not_evaluated.as_deref().expect("a reason");
    assert!(why.contains("no sample after the 2 s transient"), "{why}");
    assert!(why.contains("1.000 s"), "{why}");
    assert!(r.summary.starts_with("NOT EVALUATED"), "{}", r.summary);
}

#[test]
fn a_stopped_run_fails_and_is_decided() {
    let on = summary(
        true,
        Outcome::Stopped {
            time: 0.196,
            reason: "diverged: ||e_p|| = 1.2 m > 1 m".into(),
        },
        stats(0, good()),
        0.196,
    );
    let r = checks::tracking(&ChecksSection::default(), 2.0, &on, None);
    assert!(!r.passed && r.not_evaluated.is_none());
    assert_eq!(r.verdict(), "FAIL");
    assert!(r.summary.contains("stopped at 0.196 s"), "{}", r.summary);
    // The criteria say why: the run did not complete.
    assert_eq!(
        r.failing()[0],
        "run completed (not stopped by the divergence limits)"
    );
}

#[test]
fn within_every_limit_passes_and_says_so_with_numbers() {
    let on = summary(true, Outcome::Completed, stats(100, good()), 10.0);
    let r = checks::tracking(&ChecksSection::default(), 2.0, &on, None);
    assert!(r.passed, "{}", r.summary);
    assert_eq!(r.verdict(), "pass");
    assert!(
        r.summary
            .contains("max ‖e_p‖ = 0.0100 m <= 0.015 m (e_p_max): ok"),
        "{}",
        r.summary
    );
    let figures = r.details["figures"].as_array().expect("figures");
    assert_eq!(figures.len(), 5);
    assert!(figures.iter().all(|f| f["within"] == true));
    assert_eq!(figures[4]["limit_key"], "joint_max");
    assert_eq!(figures[4]["limit"], 0.08);
    assert_eq!(r.details["samples_after_transient"], 100);
    assert!(
        r.failing().is_empty() && r.criteria.len() == 7,
        "{:?}",
        r.criteria
    );
}

#[test]
fn every_exceeded_limit_is_named_with_its_number() {
    // e_o and the joints beyond their limits, e_p within: the summary names both, with ">",
    // and neither reads as a passing number.
    let on = summary(
        true,
        Outcome::Completed,
        stats(100, norms(0.010, 0.0349, 0.004, 0.02, 0.2)),
        10.0,
    );
    let r = checks::tracking(&ChecksSection::default(), 2.0, &on, None);
    assert!(!r.passed && r.not_evaluated.is_none());
    let s = &r.summary;
    assert!(s.contains("2 of 5 limits exceeded"), "{s}");
    assert!(
        s.contains("max ‖e_o‖ = 0.0349 > 0.025 (e_o_max): EXCEEDED"),
        "{s}"
    );
    assert!(
        s.contains("max joint error = 0.2000 rad > 0.08 rad (joint_max): EXCEEDED"),
        "{s}"
    );
    assert!(!s.contains("e_p_max"), "{s}");
    // The same as numbers: exactly the two exceeded limits fail, each with its bound's name.
    assert_eq!(r.failing(), ["max ‖e_o‖", "max joint error"]);
    let e_o = r
        .criteria
        .iter()
        .find(|c| c.quantity == "max ‖e_o‖")
        .unwrap();
    assert_eq!((e_o.value, e_o.bound), (0.0349, 0.025));
    assert_eq!(e_o.comparison(), "0.0349 > 0.025 (e_o_max)");
    // A limit the README's first example does not show (vehicle orientation) is named too.
    let limits = ChecksSection {
        vehicle_orientation_max: 0.01,
        ..ChecksSection::default()
    };
    let on = summary(true, Outcome::Completed, stats(100, good()), 10.0);
    let r = checks::tracking(&limits, 2.0, &on, None);
    assert!(!r.passed);
    assert!(
        r.summary.contains(
            "max vehicle orientation error = 0.0200 rad > 0.01 rad (vehicle_orientation_max)"
        ),
        "{}",
        r.summary
    );
}

#[test]
fn the_adaptive_comparison_states_what_the_run_measured() {
    // Adaptive on: lower vehicle position error, higher orientation error. The note must say
    // both, and never that the term reduced the orientation error.
    let on = summary(
        true,
        Outcome::Completed,
        stats(100, norms(0.010, 0.0974, 0.003, 0.0974, 0.01)),
        10.0,
    );
    let off = summary(
        false,
        Outcome::Completed,
        stats(100, norms(0.011, 0.0966, 0.005, 0.0966, 0.01)),
        10.0,
    );
    let limits = ChecksSection {
        e_o_max: 1.0,
        vehicle_orientation_max: 1.0,
        ..ChecksSection::default()
    };
    let r = checks::tracking(&limits, 2.0, &on, Some(&off));
    let note = r
        .notes
        .iter()
        .find(|n| n.starts_with("Adaptive term on against off"))
        .expect("the comparison note");
    let (lower, not_lower) = note.split_once("; not lower: ").expect("both parts");
    assert!(
        lower.contains("vehicle position RMS 0.00300 against 0.00500 (-40 %)"),
        "{note}"
    );
    assert!(!lower.contains("orientation"), "{note}");
    assert!(
        not_lower.contains("vehicle orientation RMS 0.09740 against 0.09660"),
        "{note}"
    );
    assert!(
        not_lower.contains("joint RMS"),
        "equal is not lower: {note}"
    );
    assert!(!note.contains("visibly"), "{note}");
}
