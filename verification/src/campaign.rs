//! Campaigns: N independent runs over noise seeds and perturbations of the plant's parameters,
//! in parallel with rayon. The `fmi` crate's instances are not `Send`: every worker thread loads
//! its own FMUs once and creates its own instances. Run `k` uses seed `base_seed + k` for both the noise and
//! the perturbation, so any run can be replayed alone (`aerial-arm run SCENARIO --campaign-run k`).

use std::ops::Range;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::HarnessError;
use crate::master::Fmus;
use crate::report::RunSummary;
use crate::run::{Outcome, run};
use crate::scenario::Scenario;

/// The plant-parameter overrides and noise seed of campaign run `k`: the vehicle's mass and
/// principal moments, each link's mass and (with `link_inertia`) its inertia tensor, uniform
/// within their relative half-ranges, and (with `payload_mass`) a payload of mass uniform in
/// `[0, payload_mass]` picked up at `payload_time`.
pub fn perturbation(s: &Scenario, k: usize) -> (u64, Vec<(String, f64)>) {
    let seed = s.campaign.base_seed + k as u64;
    let mut rng = Pcg64::seed_from_u64(seed ^ 0x005e_ed0f_ca4a_a1e5);
    let c = &s.campaign;
    let mut u = |r: f64| 1.0 + r * (2.0 * rng.random::<f64>() - 1.0);
    let p = aerial_arm_model::Params::default();
    let mut o = vec![(
        "vehicle_mass".to_owned(),
        p.vehicle_mass * u(c.vehicle_mass),
    )];
    // Perturb the vehicle's second moments (a, b, c) with I_x = b + c, I_y = a + c,
    // I_z = a + b, so that every sample is a physical rigid body (triangle inequality).
    let i = p.vehicle_inertia;
    let (a0, b0, c0) = (
        0.5 * (i[1][1] + i[2][2] - i[0][0]),
        0.5 * (i[0][0] + i[2][2] - i[1][1]),
        0.5 * (i[0][0] + i[1][1] - i[2][2]),
    );
    let (a, b, cc) = (
        a0 * u(c.vehicle_inertia),
        b0 * u(c.vehicle_inertia),
        c0 * u(c.vehicle_inertia),
    );
    o.push(("vehicle_inertia.Ixx".into(), b + cc));
    o.push(("vehicle_inertia.Iyy".into(), a + cc));
    o.push(("vehicle_inertia.Izz".into(), a + b));
    for (n, l) in p.links.iter().enumerate() {
        o.push((format!("link[{}].mass", n + 1), l.mass * u(c.link_mass)));
    }
    // Drawn after the draws above, so that campaigns without these keys keep their runs.
    for (n, l) in p.links.iter().enumerate() {
        // The whole tensor scaled by one factor: still a physical rigid body.
        let f = u(c.link_inertia);
        if c.link_inertia > 0.0 {
            for (name, i, j) in aerial_arm_params::INERTIA_ELEMENTS {
                o.push((
                    format!("link[{}].inertia.{name}", n + 1),
                    l.inertia[i][j] * f,
                ));
            }
        }
    }
    // u(1) is uniform in [0, 2]: the payload's mass is uniform in [0, payload_mass].
    let payload = 0.5 * c.payload_mass * u(1.0);
    if c.payload_mass > 0.0 {
        o.push(("payload_mass".into(), payload));
        o.push(("payload_pick_time".into(), c.payload_time));
    }
    (seed, o)
}

/// One run of a campaign.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CampaignRun {
    /// Index.
    pub index: usize,
    /// Noise and perturbation seed.
    pub seed: u64,
    /// The plant parameters of the run.
    pub overrides: Vec<(String, f64)>,
    /// Its figures.
    pub summary: Option<RunSummary>,
    /// Why it could not run, if so.
    pub error: Option<String>,
    /// Check verdicts `(id, passed)`.
    pub checks: Vec<(String, bool)>,
}

impl CampaignRun {
    /// Whether the run completed: it ran, and did not stop as diverged or on an FMI error.
    pub fn completed(&self) -> bool {
        self.summary
            .as_ref()
            .is_some_and(|s| s.outcome == Outcome::Completed)
    }
}

/// Percentiles of one figure over the runs.
#[derive(Debug, Clone, Serialize)]
pub struct Percentiles {
    /// Figure.
    pub name: String,
    /// 50th percentile.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Maximum.
    pub max: f64,
    /// Runs counted as `∞` (infinitely bad) in these percentiles: runs that stopped (diverged,
    /// or an FMI error) and, for the recovery time, runs that never recover.
    pub infinite: usize,
}

