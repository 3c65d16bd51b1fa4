//! Checkpoints: everything a run needs to go on, in one directory.
//!
//! `config.toml` (the run's [`Config`]), `online.bpk` and `target.bpk` (the two networks, burnpack),
//! `optimizer.bpk` (Adam's moments) and `state.json` (counters). The replay buffer is not saved
//! (600 MB); a resumed run refills it for `learning_starts` steps with its current epsilon
//! before learning again. A checkpoint is written to a sibling directory and renamed into place,
//! so a run killed mid-write leaves the previous one intact.

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::optim::ModuleOptimizer;
use burn::store::ModuleRecord;
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use crate::config::{Config, ConfigError};
use crate::net::QNet;

/// Counters of a run at a checkpoint.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunState {
    /// Environment steps taken, all worlds together.
    pub global_step: usize,
    /// Episodes finished.
    pub episodes: usize,
    /// Gradient updates done.
    pub updates: usize,
    /// Wall time spent in the run so far, over every resume, s.
    pub wall_s: f64,
    /// Best periodic-evaluation score on the first eval map (the training map), kept in
    /// `checkpoint_best/`: success rate plus mean steps / 10⁶ to break ties.
    #[serde(default)]
    pub best_score: Option<f32>,
}

/// Why a checkpoint cannot be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// File-system trouble.
    #[error("checkpoint {path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A network or optimizer file is damaged or belongs to another architecture.
    #[error("checkpoint {path}: {message}")]
    Record {
        /// The file.
        path: PathBuf,
        /// burn's explanation.
        message: String,
    },
    /// The config inside is unusable.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// `state.json` is damaged.
    #[error("checkpoint {path}: bad state.json: {message}")]
    State {
        /// The file.
        path: PathBuf,
        /// serde's explanation.
        message: String,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CheckpointError + '_ {
    move |source| CheckpointError::Io { path: path.into(), source }
}

fn record(path: &Path) -> impl FnOnce(burn::store::RecordError) -> CheckpointError + '_ {
    move |e| CheckpointError::Record { path: path.into(), message: e.to_string() }
}

/// Writes a checkpoint to `dir` (replacing what is there).
pub fn save(
    dir: &Path,
    config: &Config,
    online: &QNet,
    target: &QNet,
    optimizer: &ModuleOptimizer,
    state: &RunState,
) -> Result<(), CheckpointError> {
    let tmp = dir.with_extension("tmp");
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(io(&tmp))?;
    }
    std::fs::create_dir_all(&tmp).map_err(io(&tmp))?;
    let p = tmp.join("config.toml");
    std::fs::write(&p, config.to_toml()).map_err(io(&p))?;
    let p = tmp.join("online.bpk");
    online.clone().save_file(&p).map_err(record(&p))?;
    let p = tmp.join("target.bpk");
    target.clone().save_file(&p).map_err(record(&p))?;
    let p = tmp.join("optimizer.bpk");
    optimizer.save(&p).map_err(record(&p))?;
    let p = tmp.join("state.json");
    std::fs::write(&p, serde_json::to_string_pretty(state).expect("state serialises"))
        .map_err(io(&p))?;
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(io(dir))?;
    }
    std::fs::rename(&tmp, dir).map_err(io(dir))
}

/// A checkpoint's config and state, without the networks.
pub fn load_meta(dir: &Path) -> Result<(Config, RunState), CheckpointError> {
    if !dir.is_dir() {
        return Err(CheckpointError::Io {
            path: dir.into(),
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "no checkpoint directory here",
            ),
        });
    }
    let config = Config::from_toml_file(&dir.join("config.toml"))?;
    let p = dir.join("state.json");
    let text = std::fs::read_to_string(&p).map_err(io(&p))?;
    let state = serde_json::from_str(&text)
        .map_err(|e| CheckpointError::State { path: p.clone(), message: e.to_string() })?;
    Ok((config, state))
}

/// Loads one of the checkpoint's networks (`"online"` or `"target"`) onto `device`.
pub fn load_net(
    dir: &Path,
    which: &str,
    config: &Config,
    device: &Device,
) -> Result<QNet, CheckpointError> {
    let p = dir.join(format!("{which}.bpk"));
    if !p.is_file() {
        return Err(CheckpointError::Io {
            path: p,
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "network file missing"),
        });
    }
    let rec = ModuleRecord::load(&p).map_err(record(&p))?;
    QNet::new(&config.net_shape(), device).try_load_record(rec).map_err(record(&p))
}

/// Restores the optimizer state into `optimizer`.
pub fn load_optimizer(
    dir: &Path,
    optimizer: ModuleOptimizer,
) -> Result<ModuleOptimizer, CheckpointError> {
    let p = dir.join("optimizer.bpk");
    optimizer.load(&p).map_err(record(&p))
}
