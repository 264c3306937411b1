//! The harness on the real FMUs (built into target/fmu by scripts/build-fmus, which
//! scripts/test runs first).

use std::path::{Path, PathBuf};
use std::process::Command;

use aerial_arm_verification::master::Fmus;
use aerial_arm_verification::report::RunSummary;
use aerial_arm_verification::run::{Outcome, run};
use aerial_arm_verification::scenario::Scenario;
use aerial_arm_verification::{
    campaign, checks, decide, decide_per_run, decide_run, decide_static,
};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A scratch folder named `prefix`..., removed when the value is dropped.
fn scratch(prefix: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(prefix).tempdir().unwrap()
}

fn scenario(name: &str) -> Scenario {
    let path = root().join("scenarios").join(format!("{name}.toml"));
    let s = Scenario::load(&path).expect("the shipped scenarios load");
    for p in [&s.fmus.trajectory, &s.fmus.controller, &s.fmus.plant] {
        assert!(
            p.exists(),
            "{} is missing: build the FMUs first with scripts/build-fmus (scripts/test does)",
            p.display()
        );
    }
    s
}

fn fmus(s: &Scenario) -> Fmus {
    Fmus::load(&s.fmus.trajectory, &s.fmus.controller, &s.fmus.plant).expect("the FMUs load")
}

fn set(s: &mut Scenario, name: &str, v: f64) {
    s.controller
        .parameters
        .insert(name.into(), toml::Value::Float(v));
}

/// The default scenario passes every check (the co-simulation with and without adaptation).
#[test]
fn default_scenario_passes_every_check() {
    let s = scenario("case-study");
    let f = fmus(&s);
    let on = run(&s, &f, None, &[], false, "", &|_| {}).unwrap();
    let off = run(&s, &f, Some(false), &[], false, "-off", &|_| {}).unwrap();
    assert_eq!(on.outcome, Outcome::Completed);
    let end = s.experiment.start_time + s.experiment.transient;
    let (son, soff) = (
        RunSummary::of(&on, end, &s.checks),
        RunSummary::of(&off, end, &s.checks),
    );
    let mut checks = decide(&s, &on);
    checks.push(checks::tracking(
        &s.checks,
        s.experiment.transient,
        &son,
        Some(&soff),
    ));
    for c in &checks {
        assert!(c.passed, "{}: {}", c.id, c.summary);
        // Decided, not NOT EVALUATED: a check that stops deciding must not pass this test.
        assert_eq!(c.not_evaluated, None, "{}: {}", c.id, c.summary);
        verdict_is_its_criteria(c);
    }
    let ids: Vec<&str> = checks.iter().map(|c| c.id).collect();
    assert_eq!(
        ids,
        [
            "hurwitz",
            "condition48",
            "linearization",
            "lyapunov",
            "tracking"
        ]
    );
    assert!(
        son.after_transient.vehicle_position.rms < 0.8 * soff.after_transient.vehicle_position.rms
    );
    eprintln!(
        "harness run: {:.3} s wall for 60 s ({:.0}x real time)",
        on.wall_time, son.real_time_factor
    );
}

/// Tight rotors through the FMUs: the Plant FMU clips each rotor at 7 N (hover needs 5.6 N)
/// and the Controller FMU allocates within that. With the default anti-windup window the
/// short, frequent cuts of the collective leave the vertical estimate free to adapt and the
/// case study tracks; with window 0 (every cut sample stops the update) the vertical estimate
/// starves and tracking fails (measured: max ||e_p|| 0.0120 against 0.0264 m, in process, seed
/// 1). In both, the Lyapunov check's reconstruction of the update law, which follows the
/// FMU's `frozen_channels`, is the FMU's estimate: at window 0 channels are frozen at many
/// samples, so a reconstruction that followed `cut_channels` instead would not be.
#[test]
fn tight_rotor_limits_track_with_the_default_anti_windup_and_not_with_a_zero_window() {
    let base = scenario("case-study");
    let f = fmus(&base);
    let mut tracking = Vec::new();
    for window in [0.2, 0.0] {
        let mut s = base.clone();
        s.plant
            .parameters
            .insert("thrust_limits_enabled".into(), toml::Value::Boolean(true));
        s.plant
            .parameters
            .insert("thrust_max".into(), toml::Value::Float(7.0));
        s.controller
            .parameters
            .insert("actuator_limits_enabled".into(), toml::Value::Boolean(true));
        set(&mut s, "thrust_max", 7.0);
        set(&mut s, "anti_windup_window", window);
        let rec = run(&s, &f, None, &[], false, "", &|_| {}).unwrap();
        assert_eq!(rec.outcome, Outcome::Completed, "window {window}");
        let lyap = decide(&s, &rec)
            .into_iter()
            .find(|c| c.id == "lyapunov")
            .unwrap();
        let law = lyap
            .criteria
            .iter()
            .find(|c| c.quantity == "inner decision: max |delta_hat - Lambda chi_hat|")
            .expect("the inner decision compares the estimate with the law");
        assert!(law.holds, "window {window}: {law:?}");
        let end = s.experiment.start_time + s.experiment.transient;
        let summary = RunSummary::of(&rec, end, &s.checks);
        let t = checks::tracking(&s.checks, s.experiment.transient, &summary, None);
        verdict_is_its_criteria(&t);
        tracking.push((t.passed, summary.after_transient.e_p.max));
    }
    assert!(tracking[0].0, "default window: {tracking:?}");
    assert!(!tracking[1].0, "window 0: {tracking:?}");
}

