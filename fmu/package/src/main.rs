//! `aerial-arm-package`: writes `AerialArmTrajectory.fmu`, `AerialArmController.fmu`,
//! `AerialArmPlant.fmu`, `AerialArm.ssp` (docs/SPEC.md §5) and `AerialArmClosedLoop.fmu` (the three in
//! one) from the built shared libraries.
//!
//! ```text
//! cargo build --release -p aerial-arm-fmu-trajectory -p aerial-arm-fmu-controller -p aerial-arm-fmu-plant \
//!     -p aerial-arm-fmu-closed-loop
//! cargo run --release -p aerial-arm-package -- --out target/fmu
//! ```
//! Other platforms: build the cdylibs for the target (e.g. `--target x86_64-pc-windows-gnu`)
//! and add `--binaries win64=target/x86_64-pc-windows-gnu/release`.

use std::path::PathBuf;
use std::process::ExitCode;

use aerial_arm_package::{Platform, write_fmu, write_ssp};
use clap::Parser;

/// Packages the three FMUs and the SSP of their closed loop.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Output folder.
    #[arg(long, default_value = "target/fmu")]
    out: PathBuf,
    /// Folder of the linux64 shared libraries (cargo's output).
    #[arg(long, default_value = "target/release")]
    lib_dir: PathBuf,
    /// Extra platforms: `win64=DIR` or `darwin64=DIR` (DIR holds cargo's output for that
    /// target). Repeatable.
    #[arg(long = "binaries", value_name = "PLATFORM=DIR")]
    binaries: Vec<String>,
    /// Skip the linux64 binaries (e.g. when packaging on another host).
    #[arg(long)]
    no_linux64: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let mut libs = Vec::new();
    if !args.no_linux64 {
        libs.push((Platform::Linux64, args.lib_dir.clone()));
    }
    for b in &args.binaries {
        let Some((p, dir)) = b.split_once('=') else {
            eprintln!("error: --binaries expects PLATFORM=DIR, got `{b}`");
            return ExitCode::from(2);
        };
        let Some(platform) = Platform::parse(p) else {
            eprintln!("error: unknown platform `{p}` (linux64, win64, darwin64)");
            return ExitCode::from(2);
        };
        libs.push((platform, PathBuf::from(dir)));
    }
    let packages = aerial_arm_fmus::packages();
    for p in &packages {
        match write_fmu(p, &libs, &args.out) {
            Ok(path) => println!("wrote {} (GUID {})", path.display(), p.described.guid),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    let closed = aerial_arm_fmus::closed_loop_package();
    match write_fmu(&closed, &libs, &args.out) {
        Ok(path) => println!("wrote {} (GUID {})", path.display(), closed.described.guid),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    }
    match write_ssp(&packages, &args.out) {
        Ok(path) => println!("wrote {}", path.display()),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    }
    ExitCode::SUCCESS
}
