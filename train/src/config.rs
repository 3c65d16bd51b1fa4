//! Every hyperparameter of a training run, in one struct: clap flags with these docs as `--help`,
//! overridable by a TOML file (`train run --config FILE`; flags given on the command line win).

use std::path::{Path, PathBuf};

use clap::parser::ValueSource;
use depthnav_contract::ObservationSpec;
use serde::{Deserialize, Serialize};

use crate::net::NetShape;
use crate::oracle::OracleParams;
use crate::task::TaskConfig;

/// Who teaches a DQfD run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Teacher {
    /// The classical baseline (`train::reactive`), from the depth the learner sees.
    #[default]
    Reactive,
    /// The privileged planner (`train::oracle`), from the map and the true state.
    Oracle,
}

impl std::fmt::Display for Teacher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Reactive => "reactive",
            Self::Oracle => "oracle",
        })
    }
}

/// The D3QN training run.
#[derive(Debug, Clone, PartialEq, clap::Args, Serialize, Deserialize)]
// No `deny_unknown_fields`: serde cannot combine it with the flattened task; the parsers below
// refuse unknown keys themselves ([`Config::from_toml_str`]).
#[serde(default)]
pub struct Config {
    /// Name of the experiment, the first part of the run directory's name.
    #[arg(long, default_value_t = Config::default().exp_name)]
    pub exp_name: String,
    /// Seed of every random choice: weights, exploration, spawns, replay sampling.
    #[arg(long, default_value_t = Config::default().seed)]
    pub seed: u64,
    /// Map the agent trains on.
    #[arg(long, default_value_os_t = Config::default().train_map)]
    pub train_map: PathBuf,
    /// Maps of the periodic evaluation (greedy policy, map centre, random heading).
    #[arg(long, value_delimiter = ',', default_values_os_t = Config::default().eval_maps)]
    pub eval_maps: Vec<PathBuf>,
    /// Simulated worlds stepped side by side; their observations go through the network as one batch.
    #[arg(long, default_value_t = Config::default().num_envs)]
    pub num_envs: usize,
    /// Environment steps of the whole run, all worlds together.
    #[arg(long, default_value_t = Config::default().total_steps)]
    pub total_steps: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = Config::default().learning_rate)]
    pub learning_rate: f64,
    /// Adam learning rate at `total_steps`, reached linearly from `learning_rate` (unset =
    /// constant): late updates move the network less, so snapshots near the end swing less.
    #[arg(long)]
    pub learning_rate_end: Option<f64>,
    /// Transitions the replay buffer holds.
    #[arg(long, default_value_t = Config::default().buffer_size)]
    pub buffer_size: usize,
    /// Discount factor.
    #[arg(long, default_value_t = Config::default().gamma)]
    pub gamma: f32,
    /// Steps summed in each replayed return before bootstrapping (1 = the textbook DQN target).
    #[arg(long, default_value_t = Config::default().n_step)]
    pub n_step: usize,
    /// Environment steps between copies of the online network into the target network.
    #[arg(long, default_value_t = Config::default().target_network_frequency)]
    pub target_network_frequency: usize,
    /// Random-shift augmentation (DrQ) of every replayed observation: up to this many pixels in x
    /// and y, edges repeated (0 = off).
    #[arg(long, default_value_t = Config::default().shift_px)]
    pub shift_px: usize,
    /// Target network update rate: each target update moves it this share of the way to the
    /// online network (1 = the hard copy of DQN; CleanRL's `tau`).
    #[arg(long, default_value_t = Config::default().tau)]
    pub tau: f32,
    /// Prioritised replay's exponent α (Schaul et al. 2016): the agent's transitions are replayed
    /// with chance ∝ (|TD error| + `priority_epsilon`)^α (0 = uniform, the paper's; demonstrations
    /// stay uniform in their own share).
    #[arg(long, default_value_t = Config::default().priority_alpha)]
    pub priority_alpha: f32,
    /// Prioritised replay's importance-sampling exponent β at step 0, rising linearly to 1 at
    /// `total_steps` (full correction of the sampling bias by the end).
    #[arg(long, default_value_t = Config::default().priority_beta_start)]
    pub priority_beta_start: f32,
    /// Added to every |TD error| so that no transition's priority is 0.
    #[arg(long, default_value_t = Config::default().priority_epsilon)]
    pub priority_epsilon: f32,
    /// Transitions per gradient update.
    #[arg(long, default_value_t = Config::default().batch_size)]
    pub batch_size: usize,
    /// Exploration epsilon at the start.
    #[arg(long, default_value_t = Config::default().start_e)]
    pub start_e: f32,
    /// Exploration epsilon at the end of the schedule.
    #[arg(long, default_value_t = Config::default().end_e)]
    pub end_e: f32,
    /// Share of `total_steps` over which epsilon falls linearly from `start_e` to `end_e`.
    #[arg(long, default_value_t = Config::default().exploration_fraction)]
    pub exploration_fraction: f32,
    /// Environment steps of random play before learning starts.
    #[arg(long, default_value_t = Config::default().learning_starts)]
    pub learning_starts: usize,
    /// Environment steps per gradient update.
    #[arg(long, default_value_t = Config::default().train_frequency)]
    pub train_frequency: usize,
    /// Largest L2 norm of each parameter's gradient (burn clips per parameter tensor).
    #[arg(long, default_value_t = Config::default().max_grad_norm)]
    pub max_grad_norm: f32,
    /// Huber loss threshold between its quadratic and linear parts.
    #[arg(long, default_value_t = Config::default().huber_delta)]
    pub huber_delta: f32,
    /// Output channels of the three convolutions, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = Config::default().conv_channels)]
    pub conv_channels: Vec<usize>,
    /// Width of the hidden fully connected layer.
    #[arg(long, default_value_t = Config::default().hidden)]
    pub hidden: usize,
    /// Environment steps between periodic evaluations (0 = none).
    #[arg(long, default_value_t = Config::default().eval_every)]
    pub eval_every: usize,
    /// Episodes per map in a periodic evaluation.
    #[arg(long, default_value_t = Config::default().eval_episodes)]
    pub eval_episodes: usize,
    /// How many of the first eval maps choose `checkpoint_best` (mean success, then steps); the
    /// others are only watched. Keep the unseen maps out of it.
    #[arg(long, default_value_t = Config::default().best_on)]
    pub best_on: usize,
    /// Seconds of wall time between checkpoints (one is also written at the end).
    #[arg(long, default_value_t = Config::default().checkpoint_every_s)]
    pub checkpoint_every_s: u64,
    /// Directory that holds one directory per run.
    #[arg(long, default_value_os_t = Config::default().runs_dir)]
    pub runs_dir: PathBuf,
    /// The task: reward, episodes, worlds, camera and timing randomisation (the same flags and
    /// TOML keys as its fields; [`TaskConfig`]).
    #[command(flatten)]
    #[serde(flatten)]
    pub task: TaskConfig,
    /// Demonstrations (DQfD): episodes the reactive baseline (`train::reactive`) flies in the
    /// training worlds before learning, kept in their own buffer for the whole run (0 = none).
    #[arg(long, default_value_t = Config::default().demo_episodes)]
    pub demo_episodes: usize,
    /// The demonstrating rule's constants: look-ahead s, band share, fast clearance m, clear-enough
    /// m, turn cost m (`train::reactive::ReactiveParams`; default the tuned baseline).
    #[arg(long, value_delimiter = ',', default_values_t = Config::default().demo_expert)]
    pub demo_expert: Vec<f32>,
    /// Share of every minibatch drawn from the demonstrations.
    #[arg(long, default_value_t = Config::default().demo_share)]
    pub demo_share: f32,
    /// Large-margin term's margin: a non-demonstrated action must score this much below the
    /// demonstrated one before the term stops pushing.
    #[arg(long, default_value_t = Config::default().demo_margin)]
    pub demo_margin: f32,
    /// Weight of the large-margin term against the TD loss (DQfD's λ₂).
    #[arg(long, default_value_t = Config::default().demo_margin_weight)]
    pub demo_margin_weight: f32,
    /// Who flies the demonstrations: `reactive`, the classical baseline with `demo_expert`'s
    /// constants, or `oracle`, the privileged planner that sees the map (`train::oracle`).
    #[arg(long, value_enum, default_value_t = Config::default().teacher)]
    pub teacher: Teacher,
    /// The teacher also labels every step the learner flies itself (DAgger's labels), and the
    /// large-margin term applies to those rows too: the learner is taught in the states its own
    /// mistakes lead to, not only in the teacher's.
    #[arg(long, default_value_t = Config::default().label_own_steps)]
    pub label_own_steps: bool,
    /// Gradient updates on the demonstrations alone before the first environment step (DQfD's
    /// pre-training).
    #[arg(long, default_value_t = Config::default().pretrain_updates)]
    pub pretrain_updates: usize,
    /// Keep a resumable copy of the network at every periodic evaluation
    /// (`snapshots/step-N`), to validate candidates afterwards on maps of one's choosing.
    #[arg(long, default_value_t = Config::default().keep_snapshots)]
    pub keep_snapshots: bool,
    /// The planner's constants when `teacher = "oracle"` (a TOML table `[oracle]`; any field left
    /// out keeps `train::oracle::OracleParams::DEFAULT`).
    #[arg(skip = OracleParams::DEFAULT)]
    pub oracle: OracleParams,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            exp_name: "d3qn".into(),
            seed: 1,
            train_map: "maps/train.toml".into(),
            eval_maps: vec!["maps/train.toml".into(), "maps/map_b.toml".into()],
            num_envs: 4,
            total_steps: 200_000,
            learning_rate: 2.5e-4,
            learning_rate_end: None,
            buffer_size: 100_000,
            gamma: 0.99,
            n_step: 3,
            target_network_frequency: 2_000,
            tau: 1.0,
            shift_px: 0,
            priority_alpha: 0.0,
            priority_beta_start: 0.4,
            priority_epsilon: 0.01,
            batch_size: 64,
            start_e: 1.0,
            end_e: 0.02,
            exploration_fraction: 0.3,
            learning_starts: 5_000,
            train_frequency: 4,
            max_grad_norm: 10.0,
            huber_delta: 1.0,
            conv_channels: vec![16, 32, 32],
            hidden: 256,
            eval_every: 20_000,
            eval_episodes: 5,
            best_on: 1,
            checkpoint_every_s: 180,
            runs_dir: "runs".into(),
            task: TaskConfig::default(),
            demo_episodes: 0,
            demo_expert: crate::reactive::ReactiveParams::TUNED.to_vec(),
            demo_share: 0.25,
            demo_margin: 0.8,
            demo_margin_weight: 1.0,
            pretrain_updates: 0,
            teacher: Teacher::Reactive,
            label_own_steps: false,
            oracle: OracleParams::DEFAULT,
            keep_snapshots: false,
        }
    }
}