/// A negative gain fails the Hurwitz check (read back from the Controller FMU it was set on).
#[test]
fn negative_gain_fails_hurwitz() {
    let mut s = scenario("case-study");
    set(&mut s, "K_pP[1]", -1.0);
    s.experiment.stop_time = s.experiment.step;
    let rec = run(&s, &fmus(&s), None, &[], false, "", &|_| {}).unwrap();
    assert_eq!(rec.controller.gains.position_p[0], -1.0);
    let checks = decide_static(&s, &rec);
    let h = checks.iter().find(|c| c.id == "hurwitz").unwrap();
    assert!(!h.passed, "{}", h.summary);
    checks.iter().for_each(verdict_is_its_criteria);
    assert_eq!(
        h.failing(),
        ["max Re(lambda), vehicle position (p_x, p_y, p_z) (p_x)"]
    );
    let c48 = checks.iter().find(|c| c.id == "condition48").unwrap();
    assert!(c48.passed);
}

/// A deliberately slow attitude loop (Table 1's 2 and 1) with otherwise default gains: every
/// channel is Hurwitz and (48) holds, but the cascade is unstable and the linearisation says so.
#[test]
fn slow_attitude_loop_fails_the_linearisation() {
    let mut s = scenario("case-study");
    for (n, v) in [
        ("k_thetaP", 2.0),
        ("k_thetaV", 1.0),
        ("k_phiP", 2.0),
        ("k_phiV", 1.0),
    ] {
        set(&mut s, n, v);
    }
    s.experiment.stop_time = s.experiment.step;
    let rec = run(&s, &fmus(&s), None, &[], false, "", &|_| {}).unwrap();
    assert_eq!(rec.controller.gains.pitch_p, 2.0);
    let checks = decide_static(&s, &rec);
    let get = |id: &str| checks.iter().find(|c| c.id == id).unwrap();
    assert!(get("hurwitz").passed);
    assert!(get("condition48").passed);
    assert!(
        !get("linearization").passed,
        "{}",
        get("linearization").summary
    );
    checks.iter().for_each(verdict_is_its_criteria);
    let lin = get("linearization");
    let unstable = lin
        .criteria
        .iter()
        .find(|c| c.quantity == "spectral radius of the one-period map, at hover")
        .unwrap();
    assert!(!unstable.holds && unstable.value > 1.0, "{unstable:?}");
}

/// The paper preset diverges: the run stops cleanly with the time and reason, values finite.
#[test]
fn paper_preset_divergence_stops_the_run_cleanly() {
    let s = scenario("paper");
    let rec = run(&s, &fmus(&s), None, &[], true, "", &|_| {}).unwrap();
    match &rec.outcome {
        Outcome::Stopped { time, reason } => {
            assert!(*time > 0.0 && *time < 5.0, "{time}");
            assert!(reason.contains("diverged"), "{reason}");
        }
        o => panic!("expected divergence, got {o:?}"),
    }
    assert!(rec.columns.iter().all(|c| c.iter().all(|x| x.is_finite())));
    assert!(rec.columns[0].len() > 10);
}

/// The harness's co-simulation through the FMUs reproduces the in-process simulation of the
/// controller library with the same seed. Same code, same inputs, the same order of operations
/// and time advanced as t += h on both sides: the agreement is exact; 1e-9 m would still be
/// far below the 5 mm measurement noise.
#[test]
fn harness_agrees_with_the_in_process_simulation() {
    let s = scenario("case-study");
    let rec = run(&s, &fmus(&s), None, &[], true, "", &|_| {}).unwrap();
    let reference = aerial_arm_sim::simulate(&aerial_arm_sim::Scenario::default()).unwrap();
    assert_eq!(reference.samples.len(), rec.columns[0].len());
    for k in 1..=3 {
        let col = rec
            .names
            .iter()
            .position(|n| n == &format!("plant.p_e[{k}]"))
            .unwrap();
        let d = rec.columns[col]
            .iter()
            .zip(&reference.samples)
            .map(|(a, b)| (a - b.p_e[k - 1]).abs())
            .fold(0.0, f64::max);
        assert!(d <= 1e-9, "p_e[{k}] differs by {d} m");
    }
    let e_ref = reference.after_transient.e_p.max;
    let e = rec.errors.stats(2.0, &[]).e_p.max;
    assert!((e - e_ref).abs() <= 1e-9, "{e} vs {e_ref}");
}

/// The same campaign twice gives the same summary (runs are independent and seeded).
#[test]
fn campaign_is_reproducible() {
    let mut s = scenario("case-study");
    s.experiment.stop_time = 4.0;
    s.experiment.transient = 1.0;
    let checks = |_: &aerial_arm_verification::run::RunRecord, _: &RunSummary| Vec::new();
    let a = campaign::campaign(&s, 6, &checks, &|| {}).unwrap();
    let b = campaign::campaign(&s, 6, &checks, &|| {}).unwrap();
    let strip = |c: &campaign::CampaignSummary| {
        let mut v = serde_json::to_value(c).unwrap();
        v["wall_time"] = 0.into();
        for r in v["all"].as_array_mut().unwrap() {
            r["summary"]["wall_time"] = 0.into();
            r["summary"]["real_time_factor"] = 0.into();
        }
        v["worst"]["summary"]["wall_time"] = 0.into();
        v["worst"]["summary"]["real_time_factor"] = 0.into();
        v
    };
    assert_eq!(strip(&a), strip(&b));
    // Different seeds and perturbations give different runs.
    let e: Vec<f64> = a
        .all
        .iter()
        .map(|r| r.summary.as_ref().unwrap().after_transient.e_p.max)
        .collect();
    assert!(e.windows(2).any(|w| w[0] != w[1]));
    assert!(a.all.iter().all(|r| r.error.is_none()));
    // Any run replays alone from its index (`aerial-arm run --campaign-run K`).
    let (seed, overrides) = campaign::perturbation(&s, 3);
    let mut replay = s.clone();
    replay.plant.seed = Some(seed);
    let r = run(&replay, &fmus(&s), None, &overrides, false, "", &|_| {}).unwrap();
    let e3 = a.all[3].summary.as_ref().unwrap().after_transient;
    assert_eq!(
        r.errors
            .stats(s.experiment.start_time + s.experiment.transient, &[]),
        e3
    );
}

