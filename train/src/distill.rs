//! Policy distillation (Rusu et al. 2016): one network learns a teacher's Q-values — the teacher an
//! ensemble of D3QN networks in one ONNX file (`train export` of several checkpoints) — so the
//! companion flies one network with the ensemble's decisions.
//!
//! Rounds as in DAgger (Ross et al. 2011): in round 0 the teacher flies (ε-greedy) and labels its
//! own states; in every later round the student flies and the teacher labels the states the
//! student's own decisions lead to. Each round's states join one dataset, and after each round
//! the student learns the teacher's Q-values over the whole dataset ([`Learner::regress`]: the
//! KL divergence of their softmax at a low temperature, which weighs the choice between actions,
//! and the mean level; or a plain Huber regression). Before a round's states are trained on, they
//! measure how often the student already picks the teacher's action there (its agreement on
//! states it has not seen). Everything is drawn from `seed`.
//!
//! With `privileged` the teacher labels the noise-free twin of each state (the frames before
//! invalid pixels are drawn) while the student learns from the damaged frames it will fly on:
//! distillation with privileged information (Lopez-Paz et al. 2016; Chen et al. 2019, "Learning
//! by Cheating"): the teacher's choice comes from the whole room, and the student learns to make it
//! with part of the room hidden.

use burn::module::Module;
use burn::tensor::Device;
use depthnav_contract::action::argmax;
use depthnav_contract::{NUM_ACTIONS, ObservationSpec};
use depthnav_policy::{ModelError, QNetwork};
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::config::Config;
use crate::d3qn::greedy_actions;
use crate::env::{Env, NavEnv, open_world};
use crate::learner::Learner;
use crate::net::{NetShape, QNet};
use crate::{AnyError, checkpoint};

/// Every setting of a distillation, in one place.
#[derive(Debug, Clone, PartialEq, clap::Args, Serialize, Deserialize)]
pub struct DistillConfig {
    /// Rounds of collecting states and training on all of them (round 0: the teacher flies).
    #[arg(long, default_value_t = 3)]
    pub rounds: usize,
    /// States collected in each round, all worlds together.
    #[arg(long, default_value_t = 40_000)]
    pub states_per_round: usize,
    /// Chance of a random action while collecting, so states beside the greedy path are seen.
    #[arg(long, default_value_t = 0.05)]
    pub epsilon: f32,
    /// Passes over the whole dataset after each round.
    #[arg(long, default_value_t = 2)]
    pub epochs: usize,
    /// States per gradient step.
    #[arg(long = "distill-batch-size", default_value_t = 128)]
    pub batch_size: usize,
    /// 0: regress every action's Q-value (Huber). Above 0: match `softmax(Q / temperature)`
    /// (KL divergence, Rusu et al.; they found a low temperature best) and the mean Q
    /// ([`Learner::regress`]).
    #[arg(long, default_value_t = 0.1)]
    pub temperature: f32,
    /// Adam learning rate of the regression.
    #[arg(long = "distill-learning-rate", default_value_t = 1e-4)]
    pub learning_rate: f64,
    /// Seed of the worlds, the exploration and the minibatch order.
    #[arg(long = "distill-seed", default_value_t = 1)]
    pub seed: u64,
    /// Privileged distillation: the teacher labels each state from the noise-free twin of what
    /// the student sees ([`Env::clean_observation`]), so the student learns to act on frames
    /// with invalid pixels as the teacher acts on the clean frame.
    #[arg(long, default_value_t = false)]
    #[serde(default)]
    pub privileged: bool,
}

/// Observations and the teacher's Q-values for them, row by row.
#[derive(Debug, Default)]
pub struct Dataset {
    /// `len × observation_len` observations.
    pub obs: Vec<f32>,
    /// `len × NUM_ACTIONS` teacher Q-values.
    pub q: Vec<f32>,
}

impl Dataset {
    /// Rows held.
    pub fn len(&self) -> usize {
        self.q.len() / NUM_ACTIONS
    }

    /// Whether no row is held.
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }
}

/// One round's figures.
#[derive(Debug, Clone, Serialize)]
pub struct Round {
    /// Round number (0: the teacher flew).
    pub round: usize,
    /// Episodes finished while collecting.
    pub episodes: usize,
    /// Share of those that ran to the step limit without a collision.
    pub success: f32,
    /// Share of the new states where the student's greedy action was already the teacher's.
    pub agreement_before: f32,
    /// Mean Huber loss of the round's last epoch.
    pub loss: f32,
    /// Share of all states where the student's greedy action is the teacher's, after training.
    pub agreement_after: f32,
}

