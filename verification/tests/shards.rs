//! Sharded campaigns through the binary: K shards merged give the single-process campaign's
//! report (timing apart), including stopped runs and baselines; a finished shard is not rerun;
//! missing shards and shards of another campaign are refused with what to do.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use aerial_arm_verification::shard::ShardSpec;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A short copy of a shipped scenario (`stop_time` 4 s, 1 s transient) in `dir`, its FMU paths
/// absolute, with `extra` appended.
fn scenario(dir: &Path, from: &str, extra: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let text = std::fs::read_to_string(root().join("scenarios").join(format!("{from}.toml")))
        .unwrap()
        .replace("stop_time = 60.0", "stop_time = 4.0")
        .replace("transient = 2.0", "transient = 1.0")
        .replace(
            "\"../target/",
            &format!("\"{}/target/", root().canonicalize().unwrap().display()),
        );
    let path = dir.join(format!("{from}.toml"));
    std::fs::write(&path, format!("{text}\n{extra}")).unwrap();
    path
}

fn harness(out: &Path, args: &[&str], scenario: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aerial-arm"))
        .arg("--out")
        .arg(out)
        .arg("campaign")
        .arg(scenario)
        .args(args)
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// campaign.json without its timing fields (the campaign's and each run's wall time, threads).
fn untimed(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("campaign.json")).unwrap()).unwrap();
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                for k in ["wall_time", "real_time_factor", "threads", "shards"] {
                    if m.contains_key(k) {
                        m.insert(k.into(), serde_json::Value::Null);
                    }
                }
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut v);
    v
}

/// campaign.json as written.
fn campaign_json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("campaign.json")).unwrap()).unwrap()
}

/// campaign.md without its timing line.
fn md(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("campaign.md"))
        .unwrap()
        .lines()
        .filter(|l| !l.contains("of wall time on"))
        .map(str::to_owned)
        .collect()
}

/// Shards of `scenario` (runs, K) into `dir/sharded`, merged; the single-process campaign into
/// `dir/single`; asserts the reports are the same and returns the merge's output.
fn same_as_single(dir: &Path, scenario: &Path, runs: usize, k: usize) -> Output {
    let n = runs.to_string();
    let single = harness(&dir.join("single"), &["--runs", &n], scenario);
    assert!(
        single.status.code().is_some_and(|c| c < 2),
        "{}",
        text(&single)
    );
    for i in 0..k {
        let o = harness(
            &dir.join("sharded"),
            &["--runs", &n, "--shard", &format!("{i}/{k}")],
            scenario,
        );
        assert_eq!(o.status.code(), Some(0), "shard {i}: {}", text(&o));
    }
    let merged = harness(
        &dir.join("sharded"),
        &["--runs", &n, "--merge", &k.to_string()],
        scenario,
    );
    assert_eq!(
        merged.status.code(),
        single.status.code(),
        "{}",
        text(&merged)
    );
    let (a, b) = (dir.join("single"), dir.join("sharded"));
    for f in ["runs.csv", "baselines.csv"] {
        assert_eq!(
            std::fs::read_to_string(a.join(f)).ok(),
            std::fs::read_to_string(b.join(f)).ok(),
            "{f}"
        );
    }
    assert_eq!(untimed(&a), untimed(&b));
    assert_eq!(md(&a), md(&b));
    merged
}

/// A scratch folder named `prefix`..., removed when the value is dropped.
fn scratch(prefix: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(prefix).tempdir().unwrap()
}