/// The binary: exit status 0 only when every required check passes; a malformed scenario gives
/// a message naming the file.
#[test]
fn exit_status_and_messages() {
    let bin = env!("CARGO_BIN_EXE_aerial-arm");
    let tmp = scratch("aerial-arm-test-");
    let dir = tmp.path();
    let ok = Command::new(bin)
        .args(["--quiet", "check"])
        .arg(root().join("scenarios/case-study.toml"))
        .arg("--out")
        .arg(dir)
        .status()
        .unwrap();
    assert_eq!(ok.code(), Some(0));
    let fail = Command::new(bin)
        .args(["--quiet", "check"])
        .arg(root().join("scenarios/paper.toml"))
        .arg("--out")
        .arg(dir)
        .status()
        .unwrap();
    assert_eq!(fail.code(), Some(1));
    let bad = dir.join("bad.toml");
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(&bad, "name = \"x\"\n[fmus]\ntrajectory = \"a.fmu\"\ncontroller = \"b.fmu\"\nplant = \"c.fmu\"\n[experiment]\nstep = -1.0\n").unwrap();
    let out = Command::new(bin)
        .args(["check"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(msg.contains("bad.toml") && msg.contains("step"), "{msg}");
    std::fs::write(&bad, "name = \"x\"\n[fmus]\ntrajectory = \"missing.fmu\"\ncontroller = \"b.fmu\"\nplant = \"c.fmu\"\n").unwrap();
    let out = Command::new(bin)
        .args(["check"])
        .arg(&bad)
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(
        msg.contains("missing.fmu") && msg.contains("no such file"),
        "{msg}"
    );
    // The path shown is the one resolved against the scenario's folder, and the message says so.
    assert!(
        msg.contains(&dir.join("missing.fmu").display().to_string())
            && msg.contains("resolved against the scenario file's folder"),
        "{msg}"
    );
}

/// The FMUs' messages are per run: runs in parallel threads of one process, each failing with
/// its own reason (a thrust floor of its own), each report their own FMU message, never
/// another run's; and a finished run leaves no message behind.
#[test]
fn fmu_messages_are_per_run() {
    use aerial_arm_verification::fmu_log;
    let base = scenario("case-study");
    let f = fmus(&base);
    let before = fmu_log::kept();
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..4)
            .map(|k| {
                let mut s = base.clone();
                s.experiment.stop_time = 0.2;
                let floor = 1000.0 + k as f64;
                set(&mut s, "min_thrust", floor);
                let f = &f;
                scope.spawn(move || {
                    let e = match run(&s, f, None, &[], false, "", &|_| {}) {
                        Err(e) => e.to_string(),
                        Ok(r) => format!("{:?}", r.outcome),
                    };
                    (floor, e)
                })
            })
            .collect();
        for h in handles {
            let (floor, e) = h.join().expect("the run's thread");
            assert!(
                e.contains(&format!("< {floor} N")),
                "the run with min_thrust = {floor} reports: {e}"
            );
            for other in (0..4).map(|k| 1000.0 + k as f64).filter(|x| *x != floor) {
                assert!(
                    !e.contains(&format!("< {other} N")),
                    "another run's message: {e}"
                );
            }
        }
    });
    assert_eq!(
        fmu_log::kept(),
        before,
        "finished runs leave their messages behind"
    );
}

/// The Lyapunov decision's data through the FMUs equal the in-process run's (the weights the
/// harness integrates from the controller's errors are the controller's own), the decision
/// passes, and an estimate that is not the update law's fails it (negative control of the
/// check that ties the FMU's adaptation to the theory's law).
#[test]
fn the_lyapunov_decision_sees_the_controllers_adaptation() {
    let s = scenario("case-study");
    let rec = run(&s, &fmus(&s), None, &[], false, "", &|_| {}).unwrap();
    let reference = aerial_arm_sim::simulate(&aerial_arm_sim::Scenario::default()).unwrap();
    assert_eq!(rec.inner.len(), reference.samples.len());
    let mut worst = [0.0f64; 3];
    for (a, b) in rec.inner.iter().zip(&reference.samples) {
        let b = &b.inner;
        let d = |x: &[f64], y: &[f64]| {
            x.iter()
                .zip(y)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max)
        };
        worst[0] = worst[0].max(d(&a.chi_hat, &b.chi_hat));
        worst[1] = worst[1].max(d(&a.xi_err, &b.xi_err).max(d(&a.xi_err_dot, &b.xi_err_dot)));
        worst[2] = worst[2].max(
            d(&a.measured_err, &b.measured_err)
                .max(d(&a.measured_err_dot, &b.measured_err_dot))
                .max(d(&a.delta_hat, &b.delta_hat)),
        );
    }
    assert!(worst.iter().all(|w| *w <= 1e-9), "{worst:?}");
    let lyap = |rec: &aerial_arm_verification::run::RunRecord| {
        decide(&s, rec)
            .into_iter()
            .find(|c| c.id == "lyapunov")
            .expect("the Lyapunov check is decided")
    };
    let ok = lyap(&rec);
    assert!(ok.passed, "{}", ok.summary);
    assert!(
        ok.summary.contains("inner-loop decision passes"),
        "{}",
        ok.summary
    );
    // An estimate pushed the wrong way (the sign of what the controller applied reversed).
    let mut wrong = rec.clone();
    for x in &mut wrong.inner {
        x.delta_hat.iter_mut().for_each(|d| *d = -*d);
    }
    let bad = lyap(&wrong);
    assert!(!bad.passed, "{}", bad.summary);
    assert!(bad.summary.contains("not the law"), "{}", bad.summary);
}

