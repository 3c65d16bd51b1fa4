//! DQfD's demonstrations (Hester et al., 2018): who teaches a run ([`Tutor`]: the reactive
//! baseline or the privileged planner) and its flights in the training worlds, as n-step
//! transitions labelled with the teacher's action; the same teacher labels the learner's own
//! steps with `label_own_steps` (DAgger's labels).

use std::time::Instant;

use depthnav_contract::ObservationSpec;
use depthnav_contract::action::argmax;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::config::{Config, Teacher};
use crate::env::Env;
use crate::oracle::Oracle;
use crate::reactive::{Reactive, ReactiveParams};
use crate::replay::{NStepQueue, ReplayBuffer};

/// Mixed into the seed of the demonstrations, so a resumed run flies the same ones.
const DEMO_SEED: u64 = 0xDE40;

/// The teacher of a DQfD run, as it was when the run began.
pub enum Tutor {
    /// The reactive baseline with the run's `demo_expert` constants.
    Reactive(Reactive),
    /// The privileged planner.
    Oracle(Oracle),
}

impl Tutor {
    /// The run's teacher.
    pub fn of(config: &Config) -> Self {
        match config.teacher {
            Teacher::Reactive => {
                let params =
                    ReactiveParams::from_slice(&config.demo_expert).expect("validated config");
                Self::Reactive(Reactive::with_params(ObservationSpec::DEFAULT, params))
            }
            Teacher::Oracle => Self::Oracle(Oracle::new(config.oracle)),
        }
    }

    /// The teacher's action in `env`, whose observation is `obs`.
    pub fn action<E: Env>(&self, env: &mut E, obs: &[f32]) -> usize {
        let scores = match self {
            Self::Reactive(r) => r.scores(obs),
            Self::Oracle(o) => {
                env.oracle_scores(o).expect("the oracle teaches in the simulator (NavEnv) only")
            }
        };
        argmax(&scores).unwrap_or(0)
    }
}

/// The teacher's flights for DQfD: `config.demo_episodes` episodes in `envs` (the training
/// worlds, taken in turn), as n-step transitions like the agent's, each labelled with its own
/// action. Returns the buffer and the share of episodes that reached the step limit.
pub fn collect_demonstrations<E: Env>(envs: &mut [E], config: &Config) -> (ReplayBuffer, f32) {
    let tutor = Tutor::of(config);
    let obs_len = envs[0].observation_len();
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed ^ DEMO_SEED);
    let mut demos =
        ReplayBuffer::new((config.demo_episodes * config.task.max_steps).max(1), obs_len);
    let mut queue = NStepQueue::new(config.n_step, config.gamma);
    let (mut obs, mut next) = (vec![0.0; obs_len], vec![0.0; obs_len]);
    let mut successes = 0;
    for episode in 0..config.demo_episodes {
        let env = &mut envs[episode % envs.len()];
        env.reset(&mut rng, &mut obs);
        loop {
            let action = tutor.action(env, &obs);
            let out = env.step(action, &mut next);
            queue.push_labelled(
                &mut demos,
                &obs,
                action,
                Some(action),
                out.reward,
                &next,
                out.terminated,
                out.truncated,
            );
            std::mem::swap(&mut obs, &mut next);
            if out.terminated || out.truncated {
                successes += out.truncated as usize;
                break;
            }
        }
    }
    (demos, successes as f32 / config.demo_episodes.max(1) as f32)
}

/// The teacher's demonstrations ([`collect_demonstrations`]), with a line saying what they are.
pub fn demonstrations<E: Env>(envs: &mut [E], config: &Config) -> ReplayBuffer {
    let clock = Instant::now();
    let (demos, success) = collect_demonstrations(envs, config);
    println!(
        "demonstrations: {} episodes of the {} teacher, {} transitions, {:.0}% complete, {:.1} s",
        config.demo_episodes,
        config.teacher,
        demos.len(),
        100.0 * success,
        clock.elapsed().as_secs_f32()
    );
    demos
}
