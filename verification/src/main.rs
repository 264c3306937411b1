//! `aerial-arm`: the verification harness. Imports the three FMUs like any FMI master,
//! co-simulates the scenario, decides the conditions of docs/SPEC.md §4 for its gains, and writes a
//! results folder. Exit status 0 only when every check the scenario requires passes.
//!
//! ```text
//! aerial-arm run scenarios/case-study.toml --out results/case-study
//! aerial-arm check scenarios/paper.toml
//! aerial-arm campaign scenarios/case-study.toml --runs 100
//! ```

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use aerial_arm_verification::baselines::run_baselines;
use aerial_arm_verification::campaign::{
    baseline_campaigns, baseline_runs, campaign, campaign_runs, figure, perturbation, run_outcome,
    write as write_campaign,
};
use aerial_arm_verification::checks::CheckResult;
use aerial_arm_verification::master::Fmus;
use aerial_arm_verification::report::{Provenance, Replay, RunSummary, write_csv, write_reports};
use aerial_arm_verification::run::{Outcome, RunRecord, run};
use aerial_arm_verification::scenario::Scenario;
use aerial_arm_verification::{
    HarnessError, decide_per_run_cached, decide_run, decide_static, plots,
};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

/// The aerial-arm verification harness.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Results folder (default: results/<scenario name>[-campaign]).
    #[arg(long, global = true)]
    out: Option<PathBuf>,
    /// No progress bar, no tables on the terminal (for CI).
    #[arg(long, global = true)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Co-simulates the scenario through the FMUs (with and without the adaptive term when the
    /// scenario compares them), decides every check, writes CSV, JSON, Markdown and PNG.
    Run {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Replays run K of the scenario's campaign: its seed and plant perturbation, the
        /// campaign's required checks, into results/<scenario name>-campaign-run-K.
        #[arg(long, value_name = "K")]
        campaign_run: Option<usize>,
        /// With --campaign-run: the campaign's number of runs, that K must be below (default:
        /// the scenario's `[campaign] runs`).
        #[arg(long, value_name = "N", requires = "campaign_run")]
        runs: Option<usize>,
    },
    /// The checks that need no simulation: Hurwitz, condition (48), the linearisation, the
    /// Lyapunov matrices, for the gains the Controller FMU runs with.
    Check {
        /// Scenario file (TOML).
        scenario: PathBuf,
    },
    /// N runs over noise seeds and plant perturbations, in parallel; pass rates, percentiles,
    /// the worst run with its seed.
    Campaign {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Number of runs, at least 1 (default: the scenario's).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        runs: Option<u64>,
        /// Worker threads, at least 1 (default: all cores).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        threads: Option<u64>,
        /// Runs only shard I of K (0 <= I < K): the runs I N / K to (I + 1) N / K - 1, written
        /// to OUT/shards/ for `--merge K`; a shard already there is not rerun. Exit 0 once the
        /// shard is written, whatever its runs decided (the merge decides).
        #[arg(long, value_name = "I/K", conflicts_with = "merge")]
        shard: Option<aerial_arm_verification::shard::ShardSpec>,
        /// Merges the K shards in OUT/shards/ into the campaign report (the same as the
        /// single-process campaign of the same runs, timing apart); lists missing shards.
        #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
        merge: Option<u64>,
    },
}

/// What a `campaign` command does.
#[derive(Debug, Clone, Copy)]
enum CampaignMode {
    /// Every run, in this process.
    All,
    /// One shard of the runs.
    Shard(aerial_arm_verification::shard::ShardSpec),
    /// Merges this many shards.
    Merge(usize),
}

fn out_dir(cli: &Cli, s: &Scenario, suffix: &str) -> PathBuf {
    cli.out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(format!("{}{suffix}", s.name)))
}

fn create(dir: &Path) -> Result<(), HarnessError> {
    std::fs::create_dir_all(dir).map_err(|e| HarnessError::Output {
        path: dir.to_owned(),
        problem: e.to_string(),
    })
}

