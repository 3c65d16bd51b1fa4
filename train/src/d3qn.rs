//! D3QN (dueling double DQN), top to bottom, in the manner of CleanRL's `dqn.py`.
//!
//! Several worlds are stepped side by side; their observations go through the online network as
//! one batch. Every `train_frequency` environment steps, one minibatch from the replay buffer
//! takes one Adam step on the Huber loss between `Q(s, a)` and the n-step double-DQN target
//! `r_t + … + γ^(n−1) r_{t+n−1} + γ^n (1 − terminated) Q_target(s', argmax_a' Q_online(s', a'))`
//! with `s' = s_{t+n}` (`n_step = 1` is the textbook target). Truncation at the step limit is not
//! termination: those transitions still bootstrap. The target network is a copy of
//! the online one, refreshed every `target_network_frequency` steps.
//!
//! With demonstrations (`demo_episodes > 0`) it is DQfD (Hester et al., 2018) on the same reward:
//! the reactive baseline first flies `demo_episodes` episodes in the training worlds; they stay in
//! a buffer of their own for the whole run, `pretrain_updates` updates learn from them alone, and
//! afterwards `demo_share` of every minibatch comes from them. Demonstrated rows add the large-margin
//! term `λ (max_a [Q(s, a) + m·(a ≠ a_E)] − Q(s, a_E))`, which keeps the demonstrated action on top
//! where the TD loss alone has no opinion; the TD loss still decides where the agent's own
//! experience shows better.

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::module::Module;
use burn::optim::ModuleOptimizer;
use burn::tensor::Device;
use depthnav_contract::NUM_ACTIONS;
use depthnav_contract::action::argmax;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::checkpoint::{self, CheckpointError, RunState};
use crate::config::Config;
use crate::demos::{Tutor, demonstrations};
use crate::env::{Env, EpisodeStats};
use crate::learner::Learner;
use crate::net::{NetShape, QNet, observations_tensor};
use crate::progress::{EvalPoint, LogError, Logs, Progress, Rates};
use crate::replay::{Batch, NStepQueue, ReplayBuffer};

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Writing logs or the run directory failed.
    #[error(transparent)]
    Io(#[from] LogError),
    /// A checkpoint could not be written or resumed from.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
}

/// What a finished (or stopped) run reports.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The run directory.
    pub run_dir: PathBuf,
    /// Environment steps taken.
    pub global_step: usize,
    /// Episodes finished.
    pub episodes: usize,
    /// Gradient updates done.
    pub updates: usize,
    /// Wall time over all resumes, s.
    pub wall_s: f64,
    /// The last periodic evaluation, per map.
    pub last_eval: Vec<EvalPoint>,
}

/// Greedy actions for `n` observations under `net` (no gradient).
pub(crate) fn greedy_actions(
    net: &QNet,
    obs: &[f32],
    n: usize,
    shape: &NetShape,
    device: &Device,
    out: &mut [usize],
) {
    let q = net.forward(observations_tensor(obs, n, shape, device));
    let q = q.into_data().try_to_vec::<f32>().expect("f32 Q-values");
    for (a, row) in out.iter_mut().zip(q.chunks(NUM_ACTIONS)) {
        *a = argmax(row).unwrap_or(0);
    }
}

/// Runs `config.eval_episodes` greedy episodes of `net` on each of `envs` (one env per map) and
/// returns their figures.
pub fn evaluate<E: Env>(
    net: &QNet,
    envs: &mut [E],
    config: &Config,
    global_step: usize,
    device: &Device,
) -> Vec<EvalPoint> {
    let (episodes, seed, shape) = (config.eval_episodes, config.seed, &config.net_shape());
    let mut points = Vec::new();
    for (map, env) in envs.iter_mut().enumerate() {
        // The same headings every evaluation, so points along the run compare.
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (map as u64 + 1) << 32);
        let mut obs = vec![0.0; env.observation_len()];
        let (mut successes, mut steps, mut ret) = (0, 0, 0.0);
        for _ in 0..episodes {
            env.reset(&mut rng, &mut obs);
            let mut action = [0usize];
            loop {
                greedy_actions(net, &obs, 1, shape, device, &mut action);
                let out = env.step(action[0], &mut obs);
                if out.terminated || out.truncated {
                    successes += out.truncated as usize;
                    break;
                }
            }
            steps += env.stats().steps;
            ret += env.stats().return_;
        }
        let n = episodes.max(1) as f32;
        points.push(EvalPoint {
            global_step,
            map,
            success_rate: successes as f32 / n,
            mean_steps: steps as f32 / n,
            mean_return: ret / n,
        });
    }
    points
}

