//! `train bench`: what a training run's wall time is made of: environment steps per second (one
//! world and `num_envs` worlds), the acting forward pass, the gradient update, and the wall time
//! per 100k environment steps they add up to.

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::module::Module;
use depthnav_contract::{NUM_ACTIONS, ObservationSpec};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::Config;
use crate::env::{Env, NavEnv, open_world};
use crate::net::{QNet, observations_tensor};
use crate::{AnyError, learner, replay};

/// Measures on `map` with `config_file`'s network, batch and worlds (the defaults without) and
/// prints a line per figure.
pub fn run(
    map: &Path,
    env_steps: usize,
    updates: usize,
    config_file: Option<PathBuf>,
) -> Result<(), AnyError> {
    let config = match config_file {
        Some(f) => Config::from_toml_file(&f)?,
        None => Config::default(),
    };
    let spec = ObservationSpec::DEFAULT;
    let world = open_world(map)?;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let shape = config.net_shape();
    println!("network {:?}: {} MACs per observation", shape, shape.macs());

    // Env steps, random actions, one world and `num_envs` worlds stepped in turn.
    let mut results = Vec::new();
    for worlds in [1, config.num_envs] {
        let mut envs = NavEnv::worlds(&world, config.task, worlds, 0)?;
        let mut obs = vec![0.0; spec.observation_len()];
        for env in &mut envs {
            env.reset(&mut rng, &mut obs);
        }
        let t = Instant::now();
        for i in 0..env_steps {
            let env = &mut envs[i % worlds];
            let out = env.step(rng.random_range(0..NUM_ACTIONS), &mut obs);
            if out.terminated || out.truncated {
                env.reset(&mut rng, &mut obs);
            }
        }
        let sps = env_steps as f64 / t.elapsed().as_secs_f64();
        println!(
            "env steps/s, {worlds} world(s): {sps:.0} ({:.0} µs a step, resets included)",
            1e6 / sps
        );
        results.push(sps);
    }

    // Acting: one forward pass for all worlds.
    let device = burn::tensor::Device::flex();
    let ad = device.clone().autodiff();
    let online = QNet::new(&shape, &ad);
    let n = config.num_envs;
    let obs: Vec<f32> = (0..n * shape.input_len()).map(|_| rng.random::<f32>()).collect();
    let reps = 200;
    let t = Instant::now();
    for _ in 0..reps {
        let q = online.valid().forward(observations_tensor(&obs, n, &shape, &device));
        std::hint::black_box(q.into_data());
    }
    let act_s = t.elapsed().as_secs_f64() / reps as f64;
    println!("acting forward, batch {n}: {:.2} ms", act_s * 1e3);

    // Gradient updates.
    let mut learner = learner::Learner::new(&config, device.clone());
    let mut replay = replay::ReplayBuffer::new(1000, shape.input_len());
    for _ in 0..1000 {
        let o: Vec<f32> = (0..shape.input_len()).map(|_| rng.random::<f32>()).collect();
        replay.push(&o, rng.random_range(0..NUM_ACTIONS), rng.random(), &o, 0.99);
    }
    let mut batch = replay::Batch::new(config.batch_size, shape.input_len());
    let target = online.valid();
    let mut online = online;
    let mut timed = 0.0;
    for i in 0..updates + 3 {
        replay.sample(&mut rng, &mut batch);
        let t = Instant::now();
        (online, _, _) = learner.update(online, &target, config.learning_rate, &mut batch, &config);
        if i >= 3 {
            timed += t.elapsed().as_secs_f64(); // the first updates warm caches up
        }
    }
    let update_s = timed / updates as f64;
    println!(
        "gradient update, batch {}: {:.1} ms ({:.1} updates/s)",
        config.batch_size,
        update_s * 1e3,
        1.0 / update_s
    );

    let env_s = 1.0 / results[1];
    let per_100k = 100_000.0 * (env_s + act_s / n as f64)
        + 100_000.0 / config.train_frequency as f64 * update_s;
    println!(
        "wall per 100k env steps ({} worlds, one update per {} steps): {:.0} s = {:.1} min",
        n,
        config.train_frequency,
        per_100k,
        per_100k / 60.0
    );
    Ok(())
}
