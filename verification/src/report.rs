//! The results folder of a run: `signals.csv` (every recorded signal, time first, quoted
//! headers: the layout fmpy's `read_csv`/`plot_result` and the FMI cross-check tools read),
//! `report.json`, `report.md` (the tables) and the PNG plots.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::HarnessError;
use crate::baselines::Baseline;
use crate::checks::CheckResult;
use crate::run::{ErrorNorms, ErrorStats, Outcome, PAYLOAD_TRANSIENT, RunRecord, Stat};
use crate::scenario::ChecksSection;
use crate::scenario::Scenario;

fn out_err(path: &Path, e: impl std::fmt::Display) -> HarnessError {
    HarnessError::Output {
        path: path.to_owned(),
        problem: e.to_string(),
    }
}

/// Writes the recorded signals as CSV.
pub fn write_csv(r: &RunRecord, path: &Path) -> Result<(), HarnessError> {
    let f = std::fs::File::create(path).map_err(|e| out_err(path, e))?;
    let mut w = std::io::BufWriter::new(f);
    let header: Vec<String> = r.names.iter().map(|n| format!("\"{n}\"")).collect();
    writeln!(w, "{}", header.join(",")).map_err(|e| out_err(path, e))?;
    let rows = r.columns.first().map_or(0, Vec::len);
    let mut line = String::new();
    for k in 0..rows {
        line.clear();
        for (c, col) in r.columns.iter().enumerate() {
            if c > 0 {
                line.push(',');
            }
            line.push_str(&format!("{:?}", col[k]));
        }
        writeln!(w, "{line}").map_err(|e| out_err(path, e))?;
    }
    w.flush().map_err(|e| out_err(path, e))
}

/// The figures of one run for the reports.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct RunSummary {
    /// Adaptive term on.
    pub adaptive: bool,
    /// How it ended.
    pub outcome: Outcome,
    /// Simulated time (s).
    pub simulated_time: f64,
    /// Wall time of the stepping loop (s).
    pub wall_time: f64,
    /// Simulated time over wall time.
    pub real_time_factor: f64,
    /// Errors over the whole run.
    pub whole: ErrorStats,
    /// Errors after the transient, leaving out the windows after a payload's pick-up and
    /// release ([`crate::run::PAYLOAD_TRANSIENT`]).
    pub after_transient: ErrorStats,
    /// Fraction of steps with a commanded rotor force below zero.
    pub negative_thrust_fraction: f64,
    /// Fraction of samples at which an actuator limit cut the controller's command.
    pub saturated_fraction: f64,
    /// The payload's pick-up, when the run has one inside it.
    pub payload: Option<PayloadRecovery>,
}

/// What a payload's pick-up does to the tracking: the peak errors in the window the tracking
/// figures leave out, and how long until every error is back within its limit for good.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct PayloadRecovery {
    /// Payload mass (kg).
    pub mass: f64,
    /// Pick-up time (s).
    pub time: f64,
    /// Peak errors in `[time, time + PAYLOAD_TRANSIENT)`.
    pub peak: ErrorNorms,
    /// Time after the pick-up from which every error stays within its tracking limit until the
    /// release or the end (s); `None` if that never happens.
    pub recovery_time: Option<f64>,
}

impl PayloadRecovery {
    fn of(r: &RunRecord, limits: &ChecksSection) -> Option<Self> {
        let p = &r.plant.payload;
        let e = &r.errors;
        let last = e.time.last().copied()?;
        if p.mass <= 0.0 || p.pick_time < 0.0 || p.pick_time > last {
            return None;
        }
        let until = if p.release_time >= p.pick_time {
            p.release_time
        } else {
            f64::INFINITY
        };
        let mut peak = ErrorNorms::default();
        let mut recovered: Option<f64> = None;
        for k in 0..e.time.len() {
            let t = e.time[k];
            if !aerial_arm_sim::after_transient(t, p.pick_time) || t >= until {
                continue;
            }
            let n = e.norms(k);
            if t < p.pick_time + PAYLOAD_TRANSIENT {
                peak.e_p = peak.e_p.max(n.e_p);
                peak.e_o = peak.e_o.max(n.e_o);
                peak.vehicle_position = peak.vehicle_position.max(n.vehicle_position);
                peak.vehicle_orientation = peak.vehicle_orientation.max(n.vehicle_orientation);
                peak.joints = peak.joints.max(n.joints);
            }
            let within = crate::checks::limit_figures(limits, &n)
                .iter()
                .all(|f| f.within);
            match (within, recovered) {
                (true, None) => recovered = Some(t - p.pick_time),
                (false, Some(_)) => recovered = None,
                _ => {}
            }
        }
        Some(PayloadRecovery {
            mass: p.mass,
            time: p.pick_time,
            peak,
            recovery_time: recovered,
        })
    }
}

