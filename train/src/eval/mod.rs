//! The paper's evaluation through the ONNX model: trials per map from the map's centre with random
//! headings, greedy actions, success = the step limit reached without a collision.
//!
//! Beside the paper's Table 1 (Complete/Total, average steps) it reports what the paper leaves out:
//! the mean distance flown, the collisions and the share of steps at 0.8 m/s, so that a policy
//! that circles in place does not look good.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use depthnav_contract::NUM_ACTIONS;
use depthnav_contract::ObservationSpec;
use depthnav_contract::action::argmax;
use depthnav_policy::{ModelError, QNetwork};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

pub mod job;
pub mod shard;

use crate::env::{Env, EnvError, NavEnv, load_world};
use crate::task::{TaskConfig, Timing};
use sitl::sensors::InvalidPixels;

/// One trial.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Trial {
    /// The trial's number on its map, 0-based: its heading and simulator seed are the draws of
    /// [`trial_starts`] at this index (a shard's trials keep the numbers of the whole evaluation).
    pub index: usize,
    /// Start heading, rad (ENU, counter-clockwise from east).
    pub heading_rad: f32,
    /// Policy steps flown.
    pub steps: usize,
    /// Reached the step limit without a collision.
    pub complete: bool,
    /// Horizontal distance flown, m.
    pub distance_m: f32,
    /// Obstacle hit, if any.
    pub collision: Option<String>,
    /// Share of steps at the fast speed.
    pub fast_share: f32,
    /// Sum of the paper's rewards; `None` where the path cannot score it (the MAVLink evaluation:
    /// the reward needs the trainer's lidar and clearance).
    pub return_: Option<f32>,
    /// Horizontal path `[x, y]`, m (not in the JSON: drawn in the map's PNG).
    #[serde(skip)]
    pub path: Vec<[f32; 2]>,
    /// What another path records of a trial beside these fields (`scripts/eval_mavlink.py`: the
    /// SITL's seed, the logs' folder, the decision times), kept as it is through a merge.
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// All trials on one map, and their summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MapResult {
    /// Map name from its file.
    pub name: String,
    /// The map file.
    pub file: PathBuf,
    /// Trials that reached the step limit.
    pub complete: usize,
    /// Trials run.
    pub total: usize,
    /// Mean steps per trial (the paper's "Average steps").
    pub average_steps: f32,
    /// Mean distance flown per trial, m.
    pub mean_distance_m: f32,
    /// Trials that ended in a collision.
    pub collisions: usize,
    /// Share of all steps flown at 0.8 m/s.
    pub fast_share: f32,
    /// The map's own start heading (`yaw_deg`), which evaluation overrides: as in the paper, every
    /// trial draws its heading.
    pub map_yaw_deg: Option<f32>,
    /// Mean return per trial under the paper's reward: what a policy earns by flying fast and
    /// straight, which a rule that survives by circling does not; `None` when a trial has none.
    pub mean_return: Option<f32>,
    /// Every trial.
    pub trials: Vec<Trial>,
}

/// Why an evaluation cannot run.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The model cannot be loaded or run.
    #[error(transparent)]
    Policy(#[from] ModelError),
    /// A map cannot be loaded.
    #[error("{0}")]
    Map(String),
    /// The simulator cannot provide the observation.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// The network produced no usable Q-value (all NaN).
    #[error("the model produced no finite Q-value")]
    NoAction,
}

/// What `train eval` flies: a network through tract, or the classical baseline.
pub enum EvalPolicy {
    /// An ONNX model, through the companion's runtime.
    Onnx(QNetwork),
    /// The reactive rule ([`crate::reactive`]).
    Reactive(crate::reactive::Reactive),
    /// The privileged planner ([`crate::oracle`]): it reads the map and the true state, not the
    /// observation.
    Oracle(crate::oracle::Oracle),
}

impl EvalPolicy {
    fn spec(&self) -> &ObservationSpec {
        match self {
            Self::Onnx(p) => p.spec(),
            Self::Reactive(r) => r.spec(),
            Self::Oracle(_) => &ObservationSpec::DEFAULT,
        }
    }

    fn q_values(&mut self, obs: &[f32], env: &mut NavEnv) -> Result<[f32; NUM_ACTIONS], EvalError> {
        match self {
            Self::Onnx(p) => Ok(p.q_values(obs)?),
            Self::Reactive(r) => Ok(r.scores(obs)),
            Self::Oracle(o) => Ok(env.oracle_scores(o).expect("a NavEnv plans on its map")),
        }
    }
}

/// Where one trial starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialStart {
    /// The trial's number on its map, 0-based.
    pub index: usize,
    /// Start heading, rad (ENU, counter-clockwise from east).
    pub heading_rad: f32,
    /// The simulator's seed for the trial (sensor noise, invalid pixels).
    pub sim_seed: u64,
}

