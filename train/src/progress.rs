//! What a training run shows and writes while it runs: the CSV logs (`episodes.csv`,
//! `updates.csv`, `eval.csv`, appended so a resumed run continues them) and the live figures (a
//! progress bar, or a plain line every 30 s when the output is a file). Kept out of
//! [`crate::d3qn`] so the training loop reads as the algorithm.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use crate::checkpoint::RunState;
use crate::config::Config;
use crate::env::EpisodeStats;

/// Episodes whose return and success the live figures average.
const RECENT_EPISODES: usize = 20;

/// A file of the run directory that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("run directory {path}: {source}")]
pub struct LogError {
    /// The file or directory.
    pub path: PathBuf,
    /// The cause.
    pub source: std::io::Error,
}

/// Figures of one periodic evaluation on one map (a row of `eval.csv`).
#[derive(Debug, Clone, Serialize)]
pub struct EvalPoint {
    /// Environment steps when it ran.
    pub global_step: usize,
    /// Index of the map in `eval_maps`.
    pub map: usize,
    /// Episodes that reached the step limit, as a share.
    pub success_rate: f32,
    /// Mean episode length, steps.
    pub mean_steps: f32,
    /// Mean episode return.
    pub mean_return: f32,
}

/// The run's CSV logs, buffered.
pub struct Logs {
    dir: PathBuf,
    episodes: File,
    updates: File,
    eval: File,
}

impl Logs {
    /// Creates the run directory `dir`, writes the run's `config.toml` there (hyperparameters
    /// first, as CleanRL logs them) and opens (or continues) the three logs.
    pub fn open(dir: &Path, config: &Config) -> Result<Self, LogError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| LogError { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let config_path = dir.join("config.toml");
        std::fs::write(&config_path, config.to_toml()).map_err(io(&config_path))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            episodes: open_log(
                dir,
                "episodes.csv",
                "global_step,episode,return,length,success,distance_m,fast_share,epsilon",
            )?,
            updates: open_log(
                dir,
                "updates.csv",
                "global_step,update,loss,mean_q,updates_per_s,env_steps_per_s",
            )?,
            eval: open_log(dir, "eval.csv", "global_step,map,success_rate,mean_steps,mean_return")?,
        })
    }

    /// One finished episode.
    pub fn episode(
        &mut self,
        global_step: usize,
        episode: usize,
        stats: &EpisodeStats,
        success: bool,
        epsilon: f32,
    ) -> Result<(), LogError> {
        let fast = stats.fast_steps as f32 / stats.steps.max(1) as f32;
        writeln!(
            self.episodes,
            "{global_step},{episode},{:.3},{},{},{:.2},{fast:.3},{epsilon:.4}",
            stats.return_, stats.steps, success as u8, stats.distance_m,
        )
        .map_err(|source| LogError { path: self.dir.clone(), source })
    }

    /// One gradient update's figures (the loop writes every 100th).
    pub fn update(
        &mut self,
        global_step: usize,
        update: usize,
        loss: f32,
        mean_q: f32,
        rates: Rates,
    ) -> Result<(), LogError> {
        writeln!(
            self.updates,
            "{global_step},{update},{loss:.5},{mean_q:.3},{:.2},{:.1}",
            rates.updates_per_s, rates.steps_per_s
        )
        .map_err(|source| LogError { path: self.dir.clone(), source })
    }

    /// One periodic evaluation, a row per map.
    pub fn evaluation(&mut self, points: &[EvalPoint]) -> Result<(), LogError> {
        for p in points {
            writeln!(
                self.eval,
                "{},{},{:.3},{:.1},{:.2}",
                p.global_step, p.map, p.success_rate, p.mean_steps, p.mean_return
            )
            .map_err(|source| LogError { path: self.dir.clone(), source })?;
        }
        Ok(())
    }

    /// Writes what is buffered (at every checkpoint).
    pub fn flush(&mut self) -> Result<(), LogError> {
        for f in [&mut self.episodes, &mut self.updates, &mut self.eval] {
            f.flush().map_err(|source| LogError { path: self.dir.clone(), source })?;
        }
        Ok(())
    }
}