impl RunSummary {
    /// The summary of a run, its payload's recovery judged on the tracking `limits`.
    pub fn of(r: &RunRecord, transient_end: f64, limits: &ChecksSection) -> Self {
        let simulated = r.errors.time.last().copied().unwrap_or(0.0)
            - r.errors.time.first().copied().unwrap_or(0.0);
        RunSummary {
            adaptive: r.adaptive,
            outcome: r.outcome.clone(),
            simulated_time: simulated,
            wall_time: r.wall_time,
            real_time_factor: if r.wall_time > 0.0 {
                simulated / r.wall_time
            } else {
                0.0
            },
            whole: r.errors.stats(f64::NEG_INFINITY, &[]),
            after_transient: r.errors.stats(transient_end, &r.payload_windows()),
            negative_thrust_fraction: r.negative_thrust_fraction,
            saturated_fraction: r.saturated_fraction,
            payload: PayloadRecovery::of(r, limits),
        }
    }
}

/// A replay of one campaign run (`aerial-arm run SCENARIO --campaign-run K`).
#[derive(Debug, Clone, Serialize)]
pub struct Replay {
    /// The run's index `K`.
    pub campaign_run: usize,
    /// Its noise and perturbation seed (`base_seed + K`).
    pub seed: u64,
    /// Its plant perturbation: the plant parameters set, by FMU variable name (SI units).
    pub perturbation: Vec<(String, f64)>,
}

