//! depthnav's trainer: the paper's D3QN on the in-process simulator, its ONNX export and the
//! paper's evaluation.
//!
//! # Layout
//! - [`config`]: every hyperparameter in one struct (clap flags, TOML override).
//! - [`task`]: the task's settings (reward, episodes, worlds, invalid pixels, timing) and the
//!   paper's reward.
//! - [`env`]: the paper's MDP on [`sitl::sim::Simulator`], and the [`env::Env`] trait.
//! - [`net`]: the dueling Q-network (burn, Flex CPU backend) and its weights as plain arrays.
//! - [`replay`]: the replay buffer (uniform or prioritised, on a [`sum_tree`]).
//! - [`learner`]: one gradient step (Adam, the TD and margin losses, distillation's regression).
//! - [`d3qn`]: the training loop, top to bottom.
//! - [`demos`]: DQfD's teacher and demonstrations.
//! - [`distill`]: one network learns an ensemble's Q-values (policy distillation, DAgger rounds).
//! - [`checkpoint`]: saving and resuming a run.
//! - [`onnx`]: writing the policy as ONNX (run by [`depthnav_policy::QNetwork`], as on the drone).
//! - [`eval`]: the paper's Table 1 on our maps, through the ONNX model (or the baseline); its
//!   shards and their merge ([`eval::shard`]); the `train eval` command ([`eval::job`]).
//! - [`reactive`]: the classical baseline, a hand-written reactive rule.
//! - [`oracle`]: a privileged planner (sees the map), the teacher and the ceiling.
//! - [`progress`]: a run's CSV logs and live figures.
//! - [`plot`]: training curves and their CSV.
//! - [`run`], [`export`], [`bench`]: the bodies of `train run`, `train export` and `train bench`
//!   (`train distill`'s is [`distill::run`]); `main.rs` is only the command table.
#![warn(missing_docs)]

pub mod bench;
pub mod checkpoint;
pub mod config;
pub mod d3qn;
pub mod demos;
pub mod distill;
pub mod env;
pub mod eval;
pub mod export;
pub mod learner;
pub mod net;
pub mod onnx;
pub mod oracle;
pub mod plot;
pub mod progress;
pub mod reactive;
pub mod replay;
pub mod run;
pub mod sum_tree;
pub mod task;

/// What a command body returns: any error, which `train` prints and exits on.
pub type AnyError = Box<dyn std::error::Error>;
