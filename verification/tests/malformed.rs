//! Malformed input to the harness: each is refused with exit status 2 and a one-line error that
//! names the file and the problem, and nothing is written outside the results folder (an archive
//! entry named `../x` or `/tmp/x` is not extracted anywhere).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn fmu(name: &str) -> PathBuf {
    let p = root().join("target/fmu").join(format!("{name}.fmu"));
    assert!(
        p.exists(),
        "{} is missing: build the FMUs first with scripts/build-fmus (scripts/test does)",
        p.display()
    );
    p
}

/// A scratch folder of its own for each case, removed when the value is dropped.
fn scratch(case: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("aerial-arm-malformed-{case}-"))
        .tempdir()
        .unwrap()
}

/// The case study's scenario with the FMUs and `extra` lines substituted.
fn scenario(
    dir: &Path,
    fmus: [&Path; 3],
    experiment: &str,
    controller: &str,
    extra: &str,
) -> PathBuf {
    let text = format!(
        "name = \"malformed\"\n{extra}\n[fmus]\ntrajectory = {:?}\ncontroller = {:?}\nplant = {:?}\n\n[experiment]\n{experiment}\n\n[controller]\n{controller}\n",
        fmus[0], fmus[1], fmus[2]
    );
    let p = dir.join("scenario.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn default_fmus() -> [PathBuf; 3] {
    [
        fmu("AerialArmTrajectory"),
        fmu("AerialArmController"),
        fmu("AerialArmPlant"),
    ]
}

/// Runs `aerial-arm check SCENARIO --out DIR/out`; returns the exit status and stderr, and checks
/// that the scratch folder holds nothing but the scenario, the inputs and the results folder.
fn check(dir: &Path, scenario: &Path, inputs: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_aerial-arm"))
        .arg("check")
        .arg(scenario)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        assert!(
            name == "scenario.toml" || name == "out" || inputs.contains(&name.as_str()),
            "`{name}` was written outside the results folder"
        );
    }
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[track_caller]
fn refused(code: Option<i32>, err: &str, needles: &[&str]) {
    assert_eq!(code, Some(2), "exit status; stderr: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line of error, got: {err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
}

/// Writes a zip archive with the given entries.
fn archive(path: &Path, entries: &[(&str, &[u8])]) {
    let f = std::fs::File::create(path).unwrap();
    let mut z = zip::ZipWriter::new(f);
    let o = zip::write::SimpleFileOptions::default();
    for (name, data) in entries {
        z.start_file(*name, o).unwrap();
        z.write_all(data).unwrap();
    }
    z.finish().unwrap();
}

fn model_description(fmu: &Path) -> Vec<u8> {
    let mut z = zip::ZipArchive::new(std::fs::File::open(fmu).unwrap()).unwrap();
    let mut f = z.by_name("modelDescription.xml").unwrap();
    let mut v = Vec::new();
    std::io::copy(&mut f, &mut v).unwrap();
    v
}

#[test]
fn truncated_and_corrupt_fmus_are_refused() {
    let [t, c, p] = default_fmus();
    let bytes = std::fs::read(&c).unwrap();
    for (case, data) in [
        ("truncated", bytes[..bytes.len() / 2].to_vec()),
        (
            "corrupt",
            bytes.iter().map(|b| b ^ 0x5a).collect::<Vec<u8>>(),
        ),
        ("empty", Vec::new()),
    ] {
        let tmp = scratch(case);
        let dir = tmp.path();
        let bad = dir.join("bad.fmu");
        std::fs::write(&bad, data).unwrap();
        let s = scenario(dir, [&t, &bad, &p], "stop_time = 1.0", "", "");
        let (code, err) = check(dir, &s, &["bad.fmu"]);
        refused(code, &err, &["bad.fmu"]);
    }
}

#[test]
fn archive_entries_outside_the_archive_are_not_extracted() {
    let [t, c, p] = default_fmus();
    let md = model_description(&c);
    let escape = std::env::temp_dir().join(format!("aerial-arm-escaped-{}", std::process::id()));
    let _ = std::fs::remove_file(&escape);
    let absolute = escape.to_string_lossy().into_owned();
    let relative = format!("../../../../../../..{absolute}");
    for (case, name) in [
        ("dotdot", relative.as_str()),
        ("absolute", absolute.as_str()),
    ] {
        let tmp = scratch(case);
        let dir = tmp.path();
        let bad = dir.join("bad.fmu");
        archive(&bad, &[("modelDescription.xml", &md), (name, b"escaped")]);
        let s = scenario(dir, [&t, &bad, &p], "stop_time = 1.0", "", "");
        let (code, err) = check(dir, &s, &["bad.fmu"]);
        assert!(
            !escape.exists(),
            "{case}: an archive entry was written to {}",
            escape.display()
        );
        refused(code, &err, &["bad.fmu"]);
    }
}

#[test]
fn a_model_description_that_does_not_match_the_binary_is_refused() {
    let [t, c, p] = default_fmus();
    // The controller's binary with the plant's modelDescription.xml: another GUID, another
    // model identifier.
    let tmp = scratch("mismatch");
    let dir = tmp.path();
    let bad = dir.join("bad.fmu");
    let md = model_description(&p);
    let mut entries: Vec<(String, Vec<u8>)> = Vec::new();
    let mut z = zip::ZipArchive::new(std::fs::File::open(&c).unwrap()).unwrap();
    for k in 0..z.len() {
        let mut f = z.by_index(k).unwrap();
        if f.is_dir() {
            continue;
        }
        let mut v = Vec::new();
        std::io::copy(&mut f, &mut v).unwrap();
        let name = f.name().expect("an entry name of our own FMU").into_owned();
        entries.push((
            name.clone(),
            if name == "modelDescription.xml" {
                md.clone()
            } else {
                v
            },
        ));
    }
    let refs: Vec<(&str, &[u8])> = entries
        .iter()
        .map(|(n, v)| (n.as_str(), v.as_slice()))
        .collect();
    archive(&bad, &refs);
    let s = scenario(dir, [&t, &bad, &p], "stop_time = 1.0", "", "");
    let (code, err) = check(dir, &s, &["bad.fmu"]);
    refused(code, &err, &["bad.fmu"]);
}

#[test]
fn malformed_scenarios_are_refused() {
    let [t, c, p] = default_fmus();
    for (case, experiment, controller, extra, needle) in [
        (
            "unknown-key",
            "stop_time = 1.0",
            "",
            "colour = \"blue\"",
            "colour",
        ),
        (
            "unknown-experiment-key",
            "stop_time = 1.0\nstpe = 0.004",
            "",
            "",
            "stpe",
        ),
        ("negative-stop", "stop_time = -1.0", "", "", "stop_time"),
        ("zero-stop", "stop_time = 0.0", "", "", "stop_time"),
        ("zero-step", "stop_time = 1.0\nstep = 0.0", "", "", "step"),
        (
            "negative-transient",
            "stop_time = 1.0\ntransient = -2.0",
            "",
            "",
            "transient",
        ),
        (
            "nan-gain",
            "stop_time = 1.0",
            "k_thetaP = nan",
            "",
            "k_thetaP",
        ),
        (
            "inf-gain",
            "stop_time = 1.0",
            "k_thetaP = inf",
            "",
            "k_thetaP",
        ),
        (
            "unknown-gain",
            "stop_time = 1.0",
            "k_nosuch = 1.0",
            "",
            "k_nosuch",
        ),
        (
            "string-gain",
            "stop_time = 1.0",
            "k_thetaP = \"high\"",
            "",
            "k_thetaP",
        ),
    ] {
        let tmp = scratch(case);
        let dir = tmp.path();
        let s = scenario(dir, [&t, &c, &p], experiment, controller, extra);
        let (code, err) = check(dir, &s, &[]);
        refused(code, &err, &["scenario.toml", needle]);
    }
}