/// The target network after one update: a copy of the online network (`tau` = 1, DQN's hard
/// update) or a step of `tau` toward it (Polyak averaging).
fn target_update(target: QNet, online: &QNet, tau: f32) -> QNet {
    if tau >= 1.0 { online.clone() } else { target.blended_toward(online, tau) }
}

/// Fills `batch`: `demo_share` of it from `demos` (when there are any), the rest from `replay`
/// (by priority at `beta` when it is prioritised).
fn sample_batch(
    rng: &mut ChaCha8Rng,
    replay: &ReplayBuffer,
    demos: Option<&ReplayBuffer>,
    demo_share: f32,
    beta: f32,
    batch: &mut Batch,
) {
    let k = match demos {
        Some(d) if !d.is_empty() => {
            let k = (demo_share * batch.size as f32).round() as usize;
            d.sample_into(rng, batch, 0..k);
            k
        }
        _ => 0,
    };
    if replay.is_prioritized() {
        replay.sample_prioritized_into(rng, batch, k..batch.size, beta);
    } else {
        replay.sample_into(rng, batch, k..batch.size);
    }
}

/// Trains a policy on `envs` (as many as `config.num_envs`), evaluating on `eval_envs` (one per
/// eval map) and writing logs and checkpoints to `run_dir`. With `resume`, continues from that
/// checkpoint directory.
pub fn train<E: Env>(
    config: &Config,
    mut envs: Vec<E>,
    mut eval_envs: Vec<E>,
    run_dir: &Path,
    resume: Option<&Path>,
    show_progress: bool,
) -> Result<Summary, TrainError> {
    assert!(!envs.is_empty(), "training needs at least one environment");
    let mut logs = Logs::open(run_dir, config)?;

    // TRY NOT TO MODIFY: seeding, devices, networks, optimizer
    let device = Device::flex();
    device.seed(config.seed);
    let shape = config.net_shape();
    let obs_len = shape.input_len();
    let (mut learner, mut online, mut target, mut state) =
        start_or_resume(config, resume, device.clone())?;
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed ^ state.global_step as u64);
    let mut replay = if config.prioritized() {
        let (alpha, epsilon) = (config.priority_alpha, config.priority_epsilon);
        ReplayBuffer::prioritized(config.buffer_size, obs_len, alpha, epsilon)
    } else {
        ReplayBuffer::new(config.buffer_size, obs_len)
    };
    let mut batch = Batch::new(config.batch_size, obs_len);
    let demos = (config.demo_episodes > 0).then(|| demonstrations(&mut envs, config));
    let tutor = config.label_own_steps.then(|| Tutor::of(config));

    if let Some(demos) = demos.as_ref().filter(|_| state.updates == 0) {
        (online, target) = pretrain(
            &mut learner,
            online,
            target,
            demos,
            &mut batch,
            &mut rng,
            config,
            &mut state,
            &mut logs,
            show_progress,
        )?;
    }

    let mut worlds = Worlds::start(envs, config, &mut rng);
    let n_envs = worlds.envs.len();
    let learning_restarts_at = state.global_step + config.learning_starts;
    let (started, wall_before) = (Instant::now(), state.wall_s);
    let wall = || wall_before + started.elapsed().as_secs_f64();
    let mut last_checkpoint = Instant::now();
    let mut last_eval = Vec::new();
    let (mut last_loss, mut last_q) = (f32::NAN, f32::NAN);
    let mut progress =
        Progress::new(show_progress, state.global_step, state.updates, config.total_steps);

    while state.global_step < config.total_steps {
        // ALGO LOGIC: epsilon-greedy action for every world, one network pass for all
        let epsilon = config.epsilon(state.global_step);
        worlds.choose_actions(&online, epsilon, &mut rng, &shape, &device);

        // TRY NOT TO MODIFY: step the worlds, record transitions and finished episodes
        worlds.step(&mut replay, tutor.as_ref(), &mut rng, |stats| {
            let success = stats.success(config.task.max_steps);
            state.episodes += 1;
            logs.episode(state.global_step, state.episodes, stats, success, epsilon)?;
            progress.episode(stats.return_, success);
            Ok(())
        })?;
        let step_before = state.global_step;
        state.global_step += n_envs;
        let crossed = |every: usize| state.global_step / every != step_before / every;

        // ALGO LOGIC: training
        if state.global_step > learning_restarts_at && replay.len() >= config.batch_size {
            let due =
                state.global_step / config.train_frequency - step_before / config.train_frequency;
            for _ in 0..due {
                let beta = config.priority_beta_at(state.global_step);
                let share = config.demo_share;
                sample_batch(&mut rng, &replay, demos.as_ref(), share, beta, &mut batch);
                batch.shift_randomly(&mut rng, shape.height, shape.width, config.shift_px);
                let learning_rate = config.learning_rate_at(state.global_step);
                (online, last_loss, last_q) =
                    learner.update(online, &target, learning_rate, &mut batch, config);
                replay.update_priorities(&batch);
                state.updates += 1;
                if state.updates % 100 == 0 {
                    logs.update(
                        state.global_step,
                        state.updates,
                        last_loss,
                        last_q,
                        progress.rates,
                    )?;
                }
            }
            // Target update, once per `target_network_frequency` steps (hard unless `tau` < 1).
            if crossed(config.target_network_frequency) {
                target = target_update(target, &online.valid(), config.tau);
            }
        }

        if config.eval_every > 0 && !eval_envs.is_empty() && crossed(config.eval_every) {
            let online = online.valid();
            last_eval = evaluate(&online, &mut eval_envs, config, state.global_step, &device);
            logs.evaluation(&last_eval)?;
            state.wall_s = wall();
            keep_if_best(run_dir, config, &online, &target, &learner, &mut state, &last_eval)?;
        }

        progress.tick(&state, epsilon, last_loss, last_q, &last_eval);

        // Checkpoint on a wall-clock period.
        if last_checkpoint.elapsed().as_secs() >= config.checkpoint_every_s {
            state.wall_s = wall();
            save_run(run_dir, config, &online.valid(), &target, &learner.optimizer, &state)?;
            logs.flush()?;
            last_checkpoint = Instant::now();
        }
    }
    progress.finish();
    state.wall_s = wall();
    save_run(run_dir, config, &online.valid(), &target, &learner.optimizer, &state)?;
    Ok(Summary {
        run_dir: run_dir.to_path_buf(),
        global_step: state.global_step,
        episodes: state.episodes,
        updates: state.updates,
        wall_s: state.wall_s,
        last_eval,
    })
}