/// Why a configuration cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The TOML file cannot be read.
    #[error("cannot read config {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The TOML is malformed or names an unknown field or a wrong type.
    #[error("bad config {path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong, from the TOML parser.
        message: String,
    },
    /// A value out of range.
    #[error("bad config: {0}")]
    Invalid(String),
}

impl Config {
    /// `self` (defaults and command-line flags) with the keys of the TOML file at `path` laid over
    /// it, except those whose flag `matches` shows was given on the command line.
    pub fn with_file(&self, path: &Path, matches: &clap::ArgMatches) -> Result<Self, ConfigError> {
        let parse_err = |message: String| ConfigError::Parse { path: path.into(), message };
        let file = read_table(path)?;
        let mut merged = toml::Table::try_from(self).map_err(|e| parse_err(e.to_string()))?;
        let known: Vec<String> = matches.ids().map(|id| id.as_str().to_owned()).collect();
        for (key, value) in file.clone() {
            let from_cli = known.contains(&key)
                && matches.value_source(&key) == Some(ValueSource::CommandLine);
            if !from_cli {
                merged.insert(key, value);
            }
        }
        let config = Self::from_table(merged, &file).map_err(parse_err)?;
        config.validate()?;
        Ok(config)
    }

    /// Reads a config file (a checkpoint's, written by [`Config::to_toml`], or a partial one: the
    /// keys it leaves out keep [`Config::default`]).
    pub fn from_toml_file(path: &Path) -> Result<Self, ConfigError> {
        let file = read_table(path)?;
        let config = Self::from_table(file.clone(), &file)
            .map_err(|message| ConfigError::Parse { path: path.into(), message })?;
        config.validate()?;
        Ok(config)
    }

