//! Check 5 of SPEC §4: the case study with and without the adaptive term, max and RMS of every
//! error norm of Figs. 4-5, after and including the transient, against the scenario's limits.

use crate::checks::{Check, CheckResult};
use crate::report::RunSummary;
use crate::run::Outcome;
use crate::scenario::ChecksSection;

/// The tracking verdict of the run with the adaptive term (`on`), compared with `off`.
pub fn tracking(
    limits: &ChecksSection,
    transient: f64,
    on: &RunSummary,
    off: Option<&RunSummary>,
) -> CheckResult {
    let a = &on.after_transient;
    let bounds = [
        ("max ‖e_p‖ (m)", a.e_p.max, limits.e_p_max),
        ("max ‖e_o‖", a.e_o.max, limits.e_o_max),
        (
            "max vehicle position error (m)",
            a.vehicle_position.max,
            limits.vehicle_position_max,
        ),
        (
            "max vehicle orientation error (rad)",
            a.vehicle_orientation.max,
            limits.vehicle_orientation_max,
        ),
        ("max joint error (rad)", a.joints.max, limits.joint_max),
    ];
    let completed = on.outcome == Outcome::Completed;
    let within = bounds.iter().all(|(_, v, max)| v <= max);
    let mut rows: Vec<(String, String)> = bounds
        .iter()
        .map(|(k, v, max)| {
            (
                format!("{k} after {transient} s"),
                format!(
                    "{v:.5} (limit {max}) {}",
                    if v <= max { "ok" } else { "EXCEEDED" }
                ),
            )
        })
        .collect();
    let mut notes = vec![
        "Errors on the true (noise-free) plant state: e_p = p_e,d − p_e, e_o the vector part of the quaternion error (SPEC §2); vehicle and joint errors against the controller's references.".to_owned(),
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
        notes.push("Fig. 5 of the paper: the adaptive term visibly reduces the vehicle position and attitude errors.".into());
    }
    let passed = completed && within;
    let summary = if let Outcome::Stopped { time, reason } = &on.outcome {
        format!("the run stopped at {time:.3} s: {reason}")
    } else {
        format!(
            "after {transient} s: max ‖e_p‖ = {:.4} m (≤ {}), max ‖e_o‖ = {:.4} (≤ {}){}",
            a.e_p.max,
            limits.e_p_max,
            a.e_o.max,
            limits.e_o_max,
            if within { "" } else { "; a limit is exceeded" }
        )
    };
    CheckResult {
        passed,
        summary,
        notes,
        rows,
        details: serde_json::json!({ "adaptive_on": on, "adaptive_off": off }),
        ..CheckResult::new(Check::Tracking)
    }
}