/// A payload through the harness: `[plant]` payload keys reach the Plant FMU; the tracking
/// figures leave out the 2 s after the pick-up (the peak there is reported apart, with the time
/// to recover); without the mass regressor and the bias (no adaptation) the same pick-up is not
/// recovered within the limits, with them it is. The campaign's payload and link-inertia keys
/// draw a payload in [0, payload_mass] and scale each link's tensor.
#[test]
fn a_payload_pick_up_is_left_out_of_the_figures_and_recovered_from() {
    let mut s = scenario("case-study");
    s.experiment.stop_time = 12.0;
    s.plant.payload_mass = Some(0.03);
    s.plant.payload_pick_time = Some(6.0);
    let f = fmus(&s);
    let end = s.experiment.transient_end();
    let on = run(&s, &f, None, &[], false, "", &|_| {}).unwrap();
    assert_eq!(on.outcome, Outcome::Completed);
    assert_eq!(on.plant.payload.mass, 0.03);
    assert_eq!(on.payload_windows(), vec![(6.0, 8.0)]);
    let sum = RunSummary::of(&on, end, &s.checks);
    let p = sum.payload.as_ref().expect("a pick-up inside the run");
    let whole_after = on.errors.stats(end, &[]);
    // The peak falls in the window left out: larger than what the figures report.
    assert!(p.peak.joints > sum.after_transient.joints.max, "{p:?}");
    assert_eq!(
        whole_after.joints.max,
        p.peak.joints.max(sum.after_transient.joints.max)
    );
    // Measured with 0.04 kg: every error within its limit for good 2.004 s after the pick-up,
    // and max ||e_p|| 0.0151 m after the window (just over 0.015): 0.03 kg leaves a margin.
    let recovery = p.recovery_time.expect("recovered");
    assert!(
        recovery > 0.1 && recovery < 3.0,
        "recovered after {recovery} s"
    );
    let tracking = |r: &RunSummary| checks::tracking(&s.checks, s.experiment.transient, r, None);
    assert!(tracking(&sum).passed, "{}", tracking(&sum).summary);
    // Negative control: no adaptation.
    let off = run(&s, &f, Some(false), &[], false, "-off", &|_| {}).unwrap();
    let sum_off = RunSummary::of(&off, end, &s.checks);
    assert!(!tracking(&sum_off).passed, "{}", tracking(&sum_off).summary);
    // Campaign keys.
    let mut c = s.clone();
    c.plant.payload_mass = None;
    c.campaign.payload_mass = 0.05;
    c.campaign.payload_time = 20.0;
    c.campaign.link_inertia = 0.2;
    let masses: Vec<f64> = (0..40)
        .map(|k| {
            let (_, o) = campaign::perturbation(&c, k);
            assert!(
                o.iter()
                    .any(|(n, x)| n == "payload_pick_time" && *x == 20.0)
            );
            assert!(o.iter().any(|(n, _)| n == "link[5].inertia.Izz"));
            o.iter().find(|(n, _)| n == "payload_mass").unwrap().1
        })
        .collect();
    assert!(masses.iter().all(|m| (0.0..=0.05).contains(m)));
    assert!(masses.iter().any(|m| *m < 0.01) && masses.iter().any(|m| *m > 0.04));
    // Without the keys the draws of the other parameters are unchanged.
    let (_, with) = campaign::perturbation(&c, 7);
    let (_, without) = campaign::perturbation(&s, 7);
    assert_eq!(&with[..without.len()], &without[..]);
}

/// Baselines (`[baselines]`): each variant runs the scenario's seed and plant with other
/// Controller FMU parameters and nothing else. The `none` baseline is the run without
/// adaptation exactly, `bias+mass` the default preset's own term exactly; the table tells a
/// term that tracks from one that does not (no adaptation fails where the scenario passes); a
/// custom variant with a parameter the FMU does not have is reported, not fatal; an unknown
/// built-in name is a scenario error.
#[test]
fn baselines_rerun_the_same_seed_with_other_adaptive_terms() {
    use aerial_arm_verification::baselines::{BaselinesSection, run_baselines};
    let mut s = scenario("case-study");
    s.experiment.stop_time = 12.0;
    s.plant.payload_mass = Some(0.03);
    s.plant.payload_pick_time = Some(6.0);
    s.baselines = BaselinesSection {
        variants: vec!["none".into(), "bias+mass".into(), "rbf".into()],
        custom: [(
            "typo".to_owned(),
            [("mass_adaptation_ratte".to_owned(), toml::Value::Float(5.0))].into(),
        )]
        .into(),
    };
    s.validate().unwrap();
    let f = fmus(&s);
    let end = s.experiment.transient_end();
    let on = RunSummary::of(
        &run(&s, &f, None, &[], false, "", &|_| {}).unwrap(),
        end,
        &s.checks,
    );
    let off = RunSummary::of(
        &run(&s, &f, Some(false), &[], false, "-off", &|_| {}).unwrap(),
        end,
        &s.checks,
    );
    let b = run_baselines(&s, &f, &[], &|_, _| {}).unwrap();
    assert_eq!(
        b.iter()
            .map(|b| b.baseline.name.as_str())
            .collect::<Vec<_>>(),
        ["none", "bias+mass", "rbf", "typo"]
    );
    let figures = |r: &RunSummary| serde_json::to_value(r.after_transient).unwrap();
    let none = b[0].summary.as_ref().unwrap();
    assert!(!none.adaptive);
    assert_eq!(figures(none), figures(&off));
    assert_eq!(figures(b[1].summary.as_ref().unwrap()), figures(&on));
    assert_ne!(figures(b[2].summary.as_ref().unwrap()), figures(&on));
    let tracking = aerial_arm_verification::tracking_passed(&s, &on);
    assert!(tracking && b[1].tracking && !b[0].tracking);
    let err = b[3].error.as_deref().expect("the typo is reported");
    assert!(err.contains("mass_adaptation_ratte"), "{err}");
    let table = aerial_arm_verification::report::baseline_table((&on, tracking), &b);
    assert_eq!(table.lines().count(), 2 + 1 + 4, "{table}");
    assert!(
        table.contains("| none (") && table.contains("did not run"),
        "{table}"
    );
    // An unknown built-in name fails the scenario's validation.
    s.baselines.variants.push("rfb".into());
    let e = s.validate().unwrap_err();
    assert!(e.contains("unknown variant `rfb`"), "{e}");
}

