//! Campaigns in shards, for any engine that can run a command (a Dask cluster, a Slurm job
//! array, a shell loop): `aerial-arm campaign SCENARIO --runs N --shard I/K --out DIR` runs the
//! contiguous block of indices [`ShardSpec::range`] and writes `DIR/shards/` [`ShardSpec::file_name`];
//! `aerial-arm campaign SCENARIO --runs N --merge K --out DIR` reads the K shards and writes the
//! same campaign report as the single-process campaign of N runs (every run is determined by
//! its index: [`crate::campaign::perturbation`]), apart from the timing fields.
//!
//! A shard file is CBOR (every figure exact, NaN and infinities included: a stopped run's
//! figures survive the trip), written to a temporary name and renamed, so a shard is either
//! whole or absent: an interrupted campaign resumes by running the shards that are absent,
//! and a shard that is already there is not rerun. Each shard carries the campaign's
//! [`identity`] (the resolved scenario, the number of runs and the three FMUs' SHA-256), so
//! shards of another scenario, run count or FMU build are refused at the merge, by name.

use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::HarnessError;
use crate::campaign::{BaselineRuns, CampaignRun, CampaignSummary, ShardTiming, summarise};
use crate::scenario::Scenario;

/// The version of the shard file format.
pub const FORMAT: u32 = 1;

/// Shard `index` of `count` (`--shard I/K`, `0 <= I < K`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShardSpec {
    /// `I`.
    pub index: usize,
    /// `K`.
    pub count: usize,
}

impl std::str::FromStr for ShardSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("`{s}`: a shard is I/K with 0 <= I < K (e.g. 0/8 to 7/8)");
        let (i, k) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse::<usize>().map_err(|_| bad())?,
            k.trim().parse::<usize>().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(ShardSpec { index, count })
    }
}

impl ShardSpec {
    /// The run indices of this shard in a campaign of `runs` runs: the contiguous block
    /// `[I N / K, (I + 1) N / K)` (the blocks of `0..K` cover `0..N` once; a shard may be empty
    /// when `K > N`).
    pub fn range(self, runs: usize) -> Range<usize> {
        (self.index * runs / self.count)..((self.index + 1) * runs / self.count)
    }

    /// The shard's file name in the shards' folder.
    pub fn file_name(self) -> String {
        format!("shard-{:05}-of-{:05}.cbor", self.index, self.count)
    }
}

/// The shards' folder of a campaign's results folder.
pub fn dir(out: &Path) -> PathBuf {
    out.join("shards")
}

/// One shard's runs.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Shard {
    /// [`FORMAT`].
    pub format: u32,
    /// The campaign's [`identity`].
    pub identity: String,
    /// The scenario's name.
    pub scenario: String,
    /// The campaign's number of runs `N`.
    pub runs: usize,
    /// `I`.
    pub index: usize,
    /// `K`.
    pub count: usize,
    /// Wall time of the shard's runs (s).
    pub wall_time: f64,
    /// Threads it ran on.
    pub threads: usize,
    /// The machine it ran on (`HOSTNAME`, when set).
    pub host: String,
    /// The campaign's runs of the shard's indices, in order.
    pub main: Vec<CampaignRun>,
    /// The same indices of every baseline, in the scenario's order.
    pub baselines: Vec<BaselineRuns>,
}

fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// What makes two shards parts of the same campaign: the SHA-256 of the resolved scenario (every
/// default filled in; its file's path and the FMUs' paths left out, so that machines with the
/// files elsewhere agree), the number of runs, and the SHA-256 of each FMU file.
pub fn identity(s: &Scenario, runs: usize) -> Result<String, HarnessError> {
    let mut v = serde_json::to_value(s).map_err(|e| HarnessError::Scenario {
        path: s.path.clone(),
        problem: e.to_string(),
    })?;
    for (name, path) in [
        ("trajectory", &s.fmus.trajectory),
        ("controller", &s.fmus.controller),
        ("plant", &s.fmus.plant),
    ] {
        let bytes = std::fs::read(path).map_err(|e| HarnessError::Fmu {
            path: path.clone(),
            problem: e.to_string(),
        })?;
        v["fmus"][name] = sha256_hex(&bytes).into();
    }
    v["campaign_runs"] = runs.into();
    Ok(sha256_hex(v.to_string().as_bytes()))
}

/// Reads a shard file.
pub fn read(path: &Path) -> Result<Shard, String> {
    let f = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let shard: Shard =
        ciborium::from_reader(std::io::BufReader::new(f)).map_err(|e| e.to_string())?;
    if shard.format != FORMAT {
        return Err(format!(
            "format {} (this harness reads format {FORMAT})",
            shard.format
        ));
    }
    Ok(shard)
}