/// The training worlds, stepped side by side: each one's current and next observation (a row of
/// `obs` and `next_obs`), the action chosen for it and its n-step queue.
struct Worlds<E> {
    envs: Vec<E>,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<usize>,
    n_step: Vec<NStepQueue>,
}

impl<E: Env> Worlds<E> {
    /// Every world reset, in order, from `rng`.
    fn start(mut envs: Vec<E>, config: &Config, rng: &mut ChaCha8Rng) -> Self {
        let len = envs[0].observation_len();
        let mut obs = vec![0.0f32; envs.len() * len];
        for (env, o) in envs.iter_mut().zip(obs.chunks_mut(len)) {
            env.reset(rng, o);
        }
        Self {
            next_obs: vec![0.0f32; obs.len()],
            obs,
            actions: vec![0; envs.len()],
            n_step: (0..envs.len()).map(|_| NStepQueue::new(config.n_step, config.gamma)).collect(),
            envs,
        }
    }

    /// ε-greedy: each world explores with chance `epsilon` (drawn for all first), the others take
    /// `online`'s greedy action, one network pass for all.
    fn choose_actions(
        &mut self,
        online: &QNet,
        epsilon: f32,
        rng: &mut ChaCha8Rng,
        shape: &NetShape,
        device: &Device,
    ) {
        let n = self.envs.len();
        let explore: Vec<bool> = (0..n).map(|_| rng.random::<f32>() < epsilon).collect();
        if explore.iter().any(|e| !e) {
            greedy_actions(&online.valid(), &self.obs, n, shape, device, &mut self.actions);
        }
        for (a, &e) in self.actions.iter_mut().zip(&explore) {
            if e {
                *a = rng.random_range(0..NUM_ACTIONS);
            }
        }
    }

    /// Steps every world with its chosen action and records the n-step transitions in `replay`
    /// (labelled by `tutor`, DAgger's labels, when given); a finished episode goes to `finished`
    /// and its world starts the next one. The next observations then become the current ones.
    fn step(
        &mut self,
        replay: &mut ReplayBuffer,
        tutor: Option<&Tutor>,
        rng: &mut ChaCha8Rng,
        mut finished: impl FnMut(&EpisodeStats) -> Result<(), TrainError>,
    ) -> Result<(), TrainError> {
        let len = self.obs.len() / self.envs.len();
        for (i, env) in self.envs.iter_mut().enumerate() {
            let range = i * len..(i + 1) * len;
            // DAgger: the teacher says what it would do where the learner's own flight went.
            let label = tutor.map(|t| t.action(env, &self.obs[range.clone()]));
            let out = env.step(self.actions[i], &mut self.next_obs[range.clone()]);
            // A truncated transition keeps its real next observation: it bootstraps.
            self.n_step[i].push_labelled(
                replay,
                &self.obs[range.clone()],
                self.actions[i],
                label,
                out.reward,
                &self.next_obs[range.clone()],
                out.terminated,
                out.truncated,
            );
            if out.terminated || out.truncated {
                finished(env.stats())?;
                env.reset(rng, &mut self.next_obs[range]);
            }
        }
        // CRUCIAL step easy to overlook: the next observation becomes the current one.
        std::mem::swap(&mut self.obs, &mut self.next_obs);
        Ok(())
    }
}