#[test]
fn shards_merge_to_the_single_process_campaign() {
    let tmp = scratch("aerial-arm-shards-");
    let dir = tmp.path();
    // 7 runs in 3 shards of 2, 2 and 3 runs, with a baseline (its runs are sharded too).
    let s = scenario(dir, "case-study", "[baselines]\nvariants = [\"none\"]\n");
    let merged = same_as_single(&dir.join("case"), &s, 7, 3);
    assert!(
        text(&merged).contains("campaign of 7 runs merged from 3 shards"),
        "{}",
        text(&merged)
    );
    assert!(dir.join("case/sharded/baselines.csv").exists());
    // The merged report says how its shards ran.
    let md = std::fs::read_to_string(dir.join("case/sharded/campaign.md")).unwrap();
    assert!(md.contains("7 runs merged from 3 shards"), "{md}");
    assert_eq!(
        campaign_json(&dir.join("case/sharded"))["shards"]["count"],
        3
    );
    assert!(campaign_json(&dir.join("case/single"))["shards"].is_null());
    // More shards than runs: empty shards are shards too.
    same_as_single(&dir.join("sparse"), &s, 2, 3);
    // Runs that diverge: their stop time, reason, NaN figures and infinite percentiles survive
    // the shard files (JSON would turn them into null).
    let paper = scenario(dir, "paper", "");
    let merged = same_as_single(&dir.join("paper"), &paper, 2, 2);
    assert!(
        text(&merged).contains("2 of 2 runs stopped"),
        "{}",
        text(&merged)
    );
    assert!(text(&merged).contains("p50 ∞"), "{}", text(&merged));
}

#[test]
fn a_finished_shard_is_not_rerun_and_missing_or_foreign_shards_are_refused() {
    let tmp = scratch("aerial-arm-resume-");
    let dir = tmp.path();
    let s = scenario(dir, "case-study", "");
    let out = dir.join("out");
    let shard = |spec: &str| harness(&out, &["--runs", "4", "--shard", spec], &s);
    assert_eq!(shard("0/2").status.code(), Some(0));
    let file = out.join("shards").join("shard-00000-of-00002.cbor");
    let written = std::fs::metadata(&file).unwrap().modified().unwrap();
    // The same shard again: not rerun, the file untouched.
    let again = shard("0/2");
    assert_eq!(again.status.code(), Some(0));
    assert!(text(&again).contains("already done"), "{}", text(&again));
    assert_eq!(
        std::fs::metadata(&file).unwrap().modified().unwrap(),
        written
    );
    // A merge with shard 1 missing says which, and how to run it.
    let merge = harness(&out, &["--runs", "4", "--merge", "2"], &s);
    assert_eq!(merge.status.code(), Some(2));
    let m = text(&merge);
    assert!(
        m.contains("1 of the 2 shards are missing (shards 1)"),
        "{m}"
    );
    assert!(m.contains("--runs 4 --shard 1/2"), "{m}");
    assert!(!out.join("campaign.json").exists());
    // A shard of another campaign (another number of runs) in the same folder is refused by
    // name, at the shard and at the merge; no report is written from it.
    let foreign = harness(&out, &["--runs", "6", "--shard", "0/2"], &s);
    assert_eq!(foreign.status.code(), Some(2));
    assert!(
        text(&foreign).contains("shard-00000-of-00002.cbor belongs to another campaign"),
        "{}",
        text(&foreign)
    );
    // A shard file cut short (a copy interrupted) is refused, not read as fewer runs.
    let bytes = std::fs::read(&file).unwrap();
    std::fs::write(&file, &bytes[..bytes.len() / 2]).unwrap();
    assert_eq!(shard("1/2").status.code(), Some(0));
    let merge = harness(&out, &["--runs", "4", "--merge", "2"], &s);
    assert_eq!(merge.status.code(), Some(2));
    assert!(text(&merge).contains("cannot be read"), "{}", text(&merge));
}

#[test]
fn shard_specs_cover_every_run_once() {
    for bad in ["3/3", "0/0", "1", "a/2", "-1/2", "1/2/3"] {
        assert!(bad.parse::<ShardSpec>().is_err(), "{bad}");
    }
    for n in [0, 1, 2, 7, 100, 1000] {
        for k in [1, 2, 3, 8, 13, 1000] {
            let mut covered = Vec::new();
            for index in 0..k {
                let r = ShardSpec { index, count: k }.range(n);
                // Balanced: no shard has more than one run more than another.
                assert!(r.len() <= n / k + 1, "n {n} k {k}: {r:?}");
                covered.extend(r);
            }
            assert_eq!(covered, (0..n).collect::<Vec<_>>(), "n {n} k {k}");
        }
    }
    assert_eq!(
        "2/8".parse::<ShardSpec>().unwrap(),
        ShardSpec { index: 2, count: 8 }
    );
}