impl Replay {
    /// The perturbation in words, `name = value, ...`, values to `decimals` places.
    pub fn plant_text(&self, decimals: usize) -> String {
        self.perturbation
            .iter()
            .map(|(k, v)| format!("{k} = {v:.decimals$}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Where a report's figures come from: the scenario as resolved (every default filled in), the
/// configurations the FMUs ran with (read back from them), and the campaign run it replays.
#[derive(Debug, Clone, Serialize)]
pub struct Provenance<'a> {
    /// The scenario file.
    pub scenario_file: String,
    /// The scenario with every default filled in: FMU paths, experiment, controller and plant
    /// sections with their parameters, the check limits as numbers, the campaign.
    pub scenario: &'a Scenario,
    /// The noise seed of the run (`plant.seed`, or the replayed run's), `None`: the FMU's own.
    pub seed: Option<u64>,
    /// Whether the plant's measurement noise was on (read back from the Plant FMU).
    pub noise: bool,
    /// The replayed campaign run, if this is one.
    pub replay: Option<Replay>,
    /// The controller's configuration as the Controller FMU reported it (every gain).
    pub controller: &'a aerial_arm_control::ControllerConfig,
    /// The plant's configuration as the Plant FMU reported it (every physical parameter).
    pub plant: &'a aerial_arm_sim::PlantConfig,
    /// The reference's parameters as the Trajectory FMU reported them.
    pub trajectory: &'a aerial_arm_control::CaseStudyParams,
}

impl<'a> Provenance<'a> {
    /// The provenance of the run `rec` of scenario `s` (`replay`: the campaign run it replays).
    pub fn of(s: &'a Scenario, rec: &'a RunRecord, replay: Option<Replay>) -> Self {
        Provenance {
            scenario_file: s.path.display().to_string(),
            scenario: s,
            seed: s.plant.seed,
            noise: rec.plant.noise.enabled,
            replay,
            controller: &rec.controller,
            plant: &rec.plant,
            trajectory: &rec.trajectory,
        }
    }
}

/// The JSON report.
#[derive(Debug, Serialize)]
pub struct Report<'a> {
    /// Scenario name.
    pub scenario: &'a str,
    /// Scenario description.
    pub description: &'a str,
    /// Whether every required check passed.
    pub passed: bool,
    /// The required checks that were not evaluated (they fail the run), by id.
    pub not_evaluated: Vec<&'static str>,
    /// What the figures come from.
    pub provenance: &'a Provenance<'a>,
    /// The checks.
    pub checks: &'a [CheckResult],
    /// The runs (adaptive on, and off when compared).
    pub runs: Vec<RunSummary>,
    /// The baselines of the adaptive term, when the scenario asks for them.
    pub baselines: &'a [BaselineRun],
    /// Files written.
    pub files: Vec<String>,
}

/// One baseline's run ([`crate::baselines`]): the scenario with another adaptive term.
#[derive(Debug, Clone, Serialize)]
pub struct BaselineRun {
    /// Which.
    pub baseline: Baseline,
    /// Its figures, when it ran.
    pub summary: Option<RunSummary>,
    /// Why it could not run (for instance a parameter the Controller FMU rejects).
    pub error: Option<String>,
    /// The tracking verdict on the scenario's limits.
    pub tracking: bool,
}

fn baseline_cells(tracking: bool, r: &RunSummary) -> String {
    let a = &r.after_transient;
    let outcome = match &r.outcome {
        Outcome::Completed => "completed".to_owned(),
        Outcome::Stopped { time, .. } => format!("stopped at {time:.2} s"),
    };
    let (peak, recovery) = match &r.payload {
        Some(p) => (
            format!("{:.5}", p.peak.e_p),
            p.recovery_time
                .map_or_else(|| "never".to_owned(), |t| format!("{t:.2}")),
        ),
        None => ("–".into(), "–".into()),
    };
    format!(
        "{outcome} | {} | {:.5} | {:.5} | {:.5} | {:.5} | {:.5} | {peak} | {recovery} |",
        if tracking { "pass" } else { "**FAIL**" },
        a.e_p.max,
        a.e_o.max,
        a.vehicle_position.max,
        a.vehicle_orientation.max,
        a.joints.max,
    )
}

/// The side-by-side table of a run and its baselines (Markdown).
pub fn baseline_table(scenario: (&RunSummary, bool), baselines: &[BaselineRun]) -> String {
    let mut md = String::from(
        "| adaptive term | outcome | tracking | max ‖e_p‖ (m) | max ‖e_o‖ | max vehicle position (m) | max vehicle orientation (rad) | max joints (rad) | payload: peak ‖e_p‖ (m) | payload: recovery (s) |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    md.push_str(&format!(
        "| the scenario's | {}\n",
        baseline_cells(scenario.1, scenario.0)
    ));
    for b in baselines {
        let cells = match (&b.summary, &b.error) {
            (Some(r), _) => baseline_cells(b.tracking, r),
            (None, e) => format!(
                "did not run: {} | | | | | | | | |",
                e.as_deref().unwrap_or("").replace('|', "\\|")
            ),
        };
        md.push_str(&format!(
            "| {} ({}) | {cells}\n",
            b.baseline.name, b.baseline.description
        ));
    }
    md
}

fn stat_cells(s: &Stat) -> String {
    format!("{:.5} | {:.5}", s.max, s.rms)
}

fn error_table(
    md: &mut String,
    title: &str,
    runs: &[RunSummary],
    pick: impl Fn(&RunSummary) -> &ErrorStats,
) {
    md.push_str(&format!("\n### {title}\n\n| signal |"));
    for r in runs {
        let label = if r.adaptive {
            "adaptive on"
        } else {
            "adaptive off"
        };
        md.push_str(&format!(" {label}: max | RMS |"));
    }
    md.push_str("\n|---|");
    for _ in runs {
        md.push_str("---|---|");
    }
    md.push('\n');
    type Pick = fn(&ErrorStats) -> &Stat;
    let rows: [(&str, Pick); 5] = [
        ("‖e_p‖ (m), Fig. 4(a)", |e| &e.e_p),
        ("‖e_o‖, Fig. 4(b)", |e| &e.e_o),
        ("vehicle position ‖p_r − p‖ (m), Fig. 5(a)", |e| {
            &e.vehicle_position
        }),
        (
            "vehicle orientation ‖φ_r − φ‖ (rad), Fig. 5(b)",
            |e| &e.vehicle_orientation,
        ),
        ("joints ‖q_r − q‖ (rad), Fig. 5(c)", |e| &e.joints),
    ];
    for (label, f) in rows {
        md.push_str(&format!("| {label} |"));
        for r in runs {
            md.push_str(&format!(" {} |", stat_cells(f(pick(r)))));
        }
        md.push('\n');
    }
}

/// The Markdown report.
pub fn markdown(
    s: &Scenario,
    passed: bool,
    checks: &[CheckResult],
    runs: &[RunSummary],
    baselines: &[BaselineRun],
    plots: &[String],
    provenance: &Provenance<'_>,
) -> String {
    let mut md = format!(
        "# {} — verification report\n\n{}\n\n",
        s.name, s.description
    );
    if let Some(r) = &provenance.replay {
        md.push_str(&format!(
            "**Replay of campaign run {} (seed {})**, deciding the campaign's required checks \
             ({}). Its plant: {}.\n\n",
            r.campaign_run,
            r.seed,
            s.checks.required.join(", "),
            r.plant_text(6)
        ));
    }
    md.push_str(&format!(
        "Scenario `{}`; noise {} (seed {}); limits after the {} s transient: e_p_max {} m, \
         e_o_max {}, vehicle_position_max {} m, vehicle_orientation_max {} rad, joint_max {} \
         rad. report.json has the resolved scenario and every parameter the FMUs ran with.\n\n",
        provenance.scenario_file,
        if provenance.noise { "on" } else { "off" },
        provenance
            .seed
            .map_or_else(|| "the FMU's".to_owned(), |k| k.to_string()),
        s.experiment.transient,
        s.checks.e_p_max,
        s.checks.e_o_max,
        s.checks.vehicle_position_max,
        s.checks.vehicle_orientation_max,
        s.checks.joint_max
    ));
    md.push_str(&format!(
        "**Verdict: {}** (required checks: {}).\n\n",
        if passed { "PASS" } else { "FAIL" },
        s.checks.required.join(", ")
    ));
    md.push_str("| check | required | verdict | summary |\n|---|---|---|---|\n");
    for c in checks {
        md.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            c.title,
            if c.required { "yes" } else { "no" },
            if c.passed {
                "pass".to_owned()
            } else {
                format!("**{}**", c.verdict())
            },
            c.summary.replace('|', "\\|")
        ));
    }
    for c in checks {
        md.push_str(&format!("\n## {}\n\n{}\n", c.title, c.summary));
        if let Some(why) = c
            .not_evaluated
            .as_ref()
            .filter(|_| !c.summary.contains("NOT EVALUATED: "))
        {
            md.push_str(&format!("\n**NOT EVALUATED**: {why}.\n"));
        }
        if !c.criteria.is_empty() {
            md.push_str(&format!(
                "\nThe verdict ({}) rests on these comparisons{}:\n\n| criterion | comparison | holds |\n|---|---|---|\n",
                c.verdict(),
                if c.not_evaluated.is_some() {
                    ", as far as they could be made"
                } else {
                    ""
                }
            ));
            for k in &c.criteria {
                md.push_str(&format!(
                    "| {} | {} | {} |\n",
                    k.quantity.replace('|', "\\|"),
                    k.comparison().replace('|', "\\|"),
                    if k.holds { "yes" } else { "**no**" }
                ));
            }
        }
        for n in &c.notes {
            md.push_str(&format!("\n- {n}"));
        }
        if !c.notes.is_empty() {
            md.push('\n');
        }
        if !c.rows.is_empty() {
            md.push_str("\n| quantity | value |\n|---|---|\n");
            for (k, v) in &c.rows {
                md.push_str(&format!(
                    "| {} | {} |\n",
                    k.replace('|', "\\|"),
                    v.replace('|', "\\|")
                ));
            }
        }
    }
    md.push_str("\n## Runs\n\n| run | outcome | simulated (s) | wall (s) | × real time | negative rotor force | command cut by a limit |\n|---|---|---|---|---|---|---|\n");
    for r in runs {
        let outcome = match &r.outcome {
            Outcome::Completed => "completed".to_owned(),
            Outcome::Stopped { time, reason } => format!("stopped at {time:.3} s: {reason}"),
        };
        md.push_str(&format!(
            "| adaptive {} | {} | {:.2} | {:.3} | {:.0} | {:.1} % of steps | {:.1} % of samples |\n",
            if r.adaptive { "on" } else { "off" },
            outcome.replace('|', "\\|"),
            r.simulated_time,
            r.wall_time,
            r.real_time_factor,
            100.0 * r.negative_thrust_fraction,
            100.0 * r.saturated_fraction
        ));
    }
    error_table(&mut md, "Tracking errors, whole run", runs, |r| &r.whole);
    error_table(
        &mut md,
        &format!(
            "Tracking errors after the first {} s{}",
            s.experiment.transient,
            if runs.iter().any(|r| r.payload.is_some()) {
                format!(" and the {PAYLOAD_TRANSIENT} s after a payload's pick-up or release")
            } else {
                String::new()
            }
        ),
        runs,
        |r| &r.after_transient,
    );
    for r in runs {
        if let Some(p) = &r.payload {
            let label = if r.adaptive {
                "adaptive on"
            } else {
                "adaptive off"
            };
            let recovery = p
                .recovery_time
                .map_or_else(|| "never".to_owned(), |t| format!("{t:.3} s"));
            md.push_str(&format!(
                "
Payload of {:.4} kg picked up at {} s ({label}): the tracking figures leave out \
                 the {PAYLOAD_TRANSIENT} s after it; peak errors there: ‖e_p‖ {:.5} m, ‖e_o‖ \
                 {:.5}, vehicle position {:.5} m, vehicle orientation {:.5} rad, joints {:.5} \
                 rad; every error back within its limit for good after {recovery}.\n",
                p.mass,
                p.time,
                p.peak.e_p,
                p.peak.e_o,
                p.peak.vehicle_position,
                p.peak.vehicle_orientation,
                p.peak.joints
            ));
        }
    }
    if let Some(first) = runs.first()
        && !baselines.is_empty()
    {
        let tracking = checks
            .iter()
            .find(|c| c.id == crate::checks::Check::Tracking.id())
            .is_some_and(|c| c.passed);
        md.push_str(&format!(
            "\n## Baselines\n\nThe same seed and plant with other adaptive terms (Controller FMU parameters changed, every gain and the controller's model kept); figures after the transient, on the tracking check's limits.\n\n{}",
            baseline_table((first, tracking), baselines)
        ));
    }
    if !plots.is_empty() {
        md.push_str("\n## Plots\n\n");
        for p in plots {
            md.push_str(&format!("![{p}]({p})\n\n"));
        }
    }
    md
}