fn progress(quiet: bool, len: u64, what: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{msg:>20} [{bar:40}] {pos}/{len} {elapsed_precise}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(what.to_owned());
    bar
}

/// The scale of the `run` command's progress bar: a unit per millisecond of simulated time, over
/// its runs in the order they are made (adaptive; without adaptation, when compared; the
/// baselines).
#[derive(Debug, Clone, Copy)]
struct RunProgress {
    /// The experiment's start time (s).
    start: f64,
    /// A run's length (ms of simulated time, whole).
    per_run: u64,
    /// Whether a run without adaptation follows the adaptive one.
    compared: bool,
    /// The number of baseline runs after them.
    baselines: u64,
}

impl RunProgress {
    /// From the experiment's start and stop times (s), whether the run without adaptation is
    /// made, and the number of baselines.
    fn new(start: f64, stop: f64, compared: bool, baselines: u64) -> Self {
        RunProgress {
            start,
            per_run: millis(stop - start),
            compared,
            baselines,
        }
    }

    /// The number (0-based) of the run of baseline `k` (0-based).
    fn baseline_run(&self, k: u64) -> u64 {
        1 + u64::from(self.compared) + k
    }

    /// The bar's length: every run to its end.
    fn len(&self) -> u64 {
        self.per_run * self.baseline_run(self.baselines)
    }

    /// The bar's position at the simulated time `t` (s) of run `k` (0-based).
    fn position(&self, k: u64, t: f64) -> u64 {
        k * self.per_run + millis(t - self.start)
    }
}

/// Whole milliseconds of a duration `d` (s), rounded down (0 for a negative one).
fn millis(d: f64) -> u64 {
    (d * 1000.0) as u64
}

fn describe(o: &Outcome) -> String {
    match o {
        Outcome::Completed => "completed".into(),
        Outcome::Stopped { time, reason } => format!("STOPPED at {time:.3} s ({reason})"),
    }
}

fn print_checks(checks: &[CheckResult]) {
    for c in checks {
        println!(
            "  {:<4} {:<40} {}{}",
            c.verdict(),
            c.title,
            c.summary,
            if c.required { "" } else { " (not required)" }
        );
    }
}