/// A campaign's baselines run the campaign's own seeds and perturbations: the `none` row's
/// run `k` is the campaign's run `k` without adaptation (replayed alone), and its pass count is
/// its runs' tracking verdicts.
#[test]
fn campaign_baselines_use_the_campaigns_runs() {
    use aerial_arm_verification::baselines::BaselinesSection;
    let mut s = scenario("case-study");
    s.experiment.stop_time = 4.0;
    s.experiment.transient = 1.0;
    s.baselines = BaselinesSection {
        variants: vec!["none".into()],
        ..Default::default()
    };
    let rows = campaign::baseline_campaigns(&s, 3, &|| {}).unwrap();
    assert_eq!(rows.len(), 1);
    let none = &rows[0];
    assert_eq!((none.name.as_str(), none.runs), ("none", 3));
    let (seed, overrides) = campaign::perturbation(&s, 2);
    let mut replay = s.clone();
    replay.plant.seed = Some(seed);
    let r = run(
        &replay,
        &fmus(&s),
        Some(false),
        &overrides,
        false,
        "",
        &|_| {},
    )
    .unwrap();
    let e2 = none.all[2].summary.as_ref().unwrap().after_transient;
    assert_eq!(r.errors.stats(s.experiment.transient_end(), &[]), e2);
    let passed = none
        .all
        .iter()
        .filter(|r| aerial_arm_verification::tracking_passed(&s, r.summary.as_ref().unwrap()))
        .count();
    assert_eq!(none.tracking_passed, passed);
}

/// A decided check passes exactly when each of its criteria holds, and has at least one.
fn verdict_is_its_criteria(c: &checks::CheckResult) {
    assert!(c.verdict_is_its_criteria(), "{}: {:?}", c.id, c.criteria);
}

/// A scenario file next to the test's results: `edit` applied to the case study's text, the
/// FMU paths made absolute.
fn scenario_file(dir: &Path, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let text = std::fs::read_to_string(root().join("scenarios/case-study.toml")).unwrap();
    let fmu = root().join("target/fmu");
    let text = text.replace("../target/fmu", &fmu.display().to_string());
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, edit(text)).unwrap();
    path
}

fn report_json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

/// The case study cut at 30 s, in the middle of the helix's acceleration, decides every check
/// as the full run does (before, V_o's growth test failed the Lyapunov check there: V_o follows
/// the reference's acceleration, 1.9e-5 in the first two thirds and 6.6e-5 in the last).
#[test]
fn the_verdicts_do_not_depend_on_where_the_run_stops() {
    let mut s = scenario("case-study");
    s.experiment.stop_time = 30.0;
    let rec = run(&s, &fmus(&s), None, &[], false, "", &|_| {}).unwrap();
    let sum = RunSummary::of(&rec, s.experiment.transient_end(), &s.checks);
    let mut all = decide(&s, &rec);
    all.push(checks::tracking(
        &s.checks,
        s.experiment.transient,
        &sum,
        None,
    ));
    for c in &all {
        assert!(c.passed, "{}: {}", c.id, c.summary);
        verdict_is_its_criteria(c);
    }
    let lyap = all.iter().find(|c| c.id == "lyapunov").unwrap();
    // V_o's criterion is its limit level, not the growth it shows at this cut.
    let v_o_level = lyap
        .criteria
        .iter()
        .find(|c| c.quantity == "V_o: max over the window")
        .expect("the level decides V_o");
    assert!(v_o_level.holds && v_o_level.value > 0.0);
    let v_o = &lyap.details["series"]["v_o"];
    assert_eq!(v_o["growing"], true, "the cut is where V_o grows: {v_o}");
    assert_eq!(v_o["within_level"], true, "{v_o}");
}

/// Run 257 of the case study's campaign: a healthy run (tracking and the inner decision pass)
/// whose reported `V_i` grows past twice its early maximum only because the mass estimate's
/// energy rises while it converges. Before `V_i` had a limit level the growth test failed it
/// (13.47 against 13.45, measured on the 1000-run campaign); now `c_i` decides, and without
/// the projection (no bound by construction) the growth test decides again and fails it.
#[test]
fn a_converging_estimate_is_not_v_i_divergence() {
    let s = scenario("case-study");
    let f = fmus(&s);
    let (seed, overrides) = campaign::perturbation(&s, 257);
    let mut sc = s.clone();
    sc.plant.seed = Some(seed);
    let rec = run(&sc, &f, None, &overrides, false, "#257", &|_| {}).unwrap();
    let lyap = decide(&sc, &rec)
        .into_iter()
        .find(|c| c.id == "lyapunov")
        .unwrap();
    verdict_is_its_criteria(&lyap);
    assert!(lyap.passed, "{}", lyap.summary);
    let v_i = &lyap.details["series"]["v_i"];
    assert_eq!(
        v_i["growing"], true,
        "the growth test alone fails it: {v_i}"
    );
    assert_eq!(v_i["within_level"], true, "{v_i}");
    let level = lyap
        .criteria
        .iter()
        .find(|c| c.quantity == "V_i: max over the window")
        .expect("the level decides V_i");
    assert_eq!(level.bound_name.as_deref(), Some("its limit level c_i"));
    // The same run decided without the projection: no level, the growth test fails it.
    let mut cfg = rec.controller.clone();
    cfg.projection_radius = None;
    assert_eq!(
        checks::v_i_level(&cfg, s.checks.divergence_position, s.checks.divergence_tilt),
        None
    );
    let e = &rec.errors;
    let series = checks::lyapunov_series(
        &e.time,
        &e.v_o,
        &e.v_i,
        false,
        s.experiment.transient_end(),
        None,
        None,
    );
    assert!(!series.v_i.bounded, "{:?}", series.v_i);
}