/// Flies `envs` for `states` steps in all, the teacher labelling every state (from its clean
/// twin when `privileged` and the environment keeps one); `student` flies when given, on what
/// the camera delivered, else the teacher, on what it labels. Returns the episodes finished and how many of
/// them were successes.
#[allow(clippy::too_many_arguments)]
pub fn collect<E: Env>(
    envs: &mut [E],
    teacher: &mut QNetwork,
    student: Option<(&QNet, &NetShape)>,
    states: usize,
    epsilon: f32,
    privileged: bool,
    max_steps: usize,
    rng: &mut ChaCha8Rng,
    data: &mut Dataset,
) -> Result<(usize, usize), ModelError> {
    let len = envs[0].observation_len();
    let mut obs = vec![0.0; envs.len() * len];
    let mut twin = vec![0.0; len];
    for (env, o) in envs.iter_mut().zip(obs.chunks_mut(len)) {
        env.reset(rng, o);
    }
    let (mut episodes, mut successes, mut taken) = (0, 0, 0);
    let device = Device::flex();
    while taken < states {
        let own = student.map(|(net, shape)| greedy(net, shape, &obs, envs.len(), &device));
        for (i, (env, o)) in envs.iter_mut().zip(obs.chunks_mut(len)).enumerate() {
            let label =
                if privileged && env.clean_observation(&mut twin) { &twin[..] } else { &o[..] };
            let q = teacher.q_values(label)?;
            data.obs.extend_from_slice(o);
            data.q.extend_from_slice(&q);
            let greedy_action = own.as_ref().map_or_else(|| argmax(&q).unwrap_or(0), |a| a[i]);
            let action = if rng.random::<f32>() < epsilon {
                rng.random_range(0..NUM_ACTIONS)
            } else {
                greedy_action
            };
            let step = env.step(action, o);
            if step.terminated || step.truncated {
                episodes += 1;
                successes += env.stats().success(max_steps) as usize;
                env.reset(rng, o);
            }
            taken += 1;
        }
    }
    Ok((episodes, successes))
}

/// The student's greedy actions for `n` observations.
fn greedy(net: &QNet, shape: &NetShape, obs: &[f32], n: usize, device: &Device) -> Vec<usize> {
    let mut actions = vec![0; n];
    greedy_actions(net, obs, n, shape, device, &mut actions);
    actions
}

/// Share of `data`'s rows from `from` on where `student`'s greedy action is the teacher's.
pub fn agreement(student: &QNet, shape: &NetShape, data: &Dataset, from: usize) -> f32 {
    let len = data.obs.len() / data.len().max(1);
    let device = Device::flex();
    let (mut same, mut rows) = (0, 0);
    for start in (from..data.len()).step_by(512) {
        let n = 512.min(data.len() - start);
        let actions = greedy(student, shape, &data.obs[start * len..(start + n) * len], n, &device);
        for (k, a) in actions.into_iter().enumerate() {
            let q = &data.q[(start + k) * NUM_ACTIONS..(start + k + 1) * NUM_ACTIONS];
            same += (argmax(q) == Some(a)) as usize;
        }
        rows += n;
    }
    same as f32 / rows.max(1) as f32
}

/// `epochs` passes over `data` in a random order; returns the student and the last pass's mean
/// loss.
pub fn fit(
    learner: &mut Learner,
    mut student: QNet,
    data: &Dataset,
    config: &DistillConfig,
    rng: &mut ChaCha8Rng,
) -> (QNet, f32) {
    let len = data.obs.len() / data.len().max(1);
    let b = config.batch_size;
    let mut order: Vec<usize> = (0..data.len()).collect();
    let (mut obs, mut q) = (Vec::with_capacity(b * len), Vec::with_capacity(b * NUM_ACTIONS));
    let mut last_loss = f32::NAN;
    for _ in 0..config.epochs {
        order.shuffle(rng);
        let (mut sum, mut steps) = (0.0, 0);
        for rows in order.chunks_exact(b) {
            obs.clear();
            q.clear();
            for &r in rows {
                obs.extend_from_slice(&data.obs[r * len..(r + 1) * len]);
                q.extend_from_slice(&data.q[r * NUM_ACTIONS..(r + 1) * NUM_ACTIONS]);
            }
            let (next, loss) =
                learner.regress(student, &obs, &q, config.temperature, config.learning_rate);
            student = next;
            sum += loss;
            steps += 1;
        }
        last_loss = sum / steps.max(1) as f32;
    }
    (student, last_loss)
}

