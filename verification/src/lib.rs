//! The verification harness of aerial-arm: a command-line FMI master (`aerial-arm`) that imports
//! the three FMUs through the `fmi` crate, co-simulates the paper's case study, decides the
//! conditions of docs/SPEC.md §4 for the scenario's gains, and writes a results folder (CSV, JSON and
//! Markdown reports, PNG plots).

use std::path::PathBuf;

pub mod baselines;
pub mod campaign;
pub mod checks;
pub mod fmu_log;
pub mod master;
pub mod plots;
pub mod report;
pub mod run;
pub mod scenario;
pub mod shard;

use checks::{Check, CheckResult, Criterion, Relation};
use report::RunSummary;
use run::RunRecord;
use scenario::Scenario;

/// The figures a run gives the checks that need them ([`Check::needs_run`]).
#[derive(Debug, Clone, Copy)]
struct Figures<'a> {
    /// The run with the adaptive term on.
    on: &'a RunSummary,
    /// The run with it off, when the scenario compares them.
    off: Option<&'a RunSummary>,
}

/// Decides one check for the configuration a run read back from the FMUs; `simulated`: `rec`
/// is a simulated run (its `V_o`, `V_i` series are analysed); `None` when the check needs
/// figures that are not given.
fn decide_check(
    check: Check,
    s: &Scenario,
    rec: &RunRecord,
    simulated: bool,
    figures: Option<Figures<'_>>,
    points: &checks::PointsCache,
) -> Option<CheckResult> {
    Some(match check {
        Check::Hurwitz => checks::hurwitz(&rec.controller),
        Check::Condition48 => checks::condition_48(&rec.controller),
        Check::Linearization => linearization_of(rec, points),
        Check::Lyapunov if simulated => lyapunov_along_the_run(s, rec),
        Check::Lyapunov => checks::lyapunov(&rec.controller, None),
        Check::Tracking => {
            let f = figures?;
            checks::tracking(&s.checks, s.experiment.transient, f.on, f.off)
        }
    })
}

/// Every check of [`Check::ALL`] that the evidence allows, in order, marked required as the
/// scenario says.
fn decide_all(
    s: &Scenario,
    rec: &RunRecord,
    simulated: bool,
    figures: Option<Figures<'_>>,
    points: &checks::PointsCache,
) -> Vec<CheckResult> {
    Check::ALL
        .into_iter()
        .filter(|c| figures.is_some() || !c.needs_run())
        .filter_map(|c| decide_check(c, s, rec, simulated, figures, points))
        .map(|mut c| {
            c.required = s.requires(c.id);
            c
        })
        .collect()
}

/// Times along the case-study reference (s) the linearisation is also decided about: the
/// quarters of its motion.
pub const LINEARISATION_TIMES: [f64; 4] = [13.75, 27.5, 41.25, 55.0];

fn linearization_of(rec: &RunRecord, points: &checks::PointsCache) -> CheckResult {
    checks::linearization_along_cached(
        &rec.controller,
        &rec.plant,
        &rec.plant.params,
        &rec.trajectory,
        &LINEARISATION_TIMES,
        points,
    )
}

/// The Lyapunov check with the run's `V_o(t)`, `V_i(t)` after the transient, and the
/// scenario's required decrease fraction of `V_i` when it sets one.
fn lyapunov_along_the_run(s: &Scenario, rec: &RunRecord) -> CheckResult {
    let e = &rec.errors;
    let exact = rec.controller.nominal_factor == 1.0 && !rec.plant.noise.enabled;
    let level = checks::v_o_level(
        &rec.controller,
        s.checks.divergence_position,
        s.checks.divergence_tilt,
    );
    let v_i_level = checks::v_i_level(
        &rec.controller,
        s.checks.divergence_position,
        s.checks.divergence_tilt,
    );
    let series = checks::lyapunov_series(
        &e.time,
        &e.v_o,
        &e.v_i,
        exact,
        s.experiment.transient_end(),
        level,
        v_i_level,
    );
    let mut lyap = checks::lyapunov(&rec.controller, Some(&series));
    let decision = inner_decision_of(s, rec);
    match &decision {
        Some(d) => {
            if lyap.passed
                && d.verdict == checks::Verdict::NotYetDecided
                && d.estimate_is_the_laws()
            {
                lyap.not_evaluated = Some(
                    "the inner-loop decision is not yet decided: the error has not entered its \
                     ultimate bound within the run"
                        .into(),
                );
            }
            lyap.passed &= d.passed();
            lyap.criteria.extend(d.criteria());
            lyap.summary = format!("{} {}.", lyap.summary, capitalise(&d.sentence()));
            lyap.rows.extend(d.rows());
            lyap.notes.push(checks::DECISION_NOTE.to_owned());
        }
        None => {
            if lyap.passed {
                lyap.not_evaluated = Some(
                    "the inner-loop decision needs at least 4 samples after the transient".into(),
                );
            }
            lyap.passed = false;
            lyap.criteria.push(Criterion::flag(
                "inner decision: at least 4 samples after the transient",
                false,
            ));
            lyap.summary = format!(
                "{} The inner-loop decision is NOT EVALUATED: fewer than 4 samples after the \
                 transient.",
                lyap.summary
            );
        }
    }
    if let serde_json::Value::Object(m) = &mut lyap.details {
        m.insert(
            "inner_decision".into(),
            serde_json::to_value(&decision).unwrap_or(serde_json::Value::Null),
        );
    }
    if let Some(min) = s.checks.lyapunov_min_decrease_fraction {
        let frac = series.v_i.decrease_fraction;
        lyap.criteria.push(
            Criterion::new(
                "V_i: fraction of steps not increasing",
                frac,
                Relation::Ge,
                min,
                "",
            )
            .named("lyapunov_min_decrease_fraction"),
        );
        lyap.rows.push((
            "required decrease fraction of V_i".into(),
            format!("{min} (measured {frac:.3})"),
        ));
        if frac < min {
            lyap.passed = false;
            lyap.summary = format!(
                "{}; V_i decreases in only {:.1} % of the steps (< {:.1} %)",
                lyap.summary,
                100.0 * frac,
                100.0 * min
            );
        }
    }
    lyap
}

