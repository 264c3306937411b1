//! The paper's case study (§5) in closed loop, in process: controller at 250 Hz, plant by RK4
//! between samples, seeded measurement noise. Figures asserted after the first 2 s.

use aerial_arm_control::{ControllerConfig, Preset};
use aerial_arm_sim::{Outcome, Run, Scenario, simulate};

fn run(seed: u64, adaptive: bool, noise: bool) -> Run {
    let mut s = Scenario::default();
    s.plant.noise.seed = seed;
    s.plant.noise.enabled = noise;
    s.controller.adaptive_enabled = adaptive;
    simulate(&s).expect("valid scenario")
}

fn completed(r: &Run) {
    assert_eq!(r.outcome, Outcome::Completed);
    assert_eq!(
        r.samples.len(),
        15001,
        "60 s at 250 Hz plus the initial sample"
    );
    assert!(r.samples.iter().all(|s| s.xi.iter().all(|x| x.is_finite())));
}

/// docs/SPEC.md §3 / issue 3 bounds: after 2 s, ||e_p|| <= 0.015 m and ||e_o|| <= 0.025 on every seed;
/// vehicle and joint errors bounded as in Fig. 5 (vehicle position ~0.016 m, orientation
/// ~0.1 rad, joints ~0.08 rad); the adaptive term lowers the RMS vehicle position error.
#[test]
fn default_preset_tracks_the_case_study_on_several_seeds() {
    for seed in [1, 2, 3, 7] {
        let on = run(seed, true, true);
        let off = run(seed, false, true);
        completed(&on);
        completed(&off);
        let a = &on.after_transient;
        eprintln!(
            "seed {seed}: e_p max {:.4} rms {:.4} | e_o max {:.4} rms {:.4} | vehicle pos max {:.4} rms {:.4} (off: rms {:.4}) | orient max {:.4} | joints max {:.4}",
            a.e_p.max,
            a.e_p.rms,
            a.e_o.max,
            a.e_o.rms,
            a.vehicle_position.max,
            a.vehicle_position.rms,
            off.after_transient.vehicle_position.rms,
            a.vehicle_orientation.max,
            a.joints.max
        );
        assert!(a.e_p.max <= 0.015, "seed {seed}: max ||e_p|| {}", a.e_p.max);
        assert!(a.e_o.max <= 0.025, "seed {seed}: max ||e_o|| {}", a.e_o.max);
        assert!(
            a.vehicle_position.max <= 0.016,
            "seed {seed}: {}",
            a.vehicle_position.max
        );
        assert!(
            a.vehicle_orientation.max <= 0.15,
            "seed {seed}: {}",
            a.vehicle_orientation.max
        );
        assert!(a.joints.max <= 0.08, "seed {seed}: {}", a.joints.max);
        assert!(
            a.vehicle_position.rms < 0.8 * off.after_transient.vehicle_position.rms,
            "seed {seed}: adaptation must lower the vehicle position RMS error: {} vs {}",
            a.vehicle_position.rms,
            off.after_transient.vehicle_position.rms
        );
        assert!(on.samples.last().unwrap().chi_norm > 0.0);
        assert_eq!(off.samples.last().unwrap().chi_norm, 0.0);
    }
}

/// Noise off, the tracking is limited only by the controller: a few millimetres.
///
/// A regression test, not a derived bound: the limits are the measured figures (commit 26b7a71
/// and after, whole run: max ||e_p|| 0.00168 m, max ||e_o|| 0.00478) with about 1.7x headroom,
/// so that a change of the controller that doubles the noise-free error fails here. What the
/// theory bounds is decided by the inner Lyapunov decision
/// (verification/tests/lyapunov_decision.rs), not by these numbers.
#[test]
fn noise_free_tracking_is_millimetric() {
    let r = run(1, true, false);
    completed(&r);
    let w = &r.whole;
    eprintln!(
        "noise off: e_p max {:.5}, e_o max {:.5}",
        w.e_p.max, w.e_o.max
    );
    assert!(w.e_p.max <= 0.003, "{}", w.e_p.max);
    assert!(w.e_o.max <= 0.008, "{}", w.e_o.max);
}

/// The same seed gives the same run, bit for bit; another seed gives another.
#[test]
fn runs_are_reproducible_from_the_seed() {
    let mut s = Scenario {
        stop_time: 3.0,
        ..Scenario::default()
    };
    let a = simulate(&s).unwrap();
    let b = simulate(&s).unwrap();
    assert_eq!(a.samples, b.samples);
    s.plant.noise.seed = 99;
    let c = simulate(&s).unwrap();
    assert_ne!(a.samples, c.samples);
}

/// Table 1 verbatim with the paper's CLIK form diverges (docs/SPEC.md §2); the run detects it, stops,
/// and reports the time, with every recorded value finite.
#[test]
fn paper_preset_divergence_is_detected_and_reported() {
    let s = Scenario {
        controller: ControllerConfig::preset(Preset::Paper),
        ..Scenario::default()
    };
    let r = simulate(&s).unwrap();
    match &r.outcome {
        Outcome::Stopped { time, reason } => {
            eprintln!("paper preset diverged at t = {time} s: {reason}");
            assert!(*time > 0.0 && *time < 60.0);
            assert!((r.samples.last().unwrap().time - time).abs() < 1e-9);
        }
        Outcome::Completed => panic!("Table 1 verbatim was expected to diverge"),
    }
    assert!(r.samples.iter().all(|s| s.xi.iter().all(|x| x.is_finite())));
    assert!(
        r.samples
            .iter()
            .all(|s| s.rotor_thrust.iter().all(|x| x.is_finite()))
    );
}