    /// Parses TOML text into a config, refusing keys that name no field.
    pub fn from_toml_str(text: &str) -> Result<Self, String> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| e.to_string())?;
        Self::from_table(table.clone(), &table)
    }

    /// `table` as a config; every key of `given` (what a person wrote) must name a field. The
    /// check is ours because serde's `deny_unknown_fields` does not work with a flattened struct:
    /// a key is known if it comes back when the parsed config is written out again.
    fn from_table(table: toml::Table, given: &toml::Table) -> Result<Self, String> {
        let config: Config = table.try_into().map_err(|e: toml::de::Error| e.to_string())?;
        let written = toml::Table::try_from(&config).map_err(|e| e.to_string())?;
        let unknown: Vec<&str> =
            given.keys().filter(|k| !written.contains_key(*k)).map(String::as_str).collect();
        if !unknown.is_empty() {
            return Err(format!("unknown field(s) {}", unknown.join(", ")));
        }
        Ok(config)
    }

    /// The config as TOML, every field written.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a config always serialises")
    }

    /// Checks ranges that would otherwise fail deep inside the run.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |m: &str| Err(ConfigError::Invalid(m.into()));
        if self.conv_channels.len() != 3 || self.conv_channels.contains(&0) {
            return bad("conv_channels must be three positive numbers");
        }
        if self.num_envs == 0
            || self.batch_size == 0
            || self.hidden == 0
            || self.train_frequency == 0
            || self.n_step == 0
        {
            return bad(
                "num_envs, batch_size, hidden, train_frequency and n_step must be positive",
            );
        }
        if self.buffer_size < self.batch_size {
            return bad("buffer_size must hold at least one batch");
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return bad("gamma must lie in [0, 1]");
        }
        if !(0.0..=1.0).contains(&self.demo_share)
            || !(0.0..f32::INFINITY).contains(&self.demo_margin)
            || !(0.0..f32::INFINITY).contains(&self.demo_margin_weight)
        {
            return bad("demo_share must lie in [0, 1]; demo_margin and demo_margin_weight ≥ 0");
        }
        if crate::reactive::ReactiveParams::from_slice(&self.demo_expert).is_none() {
            return bad("demo_expert must be five numbers (train::reactive::ReactiveParams)");
        }
        if self.label_own_steps && self.teacher != Teacher::Oracle {
            return bad("label_own_steps needs teacher = \"oracle\"");
        }
        if self.pretrain_updates > 0 && self.demo_episodes == 0 {
            return bad("pretrain_updates needs demonstrations (demo_episodes > 0)");
        }
        if self.learning_rate.is_nan()
            || self.learning_rate <= 0.0
            || self.target_network_frequency == 0
        {
            return bad("learning_rate and target_network_frequency must be positive");
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return bad("tau must lie in (0, 1]");
        }
        let unit = 0.0..=1.0;
        let priorities_ok = unit.contains(&self.priority_alpha)
            && unit.contains(&self.priority_beta_start)
            && self.priority_epsilon > 0.0
            && self.priority_epsilon.is_finite();
        if !priorities_ok {
            return bad(
                "priority_alpha and priority_beta_start lie in [0, 1]; priority_epsilon > 0",
            );
        }
        if self.learning_rate_end.is_some_and(|lr| lr.is_nan() || lr <= 0.0) {
            return bad("learning_rate_end must be positive");
        }
        self.task.validate().map_err(ConfigError::Invalid)
    }

    /// The network architecture for the shared observation spec.
    pub fn net_shape(&self) -> NetShape {
        let c = &self.conv_channels;
        NetShape::for_spec(&ObservationSpec::DEFAULT, [c[0], c[1], c[2]], self.hidden)
    }

    /// Adam learning rate after `step` environment steps: linear from `learning_rate` to
    /// `learning_rate_end` over `total_steps`, then flat (constant when no end is set).
    pub fn learning_rate_at(&self, step: usize) -> f64 {
        let Some(end) = self.learning_rate_end else { return self.learning_rate };
        let t = (step as f64 / self.total_steps.max(1) as f64).min(1.0);
        self.learning_rate + t * (end - self.learning_rate)
    }

    /// Whether the agent's replay is prioritised.
    pub fn prioritized(&self) -> bool {
        self.priority_alpha > 0.0
    }

    /// Prioritised replay's β after `step` environment steps: linear from `priority_beta_start`
    /// to 1 over `total_steps`, then 1.
    pub fn priority_beta_at(&self, step: usize) -> f32 {
        let t = (step as f32 / self.total_steps.max(1) as f32).min(1.0);
        self.priority_beta_start + t * (1.0 - self.priority_beta_start)
    }

    /// Epsilon after `step` environment steps: linear from `start_e` to `end_e`, then flat.
    pub fn epsilon(&self, step: usize) -> f32 {
        let span = self.exploration_fraction * self.total_steps as f32;
        if span <= 0.0 {
            return self.end_e;
        }
        let t = (step as f32 / span).min(1.0);
        self.start_e + t * (self.end_e - self.start_e)
    }
}