/// Opens `dir/name` for appending, writing `header` first when the file is new.
fn open_log(dir: &Path, name: &str, header: &str) -> Result<File, LogError> {
    let path = dir.join(name);
    let fresh = !path.exists();
    let mut f = File::options()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(|source| LogError { path: path.clone(), source })?;
    if fresh {
        writeln!(f, "{header}").map_err(|source| LogError { path, source })?;
    }
    Ok(f)
}

/// Environment steps and gradient updates per second, over the last second or so.
#[derive(Debug, Clone, Copy, Default)]
pub struct Rates {
    /// Gradient updates per second.
    pub updates_per_s: f32,
    /// Environment steps per second, all worlds together.
    pub steps_per_s: f32,
}

/// The live figures: the rates, the last episodes, the bar.
pub struct Progress {
    bar: ProgressBar,
    show: bool,
    total_steps: usize,
    last_line: Instant,
    rate_clock: (Instant, usize, usize),
    /// The latest rates (zero until the first second has passed).
    pub rates: Rates,
    recent: Vec<(f32, bool)>,
}

impl Progress {
    /// A bar at `global_step` of `total_steps` (hidden when `show` is off).
    pub fn new(show: bool, global_step: usize, updates: usize, total_steps: usize) -> Self {
        let bar = if show { ProgressBar::new(total_steps as u64) } else { ProgressBar::hidden() };
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} eta {eta} {msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_position(global_step as u64);
        Self {
            bar,
            show,
            total_steps,
            last_line: Instant::now(),
            rate_clock: (Instant::now(), global_step, updates),
            rates: Rates::default(),
            recent: Vec::new(),
        }
    }

    /// One episode finished.
    pub fn episode(&mut self, return_: f32, success: bool) {
        self.recent.push((return_, success));
        if self.recent.len() > RECENT_EPISODES {
            self.recent.remove(0);
        }
    }

    /// About once a second: new rates and the figures on the bar (or a line every 30 s).
    #[allow(clippy::too_many_arguments)]
    pub fn tick(
        &mut self,
        state: &RunState,
        epsilon: f32,
        loss: f32,
        mean_q: f32,
        last_eval: &[EvalPoint],
    ) {
        let RunState { global_step, updates, episodes, .. } = *state;
        let (t0, s0, u0) = self.rate_clock;
        let dt = t0.elapsed().as_secs_f32();
        if dt < 1.0 {
            return;
        }
        self.rates = Rates {
            steps_per_s: (global_step - s0) as f32 / dt,
            updates_per_s: (updates - u0) as f32 / dt,
        };
        self.rate_clock = (Instant::now(), global_step, updates);
        let n = self.recent.len().max(1) as f32;
        let mean_ret = self.recent.iter().map(|r| r.0).sum::<f32>() / n;
        let succ = self.recent.iter().filter(|r| r.1).count() as f32 / n;
        let eval: String = last_eval
            .iter()
            .map(|p| format!(" eval{}={:.0}%", p.map, 100.0 * p.success_rate))
            .collect();
        let Rates { updates_per_s, steps_per_s } = self.rates;
        let figures = format!(
            "ep {episodes} ret {mean_ret:.1} succ {:.0}% eps {epsilon:.2} loss {loss:.3} q {mean_q:.1} upd/s {updates_per_s:.1} sps {steps_per_s:.0}{eval}",
            100.0 * succ
        );
        // A log file gets no progress bar: a plain line every 30 s instead.
        if self.show && self.bar.is_hidden() && self.last_line.elapsed().as_secs() >= 30 {
            println!("step {global_step}/{} {figures}", self.total_steps);
            self.last_line = Instant::now();
        }
        self.bar.set_message(figures);
        self.bar.set_position(global_step as u64);
    }

    /// The run ended.
    pub fn finish(&self) {
        self.bar.finish();
    }
}