/// A figure of the campaign tables: `∞` for a stopped run's, `NaN` for none, else 5 decimals.
pub fn figure(x: f64) -> String {
    if x == f64::INFINITY {
        "∞".to_owned()
    } else {
        format!("{x:.5}")
    }
}

/// How a run ended, in words: `completed`, `stopped at 0.196 s: reason` or `failed: error`.
pub fn run_outcome(r: &CampaignRun) -> String {
    match (&r.summary, &r.error) {
        (Some(s), _) => match &s.outcome {
            Outcome::Completed => "completed".to_owned(),
            Outcome::Stopped { time, reason } => format!("stopped at {time:.3} s: {reason}"),
        },
        (None, Some(e)) => format!("failed: {e}"),
        (None, None) => "did not run".to_owned(),
    }
}

/// A figure of one run for the percentiles: `f` of its summary when it completed, `∞` when it
/// stopped or failed (its error is unbounded, or unknown: it counts as the worst).
fn run_figure(r: &CampaignRun, f: impl Fn(&RunSummary) -> f64) -> f64 {
    match &r.summary {
        Some(s) if r.completed() => f(s),
        _ => f64::INFINITY,
    }
}

fn percentiles(name: &str, mut v: Vec<f64>) -> Percentiles {
    let infinite = v.iter().filter(|x| **x == f64::INFINITY).count();
    v.sort_by(f64::total_cmp);
    let q = |p: f64| {
        if v.is_empty() {
            f64::NAN
        } else {
            v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)]
        }
    };
    Percentiles {
        name: name.into(),
        p50: q(0.5),
        p90: q(0.9),
        p99: q(0.99),
        max: q(1.0),
        infinite,
    }
}

/// The campaign's result.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignSummary {
    /// Scenario.
    pub scenario: String,
    /// Number of runs.
    pub runs: usize,
    /// Wall time (s).
    pub wall_time: f64,
    /// Threads.
    pub threads: usize,
    /// Pass rate of each check `(id, passed runs, total)`.
    pub pass_rates: Vec<(String, usize, usize)>,
    /// Percentiles of the tracking figures after the transient.
    pub percentiles: Vec<Percentiles>,
    /// The worst run (largest max `||e_p||` after the transient; a failed run is worse).
    pub worst: Option<CampaignRun>,
    /// Every run.
    pub all: Vec<CampaignRun>,
    /// The baselines of the adaptive term on the same runs, when the scenario asks for them
    /// ([`baseline_campaigns`]); the first row is the scenario's own adaptive term.
    pub baselines: Vec<BaselineCampaign>,
    /// For a campaign merged from shards ([`crate::shard`]): how they ran (`wall_time` is then
    /// the longest shard's, `threads` the sum of theirs).
    pub shards: Option<ShardTiming>,
}

impl CampaignSummary {
    /// Sets the baselines table: the scenario's own adaptive term first (this campaign's runs),
    /// then `others` ([`baseline_campaigns`], or their merged shards).
    pub fn set_baselines(&mut self, others: impl IntoIterator<Item = BaselineCampaign>) {
        let mut rows = vec![BaselineCampaign::of(
            "scenario",
            "the scenario's own adaptive term",
            self,
        )];
        rows.extend(others);
        self.baselines = rows;
    }
}

/// The timing of a campaign merged from shards.
#[derive(Debug, Clone, Serialize)]
pub struct ShardTiming {
    /// Number of shards.
    pub count: usize,
    /// Sum of the shards' wall times (s).
    pub total_wall_time: f64,
    /// The machines they ran on, as they reported them (`HOSTNAME`), each once.
    pub hosts: Vec<String>,
}

/// The name of the payload's recovery-time percentiles.
const RECOVERY: &str = "payload: recovery time (s)";

/// A campaign's figures for one adaptive term: its row of the baselines table.
#[derive(Debug, Clone, Serialize)]
pub struct BaselineCampaign {
    /// The variant ([`crate::baselines`]); `scenario` for the scenario's own term.
    pub name: String,
    /// What it is.
    pub description: String,
    /// Runs.
    pub runs: usize,
    /// Runs that completed (did not stop as diverged or on an FMI error).
    pub completed: usize,
    /// Runs whose tracking check passed.
    pub tracking_passed: usize,
    /// Percentiles over the runs of the maxima after the transient, and of the payload's
    /// recovery time when there is one (a run that never recovers counts as infinitely slow).
    pub percentiles: Vec<Percentiles>,
    /// Every run (for `baselines.csv`).
    #[serde(skip)]
    pub all: Vec<CampaignRun>,
}