/// Writes a shard file whole or not at all (a temporary file renamed into place).
pub fn write(out: &Path, shard: &Shard) -> Result<PathBuf, HarnessError> {
    let spec = ShardSpec {
        index: shard.index,
        count: shard.count,
    };
    let d = dir(out);
    let err = |p: &Path, e: &dyn std::fmt::Display| HarnessError::Output {
        path: p.to_owned(),
        problem: e.to_string(),
    };
    std::fs::create_dir_all(&d).map_err(|e| err(&d, &e))?;
    let path = d.join(spec.file_name());
    let tmp = d.join(format!(".{}.{}.tmp", spec.file_name(), std::process::id()));
    let f = std::fs::File::create(&tmp).map_err(|e| err(&tmp, &e))?;
    let mut w = std::io::BufWriter::new(f);
    ciborium::into_writer(shard, &mut w).map_err(|e| err(&tmp, &e))?;
    let f = w.into_inner().map_err(|e| err(&tmp, &e))?;
    f.sync_all().map_err(|e| err(&tmp, &e))?;
    std::fs::rename(&tmp, &path).map_err(|e| err(&path, &e))?;
    Ok(path)
}

/// The finished shard `spec` of the campaign `identity` in `out`, if it is there. A shard file
/// of another campaign, or one that cannot be read, is an error that names it (it is not
/// overwritten silently).
pub fn finished(
    out: &Path,
    spec: ShardSpec,
    identity: &str,
) -> Result<Option<Shard>, HarnessError> {
    let path = dir(out).join(spec.file_name());
    if !path.exists() {
        return Ok(None);
    }
    let shard = read(&path).map_err(|problem| HarnessError::Shards {
        dir: dir(out),
        problem: format!(
            "{} cannot be read ({problem}): remove it to run the shard again",
            spec.file_name()
        ),
    })?;
    if shard.identity != identity {
        return Err(HarnessError::Shards {
            dir: dir(out),
            problem: format!(
                "{} belongs to another campaign (its scenario, number of runs or FMUs differ \
                 from this one's): remove the folder, or give another --out",
                spec.file_name()
            ),
        });
    }
    Ok(Some(shard))
}

/// The `count` shards of the campaign `identity` in `out`, in order; an error lists the
/// missing ones with the command that runs each (`command`: the campaign command without
/// `--shard`).
pub fn collect(
    out: &Path,
    count: usize,
    identity: &str,
    command: &str,
) -> Result<Vec<Shard>, HarnessError> {
    let mut shards = Vec::with_capacity(count);
    let mut missing = Vec::new();
    for index in 0..count {
        match finished(out, ShardSpec { index, count }, identity)? {
            Some(s) => shards.push(s),
            None => missing.push(index),
        }
    }
    if let Some(first) = missing.first() {
        let list: Vec<String> = missing.iter().map(|i| i.to_string()).collect();
        return Err(HarnessError::Shards {
            dir: dir(out),
            problem: format!(
                "{} of the {count} shards are missing (shards {}): run each, e.g. `{command} \
                 --shard {first}/{count}`, then merge again",
                missing.len(),
                list.join(", ")
            ),
        });
    }
    Ok(shards)
}

/// The summary of the campaign of `n` runs of `s` (results folder `dir`) from its `shards`
/// ([`collect`], in order): the runs
/// concatenated, each baseline's too. Timing: the longest shard's wall time, the sum of their
/// threads.
pub fn merge(
    s: &Scenario,
    n: usize,
    dir: &Path,
    shards: Vec<Shard>,
) -> Result<CampaignSummary, HarnessError> {
    let wall = shards.iter().map(|x| x.wall_time).fold(0.0, f64::max);
    let threads = shards.iter().map(|x| x.threads).sum();
    let mut hosts: Vec<String> = Vec::new();
    for h in shards.iter().map(|x| &x.host).filter(|h| !h.is_empty()) {
        if !hosts.contains(h) {
            hosts.push(h.clone());
        }
    }
    let timing = ShardTiming {
        count: shards.len(),
        total_wall_time: shards.iter().map(|x| x.wall_time).sum(),
        hosts,
    };
    let mut all = Vec::with_capacity(n);
    let mut variants: Vec<BaselineRuns> = Vec::new();
    for sh in shards {
        all.extend(sh.main);
        for (j, b) in sh.baselines.into_iter().enumerate() {
            match variants.get_mut(j) {
                Some(v) if v.name == b.name => v.runs.extend(b.runs),
                Some(v) => {
                    return Err(HarnessError::Shards {
                        dir: self::dir(dir),
                        problem: format!(
                            "shard {} has baseline {} where the others have {}",
                            sh.index, b.name, v.name
                        ),
                    });
                }
                None => variants.push(b),
            }
        }
    }
    let indices: Vec<usize> = all.iter().map(|r| r.index).collect();
    if indices != (0..n).collect::<Vec<_>>() {
        return Err(HarnessError::Shards {
            dir: self::dir(dir),
            problem: format!(
                "the shards hold {} runs, not the campaign's runs 0 to {} once each",
                indices.len(),
                n.saturating_sub(1)
            ),
        });
    }
    let mut summary = summarise(s, n, all, wall, threads);
    summary.shards = Some(timing);
    if !variants.is_empty() {
        summary.set_baselines(variants.into_iter().map(|v| v.summarise(s, n, wall)));
    }
    Ok(summary)
}