/// The TOML table of the file at `path`.
fn read_table(path: &Path) -> Result<toml::Table, ConfigError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| ConfigError::Io { path: path.into(), source })?;
    text.parse().map_err(|e: toml::de::Error| ConfigError::Parse {
        path: path.into(),
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_configs_parse_and_validate() {
        let dir =
            std::path::Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
                .join("configs");
        let mut n = 0;
        for entry in std::fs::read_dir(dir).expect("train/configs") {
            let path = entry.expect("entry").path();
            let config = Config::from_toml_file(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(config.best_on >= 1 && config.n_step >= 1, "{}", path.display());
            n += 1;
        }
        assert!(n >= 2, "{n} configs");
    }

    #[test]
    fn epsilon_falls_linearly_then_stays() {
        let c = Config {
            total_steps: 1000,
            exploration_fraction: 0.5,
            start_e: 1.0,
            end_e: 0.1,
            ..Config::default()
        };
        assert_eq!(c.epsilon(0), 1.0);
        assert!((c.epsilon(250) - 0.55).abs() < 1e-6);
        assert!((c.epsilon(500) - 0.1).abs() < 1e-6);
        assert!((c.epsilon(900) - 0.1).abs() < 1e-6);
    }

    #[test]
    fn learning_rate_is_constant_unless_it_has_an_end() {
        let c = Config { total_steps: 1000, learning_rate: 1e-3, ..Config::default() };
        assert_eq!(c.learning_rate_at(0), 1e-3);
        assert_eq!(c.learning_rate_at(5000), 1e-3);
        let c = Config { learning_rate_end: Some(1e-4), ..c };
        assert_eq!(c.learning_rate_at(0), 1e-3);
        assert!((c.learning_rate_at(500) - 5.5e-4).abs() < 1e-12);
        assert!((c.learning_rate_at(2000) - 1e-4).abs() < 1e-12);
        let back = Config::from_toml_str(&c.to_toml()).unwrap();
        assert_eq!(back, c);
        assert!(Config { learning_rate_end: Some(0.0), ..c }.validate().is_err());
    }

    #[test]
    fn toml_round_trips_and_rejects_unknown_keys() {
        let c = Config::default();
        let back = Config::from_toml_str(&c.to_toml()).unwrap();
        assert_eq!(back, c);
        assert!(Config::from_toml_str("learning_rat = 0.1").unwrap_err().contains("learning_rat"));
        assert!(Config::from_toml_str("invalid_pixel_max = 0.1").is_ok(), "a task key");
        assert!(Config::from_toml_str("room_kind_weights = [1, 2]").is_err(), "four shares");
        let text = "frame_age_max_s = 0.05\nroom_prob = 0.5\n[oracle]\ncomfort_m = 0.8\n";
        let partial = Config::from_toml_str(text).unwrap();
        assert_eq!((partial.task.timing.frame_age_max_s, partial.task.room_prob), (0.05, 0.5));
        assert_eq!(partial.seed, c.seed, "left out: the default");
        assert!(Config { conv_channels: vec![8, 8], ..c.clone() }.validate().is_err());
    }
}
