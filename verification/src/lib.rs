//! The verification harness of aerial-arm: a command-line FMI master (`aerial-arm`) that imports
//! the three FMUs through the `fmi` crate, co-simulates the paper's case study, decides the
//! conditions of SPEC §4 for the scenario's gains, and writes a results folder (CSV, JSON and
//! Markdown reports, PNG plots).

use std::path::PathBuf;

pub mod campaign;
pub mod checks;
pub mod fmu_log;
pub mod master;
pub mod plots;
pub mod report;
pub mod run;
pub mod scenario;
pub mod tracking;

use checks::CheckResult;
use run::RunRecord;
use scenario::Scenario;

/// The checks that need no simulation, for the configuration a run read back from the FMUs:
/// Hurwitz, condition (48), the linearisation about hover at the plant's initial state, and the
/// Lyapunov matrices.
pub fn decide_static(_s: &Scenario, rec: &RunRecord) -> Vec<CheckResult> {
    vec![
        checks::hurwitz(&rec.controller),
        checks::condition_48(&rec.controller),
        linearization_of(rec),
        checks::lyapunov(&rec.controller, None),
    ]
}

fn linearization_of(rec: &RunRecord) -> CheckResult {
    let reference = checks::hover_reference(&rec.plant, &rec.plant.params);
    checks::linearization(&rec.controller, &rec.plant, &reference)
}

/// Every check but tracking for a simulated run: the static ones, with the Lyapunov check
/// analysing the run's `V_o(t)`, `V_i(t)`.
pub fn decide(s: &Scenario, rec: &RunRecord) -> Vec<CheckResult> {
    let e = &rec.errors;
    let exact = rec.controller.nominal_factor == 1.0 && !rec.plant.noise.enabled;
    let series = checks::lyapunov_series(
        &e.time,
        &e.v_o,
        &e.v_i,
        exact,
        s.experiment.start_time + s.experiment.transient,
    );
    let mut lyap = checks::lyapunov(&rec.controller, Some(&series));
    if let Some(min) = s.checks.lyapunov_min_decrease_fraction {
        let frac = series.v_i.decrease_fraction;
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
    vec![
        checks::hurwitz(&rec.controller),
        checks::condition_48(&rec.controller),
        linearization_of(rec),
        lyap,
    ]
}

/// The checks of one campaign run (the plant is perturbed, so the linearisation is redone).
pub fn decide_per_run(s: &Scenario, rec: &RunRecord) -> Vec<CheckResult> {
    decide(s, rec)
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
    /// An FMU that cannot be loaded or does not have the interface of SPEC §5.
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
    /// Writing results failed.
    #[error("cannot write {}: {problem}", path.display())]
    Output {
        /// The file.
        path: PathBuf,
        /// Why.
        problem: String,
    },
}