/// The decrease fractions are the test of the theory only with the exact model and no noise:
/// the Lyapunov check's `exact_and_noise_free` (and its note) follow the model the Controller
/// FMU ran with and the Plant FMU's noise, each alone. (Two mutants of that flag survived the
/// mutation sample of 2026-12-20: `&&` for `||`, `==` for `!=`.)
#[test]
fn the_decrease_fractions_test_the_theory_only_for_the_exact_model_without_noise() {
    let base = scenario("case-study");
    let f = fmus(&base);
    for (nominal, noise, exact) in [(1.0, false, true), (1.0, true, false), (0.9, false, false)] {
        let mut s = base.clone();
        s.experiment.stop_time = 6.0;
        s.controller.nominal_factor = Some(nominal);
        s.plant.noise = Some(noise);
        let rec = run(&s, &f, None, &[], false, "", &|_| {}).unwrap();
        let lyap = decide(&s, &rec)
            .into_iter()
            .find(|c| c.id == "lyapunov")
            .unwrap();
        assert_eq!(
            lyap.details["series"]["exact_and_noise_free"], exact,
            "nominal_factor {nominal}, noise {noise}"
        );
        let theory = lyap
            .notes
            .iter()
            .any(|n| n.starts_with("Exact model and no noise"));
        assert_eq!(theory, exact, "nominal_factor {nominal}, noise {noise}");
    }
}

/// Runs that cannot decide tracking (shorter than the transient, or a transient longer than the
/// run) are NOT EVALUATED with the reason, and the run does not exit 0.
#[test]
fn a_run_that_cannot_decide_tracking_does_not_exit_0() {
    let bin = env!("CARGO_BIN_EXE_aerial-arm");
    let tmp = scratch("aerial-arm-degenerate-");
    let dir = tmp.path();
    for (name, from, to) in [
        ("short", "stop_time = 60.0", "stop_time = 1.0"),
        ("long-transient", "transient = 2.0", "transient = 70.0"),
    ] {
        let path = scenario_file(dir, name, |t| t.replace(from, to));
        let out_dir = dir.join(name);
        let out = Command::new(bin)
            .args(["run"])
            .arg(&path)
            .arg("--out")
            .arg(&out_dir)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.code(), Some(1), "{name}: {stdout}");
        assert!(
            stdout.contains("NOT EVALUATED 5. Tracking"),
            "{name}: {stdout}"
        );
        assert!(!stdout.contains("0.0000 m"), "{name}: {stdout}");
        let report = report_json(&out_dir);
        assert_eq!(report["passed"], false);
        let tracking = report["checks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["id"] == "tracking")
            .unwrap();
        assert_eq!(tracking["passed"], false);
        let why = tracking["not_evaluated"].as_str().expect("a reason");
        assert!(why.contains("no sample after the"), "{name}: {why}");
        // The Lyapunov series have no window after the transient either: not evaluated, and
        // never called bounded on the samples of the transient.
        let lyapunov = report["checks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["id"] == "lyapunov")
            .unwrap();
        assert_eq!(lyapunov["verdict"], "NOT EVALUATED", "{name}: {lyapunov}");
        assert!(
            !lyapunov["summary"]
                .as_str()
                .unwrap()
                .contains("V_o bounded"),
            "{name}: {}",
            lyapunov["summary"]
        );
        every_verdict_is_its_criteria(&report);
        let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
        assert!(md.contains("**NOT EVALUATED**"), "{name}");
    }
}

/// A campaign whose runs diverge records them as stopped, with the time and reason and NaN
/// figures (never 0.0), counts them as the worst in the percentiles, and fails.
#[test]
fn a_diverging_campaign_records_its_stopped_runs() {
    let bin = env!("CARGO_BIN_EXE_aerial-arm");
    let tmp = scratch("aerial-arm-diverging-");
    let dir = tmp.path();
    let out = Command::new(bin)
        .args(["campaign"])
        .arg(root().join("scenarios/paper.toml"))
        .args(["--runs", "2", "--out"])
        .arg(dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains("2 of 2 runs stopped"), "{stdout}");
    assert!(stdout.contains("p50 ∞"), "{stdout}");
    assert!(!stdout.contains("0.00000"), "{stdout}");
    let csv = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == format!("\"{name}\""))
            .unwrap()
    };
    for line in lines {
        // The reason is quoted and may hold commas: read the fixed columns before it.
        let cells: Vec<&str> = line.splitn(5, ',').collect();
        assert_eq!(cells[col("completed")], "0", "{line}");
        let t: f64 = cells[col("stopped_at")].parse().unwrap();
        assert!(t > 0.0 && t < 5.0, "{line}");
        assert!(
            cells[4].contains("stopped at") && cells[4].contains("diverged"),
            "{line}"
        );
        assert!(line.contains(",NaN,NaN,NaN,NaN,NaN,NaN,"), "{line}");
    }
    let md = std::fs::read_to_string(dir.join("campaign.md")).unwrap();
    assert!(md.contains("2 of 2 runs stopped"), "{md}");
    assert!(!md.contains("Stopped {"), "{md}");
    assert!(md.contains("| max ‖e_p‖ (m) | ∞ | ∞ | ∞ | ∞ |"), "{md}");
}

/// `--runs 0`, `--threads 0` and `campaign.runs = 0` are refused with a message.
#[test]
fn a_campaign_needs_a_run_and_a_thread() {
    let bin = env!("CARGO_BIN_EXE_aerial-arm");
    let tmp = scratch("aerial-arm-zero-");
    let dir = tmp.path();
    let scenario = root().join("scenarios/case-study.toml");
    for args in [["--runs", "0"], ["--threads", "0"]] {
        let out = Command::new(bin)
            .arg("campaign")
            .arg(&scenario)
            .args(args)
            .arg("--out")
            .arg(dir)
            .output()
            .unwrap();
        let msg = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {msg}");
        assert!(
            msg.contains(args[0]) && msg.contains('0'),
            "{args:?}: {msg}"
        );
    }
    let path = scenario_file(dir, "zero", |t| t.replace("runs = 100", "runs = 0"));
    let out = Command::new(bin)
        .arg("campaign")
        .arg(&path)
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{msg}");
    assert!(msg.contains("campaign.runs = 0"), "{msg}");
    assert!(!dir.join("runs.csv").exists());
}

