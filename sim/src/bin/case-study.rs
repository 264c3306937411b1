//! `aerial-arm-case-study`: the paper's case study (§5) simulated in process (controller, plant
//! and reference linked directly, no FMI), with the figures of Figs. 4-5. Writes
//! `case_study.csv` (every signal) and `summary.json` to the output folder.

use std::path::PathBuf;
use std::process::ExitCode;

use aerial_arm_control::{ControllerConfig, Preset};
use aerial_arm_sim::{ErrorStats, Outcome, Scenario, simulate};
use clap::Parser;

/// Runs the case study in process.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// A scenario file (JSON, the fields of `aerial_arm_sim::Scenario`; omitted fields take the
    /// case study's values).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Gain preset: `default` or `paper`.
    #[arg(long)]
    preset: Option<String>,
    /// Noise seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Switches the measurement noise off.
    #[arg(long)]
    no_noise: bool,
    /// Switches the adaptive term off.
    #[arg(long)]
    no_adaptive: bool,
    /// Stop time (s).
    #[arg(long)]
    stop_time: Option<f64>,
    /// Output folder.
    #[arg(long, default_value = "results/case-study")]
    out: PathBuf,
}

fn table(name: &str, e: &ErrorStats) {
    println!("{name}");
    println!("  {:<28} {:>10} {:>10}", "signal", "max", "RMS");
    for (label, s) in [
        ("||e_p|| (m)", e.e_p),
        ("||e_o||", e.e_o),
        ("vehicle position (m)", e.vehicle_position),
        ("vehicle orientation (rad)", e.vehicle_orientation),
        ("joints (rad)", e.joints),
    ] {
        println!("  {:<28} {:>10.5} {:>10.5}", label, s.max, s.rms);
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    let mut s = match &args.scenario {
        Some(path) => match std::fs::read_to_string(path)
            .map_err(|e| e.to_string())
            .and_then(|t| serde_json::from_str::<Scenario>(&t).map_err(|e| e.to_string()))
        {
            Ok(s) => s,
            Err(e) => {
                eprintln!("error: scenario {}: {e}", path.display());
                return ExitCode::from(2);
            }
        },
        None => Scenario::default(),
    };
    match args.preset.as_deref() {
        None => {}
        Some("default") => s.controller = ControllerConfig::preset(Preset::Default),
        Some("paper") => s.controller = ControllerConfig::preset(Preset::Paper),
        Some(other) => {
            eprintln!("error: unknown preset `{other}` (default, paper)");
            return ExitCode::from(2);
        }
    }
    if let Some(seed) = args.seed {
        s.plant.noise.seed = seed;
    }
    if args.no_noise {
        s.plant.noise.enabled = false;
    }
    if args.no_adaptive {
        s.controller.adaptive_enabled = false;
    }
    if let Some(t) = args.stop_time {
        s.stop_time = t;
    }
    let t0 = std::time::Instant::now();
    let run = match simulate(&s) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let wall = t0.elapsed().as_secs_f64();
    if let Err(e) = std::fs::create_dir_all(&args.out) {
        eprintln!("error: cannot create {}: {e}", args.out.display());
        return ExitCode::FAILURE;
    }
    let csv = args.out.join("case_study.csv");
    if let Err(e) = run.write_csv(&csv) {
        eprintln!("error: cannot write {}: {e}", csv.display());
        return ExitCode::FAILURE;
    }
    let summary = serde_json::json!({
        "outcome": run.outcome,
        "wall_time_s": wall,
        "simulated_time_s": run.samples.last().map_or(0.0, |x| x.time),
        "whole_run": run.whole,
        "after_transient": run.after_transient,
        "transient_s": s.transient,
        "negative_thrust_fraction": run.negative_thrust_fraction,
        "noise_seed": s.plant.noise.seed,
        "noise_enabled": s.plant.noise.enabled,
        "adaptive_enabled": s.controller.adaptive_enabled,
    });
    let json = args.out.join("summary.json");
    if let Err(e) = std::fs::write(
        &json,
        serde_json::to_string_pretty(&summary).unwrap_or_default(),
    ) {
        eprintln!("error: cannot write {}: {e}", json.display());
        return ExitCode::FAILURE;
    }
    println!(
        "case study: {} s simulated in {:.3} s of wall time; wrote {} and {}",
        run.samples.last().map_or(0.0, |x| x.time),
        wall,
        csv.display(),
        json.display()
    );
    table("whole run", &run.whole);
    table(
        &format!("after the first {} s", s.transient),
        &run.after_transient,
    );
    match run.outcome {
        Outcome::Completed => ExitCode::SUCCESS,
        Outcome::Stopped { time, reason } => {
            println!("STOPPED at t = {time} s: {reason}");
            ExitCode::from(1)
        }
    }
}