/// Writes `report.json` and `report.md`; returns their paths. `verdict`: whether every
/// required check passed, and the checks.
#[allow(clippy::too_many_arguments)]
pub fn write_reports(
    dir: &Path,
    s: &Scenario,
    (passed, checks): (bool, &[CheckResult]),
    runs: Vec<RunSummary>,
    baselines: &[BaselineRun],
    mut files: Vec<String>,
    plots: &[String],
    provenance: &Provenance<'_>,
) -> Result<Vec<PathBuf>, HarnessError> {
    let md_path = dir.join("report.md");
    let json_path = dir.join("report.json");
    files.extend(["report.md".to_owned(), "report.json".to_owned()]);
    std::fs::write(
        &md_path,
        markdown(s, passed, checks, &runs, baselines, plots, provenance),
    )
    .map_err(|e| out_err(&md_path, e))?;
    let report = Report {
        scenario: &s.name,
        description: &s.description,
        passed,
        not_evaluated: checks
            .iter()
            .filter(|c| c.required && c.not_evaluated.is_some())
            .map(|c| c.id)
            .collect(),
        provenance,
        checks,
        runs,
        baselines,
        files,
    };
    let json = serde_json::to_string_pretty(&report).map_err(|e| out_err(&json_path, e))?;
    std::fs::write(&json_path, json).map_err(|e| out_err(&json_path, e))?;
    Ok(vec![md_path, json_path])
}