/// scenarios/TEMPLATE.toml, every key at its default, runs and passes through the binary.
#[test]
fn the_template_runs_and_passes() {
    let bin = env!("CARGO_BIN_EXE_aerial-arm");
    let tmp = scratch("aerial-arm-template-");
    let dir = tmp.path();
    let out = Command::new(bin)
        .args(["--quiet", "run"])
        .arg(root().join("scenarios/TEMPLATE.toml"))
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = report_json(dir);
    assert_eq!(report["passed"], true);
    every_verdict_is_its_criteria(&report);
}

/// Each check of a report.json carries its verdict and its criteria as fields, and a decided
/// check's verdict is every criterion holding.
fn every_verdict_is_its_criteria(report: &serde_json::Value) {
    for c in report["checks"].as_array().unwrap() {
        let criteria = c["criteria"].as_array().unwrap();
        assert!(!criteria.is_empty(), "{}: no criteria", c["id"]);
        let all = criteria.iter().all(|k| k["holds"] == true);
        match c["verdict"].as_str().unwrap() {
            "pass" => assert!(all && c["passed"] == true, "{c}"),
            "FAIL" => assert!(!all && c["passed"] == false, "{c}"),
            "NOT EVALUATED" => assert!(c["not_evaluated"].is_string(), "{c}"),
            v => panic!("verdict {v}"),
        }
    }
}

/// The README's example scenario runs as written (its FMU paths resolved from a scenario
/// folder) and passes.
#[test]
fn the_readme_example_scenario_runs() {
    let bin = env!("CARGO_BIN_EXE_aerial-arm");
    let tmp = scratch("aerial-arm-readme-");
    let dir = tmp.path();
    std::fs::create_dir_all(dir).unwrap();
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let example = readme
        .split("```toml")
        .skip(1)
        .map(|b| b.split("```").next().unwrap())
        .find(|b| b.trim_start().starts_with("name ="))
        .expect("a whole scenario in the README");
    let fmu = root().join("target/fmu");
    let path = dir.join("example.toml");
    std::fs::write(
        &path,
        example.replace("../target/fmu", &fmu.display().to_string()),
    )
    .unwrap();
    let out = Command::new(bin)
        .args(["--quiet", "run"])
        .arg(&path)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = report_json(&dir.join("out"));
    assert_eq!(
        report["provenance"]["controller"]["gains"]["pitch_p"],
        100.0
    );
    assert_eq!(report["provenance"]["seed"], 7);
}