impl BaselineCampaign {
    /// The row of a campaign that decided the `tracking` check in every run.
    pub fn of(name: &str, description: &str, c: &CampaignSummary) -> Self {
        // The campaign's own percentiles: the maxima and the payload's recovery time.
        let percentiles = c
            .percentiles
            .iter()
            .filter(|p| p.name.starts_with("max ") || p.name == RECOVERY)
            .cloned()
            .collect();
        BaselineCampaign {
            name: name.into(),
            description: description.into(),
            runs: c.all.len(),
            completed: c.all.iter().filter(|r| r.completed()).count(),
            tracking_passed: c
                .all
                .iter()
                .filter(|r| r.checks.iter().any(|(id, p)| id == "tracking" && *p))
                .count(),
            percentiles,
            all: c.all.clone(),
        }
    }
}

/// The campaign of every baseline of the scenario ([`crate::baselines`]), on the same seeds and
/// plant perturbations, deciding the tracking check alone. `tick` is called after each run.
pub fn baseline_campaigns(
    s: &Scenario,
    runs: usize,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<BaselineCampaign>, HarnessError> {
    let t0 = std::time::Instant::now();
    Ok(baseline_runs(s, 0..runs, tick)?
        .into_iter()
        .map(|b| b.summarise(s, runs, t0.elapsed().as_secs_f64()))
        .collect())
}

/// The runs of one baseline over some of a campaign's indices.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BaselineRuns {
    /// The variant ([`crate::baselines`]).
    pub name: String,
    /// What it is.
    pub description: String,
    /// Its runs, by index.
    pub runs: Vec<CampaignRun>,
}

impl BaselineRuns {
    /// Its row of the baselines table, for a campaign of `runs` runs of `s`.
    pub fn summarise(self, s: &Scenario, runs: usize, wall_time: f64) -> BaselineCampaign {
        let c = summarise(s, runs, self.runs, wall_time, rayon::current_num_threads());
        BaselineCampaign::of(&self.name, &self.description, &c)
    }
}

/// The runs `indices` of every baseline of the scenario (see [`baseline_campaigns`]).
pub fn baseline_runs(
    s: &Scenario,
    indices: Range<usize>,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<BaselineRuns>, HarnessError> {
    let list = s
        .baselines
        .resolve()
        .map_err(|problem| HarnessError::Scenario {
            path: s.path.clone(),
            problem,
        })?;
    let mut out = Vec::with_capacity(list.len());
    for b in list {
        let sc = b.apply(s);
        let checks = |_: &crate::run::RunRecord, sum: &RunSummary| {
            vec![("tracking".to_owned(), crate::tracking_passed(&sc, sum))]
        };
        out.push(BaselineRuns {
            name: b.name.clone(),
            description: b.description.clone(),
            runs: campaign_runs(&sc, indices.clone(), &checks, tick)?,
        });
    }
    Ok(out)
}

/// Decides the checks of one run: `(check id, passed)`.
pub type RunChecks<'a> =
    dyn Fn(&crate::run::RunRecord, &RunSummary) -> Vec<(String, bool)> + Sync + 'a;

/// Runs the campaign; `checks` decides the checks of a run (given its plant overrides and
/// summary). `tick` is called after each run.
pub fn campaign(
    s: &Scenario,
    runs: usize,
    checks: &RunChecks<'_>,
    tick: &(dyn Fn() + Sync),
) -> Result<CampaignSummary, HarnessError> {
    let t0 = std::time::Instant::now();
    let all = campaign_runs(s, 0..runs, checks, tick)?;
    Ok(summarise(
        s,
        runs,
        all,
        t0.elapsed().as_secs_f64(),
        rayon::current_num_threads(),
    ))
}

/// The runs `indices` of the campaign of `s`, in parallel, sorted by index: each is
/// determined by its index alone ([`perturbation`]), so any subset of a campaign (a shard) runs
/// anywhere and gives the same runs. `checks` decides a run's checks; `tick` is called after
/// each run.
pub fn campaign_runs(
    s: &Scenario,
    indices: Range<usize>,
    checks: &RunChecks<'_>,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<CampaignRun>, HarnessError> {
    // Fail early, with the file's name, if the FMUs do not load.
    drop(Fmus::load(
        &s.fmus.trajectory,
        &s.fmus.controller,
        &s.fmus.plant,
    )?);
    // Each thread of the pool loads the FMUs once (the `fmi` crate's instances are not `Send`)
    // and takes the next index until none is left. (`map_init` loaded them again for every
    // piece rayon split the range into: 255 archive extractions for 100 runs on 2 threads,
    // counted with strace.)
    let next = AtomicUsize::new(indices.start);
    let per_thread = rayon::broadcast(|_| {
        let fmus = Fmus::load(&s.fmus.trajectory, &s.fmus.controller, &s.fmus.plant);
        let mut done = Vec::new();
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            if k >= indices.end {
                break done;
            }
            done.push(campaign_run(s, &fmus, k, checks, tick));
        }
    });
    let mut all: Vec<CampaignRun> = per_thread.into_iter().flatten().collect();
    all.sort_by_key(|r| r.index);
    Ok(all)
}

