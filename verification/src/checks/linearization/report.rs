//! Check 3 as a [`CheckResult`]: the verdict, the summary, the table rows, the notes and the
//! JSON figures of a [`Linearization`].

use serde_json::json;

use aerial_arm_control::{ControllerConfig, Reference};
use aerial_arm_sim::PlantConfig;

use super::{Linearization, LinearizationOptions, Mode, linearize};
use crate::checks::format::g4;
use crate::checks::{Check, CheckResult, Criterion, Relation};

fn describe_mode(m: &Mode) -> String {
    let dom: Vec<String> = m
        .dominant
        .iter()
        .map(|(l, v)| format!("{l} {:.2}", v))
        .collect();
    let freq = if m.im.abs() > 0.0 {
        format!(", {} Hz", g4(m.frequency))
    } else {
        String::new()
    };
    format!(
        "lambda = {}{}{}i, |lambda| = {}, rate {} 1/s{}{}",
        g4(m.re),
        if m.im < 0.0 { "-" } else { "+" },
        g4(m.im.abs()),
        g4(m.modulus),
        g4(m.rate),
        freq,
        if dom.is_empty() {
            String::new()
        } else {
            format!("; mostly {}", dom.join(", "))
        }
    )
}

/// Check 3 of docs/SPEC.md §4 (id `linearization`) with the default [`LinearizationOptions`].
pub fn linearization(
    cfg: &ControllerConfig,
    plant: &PlantConfig,
    reference: &Reference,
) -> CheckResult {
    linearization_with(cfg, plant, reference, &LinearizationOptions::default())
}

/// Check 3 of docs/SPEC.md §4 (id `linearization`): see the module docs. Passes when the spectral
/// radius of the one-period map, without the modes marginal by structure, is below 1.
pub fn linearization_with(
    cfg: &ControllerConfig,
    plant: &PlantConfig,
    reference: &Reference,
    options: &LinearizationOptions,
) -> CheckResult {
    let lin = match linearize(cfg, plant, reference, options) {
        Ok(l) => l,
        Err(e) => {
            return CheckResult {
                summary: format!("The linearisation could not be computed: {e}."),
                criteria: vec![Criterion::flag("linearisation computed at hover", false)],
                details: json!({ "error": e }),
                ..CheckResult::new(Check::Linearization)
            };
        }
    };
    let remaining: Vec<&Mode> = lin.modes.iter().filter(|m| !m.structural).collect();
    CheckResult {
        passed: lin.stable(),
        criteria: criteria(&lin, "at hover").to_vec(),
        summary: summary(&lin, remaining.len()),
        notes: notes(&lin),
        rows: rows(&lin, &remaining, options.slowest),
        details: details(&lin, &remaining, options.slowest),
        ..CheckResult::new(Check::Linearization)
    }
}

/// The linearisation's two criteria, `at` naming the point (hover, or a time along the
/// reference): the equilibrium residual within the tolerance, and the spectral radius without
/// the structural modes below 1 ([`Linearization::stable`]).
fn criteria(lin: &Linearization, at: &str) -> [Criterion; 2] {
    [
        Criterion::new(
            format!("equilibrium residual ||F(x*) - x*||_inf, {at}"),
            lin.equilibrium_residual_max.0,
            Relation::Le,
            lin.options.equilibrium_tolerance,
            "",
        )
        .named("equilibrium_tolerance"),
        Criterion::new(
            format!("spectral radius of the one-period map, {at}"),
            lin.spectral_radius,
            Relation::Lt,
            1.0,
            "",
        ),
    ]
}

/// The one-sentence verdict; `remaining` modes count in it.
fn summary(lin: &Linearization, remaining: usize) -> String {
    let structural = lin.structural_count();
    format!(
        "{}: spectral radius {} (max rate ln|lambda|/h = {} 1/s) over {} modes{}; equilibrium \
         residual {}.",
        if !lin.is_equilibrium() {
            "Hover is not an equilibrium (fails)"
        } else if lin.stable() {
            "Stable"
        } else {
            "Unstable"
        },
        g4(lin.spectral_radius),
        g4(lin.max_rate),
        remaining,
        if structural > 0 {
            format!(", {structural} more marginal by structure (equilibrium directions) left out")
        } else {
            String::new()
        },
        g4(lin.equilibrium_residual),
    )
}