/// A replay of a campaign run names its run, seed and perturbation, writes to its own folder,
/// checks the index, and decides the checks the campaign decided, with the same verdicts.
#[test]
fn a_replay_is_the_campaigns_run() {
    let bin = env!("CARGO_BIN_EXE_aerial-arm");
    let tmp = scratch("aerial-arm-replay-");
    let dir = tmp.path();
    let path = scenario_file(dir, "short", |t| {
        t.replace("stop_time = 60.0", "stop_time = 6.0")
            .replace("transient = 2.0", "transient = 1.0")
    });
    let out = Command::new(bin)
        .args(["--quiet", "campaign"])
        .arg(&path)
        .args(["--runs", "3"])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(out.status.code().is_some_and(|c| c <= 1), "{out:?}");
    let campaign: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("results/case-study-campaign/campaign.json")).unwrap(),
    )
    .unwrap();
    let k = 2;
    let out = Command::new(bin)
        .args(["--quiet", "run"])
        .arg(&path)
        .args(["--campaign-run", &k.to_string(), "--runs", "3"])
        .current_dir(dir)
        .output()
        .unwrap();
    let replay_dir = dir.join(format!("results/case-study-campaign-run-{k}"));
    assert!(replay_dir.join("report.json").exists(), "{out:?}");
    assert!(
        !dir.join("results/case-study/report.json").exists(),
        "a replay does not overwrite the nominal results"
    );
    let report = report_json(&replay_dir);
    let run = &campaign["all"][k];
    let r = &report["provenance"]["replay"];
    assert_eq!(r["campaign_run"], k);
    assert_eq!(r["seed"], run["seed"]);
    assert_eq!(r["perturbation"], run["overrides"]);
    assert_eq!(report["provenance"]["seed"], run["seed"]);
    // The campaign's checks, with its verdicts; its exit status follows them.
    let decided: Vec<(String, bool)> = report["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["required"] == true)
        .map(|c| (c["id"].as_str().unwrap().to_owned(), c["passed"] == true))
        .collect();
    let required = campaign_required();
    let expected: Vec<(String, bool)> = run["checks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| (c[0].as_str().unwrap().to_owned(), c[1] == true))
        .filter(|(id, _)| required.contains(id))
        .collect();
    assert_eq!(decided, expected);
    assert_eq!(
        out.status.code(),
        Some(if expected.iter().all(|(_, p)| *p) {
            0
        } else {
            1
        })
    );
    let md = std::fs::read_to_string(replay_dir.join("report.md")).unwrap();
    assert!(
        md.contains(&format!(
            "Replay of campaign run {k} (seed {})",
            run["seed"]
        )),
        "{md}"
    );
    // An index the campaign does not have is refused.
    let out = Command::new(bin)
        .args(["run"])
        .arg(&path)
        .args(["--campaign-run", "100000"])
        .current_dir(dir)
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{msg}");
    assert!(
        msg.contains("--campaign-run 100000") && msg.contains("0 to 99"),
        "{msg}"
    );
}

/// The case study's `[campaign] required`.
fn campaign_required() -> Vec<String> {
    scenario("case-study").campaign.required
}

/// The CLIK's internal error and the end effector's tracking error do not share a name: the
/// Controller FMU's diagnostic is `clik_e_p`, and the report's `e_p` is p_e,d - p_e.
#[test]
fn the_clik_error_is_not_called_e_p() {
    let mut s = scenario("case-study");
    s.experiment.stop_time = 0.1;
    // Recording every signal, as signals.csv does.
    let rec = run(&s, &fmus(&s), None, &[], true, "", &|_| {}).unwrap();
    assert!(rec.names.iter().any(|n| n == "controller.clik_e_p[1]"));
    assert!(rec.names.iter().any(|n| n == "controller.clik_e_o[3]"));
    assert!(
        !rec.names
            .iter()
            .any(|n| n.starts_with("controller.e_p") || n.starts_with("controller.e_o")),
        "{:?}",
        rec.names
    );
}

/// The case study cut at 6 s and its run with the adaptive term.
fn six_seconds() -> (Scenario, aerial_arm_verification::run::RunRecord) {
    let mut s = scenario("case-study");
    s.experiment.stop_time = 6.0;
    let rec = run(&s, &fmus(&s), None, &[], false, "", &|_| {}).unwrap();
    (s, rec)
}

/// The scenario's `lyapunov_min_decrease_fraction` decides: on a 6 s run of the case study, with
/// the required fraction 0, the measured fraction itself (the boundary passes), and 1 (above
/// it, as V_i does not decrease at every step), the Lyapunov check gains the criterion, which
/// holds exactly when the measured fraction reaches the required one; where it does not, the
/// check fails and says so, and where it does, the verdict is the one without the requirement.
/// (The comparison's three mutants survived the mutation run of shard 0 of 16, 2026-12-24.)
#[test]
fn the_required_decrease_fraction_of_v_i_decides() {
    let (mut s, rec) = six_seconds();
    let lyap = |s: &Scenario| {
        decide(s, &rec)
            .into_iter()
            .find(|c| c.id == "lyapunov")
            .expect("the Lyapunov check is decided")
    };
    let without = lyap(&s);
    assert!(
        without
            .criteria
            .iter()
            .all(|c| c.bound_name.as_deref() != Some("lyapunov_min_decrease_fraction"))
    );
    let criterion = |c: &checks::CheckResult| {
        c.criteria
            .iter()
            .find(|c| c.bound_name.as_deref() == Some("lyapunov_min_decrease_fraction"))
            .cloned()
            .expect("the required fraction is a criterion")
    };
    s.checks.lyapunov_min_decrease_fraction = Some(0.5);
    let measured = criterion(&lyap(&s)).value;
    assert!(
        measured > 0.0 && measured < 1.0,
        "V_i decreases in a fraction {measured} of the steps"
    );
    for (min, holds) in [(0.0, true), (measured, true), (1.0, false)] {
        s.checks.lyapunov_min_decrease_fraction = Some(min);
        let c = lyap(&s);
        let k = criterion(&c);
        assert_eq!((k.value, k.bound, k.holds), (measured, min, holds), "{min}");
        let says = c.summary.contains("V_i decreases in only");
        assert_eq!(says, !holds, "{min}: {}", c.summary);
        assert_eq!(c.passed, holds && without.passed, "{min}: {}", c.summary);
    }
}

/// `decide_per_run`, the library's per-run decision of a campaign run, decides the checks a
/// campaign run gets: those of `decide_run` without a comparison run (the same verdicts), the
/// tracking one included. (`decide_per_run` returning no checks survived the mutation run of
/// shard 0 of 16, 2026-12-24: nothing called it.)
#[test]
fn decide_per_run_decides_a_campaign_runs_checks() {
    let (s, rec) = six_seconds();
    let end = s.experiment.start_time + s.experiment.transient;
    let summary = RunSummary::of(&rec, end, &s.checks);
    let verdicts = |checks: Vec<checks::CheckResult>| -> Vec<(&'static str, bool, String)> {
        checks
            .into_iter()
            .map(|c| (c.id, c.passed, c.summary))
            .collect()
    };
    let per_run = verdicts(decide_per_run(&s, &rec, &summary));
    assert_eq!(per_run, verdicts(decide_run(&s, &rec, &summary, None)));
    let ids: Vec<&str> = per_run.iter().map(|c| c.0).collect();
    for id in ["hurwitz", "lyapunov", "tracking"] {
        assert!(ids.contains(&id), "{id} in {ids:?}");
    }
}

/// `aerial-arm run` prints each run's outcome: a 3 s case study "completed" for the run with
/// the adaptive term and the one without; the paper preset in its place (it diverges within
/// 1 s) "STOPPED at" its time with the reason, and exits 1. (The outcome's text returning nothing survived the
/// mutation run of shard 0 of 16, 2026-12-24.)
#[test]
fn the_run_command_prints_each_runs_outcome() {
    let bin = env!("CARGO_BIN_EXE_aerial-arm");
    let tmp = scratch("aerial-arm-outcome-");
    let dir = tmp.path();
    let short = |preset: &'static str| {
        move |t: String| {
            t.replace("stop_time = 60.0", "stop_time = 3.0")
                .replace("preset = \"default\"", &format!("preset = \"{preset}\""))
        }
    };
    let mut lines = Vec::new();
    for (name, preset, code) in [("short", "default", 0), ("paper", "paper", 1)] {
        let path = scenario_file(dir, name, short(preset));
        // Not --quiet, which prints nothing; the progress bar (stderr) is hidden off a terminal.
        let out = Command::new(bin)
            .arg("run")
            .arg(&path)
            .arg("--out")
            .arg(dir.join(name))
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        assert_eq!(out.status.code(), Some(code), "{name}: {stdout}");
        lines.push(stdout);
    }
    for adaptive in ["on", "off"] {
        let run = format!("run (adaptive {adaptive}): completed, 3.00 s simulated");
        assert!(lines[0].contains(&run), "{}", lines[0]);
    }
    let stopped = lines[1]
        .lines()
        .find(|l| l.contains("run (adaptive on): STOPPED at "))
        .unwrap_or_else(|| panic!("{}", lines[1]));
    assert!(stopped.contains("diverged"), "{stopped}");
}
