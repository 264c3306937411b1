//! Check 2 of docs/SPEC.md §4: the paper's condition (48) on the CLIK orientation gains,
//! `lambda_min(K_v,O) > lambda_max(K_p,O)^2 / (2 lambda_min(K_p,O))`.
//!
//! `K_p,O`, `K_v,O` are the orientation blocks of the CLIK gains (14): the last three diagonal
//! entries of `Gains::clik_p`, `Gains::clik_v`. The gains are diagonal, so their eigenvalues are
//! those entries. The condition comes from bounding the derivative of the Lyapunov function
//! `V_o` (45) by (47): it is **sufficient** for the CLIK's orientation error to converge, not
//! necessary (the linearised orientation error dynamics `s^2 + K_v s + K_p/2` are Hurwitz for any
//! positive gains, see the `hurwitz` check).

use serde_json::json;

use aerial_arm_control::ControllerConfig;

use super::format::g4;
use super::{Check, CheckResult, Criterion, Relation};

/// Check 2 of docs/SPEC.md §4 (id `condition48`): both sides of (48) and the verdict. Fails, with a note,
/// when `K_p,O` is not positive definite (the right-hand side is then undefined).
pub fn condition_48(cfg: &ControllerConfig) -> CheckResult {
    let kp: Vec<f64> = cfg.gains.clik_p[3..6].to_vec();
    let kv: Vec<f64> = cfg.gains.clik_v[3..6].to_vec();
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (kp_min, kp_max, kv_min) = (min(&kp), max(&kp), min(&kv));
    let positive = kp_min > 0.0 && kp_min.is_finite() && kp_max.is_finite();
    let lhs = kv_min;
    let rhs = if positive {
        kp_max * kp_max / (2.0 * kp_min)
    } else {
        f64::NAN
    };
    let passed = positive && lhs > rhs;
    let summary = if !positive {
        format!(
            "Condition (48) undefined: lambda_min(K_p,O) = {} is not positive; fails.",
            g4(kp_min)
        )
    } else if passed {
        format!(
            "Condition (48) holds: lambda_min(K_v,O) = {} > lambda_max(K_p,O)^2 / (2 \
             lambda_min(K_p,O)) = {}.",
            g4(lhs),
            g4(rhs)
        )
    } else {
        format!(
            "Condition (48) violated: lambda_min(K_v,O) = {} <= lambda_max(K_p,O)^2 / (2 \
             lambda_min(K_p,O)) = {}.",
            g4(lhs),
            g4(rhs)
        )
    };
    let mut notes = vec![
        "Sufficient, not necessary: (48) comes from the Lyapunov bound (47) on V_o' (45); a gain \
         set that violates it may still converge (the linearised orientation error dynamics \
         s^2 + Kv s + Kp/2 are Hurwitz for any positive gains)."
            .to_owned(),
        "K_p,O, K_v,O: the last three diagonal entries of the CLIK gains (diagonal, so these are \
         their eigenvalues)."
            .to_owned(),
        "The two sides are compared as numbers in SI units (K_v in 1/s, K_p in 1/s^2), as the \
         paper states the condition."
            .to_owned(),
        "Table 1 (Kp = 7.5, Kv = 0.6) violates it: 0.6 < 7.5^2 / (2 * 7.5) = 3.75.".to_owned(),
    ];
    if !positive {
        notes.push("K_p,O must be positive definite for (48) to be defined.".to_owned());
    }
    CheckResult {
        passed,
        summary,
        notes,
        criteria: vec![
            Criterion::new("lambda_min(K_p,O)", kp_min, Relation::Gt, 0.0, "1/s^2"),
            Criterion::new(
                "lambda_min(K_v,O) (left side of (48))",
                lhs,
                Relation::Gt,
                rhs,
                "",
            )
            .named("lambda_max(K_p,O)^2 / (2 lambda_min(K_p,O))"),
        ],
        rows: vec![
            ("lambda_min(K_v,O) (left side)".to_owned(), g4(lhs)),
            (
                "lambda_max(K_p,O)^2 / (2 lambda_min(K_p,O)) (right side)".to_owned(),
                g4(rhs),
            ),
            ("margin (left - right)".to_owned(), g4(lhs - rhs)),
            ("K_p,O diagonal".to_owned(), format!("{kp:?}")),
            ("K_v,O diagonal".to_owned(), format!("{kv:?}")),
        ],
        details: json!({
            "lhs": lhs,
            "rhs": rhs,
            "margin": lhs - rhs,
            "kp_o": kp,
            "kv_o": kv,
            "sufficient_not_necessary": true,
        }),
        ..CheckResult::new(Check::Condition48)
    }
}