/// Run `k` of the campaign of `s` on the loaded FMUs `fmus` (or the error of loading them),
/// decided by `checks`; `tick` is called once it has run.
fn campaign_run(
    s: &Scenario,
    fmus: &Result<Fmus, HarnessError>,
    k: usize,
    checks: &RunChecks<'_>,
    tick: &(dyn Fn() + Sync),
) -> CampaignRun {
    let (seed, overrides) = perturbation(s, k);
    let mut sc = s.clone();
    sc.plant.seed = Some(seed);
    let result = match fmus {
        Ok(f) => run(&sc, f, None, &overrides, false, &format!("#{k}"), &|_| {}),
        Err(e) => Err(HarnessError::Fmu {
            path: s.fmus.plant.clone(),
            problem: e.to_string(),
        }),
    };
    tick();
    match result {
        Ok(rec) => {
            let summary = RunSummary::of(&rec, s.experiment.transient_end(), &s.checks);
            let checks = checks(&rec, &summary);
            CampaignRun {
                index: k,
                seed,
                overrides,
                summary: Some(summary),
                error: None,
                checks,
            }
        }
        Err(e) => CampaignRun {
            index: k,
            seed,
            overrides,
            summary: None,
            error: Some(e.to_string()),
            checks: Vec::new(),
        },
    }
}

/// The summary of a campaign of `runs` runs of `s` from its runs `all` (every index once, in
/// order): pass rates, percentiles, the worst run. `wall_time` (s) and `threads` are what it
/// took.
pub fn summarise(
    s: &Scenario,
    runs: usize,
    all: Vec<CampaignRun>,
    wall_time: f64,
    threads: usize,
) -> CampaignSummary {
    let mut ids: Vec<String> = Vec::new();
    for r in &all {
        for (id, _) in &r.checks {
            if !ids.contains(id) {
                ids.push(id.clone());
            }
        }
    }
    let pass_rates = ids
        .iter()
        .map(|id| {
            let passed = all
                .iter()
                .filter(|r| r.checks.iter().any(|(i, p)| i == id && *p))
                .count();
            (id.clone(), passed, all.len())
        })
        .collect();
    let pick = |f: fn(&RunSummary) -> f64| all.iter().map(|r| run_figure(r, f)).collect::<Vec<_>>();
    let percentiles_of = percentiles;
    let mut percentiles = vec![
        percentiles_of("max ‖e_p‖ (m)", pick(|s| s.after_transient.e_p.max)),
        percentiles_of("RMS ‖e_p‖ (m)", pick(|s| s.after_transient.e_p.rms)),
        percentiles_of("max ‖e_o‖", pick(|s| s.after_transient.e_o.max)),
        percentiles_of("RMS ‖e_o‖", pick(|s| s.after_transient.e_o.rms)),
        percentiles_of(
            "max vehicle position (m)",
            pick(|s| s.after_transient.vehicle_position.max),
        ),
        percentiles_of(
            "max vehicle orientation (rad)",
            pick(|s| s.after_transient.vehicle_orientation.max),
        ),
        percentiles_of("max joints (rad)", pick(|s| s.after_transient.joints.max)),
    ];
    // The payload's pick-up: peaks in the window the figures above leave out, and the time to
    // recover (a run that never recovers counts as infinitely slow).
    // A run that stopped counts as infinitely bad here too.
    let payload: Vec<Option<&crate::report::PayloadRecovery>> = all
        .iter()
        .filter_map(|r| match &r.summary {
            Some(s) if s.outcome == Outcome::Completed => s.payload.as_ref().map(Some),
            _ => Some(None),
        })
        .collect();
    if payload.iter().any(Option::is_some) {
        let of = |f: fn(&crate::report::PayloadRecovery) -> f64| {
            payload
                .iter()
                .map(|p| p.map_or(f64::INFINITY, f))
                .collect::<Vec<_>>()
        };
        percentiles.extend([
            percentiles_of("payload: peak ‖e_p‖ (m)", of(|p| p.peak.e_p)),
            percentiles_of("payload: peak ‖e_o‖", of(|p| p.peak.e_o)),
            percentiles_of("payload: peak joints (rad)", of(|p| p.peak.joints)),
            percentiles_of(RECOVERY, of(|p| p.recovery_time.unwrap_or(f64::INFINITY))),
        ]);
    }
    let badness = |r: &CampaignRun| match &r.summary {
        None => f64::INFINITY,
        Some(s) if s.outcome != Outcome::Completed => 1e9,
        Some(s) => s.after_transient.e_p.max,
    };
    let worst = all
        .iter()
        .max_by(|a, b| badness(a).total_cmp(&badness(b)))
        .cloned();
    CampaignSummary {
        scenario: s.name.clone(),
        runs,
        wall_time,
        threads,
        pass_rates,
        percentiles,
        worst,
        all,
        baselines: Vec::new(),
        shards: None,
    }
}