/// The learner, the online and target networks and the counters: fresh, or as a checkpoint left
/// them (with Adam's state).
fn start_or_resume(
    config: &Config,
    resume: Option<&Path>,
    device: Device,
) -> Result<(Learner, QNet, QNet, RunState), TrainError> {
    let mut learner = Learner::new(config, device.clone());
    let Some(dir) = resume else {
        let online = QNet::new(&config.net_shape(), learner.ad_device());
        let target = online.valid();
        return Ok((learner, online, target, RunState::default()));
    };
    let (_, state) = checkpoint::load_meta(dir)?;
    let online = checkpoint::load_net(dir, "online", config, learner.ad_device())?;
    let target = checkpoint::load_net(dir, "target", config, &device)?;
    learner.optimizer = checkpoint::load_optimizer(dir, learner.optimizer)?;
    Ok((learner, online, target, state))
}

/// ALGO LOGIC: DQfD's pre-training, `pretrain_updates` updates on the demonstrations alone (a
/// fresh run only), the target network refreshed on the run's schedule; returns the online and
/// the target network, which starts the run as a copy of the online one.
#[allow(clippy::too_many_arguments)]
fn pretrain(
    learner: &mut Learner,
    mut online: QNet,
    mut target: QNet,
    demos: &ReplayBuffer,
    batch: &mut Batch,
    rng: &mut ChaCha8Rng,
    config: &Config,
    state: &mut RunState,
    logs: &mut Logs,
    show_progress: bool,
) -> Result<(QNet, QNet), TrainError> {
    let shape = config.net_shape();
    let clock = Instant::now();
    let target_every = (config.target_network_frequency / config.train_frequency).max(1);
    for u in 0..config.pretrain_updates {
        demos.sample(rng, batch);
        batch.shift_randomly(rng, shape.height, shape.width, config.shift_px);
        let (loss, mean_q);
        (online, loss, mean_q) =
            learner.update(online, &target, config.learning_rate, batch, config);
        state.updates += 1;
        if (u + 1) % target_every == 0 {
            target = target_update(target, &online.valid(), config.tau);
        }
        if state.updates.is_multiple_of(100) {
            let updates_per_s = state.updates as f32 / clock.elapsed().as_secs_f32();
            logs.update(0, state.updates, loss, mean_q, Rates { updates_per_s, steps_per_s: 0.0 })?;
        }
        if show_progress && (u + 1) % 1000 == 0 {
            println!(
                "pre-training {}/{} loss {loss:.3} q {mean_q:.1}",
                u + 1,
                config.pretrain_updates
            );
        }
    }
    let target = online.valid();
    Ok((online, target))
}

/// Keeps the best policy on the first `best_on` eval maps as `checkpoint_best` (greedy
/// Q-learning policies swing; chosen on the training map and held-out rooms only, so the unseen
/// maps stay unseen), and with `keep_snapshots` every evaluated one as `snapshots/step-N`.
fn keep_if_best(
    run_dir: &Path,
    config: &Config,
    online: &QNet,
    target: &QNet,
    learner: &Learner,
    state: &mut RunState,
    last_eval: &[EvalPoint],
) -> Result<(), TrainError> {
    let judged = &last_eval[..config.best_on.clamp(1, last_eval.len())];
    let n = judged.len() as f32;
    let score = judged.iter().map(|p| p.success_rate + p.mean_steps * 1e-6).sum::<f32>() / n;
    let improved = state.best_score.is_none_or(|best| score > best);
    if improved {
        state.best_score = Some(score);
    }
    let save =
        |dir: PathBuf| checkpoint::save(&dir, config, online, target, &learner.optimizer, state);
    if improved {
        save(run_dir.join("checkpoint_best"))?;
    }
    if config.keep_snapshots {
        save(run_dir.join("snapshots").join(format!("step-{}", state.global_step)))?;
    }
    Ok(())
}

/// Writes the run's resumable checkpoint, `run_dir/checkpoint`.
fn save_run(
    run_dir: &Path,
    config: &Config,
    online: &QNet,
    target: &QNet,
    optimizer: &ModuleOptimizer,
    state: &RunState,
) -> Result<(), TrainError> {
    Ok(checkpoint::save(&run_dir.join("checkpoint"), config, online, target, optimizer, state)?)
}