/// The whole distillation: `config.rounds` rounds of [`collect`] and [`fit`], starting from
/// `student` (on the learner's autodiff device). `report` sees each round as it ends.
#[allow(clippy::too_many_arguments)]
pub fn distill<E: Env>(
    config: &DistillConfig,
    teacher: &mut QNetwork,
    mut student: QNet,
    shape: &NetShape,
    learner: &mut Learner,
    envs: &mut [E],
    max_steps: usize,
    mut report: impl FnMut(&Round),
) -> Result<(QNet, Vec<Round>), ModelError> {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut data = Dataset::default();
    let mut rounds = Vec::new();
    for round in 0..config.rounds {
        let from = data.len();
        let pilot = (round > 0).then(|| student.valid());
        let (episodes, successes) = collect(
            envs,
            teacher,
            pilot.as_ref().map(|net| (net, shape)),
            config.states_per_round,
            config.epsilon,
            config.privileged,
            max_steps,
            &mut rng,
            &mut data,
        )?;
        let agreement_before = agreement(&student.valid(), shape, &data, from);
        let (next, loss) = fit(learner, student, &data, config, &mut rng);
        student = next;
        let r = Round {
            round,
            episodes,
            success: successes as f32 / episodes.max(1) as f32,
            agreement_before,
            loss,
            agreement_after: agreement(&student.valid(), shape, &data, 0),
        };
        report(&r);
        rounds.push(r);
    }
    Ok((student, rounds))
}

/// `train distill`: distils `teacher` into one network started from the weight mean of `init`
/// (fresh without), in the worlds of the training config `config_file`; writes the checkpoint
/// directory `output` with `distill.json`, the rounds' figures.
pub fn run(
    teacher: &Path,
    init: &[PathBuf],
    config_file: &Path,
    settings: &DistillConfig,
    output: &Path,
) -> Result<(), AnyError> {
    let config = Config::from_toml_file(config_file)?;
    let shape = config.net_shape();
    let mut teacher_net = QNetwork::load(teacher, &ObservationSpec::DEFAULT)
        .map_err(|e| format!("{}: {e}", teacher.display()))?;
    let device = burn::tensor::Device::flex();
    device.seed(settings.seed);
    let mut learner = Learner::new(&config, device.clone());
    let mut members = Vec::new();
    for dir in init {
        let (member_config, _) = checkpoint::load_meta(dir)?;
        if member_config.net_shape() != shape {
            return Err(format!(
                "{}: another architecture than {}",
                dir.display(),
                config_file.display()
            )
            .into());
        }
        members.push(checkpoint::load_net(dir, "online", &config, &device)?);
    }
    // Averaged off the tape, then forked onto the autodiff device as a fresh trainable network.
    let student = match QNet::mean_of(&members) {
        Some(mean) => mean.fork(learner.ad_device()).train(),
        None => QNet::new(&shape, learner.ad_device()),
    };
    let world = open_world(&config.train_map)?;
    let mut envs = NavEnv::worlds(&world, config.task, config.num_envs, settings.seed)?;
    for env in &mut envs {
        env.keep_clean_observations(settings.privileged);
    }
    println!(
        "distilling {}{} into one network ({}) in {}'s worlds: {} rounds of {} states",
        teacher.display(),
        if settings.privileged { " (labelling the clean frames)" } else { "" },
        if init.is_empty() {
            "fresh".to_string()
        } else {
            format!("from the mean of {} checkpoints", init.len())
        },
        config_file.display(),
        settings.rounds,
        settings.states_per_round
    );
    let clock = Instant::now();
    let (student, rounds) = distill(
        settings,
        &mut teacher_net,
        student,
        &shape,
        &mut learner,
        &mut envs,
        config.task.max_steps,
        |r| {
            println!(
                "round {}: {} by the {} ({} episodes, {:.0}% complete); agreement on the new states {:.1}%, \
                 after training {:.1}% of all; loss {:.4}; {:.0} s",
                r.round,
                settings.states_per_round,
                if r.round == 0 { "teacher" } else { "student" },
                r.episodes,
                100.0 * r.success,
                100.0 * r.agreement_before,
                100.0 * r.agreement_after,
                r.loss,
                clock.elapsed().as_secs_f32()
            )
        },
    )?;
    let state =
        checkpoint::RunState { wall_s: clock.elapsed().as_secs_f64(), ..Default::default() };
    let online = student.valid();
    checkpoint::save(output, &config, &student, &online, &learner.optimizer, &state)?;
    let log = output.join("distill.json");
    let json = serde_json::json!({ "teacher": teacher, "init": init, "config": config_file, "settings": settings, "rounds": rounds });
    std::fs::write(&log, serde_json::to_string_pretty(&json)?)?;
    println!("wrote {} (train export {} -o MODEL.onnx)", output.display(), output.display());
    Ok(())
}