/// The table rows, with the `slowest` of the `remaining` (non-structural) modes.
fn rows(lin: &Linearization, remaining: &[&Mode], slowest: usize) -> Vec<(String, String)> {
    let mut rows = vec![
        (
            "state dimension (number of eigenvalues)".to_owned(),
            lin.state_labels.len().to_string(),
        ),
        ("period h".to_owned(), format!("{} s", g4(lin.period))),
        (
            "spectral radius (verdict: < 1)".to_owned(),
            g4(lin.spectral_radius),
        ),
        (
            "max continuous rate ln|lambda|/h".to_owned(),
            format!("{} 1/s", g4(lin.max_rate)),
        ),
        (
            "spectral radius incl. structural modes".to_owned(),
            g4(lin.spectral_radius_all),
        ),
        (
            "modes marginal by structure".to_owned(),
            lin.structural_count().to_string(),
        ),
        (
            "equilibrium residual ||F(x*) - x*||".to_owned(),
            format!(
                "{} (max {} at {})",
                g4(lin.equilibrium_residual),
                g4(lin.equilibrium_residual_max.0),
                lin.equilibrium_residual_max.1
            ),
        ),
        (
            "residual at nominal hover, Newton iterations to the equilibrium".to_owned(),
            format!(
                "{}, {}{}",
                g4(lin.hover_residual),
                lin.newton_iterations,
                if lin.equilibrium_offset.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; largest offsets from hover: {}",
                        lin.equilibrium_offset
                            .iter()
                            .map(|(k, d)| format!("{k} {}", g4(*d)))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                }
            ),
        ),
        (
            "hover thrust - weight".to_owned(),
            format!(
                "{} N (thrust {} N, weight {} N)",
                g4(lin.hover_thrust - lin.weight),
                g4(lin.hover_thrust),
                g4(lin.weight)
            ),
        ),
        (
            "roll/pitch references at hover".to_owned(),
            format!(
                "theta_r = {} rad, phi_r = {} rad",
                g4(lin.hover_tilt_reference.0),
                g4(lin.hover_tilt_reference.1)
            ),
        ),
    ];
    for (k, m) in remaining.iter().take(slowest).enumerate() {
        rows.push((format!("slowest mode {}", k + 1), describe_mode(m)));
    }
    for (k, d) in lin.equilibrium_directions.iter().enumerate() {
        rows.push((
            format!("equilibrium direction test {}", k + 1),
            format!(
                "||F(x*+eps v) - (x*+eps v)||/eps = {} (at eps/10: {}) ({}), sigma(J - I) = {}",
                g4(d.residual_ratio),
                g4(d.residual_ratio_fine),
                if d.equilibrium {
                    "equilibrium direction"
                } else {
                    "not an equilibrium"
                },
                g4(d.singular_value)
            ),
        ));
    }
    rows.push(("time".to_owned(), format!("{} ms", g4(lin.elapsed * 1e3))));
    rows
}

/// What was linearised and how.
fn notes(lin: &Linearization) -> Vec<String> {
    let mut notes = vec![
        format!(
            "Linearised (one controller period, h = {} s): {}.",
            g4(lin.period),
            lin.linearised_parts.join("; ")
        ),
        "The CLIK's reference state (zeta_r, zeta_r', and with the predicted tilt its last \
         zeta_r'') is part of the loop: both layers linearised, whatever the CLIK reads."
            .to_owned(),
        "Noise off, measurement exact (Measurement::exact); adaptive estimate frozen at zero \
         (adaptive_enabled = false); reference held at the end-effector pose of the initial \
         configuration; nominal inertia factor as configured (the hover equilibrium does not \
         depend on it, the modes do)."
            .to_owned(),
        format!(
            "Jacobian by central differences (relative step {}), eigenvalues by nalgebra's Schur \
             form after power-of-two balancing.",
            g4(lin.options.fd_step)
        ),
        format!(
            "Marginal by structure: eigenvalues within {} of 1 whose directions (singular \
             vectors of J - I) are equilibrium directions of the nonlinear map: \
             ||F(x*+eps v) - (x*+eps v)|| <= {} eps at eps = {}, and of second order in eps. \
             The redundancy's internal motions form a set of equilibria when no posture term \
             pins them.",
            g4(lin.options.marginal_tolerance),
            g4(lin.options.equilibrium_ratio),
            g4(lin.options.equilibrium_step)
        ),
    ];
    if !lin.unread_parts.is_empty() {
        notes.push(format!(
            "Left out as read by nothing in this configuration (decoupled, their own stable \
             filter poles only): {}.",
            lin.unread_parts.join("; ")
        ));
    }
    notes
}

/// The JSON figures, with the `slowest` of the `remaining` (non-structural) modes.
fn details(lin: &Linearization, remaining: &[&Mode], slowest: usize) -> serde_json::Value {
    let structural = lin.structural_count();
    let remaining_json: Vec<&Mode> = remaining.iter().take(slowest).copied().collect();
    let structural_json: Vec<&Mode> = lin.modes.iter().filter(|m| m.structural).collect();
    let eigenvalues: Vec<[f64; 2]> = lin.modes.iter().map(|m| [m.re, m.im]).collect();
    json!({
        "spectral_radius": lin.spectral_radius,
        "spectral_radius_all": lin.spectral_radius_all,
        "max_rate": lin.max_rate,
        "period": lin.period,
        "state_dimension": lin.state_labels.len(),
        "mode_count": lin.modes.len(),
        "structural_count": structural,
        "equilibrium_residual": lin.equilibrium_residual,
        "equilibrium_residual_max": lin.equilibrium_residual_max.0,
        "equilibrium_residual_max_state": lin.equilibrium_residual_max.1,
        "hover_thrust": lin.hover_thrust,
        "weight": lin.weight,
        "hover_tilt_reference": [lin.hover_tilt_reference.0, lin.hover_tilt_reference.1],
        "clik_linearised": lin.clik_linearised(),
        "linearised_parts": lin.linearised_parts,
        "unread_parts": lin.unread_parts,
        "slowest_modes": remaining_json,
        "structural_modes": structural_json,
        "equilibrium_directions": lin.equilibrium_directions,
        "eigenvalues": eigenvalues,
        "state_labels": lin.state_labels,
        "options": lin.options,
        "elapsed_s": lin.elapsed,
    })
}