/// Where each of `trials` trials starts, in trial order.
///
/// One ChaCha8 stream from `seed` per map (every map gets the same headings); trial `t` takes the
/// stream's `t`-th pair of draws, its heading and its simulator seed. A shard that flies only some
/// trials takes them from this whole list, so it flies them exactly as the whole evaluation does.
pub fn trial_starts(seed: u64, trials: usize) -> Vec<TrialStart> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..trials)
        .map(|index| {
            let heading_rad = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
            TrialStart { index, heading_rad, sim_seed: rng.random() }
        })
        .collect()
}

/// Runs `trials` trials of `policy` on the map at `map_path`; headings come from `seed`; `invalid`
/// draws invalid pixels into the camera's frames (default: a clean camera, as in the paper).
pub fn evaluate_map(
    policy: &mut EvalPolicy,
    map_path: &Path,
    trials: usize,
    max_steps: usize,
    seed: u64,
    conditions: Conditions,
) -> Result<MapResult, EvalError> {
    fly_trials(policy, map_path, trial_starts(seed, trials), max_steps, conditions)
}

/// What the trials fly with beyond the map: the camera's invalid pixels and the timing of frames
/// and setpoints (both off by default: the clean camera and nominal timing of the paper's Table 1).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Conditions {
    /// Invalid pixels drawn into every frame.
    pub invalid: InvalidPixels,
    /// Frame age and control delay drawn per step.
    pub timing: Timing,
    /// Each step's velocity held in the world frame, as ArduCopter's GUIDED holds a body-frame
    /// setpoint, sent again this many times a second (0: once a step); `None`: the paper's
    /// simulator ([`TaskConfig::guided_world_velocity`], [`TaskConfig::guided_resend_hz`]).
    pub guided: Option<f32>,
    /// With `guided`: each setpoint also carries the turn's centripetal acceleration
    /// ([`TaskConfig::guided_accel_feedforward`]).
    pub guided_accel: bool,
}

/// Flies the trials that start at `starts` (some of [`trial_starts`]: a shard's share) as
/// [`evaluate_map`] does; the result summarises those trials alone.
pub fn fly_trials(
    policy: &mut EvalPolicy,
    map_path: &Path,
    starts: impl IntoIterator<Item = TrialStart>,
    max_steps: usize,
    conditions: Conditions,
) -> Result<MapResult, EvalError> {
    let world = load_world(map_path).map_err(EvalError::Map)?;
    let world = Arc::new(world);
    let spec: ObservationSpec = *policy.spec();
    let task = TaskConfig {
        max_steps,
        timing: conditions.timing,
        guided_world_velocity: conditions.guided.is_some(),
        guided_resend_hz: conditions.guided.unwrap_or(0.0),
        guided_accel_feedforward: conditions.guided.is_some() && conditions.guided_accel,
        ..TaskConfig::default()
    }
    .with_invalid(conditions.invalid);
    // The environment's seed only places the idle vehicle: every trial reseeds the simulator.
    let mut env = NavEnv::new(world.clone(), task, spec, 0)?;
    env.record_trajectories(true);
    let mut obs = vec![0.0; spec.observation_len()];
    let spawn = world.map().spawn.position;
    let mut results = Vec::new();
    for TrialStart { index, heading_rad: heading, sim_seed } in starts {
        env.reset_at(spawn, heading, sim_seed, &mut obs);
        loop {
            let q = policy.q_values(&obs, &mut env)?;
            let action = argmax(&q).ok_or(EvalError::NoAction)?;
            let out = env.step(action, &mut obs);
            if out.terminated || out.truncated {
                break;
            }
        }
        let s = env.stats();
        results.push(Trial {
            index,
            heading_rad: heading,
            steps: s.steps,
            complete: s.success(max_steps),
            distance_m: s.distance_m,
            collision: s.collision.clone(),
            fast_share: s.fast_steps as f32 / s.steps.max(1) as f32,
            return_: Some(s.return_),
            path: env.trajectory().map(<[_]>::to_vec).unwrap_or_default(),
            extra: Default::default(),
        });
    }
    Ok(MapResult::summarise(
        world.map().name.clone(),
        map_path.into(),
        world.map().spawn.yaw.map(f32::to_degrees),
        results,
    ))
}

impl MapResult {
    /// The summary of `trials` on one map, in the order given (sums run in that order, so the same
    /// trials in the same order give bit-identical figures).
    pub fn summarise(
        name: String,
        file: PathBuf,
        map_yaw_deg: Option<f32>,
        trials: Vec<Trial>,
    ) -> Self {
        let n = trials.len().max(1) as f32;
        let total_steps: usize = trials.iter().map(|t| t.steps).sum();
        let fast_steps: f32 = trials.iter().map(|t| t.fast_share * t.steps as f32).sum();
        Self {
            name,
            file,
            complete: trials.iter().filter(|t| t.complete).count(),
            total: trials.len(),
            average_steps: total_steps as f32 / n,
            mean_distance_m: trials.iter().map(|t| t.distance_m).sum::<f32>() / n,
            collisions: trials.iter().filter(|t| t.collision.is_some()).count(),
            fast_share: fast_steps / total_steps.max(1) as f32,
            map_yaw_deg,
            mean_return: trials.iter().map(|t| t.return_).sum::<Option<f32>>().map(|sum| sum / n),
            trials,
        }
    }