/// Writes `campaign.json`, `campaign.md` and `runs.csv`.
pub fn write(dir: &Path, c: &CampaignSummary, replay: &str) -> Result<(), HarnessError> {
    let err = |p: &Path, e: &dyn std::fmt::Display| HarnessError::Output {
        path: p.to_owned(),
        problem: e.to_string(),
    };
    let json = dir.join("campaign.json");
    std::fs::write(
        &json,
        serde_json::to_string_pretty(c).map_err(|e| err(&json, &e))?,
    )
    .map_err(|e| err(&json, &e))?;
    let timing = match &c.shards {
        None => format!(
            "{} runs in {:.1} s of wall time on {} threads.",
            c.runs, c.wall_time, c.threads
        ),
        Some(t) => format!(
            "{} runs merged from {} shards: {:.1} s of wall time on the longest shard, {:.1} s \
             summed over the shards, {} threads in all{}.",
            c.runs,
            t.count,
            c.wall_time,
            t.total_wall_time,
            c.threads,
            if t.hosts.is_empty() {
                String::new()
            } else {
                format!(", on {}", t.hosts.join(", "))
            }
        ),
    };
    let mut md = format!(
        "# Campaign — {}\n\n{timing}\n\n## Pass rates\n\n| check | passed | runs |\n|---|---|---|\n",
        c.scenario
    );
    for (id, p, n) in &c.pass_rates {
        md.push_str(&format!("| {id} | {p} | {n} |\n"));
    }
    let stopped = c.all.iter().filter(|r| !r.completed()).count();
    md.push_str(&format!(
        "\n## Tracking after the transient\n\n{}| figure | p50 | p90 | p99 | max |\n|---|---|---|---|---|\n",
        if stopped > 0 {
            format!(
                "{stopped} of {} runs stopped (diverged or failed, see runs.csv): their errors \
                 count as ∞, the worst.\n\n",
                c.all.len()
            )
        } else {
            String::new()
        }
    ));
    for p in &c.percentiles {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} |\n",
            p.name,
            figure(p.p50),
            figure(p.p90),
            figure(p.p99),
            figure(p.max)
        ));
    }
    if !c.baselines.is_empty() {
        md.push_str("\n## Baselines\n\nThe same runs (seeds and plant perturbations) with other adaptive terms: Controller FMU parameters changed, every gain and the controller's model kept. Percentiles over the runs of the maxima after the transient (p50 / p99).\n\n| adaptive term | runs | completed | tracking passes |");
        let first = &c.baselines[0];
        for p in &first.percentiles {
            md.push_str(&format!(" {} p50 / p99 |", p.name));
        }
        md.push_str("\n|---|---|---|---|");
        for _ in &first.percentiles {
            md.push_str("---|");
        }
        md.push('\n');
        for b in &c.baselines {
            let name = if b.description.is_empty() {
                b.name.clone()
            } else {
                format!("{} ({})", b.name, b.description)
            };
            md.push_str(&format!(
                "| {name} | {} | {} | {} |",
                b.runs, b.completed, b.tracking_passed
            ));
            for p in &b.percentiles {
                md.push_str(&format!(" {} / {} |", figure(p.p50), figure(p.p99)));
            }
            md.push('\n');
        }
    }
    if let Some(w) = &c.worst {
        md.push_str(&format!(
            "\n## Worst run\n\nRun {} (seed {}): {}. Replay: `{replay} --campaign-run {}`.\n\n| plant parameter | value |\n|---|---|\n",
            w.index,
            w.seed,
            match &w.summary {
                Some(s) if s.outcome == Outcome::Completed => format!(
                    "max ‖e_p‖ = {:.5} m, max ‖e_o‖ = {:.5} after the transient",
                    s.after_transient.e_p.max, s.after_transient.e_o.max
                ),
                _ => run_outcome(w),
            },
            w.index
        ));
        for (k, v) in &w.overrides {
            md.push_str(&format!("| {k} | {v:.6} |\n"));
        }
    }
    let md_path = dir.join("campaign.md");
    std::fs::write(&md_path, md).map_err(|e| err(&md_path, &e))?;
    let mut csv = String::from(
        "\"run\",\"seed\",\"completed\",\"stopped_at\",\"stop_reason\",\"e_p_max\",\"e_p_rms\",\"e_o_max\",\"vehicle_position_max\",\"vehicle_orientation_max\",\"joints_max\"",
    );
    if let Some(first) = c.all.first() {
        for (k, _) in &first.overrides {
            csv.push_str(&format!(",\"{k}\""));
        }
        for (k, _) in &first.checks {
            csv.push_str(&format!(",\"check.{k}\""));
        }
    }
    csv.push('\n');
    for r in &c.all {
        // A stopped or failed run has no figures: NaN, never the zeros of an empty window.
        let (done, f) = match &r.summary {
            Some(s) if s.outcome == Outcome::Completed => (
                true,
                [
                    s.after_transient.e_p.max,
                    s.after_transient.e_p.rms,
                    s.after_transient.e_o.max,
                    s.after_transient.vehicle_position.max,
                    s.after_transient.vehicle_orientation.max,
                    s.after_transient.joints.max,
                ],
            ),
            _ => (false, [f64::NAN; 6]),
        };
        let stopped_at = match &r.summary {
            Some(s) => match &s.outcome {
                Outcome::Stopped { time, .. } => format!("{time:?}"),
                Outcome::Completed => String::new(),
            },
            None => "NaN".to_owned(),
        };
        let reason = if done {
            String::new()
        } else {
            format!("\"{}\"", run_outcome(r).replace('"', "'"))
        };
        csv.push_str(&format!(
            "{},{},{},{stopped_at},{reason}",
            r.index,
            r.seed,
            u8::from(done)
        ));
        for x in f {
            csv.push_str(&format!(",{x:?}"));
        }
        for (_, v) in &r.overrides {
            csv.push_str(&format!(",{v:?}"));
        }
        for (_, p) in &r.checks {
            csv.push_str(&format!(",{}", u8::from(*p)));
        }
        csv.push('\n');
    }
    let csv_path = dir.join("runs.csv");
    std::fs::write(&csv_path, csv).map_err(|e| err(&csv_path, &e))?;
    if c.baselines.is_empty() {
        return Ok(());
    }
    let mut csv = String::from(
        "\"variant\",\"run\",\"seed\",\"completed\",\"tracking\",\"e_p_max\",\"e_o_max\",\"vehicle_position_max\",\"vehicle_orientation_max\",\"joints_max\",\"payload_recovery_time\"\n",
    );
    for b in &c.baselines {
        for r in &b.all {
            let tracking = r.checks.iter().any(|(id, p)| id == "tracking" && *p);
            let (done, f, recovery) = match &r.summary {
                Some(s) if r.completed() => (
                    true,
                    [
                        s.after_transient.e_p.max,
                        s.after_transient.e_o.max,
                        s.after_transient.vehicle_position.max,
                        s.after_transient.vehicle_orientation.max,
                        s.after_transient.joints.max,
                    ],
                    s.payload
                        .as_ref()
                        .map_or(f64::NAN, |p| p.recovery_time.unwrap_or(f64::INFINITY)),
                ),
                _ => (false, [f64::NAN; 5], f64::NAN),
            };
            csv.push_str(&format!(
                "\"{}\",{},{},{},{}",
                b.name,
                r.index,
                r.seed,
                u8::from(done),
                u8::from(tracking)
            ));
            for x in f.into_iter().chain([recovery]) {
                csv.push_str(&format!(",{x:?}"));
            }
            csv.push('\n');
        }
    }
    let csv_path = dir.join("baselines.csv");
    std::fs::write(&csv_path, csv).map_err(|e| err(&csv_path, &e))
}
