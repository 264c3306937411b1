//! Check 5 of docs/SPEC.md §4: the case study with and without the adaptive term, max and RMS of every
//! error norm of Figs. 4-5, after and including the transient, against the scenario's limits.

use crate::checks::{Check, CheckResult, Criterion, Relation};
use crate::report::RunSummary;
use crate::run::{ErrorNorms, ErrorStats, Outcome};
use crate::scenario::ChecksSection;

/// One figure of the tracking check against its limit (the JSON report's `figures`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct TrackingFigure {
    /// What (`max ‖e_p‖`, ...).
    pub name: &'static str,
    /// The scenario's key for its limit (`e_p_max`, ...).
    pub limit_key: &'static str,
    /// Unit (`m`, `rad`, or empty for the dimensionless `‖e_o‖`).
    pub unit: &'static str,
    /// The measured maximum after the transient (NaN without a sample).
    pub value: f64,
    /// The limit.
    pub limit: f64,
    /// `value <= limit` (false for NaN).
    pub within: bool,
}

impl TrackingFigure {
    /// `max ‖e_p‖ = 0.0349 m > 0.015 m (e_p_max): EXCEEDED` or `... <= ...: ok`.
    pub fn sentence(&self) -> String {
        let u = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!(
            "{} = {:.4}{u} {} {}{u} ({}): {}",
            self.name,
            self.value,
            if self.within { "<=" } else { ">" },
            self.limit,
            self.limit_key,
            if self.within { "ok" } else { "EXCEEDED" }
        )
    }
}

/// The figures of a run after the transient (their maxima) against the scenario's limits.
pub fn tracking_figures(limits: &ChecksSection, on: &RunSummary) -> Vec<TrackingFigure> {
    let a = &on.after_transient;
    let maxima = ErrorNorms {
        e_p: a.e_p.max,
        e_o: a.e_o.max,
        vehicle_position: a.vehicle_position.max,
        vehicle_orientation: a.vehicle_orientation.max,
        joints: a.joints.max,
    };
    limit_figures(limits, &maxima).to_vec()
}

/// Each error norm of `n` against its tracking limit: the one mapping of the errors to the
/// limits, for a run's maxima ([`tracking_figures`]) and for one sample (a payload's recovery).
pub fn limit_figures(limits: &ChecksSection, n: &ErrorNorms) -> [TrackingFigure; 5] {
    let f = |name, limit_key, unit, value: f64, limit: f64| TrackingFigure {
        name,
        limit_key,
        unit,
        value,
        limit,
        within: value <= limit,
    };
    [
        f("max ‖e_p‖", "e_p_max", "m", n.e_p, limits.e_p_max),
        f("max ‖e_o‖", "e_o_max", "", n.e_o, limits.e_o_max),
        f(
            "max vehicle position error",
            "vehicle_position_max",
            "m",
            n.vehicle_position,
            limits.vehicle_position_max,
        ),
        f(
            "max vehicle orientation error",
            "vehicle_orientation_max",
            "rad",
            n.vehicle_orientation,
            limits.vehicle_orientation_max,
        ),
        f(
            "max joint error",
            "joint_max",
            "rad",
            n.joints,
            limits.joint_max,
        ),
    ]
}