fn cmd_run(
    cli: &Cli,
    path: &Path,
    campaign_run: Option<usize>,
    runs: Option<usize>,
) -> Result<bool, HarnessError> {
    let mut s = Scenario::load(path)?;
    let replay = match campaign_run {
        Some(k) => {
            let n = runs.unwrap_or(s.campaign.runs);
            if k >= n {
                return Err(HarnessError::Scenario {
                    path: path.to_owned(),
                    problem: format!(
                        "--campaign-run {k}: the campaign has runs 0 to {} ({n} runs, {}; pass \
                         --runs N for a campaign run with another --runs)",
                        n.saturating_sub(1),
                        if runs.is_some() {
                            "from --runs"
                        } else {
                            "the scenario's `[campaign] runs`"
                        }
                    ),
                });
            }
            let (seed, perturbation) = perturbation(&s, k);
            s.plant.seed = Some(seed);
            // Decide what the campaign decided: its required checks, no comparison run.
            s.checks.required = s.campaign.required.clone();
            s.checks.compare_adaptive = false;
            Some(Replay {
                campaign_run: k,
                seed,
                perturbation,
            })
        }
        None => None,
    };
    let overrides = replay
        .as_ref()
        .map(|r| r.perturbation.clone())
        .unwrap_or_default();
    let fmus = Fmus::load(&s.fmus.trajectory, &s.fmus.controller, &s.fmus.plant)?;
    let suffix = replay
        .as_ref()
        .map(|r| format!("-campaign-run-{}", r.campaign_run))
        .unwrap_or_default();
    let dir = out_dir(cli, &s, &suffix);
    create(&dir)?;
    let e = &s.experiment;
    let compare = s.checks.compare_adaptive;
    let n_baselines = s.baselines.resolve().map_or(0, |b| b.len()) as u64;
    let scale = RunProgress::new(e.start_time, e.stop_time, compare, n_baselines);
    let bar = progress(cli.quiet, scale.len(), "co-simulating");
    let advance = |k: u64| {
        let bar = bar.clone();
        move |t: f64| bar.set_position(scale.position(k, t))
    };
    let on = run(&s, &fmus, None, &overrides, true, "", &advance(0))?;
    let off: Option<RunRecord> = if compare {
        Some(run(
            &s,
            &fmus,
            Some(false),
            &overrides,
            true,
            "-no-adaptive",
            &advance(1),
        )?)
    } else {
        None
    };
    let baselines = run_baselines(&s, &fmus, &overrides, &|k, t| {
        bar.set_position(scale.position(scale.baseline_run(k as u64), t))
    })?;
    bar.finish_and_clear();
    let transient_end = e.transient_end();
    let sum_on = RunSummary::of(&on, transient_end, &s.checks);
    let sum_off = off
        .as_ref()
        .map(|r| RunSummary::of(r, transient_end, &s.checks));
    let checks = decide_run(&s, &on, &sum_on, sum_off.as_ref());
    let passed = checks.iter().all(|c| c.passed || !c.required);
    let mut files = vec!["signals.csv".to_owned()];
    write_csv(&on, &dir.join("signals.csv"))?;
    if let Some(off) = &off {
        write_csv(off, &dir.join("signals_no_adaptive.csv"))?;
        files.push("signals_no_adaptive.csv".into());
    }
    let decision = aerial_arm_verification::inner_decision_of(&s, &on);
    let marks = plots::Mark::of_run(&on, transient_end);
    let plot_files = plots::write_plots(&dir, &on, off.as_ref(), decision.as_ref(), &marks)?;
    files.extend(plot_files.iter().cloned());
    let mut runs = vec![sum_on];
    runs.extend(sum_off);
    let provenance = Provenance::of(&s, &on, replay.clone());
    let written = write_reports(
        &dir,
        &s,
        (passed, &checks),
        runs.clone(),
        &baselines,
        files,
        &plot_files,
        &provenance,
    )?;
    if !cli.quiet {
        println!("{} — {}", s.name, if passed { "PASS" } else { "FAIL" });
        if let Some(r) = &replay {
            println!(
                "  replay of campaign run {} (seed {}), the campaign's required checks ({}); plant: {}",
                r.campaign_run,
                r.seed,
                s.checks.required.join(", "),
                r.plant_text(4)
            );
        }
        print_checks(&checks);
        for r in &runs {
            let figures = if r.after_transient.samples > 0 {
                format!(
                    "after {} s: max ||e_p|| {:.4} m, max ||e_o|| {:.4}, vehicle position RMS {:.4} m",
                    e.transient,
                    r.after_transient.e_p.max,
                    r.after_transient.e_o.max,
                    r.after_transient.vehicle_position.rms
                )
            } else {
                format!(
                    "no sample after the {} s transient: no tracking figures",
                    e.transient
                )
            };
            println!(
                "  run (adaptive {}): {}, {:.2} s simulated in {:.3} s ({:.0}x real time); {figures}",
                if r.adaptive { "on" } else { "off" },
                describe(&r.outcome),
                r.simulated_time,
                r.wall_time,
                r.real_time_factor,
            );
        }
        if !baselines.is_empty() {
            println!(
                "  baselines (same seed and plant; after the transient): tracking, max ||e_p|| (m), max ||e_o||, max joints (rad)"
            );
            let tracking = checks
                .iter()
                .find(|c| c.id == "tracking")
                .is_some_and(|c| c.passed);
            let mut rows = vec![("the scenario's".to_owned(), Some(&runs[0]), tracking)];
            rows.extend(
                baselines
                    .iter()
                    .map(|b| (b.baseline.name.clone(), b.summary.as_ref(), b.tracking)),
            );
            for (name, r, tracking) in rows {
                match r {
                    Some(r) => println!(
                        "    {name:<16} {:<4} {:.4} {:.4} {:.4}{}",
                        if tracking { "pass" } else { "FAIL" },
                        r.after_transient.e_p.max,
                        r.after_transient.e_o.max,
                        r.after_transient.joints.max,
                        match &r.outcome {
                            Outcome::Completed => String::new(),
                            o => format!(" ({})", describe(o)),
                        }
                    ),
                    None => println!("    {name:<16} did not run (see report.md)"),
                }
            }
        }
        println!(
            "  results: {} ({})",
            dir.display(),
            written
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(passed)
}

fn cmd_check(cli: &Cli, path: &Path) -> Result<bool, HarnessError> {
    let mut s = Scenario::load(path)?;
    let fmus = Fmus::load(&s.fmus.trajectory, &s.fmus.controller, &s.fmus.plant)?;
    // One period through the FMUs reads back the gains and parameters they run with.
    s.experiment.stop_time = s.experiment.start_time + s.experiment.step;
    let rec = run(&s, &fmus, None, &[], false, "", &|_| {})?;
    let checks = decide_static(&s, &rec);
    let passed = checks.iter().all(|c| c.passed || !c.required);
    let dir = out_dir(cli, &s, "-checks");
    create(&dir)?;
    let json = dir.join("checks.json");
    std::fs::write(
        &json,
        serde_json::to_string_pretty(&checks).unwrap_or_default(),
    )
    .map_err(|e| HarnessError::Output {
        path: json.clone(),
        problem: e.to_string(),
    })?;
    if !cli.quiet {
        println!(
            "{} — checks {}",
            s.name,
            if passed { "PASS" } else { "FAIL" }
        );
        print_checks(&checks);
        println!("  results: {}", json.display());
    }
    Ok(passed)
}

fn cmd_campaign(
    cli: &Cli,
    path: &Path,
    runs: Option<usize>,
    threads: Option<usize>,
    mode: CampaignMode,
) -> Result<bool, HarnessError> {
    let mut s = Scenario::load(path)?;
    s.checks.compare_adaptive = false;
    let n = runs.unwrap_or(s.campaign.runs);
    let dir = out_dir(cli, &s, "-campaign");
    create(&dir)?;
    if let Some(t) = threads {
        // A local pool: the global one may already be built.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .map_err(|e| HarnessError::Output {
                path: dir.clone(),
                problem: e.to_string(),
            })?;
        return pool.install(|| campaign_in(cli, &s, n, &dir, path, mode));
    }
    campaign_in(cli, &s, n, &dir, path, mode)
}