    /// One map's result from the parts that shards wrote of it: their trials, numbered, must be
    /// `0..trials` exactly once each. The merge is the result the whole evaluation writes.
    pub fn merge(parts: Vec<MapResult>, trials: usize) -> Result<Self, String> {
        let Some(first) = parts.first() else {
            return Err("no parts to merge".into());
        };
        let (name, file, map_yaw_deg) = (first.name.clone(), first.file.clone(), first.map_yaw_deg);
        let mut slots: Vec<Option<Trial>> = vec![None; trials];
        let mut repeated = Vec::new();
        let mut beyond = Vec::new();
        for part in parts {
            if part.name != name || part.file != file || part.map_yaw_deg != map_yaw_deg {
                return Err(format!(
                    "parts of different maps: {} ({}) and {} ({})",
                    name,
                    file.display(),
                    part.name,
                    part.file.display()
                ));
            }
            for trial in part.trials {
                match slots.get_mut(trial.index) {
                    None => beyond.push(trial.index),
                    Some(Some(_)) => repeated.push(trial.index),
                    Some(slot) => *slot = Some(trial),
                }
            }
        }
        let missing: Vec<usize> =
            slots.iter().enumerate().filter(|(_, t)| t.is_none()).map(|(i, _)| i).collect();
        if !(missing.is_empty() && repeated.is_empty() && beyond.is_empty()) {
            return Err(format!(
                "{name}: of trials 0..{trials}, missing {missing:?}, flown twice {repeated:?}, \
                 beyond the last {beyond:?}"
            ));
        }
        Ok(Self::summarise(name, file, map_yaw_deg, slots.into_iter().flatten().collect()))
    }
}

/// The results as the paper's Table 1, with the extra rows, as aligned text.
pub fn table(results: &[MapResult]) -> String {
    let mut rows: Vec<(String, Vec<String>)> = vec![
        ("Environment".into(), results.iter().map(|r| r.name.clone()).collect()),
        (
            "Complete/Total".into(),
            results.iter().map(|r| format!("{}/{}", r.complete, r.total)).collect(),
        ),
        (
            "Average steps".into(),
            results.iter().map(|r| format!("{:.0}", r.average_steps)).collect(),
        ),
        (
            "Mean distance (m)".into(),
            results.iter().map(|r| format!("{:.1}", r.mean_distance_m)).collect(),
        ),
        ("Collisions".into(), results.iter().map(|r| r.collisions.to_string()).collect()),
        (
            "Steps at 0.8 m/s".into(),
            results.iter().map(|r| format!("{:.0}%", 100.0 * r.fast_share)).collect(),
        ),
        (
            "Mean return".into(),
            results
                .iter()
                .map(|r| r.mean_return.map_or("—".into(), |m| format!("{m:.0}")))
                .collect(),
        ),
    ];
    let label_w = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    let col_w: Vec<usize> = (0..results.len())
        .map(|c| rows.iter().map(|r| r.1[c].chars().count()).max().unwrap_or(0))
        .collect();
    let mut out = String::new();
    for (i, (label, cells)) in rows.iter_mut().enumerate() {
        out.push_str(&format!("| {label:<label_w$} |"));
        for (cell, w) in cells.iter().zip(&col_w) {
            out.push_str(&format!(" {cell:>w$} |"));
        }
        out.push('\n');
        if i == 0 {
            out.push_str(&format!("|{}|", "-".repeat(label_w + 2)));
            for w in &col_w {
                out.push_str(&format!("{}:|", "-".repeat(w + 1)));
            }
            out.push('\n');
        }
    }
    out
}

/// One top-down PNG of the map at `map_path` with every trial's path, as the paper's Fig. 5
/// (drawn by the simulator's renderer, which marks the trials that collided).
pub fn draw_trajectories(map_path: &Path, result: &MapResult, out: &Path) -> Result<(), EvalError> {
    let world = load_world(map_path).map_err(EvalError::Map)?;
    let trajectories: Vec<sitl::render::Trajectory> = result
        .trials
        .iter()
        .map(|t| sitl::render::Trajectory {
            trial: t.index as u32,
            points: t.path.clone(),
            collided: t.collision.is_some(),
        })
        .collect();
    sitl::render::render_map(world.map(), &trajectories, out)
        .map_err(|e| EvalError::Map(e.to_string()))
}