/// The checks that need no simulation, for the configuration a run read back from the FMUs:
/// Hurwitz, condition (48), the linearisation about hover at the plant's initial state, and the
/// Lyapunov matrices.
pub fn decide_static(s: &Scenario, rec: &RunRecord) -> Vec<CheckResult> {
    decide_all(s, rec, false, None, &checks::PointsCache::default())
}

/// Every check but those on the run's figures (tracking) for a simulated run: the static ones,
/// with the Lyapunov check analysing the run's `V_o(t)`, `V_i(t)`.
pub fn decide(s: &Scenario, rec: &RunRecord) -> Vec<CheckResult> {
    decide_all(s, rec, true, None, &checks::PointsCache::default())
}

/// Every check for a simulated run with its figures `on` (adaptive term on) and, when the
/// scenario compares them, `off`.
pub fn decide_run(
    s: &Scenario,
    rec: &RunRecord,
    on: &RunSummary,
    off: Option<&RunSummary>,
) -> Vec<CheckResult> {
    decide_all(
        s,
        rec,
        true,
        Some(Figures { on, off }),
        &checks::PointsCache::default(),
    )
}

/// The checks of one campaign run (the plant is perturbed, so the linearisation is redone; no
/// run without the adaptive term to compare with).
pub fn decide_per_run(s: &Scenario, rec: &RunRecord, summary: &RunSummary) -> Vec<CheckResult> {
    decide_per_run_cached(s, rec, summary, &checks::PointsCache::default())
}

/// [`decide_per_run`] with the linearisation's points along the reference from `points`: the
/// runs of a campaign share them (the CLIK run along the reference that finds them is the same
/// in every run, [`checks::PointsCache`]).
pub fn decide_per_run_cached(
    s: &Scenario,
    rec: &RunRecord,
    summary: &RunSummary,
    points: &checks::PointsCache,
) -> Vec<CheckResult> {
    decide_all(
        s,
        rec,
        true,
        Some(Figures {
            on: summary,
            off: None,
        }),
        points,
    )
}

/// The tracking verdict alone of a run's figures (a baseline's: no comparison run).
pub fn tracking_passed(s: &Scenario, summary: &RunSummary) -> bool {
    checks::tracking(&s.checks, s.experiment.transient, summary, None).passed
}

/// What stops the harness, always naming the file, FMU or call at fault.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HarnessError {
    /// A scenario file that cannot be read or is malformed.
    #[error("scenario {}: {problem}", path.display())]
    Scenario {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// An FMU that cannot be loaded or does not have the interface of docs/SPEC.md §5.
    #[error("FMU {}: {problem}", path.display())]
    Fmu {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// An FMI call that did not return fmi2OK/fmi2Warning, with the FMU's logged reason.
    #[error("{component}: {call} returned {status}{}", message.as_ref().map(|m| format!(": {m}")).unwrap_or_default())]
    Fmi {
        /// `trajectory`, `controller` or `plant`.
        component: String,
        /// The function (and the variable, for a set).
        call: String,
        /// The status.
        status: String,
        /// What the FMU logged about it.
        message: Option<String>,
    },
    /// An output that became NaN or infinite.
    #[error("{component}: output `{name}` = {value} is not finite")]
    NonFinite {
        /// The component.
        component: String,
        /// The variable.
        name: String,
        /// Its value.
        value: f64,
    },
    /// The shards of a sharded campaign that cannot be merged (missing, of another campaign,
    /// unreadable), with what to do.
    #[error("campaign shards in {}: {problem}", dir.display())]
    Shards {
        /// The shards' folder.
        dir: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// Writing results failed.
    #[error("cannot write {}: {problem}", path.display())]
    Output {
        /// The file.
        path: PathBuf,
        /// Why.
        problem: String,
    },
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}

/// The inner-loop Lyapunov decision of a run ([`checks::inner_decision`]) with the gains the
/// Controller FMU ran with; `None` when fewer than 4 samples follow the transient.
pub fn inner_decision_of(s: &Scenario, rec: &RunRecord) -> Option<checks::InnerDecision> {
    let law = aerial_arm_control::Controller::new(rec.controller.clone()).ok()?;
    checks::inner_decision(
        &rec.inner,
        law.channels(),
        law.adaptive().beta(),
        rec.controller.adaptive_enabled,
        rec.controller.projection_radius,
        s.experiment.transient_end(),
    )
}