/// The campaign command of the scenario at `path` with `n` runs and `dir` as its results folder
/// (for a message that says what to run).
fn campaign_command(path: &Path, n: usize, dir: &Path) -> String {
    format!(
        "aerial-arm --out {} campaign {} --runs {n}",
        dir.display(),
        path.display()
    )
}

fn campaign_in(
    cli: &Cli,
    s: &Scenario,
    n: usize,
    dir: &Path,
    path: &Path,
    mode: CampaignMode,
) -> Result<bool, HarnessError> {
    use aerial_arm_verification::shard;
    // The linearisation's points along the reference, computed once for all the runs.
    let points = aerial_arm_verification::checks::PointsCache::default();
    let checks = |rec: &RunRecord, sum: &RunSummary| -> Vec<(String, bool)> {
        decide_per_run_cached(s, rec, sum, &points)
            .into_iter()
            .map(|c| (c.id.to_owned(), c.passed))
            .collect()
    };
    let variants = if s.baselines.is_empty() {
        0
    } else {
        s.baselines
            .resolve()
            .map_err(|problem| HarnessError::Scenario {
                path: path.to_owned(),
                problem,
            })?
            .len()
    };
    match mode {
        CampaignMode::All => {
            let bar = progress(cli.quiet, (n * (1 + variants)) as u64, "campaign runs");
            let tick = || bar.inc(1);
            let mut summary = campaign(s, n, &checks, &tick)?;
            if variants > 0 {
                bar.set_message("baseline runs");
                summary.set_baselines(baseline_campaigns(s, n, &tick)?);
            }
            bar.finish_and_clear();
            report_campaign(cli, s, n, dir, path, &summary)
        }
        CampaignMode::Shard(spec) => {
            let identity = shard::identity(s, n)?;
            let range = spec.range(n);
            if let Some(done) = shard::finished(dir, spec, &identity)? {
                if !cli.quiet {
                    println!(
                        "{} — shard {}/{} (runs {} to {}) is already done ({:.1} s on {}): not rerun",
                        s.name,
                        spec.index,
                        spec.count,
                        range.start,
                        range.end.saturating_sub(1),
                        done.wall_time,
                        if done.host.is_empty() {
                            "?"
                        } else {
                            &done.host
                        }
                    );
                }
                return Ok(true);
            }
            let bar = progress(
                cli.quiet,
                (range.len() * (1 + variants)) as u64,
                "shard runs",
            );
            let tick = || bar.inc(1);
            let t0 = std::time::Instant::now();
            let main = campaign_runs(s, range.clone(), &checks, &tick)?;
            let baselines = if variants > 0 {
                baseline_runs(s, range.clone(), &tick)?
            } else {
                Vec::new()
            };
            bar.finish_and_clear();
            let shard = shard::Shard {
                format: shard::FORMAT,
                identity,
                scenario: s.name.clone(),
                runs: n,
                index: spec.index,
                count: spec.count,
                wall_time: t0.elapsed().as_secs_f64(),
                threads: rayon::current_num_threads(),
                host: std::env::var("HOSTNAME").unwrap_or_default(),
                main,
                baselines,
            };
            let file = shard::write(dir, &shard)?;
            if !cli.quiet {
                println!(
                    "{} — shard {}/{}: runs {} to {} in {:.1} s on {} threads; {}",
                    s.name,
                    spec.index,
                    spec.count,
                    range.start,
                    range.end.saturating_sub(1),
                    shard.wall_time,
                    shard.threads,
                    file.display()
                );
            }
            Ok(true)
        }
        CampaignMode::Merge(count) => {
            let identity = shard::identity(s, n)?;
            let shards = shard::collect(dir, count, &identity, &campaign_command(path, n, dir))?;
            report_campaign(cli, s, n, dir, path, &shard::merge(s, n, dir, shards)?)
        }
    }
}