/// Check 3 about hover at the plant's initial configuration and about the configurations the
/// top layer commands at `times` (s) along the case-study reference `trajectory`
/// ([`super::points_along_reference`]), each held as a hover reference (the end-effector pose
/// there, from a model with `params`). Passes when every one is stable; the worst decides and
/// the report lists each point.
pub fn linearization_along(
    cfg: &ControllerConfig,
    plant: &PlantConfig,
    params: &aerial_arm_model::Params,
    trajectory: &aerial_arm_control::CaseStudyParams,
    times: &[f64],
) -> CheckResult {
    linearization_along_cached(
        cfg,
        plant,
        params,
        trajectory,
        times,
        &super::PointsCache::default(),
    )
}

/// [`linearization_along`] with the points along the reference from `cache` (a campaign's
/// runs share them: [`super::PointsCache`]).
pub fn linearization_along_cached(
    cfg: &ControllerConfig,
    plant: &PlantConfig,
    params: &aerial_arm_model::Params,
    trajectory: &aerial_arm_control::CaseStudyParams,
    times: &[f64],
    cache: &super::PointsCache,
) -> CheckResult {
    let options = LinearizationOptions::default();
    let hover_ref = match super::try_hover_reference(plant, params) {
        Ok(r) => r,
        Err(e) => {
            return CheckResult {
                summary: format!("The hover reference could not be computed: {e}."),
                criteria: vec![Criterion::flag("hover reference computed", false)],
                ..CheckResult::new(Check::Linearization)
            };
        }
    };
    let mut result = linearization_with(cfg, plant, &hover_ref, &options);
    let points = match cache.points(cfg, plant, trajectory, times) {
        Ok(p) => p,
        Err(e) => {
            result.passed = false;
            result.criteria.push(Criterion::flag(
                "points along the reference computed",
                false,
            ));
            result.summary = format!(
                "{} The points along the reference could not be computed: {e}.",
                result.summary
            );
            return result;
        }
    };
    let mut worst: Option<(f64, f64)> = None;
    let mut along = Vec::new();
    for (t, xi) in points {
        let mut p = plant.clone();
        p.initial_xi = xi;
        let lin = super::try_hover_reference(&p, params)
            .map_err(|e| e.to_string())
            .and_then(|r| linearize(cfg, &p, &r, &options));
        match lin {
            Ok(l) => {
                let ok = l.stable() && l.is_equilibrium();
                result.passed &= ok;
                result.criteria.extend(criteria(
                    &l,
                    &format!("along the reference, t = {} s", g4(t)),
                ));
                if worst.is_none_or(|(rho, _)| l.spectral_radius > rho) {
                    worst = Some((l.spectral_radius, t));
                }
                result.rows.push((
                    format!("along the reference, t = {} s", g4(t)),
                    format!(
                        "{}: spectral radius {} (max rate {} 1/s), equilibrium residual {}",
                        if ok { "stable" } else { "NOT stable" },
                        g4(l.spectral_radius),
                        g4(l.max_rate),
                        g4(l.equilibrium_residual)
                    ),
                ));
                along.push(json!({
                    "time": t,
                    "spectral_radius": l.spectral_radius,
                    "max_rate": l.max_rate,
                    "equilibrium_residual": l.equilibrium_residual,
                    "stable": ok,
                }));
            }
            Err(e) => {
                result.passed = false;
                result.criteria.push(Criterion::flag(
                    format!(
                        "linearisation computed along the reference, t = {} s",
                        g4(t)
                    ),
                    false,
                ));
                result.rows.push((
                    format!("along the reference, t = {} s", g4(t)),
                    format!("not computed: {e}"),
                ));
                along.push(json!({ "time": t, "error": e }));
            }
        }
    }
    if let Some((rho, t)) = worst {
        result.summary = format!(
            "{} Along the reference ({} points, the configurations the CLIK commands at t = {} s, \
             each held at hover): worst spectral radius {} at t = {} s.",
            result.summary,
            times.len(),
            times.iter().map(|t| g4(*t)).collect::<Vec<_>>().join(", "),
            g4(rho),
            g4(t)
        );
    }
    result.notes.push(
        "Points along the reference: the CLIK run alone along the case-study reference from the \
         initial configuration (level tilt), its zeta_r at each time made a level hover \
         configuration, the end-effector pose there held as the reference, and the whole loop \
         linearised about the equilibrium next to it. The reference's motion itself is not \
         linearised (each point is a hover)."
            .to_owned(),
    );
    if let serde_json::Value::Object(m) = &mut result.details {
        m.insert("along_reference".into(), serde_json::Value::Array(along));
    }
    result
}