/// The tracking verdict of the run with the adaptive term (`on`), compared with `off`. A run
/// that stopped (diverged, or an FMI error) fails; a run that completed with no sample after
/// the transient (shorter than it, or every sample in a payload's window) is not evaluated.
pub fn tracking(
    limits: &ChecksSection,
    transient: f64,
    on: &RunSummary,
    off: Option<&RunSummary>,
) -> CheckResult {
    let a = &on.after_transient;
    let figures = tracking_figures(limits, on);
    let completed = on.outcome == Outcome::Completed;
    let evaluated = a.samples > 0;
    let within = figures.iter().all(|f| f.within);
    let mut rows: Vec<(String, String)> = figures
        .iter()
        .map(|f| (format!("{} after {transient} s", f.name), f.sentence()))
        .collect();
    rows.push((
        "samples after the transient".into(),
        format!("{}", a.samples),
    ));
    let mut notes = vec![
        "Errors on the true (noise-free) plant state: e_p = p_e,d − p_e, e_o the vector part of the quaternion error (docs/SPEC.md §2); vehicle and joint errors against the controller's references.".to_owned(),
    ];
    if let Some(off) = off {
        let (r_on, r_off) = (
            a.vehicle_position.rms,
            off.after_transient.vehicle_position.rms,
        );
        rows.push((
            "vehicle position RMS, adaptive on / off (m)".into(),
            format!(
                "{r_on:.5} / {r_off:.5} ({:+.0} %)",
                100.0 * (r_on / r_off - 1.0)
            ),
        ));
        rows.push((
            "‖e_p‖ RMS, adaptive on / off (m)".into(),
            format!("{:.5} / {:.5}", a.e_p.rms, off.after_transient.e_p.rms),
        ));
        notes.push(adaptive_comparison(a, &off.after_transient));
    }
    let not_evaluated = (completed && !evaluated).then(|| {
        format!(
            "no sample after the {transient} s transient (the run simulated {:.3} s{})",
            on.simulated_time,
            if on.payload.is_some() {
                ", less the windows after a payload's pick-up or release"
            } else {
                ""
            }
        )
    });
    let passed = completed && evaluated && within;
    let summary = if let Outcome::Stopped { time, reason } = &on.outcome {
        format!("the run stopped at {time:.3} s: {reason}")
    } else if let Some(why) = &not_evaluated {
        format!("NOT EVALUATED: {why}")
    } else if within {
        format!(
            "after {transient} s: {}",
            figures
                .iter()
                .take(2)
                .map(TrackingFigure::sentence)
                .collect::<Vec<_>>()
                .join("; ")
        )
    } else {
        let exceeded: Vec<String> = figures
            .iter()
            .filter(|f| !f.within)
            .map(TrackingFigure::sentence)
            .collect();
        format!(
            "after {transient} s, {} of {} limits exceeded: {}",
            exceeded.len(),
            figures.len(),
            exceeded.join("; ")
        )
    };
    let mut criteria = vec![
        Criterion::flag(
            "run completed (not stopped by the divergence limits)",
            completed,
        ),
        Criterion::new(
            format!("samples after the {transient} s transient"),
            a.samples as f64,
            Relation::Gt,
            0.0,
            "",
        ),
    ];
    criteria.extend(figures.iter().map(|f| {
        Criterion::new(f.name, f.value, Relation::Le, f.limit, f.unit).named(f.limit_key)
    }));
    CheckResult {
        passed,
        not_evaluated,
        summary,
        notes,
        criteria,
        rows,
        details: serde_json::json!({
            "figures": figures,
            "samples_after_transient": a.samples,
            "adaptive_on": on,
            "adaptive_off": off,
        }),
        ..CheckResult::new(Check::Tracking)
    }
}

/// What this run measured of the adaptive term (Fig. 5's comparison), in words: which of the
/// errors it reduced and which it did not.
fn adaptive_comparison(on: &ErrorStats, off: &ErrorStats) -> String {
    let pairs = [
        (
            "vehicle position RMS",
            on.vehicle_position.rms,
            off.vehicle_position.rms,
        ),
        (
            "vehicle orientation RMS",
            on.vehicle_orientation.rms,
            off.vehicle_orientation.rms,
        ),
        ("joint RMS", on.joints.rms, off.joints.rms),
        ("‖e_p‖ RMS", on.e_p.rms, off.e_p.rms),
        ("‖e_o‖ RMS", on.e_o.rms, off.e_o.rms),
    ];
    let describe = |(name, a, b): &(&str, f64, f64)| {
        format!(
            "{name} {:.5} against {:.5} ({:+.0} %)",
            a,
            b,
            100.0 * (a / b - 1.0)
        )
    };
    let lower: Vec<String> = pairs
        .iter()
        .filter(|(_, a, b)| a < b)
        .map(describe)
        .collect();
    let not_lower: Vec<String> = pairs
        .iter()
        .filter(|(_, a, b)| a >= b || a.is_nan() || b.is_nan())
        .map(describe)
        .collect();
    let mut s = String::from("Adaptive term on against off, in this run (after the transient): ");
    if lower.is_empty() {
        s.push_str("it reduced none of the errors");
    } else {
        s.push_str(&format!("lower with it: {}", lower.join(", ")));
    }
    if !not_lower.is_empty() {
        s.push_str(&format!("; not lower: {}", not_lower.join(", ")));
    }
    s.push('.');
    s
}