/// Writes the campaign's files and prints its tables; whether every required check passed in
/// every run.
fn report_campaign(
    cli: &Cli,
    s: &Scenario,
    n: usize,
    dir: &Path,
    path: &Path,
    summary: &aerial_arm_verification::campaign::CampaignSummary,
) -> Result<bool, HarnessError> {
    let replay = format!("aerial-arm run {}", path.display());
    write_campaign(dir, summary, &replay)?;
    let required_ok = summary
        .pass_rates
        .iter()
        .filter(|(id, _, _)| s.campaign.required.contains(id))
        .all(|(_, p, total)| p == total)
        && summary.all.iter().all(|r| r.error.is_none());
    if !cli.quiet {
        println!(
            "{} — campaign of {} runs {}: {}",
            s.name,
            n,
            match &summary.shards {
                None => format!(
                    "in {:.1} s on {} threads",
                    summary.wall_time, summary.threads
                ),
                Some(t) => format!(
                    "merged from {} shards (the longest {:.1} s, {:.1} s summed, {} threads)",
                    t.count, summary.wall_time, t.total_wall_time, summary.threads
                ),
            },
            if required_ok {
                "every required check passed in every run"
            } else {
                "some runs FAIL"
            }
        );
        for (id, p, total) in &summary.pass_rates {
            let req = if s.campaign.required.contains(id) {
                ""
            } else {
                " (reported, not required)"
            };
            println!("  {id:<14} {p}/{total}{req}");
        }
        let stopped: Vec<_> = summary.all.iter().filter(|r| !r.completed()).collect();
        if let Some(first) = stopped.first() {
            println!(
                "  {} of {} runs stopped, their errors counted as ∞ (run {}: {})",
                stopped.len(),
                summary.all.len(),
                first.index,
                run_outcome(first)
            );
        }
        for p in &summary.percentiles {
            println!(
                "  {:<32} p50 {}  p90 {}  p99 {}  max {}",
                p.name,
                figure(p.p50),
                figure(p.p90),
                figure(p.p99),
                figure(p.max)
            );
        }
        if !summary.baselines.is_empty() {
            println!(
                "  baselines (same runs): tracking passes, max ||e_p|| p50 / p99 (m), max joints p50 / p99 (rad)"
            );
            for b in &summary.baselines {
                let p = |name: &str| {
                    b.percentiles
                        .iter()
                        .find(|p| p.name.starts_with(name))
                        .map_or((f64::NAN, f64::NAN), |p| (p.p50, p.p99))
                };
                let (ep, jt) = (p("max ‖e_p‖"), p("max joints"));
                println!(
                    "    {:<16} {:>4}/{:<4} {} / {}  {} / {}",
                    b.name,
                    b.tracking_passed,
                    b.runs,
                    figure(ep.0),
                    figure(ep.1),
                    figure(jt.0),
                    figure(jt.1)
                );
            }
        }
        if let Some(w) = &summary.worst {
            println!(
                "  worst: run {} (seed {}); replay: {replay} --campaign-run {}",
                w.index, w.seed, w.index
            );
        }
        println!("  results: {}", dir.display());
    }
    Ok(required_ok)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Run {
            scenario,
            campaign_run,
            runs,
        } => cmd_run(&cli, scenario, *campaign_run, *runs),
        Command::Check { scenario } => cmd_check(&cli, scenario),
        Command::Campaign {
            scenario,
            runs,
            threads,
            shard,
            merge,
        } => cmd_campaign(
            &cli,
            scenario,
            runs.map(|n| n as usize),
            threads.map(|n| n as usize),
            match (shard, merge) {
                (Some(s), _) => CampaignMode::Shard(*s),
                (None, Some(k)) => CampaignMode::Merge(*k as usize),
                (None, None) => CampaignMode::All,
            },
        ),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bar of a 6 s experiment from t = 1 s, compared, with two baselines: each of the four
    /// runs fills its own quarter, one after the other, and the last baseline ends the bar.
    #[test]
    fn the_run_progress_fills_the_bar_run_after_run() {
        let p = RunProgress::new(1.0, 7.0, true, 2);
        assert_eq!(p.len(), 24_000);
        assert_eq!((p.baseline_run(0), p.baseline_run(1)), (2, 3));
        assert_eq!(p.position(0, 1.0), 0);
        assert_eq!(p.position(0, 3.5), 2_500);
        assert_eq!(p.position(1, 1.0), 6_000);
        assert_eq!(p.position(1, 3.5), 8_500);
        for k in 0..3 {
            assert_eq!(p.position(k, 7.0), p.position(k + 1, 1.0));
        }
        assert_eq!(p.position(p.baseline_run(1), 7.0), p.len());
        // Not compared: the baseline follows the adaptive run, and ends the bar.
        let one = RunProgress::new(0.5, 2.5, false, 1);
        assert_eq!(one.baseline_run(0), 1);
        assert_eq!((one.len(), one.position(1, 2.5)), (4_000, 4_000));
        // No baseline, not compared: the bar is the one run.
        let alone = RunProgress::new(0.5, 2.5, false, 0);
        assert_eq!((alone.len(), alone.position(0, 2.5)), (2_000, 2_000));
    }

    /// Whole milliseconds, rounded down; a negative duration is none.
    #[test]
    fn millis_rounds_down() {
        assert_eq!(millis(1.2346), 1_234);
        assert_eq!(millis(-0.5), 0);
    }
}
