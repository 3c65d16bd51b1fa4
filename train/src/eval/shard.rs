//! Evaluation at scale: `train eval --shard I/N` flies one share of the trials, `train eval-merge`
//! joins the shares' `eval.json` into the one the whole evaluation writes.
//!
//! The trials are numbered map-major (map `k`, trial `t` → `k × trials + t`); shard `I` of `N`
//! flies those whose number is `I` modulo `N`. A trial's heading and simulator seed depend on its
//! map's seed stream and its index only ([`super::trial_starts`]), so a shard flies its trials
//! exactly as the whole evaluation does, and the merge equals it.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use super::MapResult;
use serde::{Deserialize, Serialize};

/// Which share of an evaluation's trials one job flies: `I/N`, 0-based `I < N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard, `0..count`.
    pub index: usize,
    /// How many shards the evaluation is split into.
    pub count: usize,
}

impl Shard {
    /// Whether this shard flies trial `trial` of map `map`, `trials` trials a map.
    pub fn flies(&self, map: usize, trial: usize, trials: usize) -> bool {
        (map * trials + trial) % self.count == self.index
    }
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let usage = || format!("--shard takes I/N, shard I (0-based) of N: {s:?}");
        let (i, n) = s.split_once('/').ok_or_else(usage)?;
        let (index, count): (usize, usize) =
            (i.trim().parse().map_err(|_| usage())?, n.trim().parse().map_err(|_| usage())?);
        if count == 0 {
            return Err(format!("--shard {s}: N must be at least 1"));
        }
        if index >= count {
            return Err(format!("--shard {s}: I counts from 0 and must be below N ({count})"));
        }
        Ok(Self { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// `eval.json`: what `train eval` (whole or one shard) and `train eval-merge` write.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Report {
    /// The model's path as given, or `reactive`.
    pub model: String,
    /// Trials per map of the whole evaluation.
    pub trials: usize,
    /// Seed of the headings.
    pub seed: u64,
    /// Steps of a complete trial.
    pub max_steps: usize,
    /// As `--invalid` takes them: hole rate, blob, band, blank frame; or `off`.
    pub invalid_pixels: String,
    /// As `--timing` takes them: largest frame age and control delay, s; or `off` (files written
    /// before the option: `off`).
    #[serde(default = "off")]
    pub timing: String,
    /// `--guided-velocity`: each step's velocity held in the world frame as GUIDED holds it, and
    /// its resend rate (Hz; 0 once a step), `,accel` with the turn's acceleration fed forward;
    /// or `off` (files written before the option: `off`).
    #[serde(default = "off")]
    pub guided_velocity: String,
    /// Seconds the evaluation took (a merge: the shards' sum).
    pub wall_s: f64,
    /// What `wall_s` is, where it is not one run's time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_s_note: Option<String>,
    /// The share of the trials this file holds; absent for the whole evaluation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
    /// One result per map, in `--maps` order (a shard's: its trials only).
    pub maps: Vec<MapResult>,
    /// What another path says of its run beside these fields (`scripts/eval_mavlink.py`:
    /// `"path": "mavlink"`, the speed-up, the jobs), kept through a merge.
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// Writes `report` as `eval.json` and its table as `table.md` into `out`; returns the table.
pub fn write(report: &Report, out: &Path) -> Result<String, String> {
    let table = super::table(&report.maps);
    // Through a `Value`, as `train eval` always wrote it: keys sorted, an f32 as the f64 it is
    // (`129.1999969482422`, which reads back as the same f32).
    let json = serde_json::to_value(report)
        .and_then(|v| serde_json::to_string_pretty(&v))
        .map_err(|e| e.to_string())?;
    let path = out.join("eval.json");
    std::fs::write(&path, json).map_err(|e| format!("writing {}: {e}", path.display()))?;
    let path = out.join("table.md");
    std::fs::write(&path, &table).map_err(|e| format!("writing {}: {e}", path.display()))?;
    Ok(table)
}

/// Reads `dir/eval.json`.
fn read(dir: &Path) -> Result<Report, String> {
    let path = dir.join("eval.json");
    let text =
        std::fs::read_to_string(&path).map_err(|e| format!("reading {}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Joins the shards' reports (each with the directory it came from, for the messages) into the
/// report of the whole evaluation: they must agree on what was evaluated, and be every shard of
/// one split exactly once.
pub fn merge(shards: Vec<(PathBuf, Report)>) -> Result<Report, String> {
    let Some((first_dir, first)) = shards.first() else {
        return Err("no shards to merge".into());
    };
    let (first_dir, first) = (first_dir.clone(), first.clone());
    let count = first.shard.ok_or_else(|| not_a_shard(&first_dir))?.count;
    let mut by_index: Vec<Option<PathBuf>> = vec![None; count];
    for (dir, r) in &shards {
        let shard = r.shard.ok_or_else(|| not_a_shard(dir))?;
        if shard.count != count {
            return Err(format!(
                "{} is shard {shard} but {} is of {count} shards: not one split",
                dir.display(),
                first_dir.display()
            ));
        }
        for ((what, a), (_, b)) in agreed(&first).iter().zip(agreed(r)) {
            if *a != b {
                return Err(format!(
                    "{} and {} disagree on {what}: {a} and {b}",
                    first_dir.display(),
                    dir.display()
                ));
            }
        }
        if let Some(other) = by_index[shard.index].replace(dir.clone()) {
            return Err(format!(
                "shard {shard} given twice: {} and {}",
                other.display(),
                dir.display()
            ));
        }
    }
    let missing: Vec<String> = (0..count)
        .filter(|&i| by_index[i].is_none())
        .map(|index| Shard { index, count }.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(format!("incomplete: shard(s) {} missing", missing.join(", ")));
    }
    let wall_s: f64 = shards.iter().map(|(_, r)| r.wall_s).sum();
    let mut parts: Vec<Vec<MapResult>> = vec![Vec::new(); first.maps.len()];
    for (_, r) in shards {
        for (k, m) in r.maps.into_iter().enumerate() {
            parts[k].push(m);
        }
    }
    let maps = parts
        .into_iter()
        .map(|p| MapResult::merge(p, first.trials))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Report {
        wall_s,
        wall_s_note: Some(format!("sum of the {count} shards' wall times")),
        shard: None,
        maps,
        ..first
    })
}

/// What the shards of one evaluation must agree on, as text.
fn agreed(r: &Report) -> [(&'static str, String); 9] {
    let maps: Vec<_> = r.maps.iter().map(|m| m.file.display().to_string()).collect();
    [
        ("the model", r.model.clone()),
        ("trials", r.trials.to_string()),
        ("the seed", r.seed.to_string()),
        ("max_steps", r.max_steps.to_string()),
        ("invalid_pixels", r.invalid_pixels.clone()),
        ("timing", r.timing.clone()),
        ("guided_velocity", r.guided_velocity.clone()),
        ("the maps", maps.join(",")),
        ("the path", r.extra.get("path").map_or("in-process".into(), |p| p.to_string())),
    ]
}

fn off() -> String {
    "off".into()
}

fn not_a_shard(dir: &Path) -> String {
    format!(
        "{}/eval.json has no \"shard\" field: not written by `train eval --shard`",
        dir.display()
    )
}

/// `train eval-merge`: reads `dirs`' `eval.json`, writes the merged `eval.json` and `table.md`
/// into `out` (no trajectory PNGs: the shards' hold the paths).
pub fn merge_dirs(out: &Path, dirs: &[PathBuf]) -> Result<(), String> {
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    };
    if let Some(d) = dirs.iter().find(|d| same(d, out)) {
        return Err(format!("the output {} is a shard's directory; give another", d.display()));
    }
    let shards = dirs.iter().map(|d| Ok((d.clone(), read(d)?))).collect::<Result<_, String>>()?;
    let report = merge(shards)?;
    std::fs::create_dir_all(out).map_err(|e| format!("creating {}: {e}", out.display()))?;
    let table = write(&report, out)?;
    println!("{table}");
    println!("merged {} shards into {}", dirs.len(), out.join("eval.json").display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_and_bad_ones_are_clear_errors() {
        assert_eq!("2/4".parse::<Shard>(), Ok(Shard { index: 2, count: 4 }));
        assert_eq!("0/1".parse::<Shard>(), Ok(Shard { index: 0, count: 1 }));
        assert!("4/4".parse::<Shard>().unwrap_err().contains("below N"));
        assert!("0/0".parse::<Shard>().unwrap_err().contains("at least 1"));
        assert!("x/3".parse::<Shard>().unwrap_err().contains("I/N"));
        assert!("3".parse::<Shard>().unwrap_err().contains("I/N"));
    }

    #[test]
    fn shards_split_every_trial_exactly_once() {
        let (maps, trials, count) = (3, 7, 4);
        for k in 0..maps {
            for t in 0..trials {
                let n = (0..count).filter(|&index| Shard { index, count }.flies(k, t, trials));
                assert_eq!(n.count(), 1);
            }
        }
    }
}
