//! The whole path on the real simulator with a tiny budget: train a few hundred steps on the
//! training map, export to ONNX, evaluate one trial through tract. What CI can afford.

use std::path::PathBuf;
use std::sync::Arc;

use burn::tensor::Device;
use depthnav_contract::ObservationSpec;
use depthnav_policy::QNetwork;
use sitl::world::World;
use train::config::Config;
use train::env::{Env, NavEnv};
use train::task::TaskConfig;
use train::{checkpoint, d3qn, eval, onnx};

fn map(name: &str) -> PathBuf {
    PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
        .join("../maps")
        .join(name)
}

#[test]
fn train_export_eval_on_the_simulator() {
    let dir = std::env::temp_dir().join(format!("train-smoke-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = Config {
        total_steps: 400,
        num_envs: 2,
        learning_starts: 100,
        buffer_size: 1_000,
        batch_size: 16,
        train_frequency: 4,
        eval_every: 200,
        eval_episodes: 1,
        task: TaskConfig { max_steps: 60, random_spawn_prob: 0.5, ..TaskConfig::default() },
        train_map: map("train.toml"),
        eval_maps: vec![map("map_a.toml")],
        ..Config::default()
    };
    let spec = ObservationSpec::DEFAULT;
    let world = Arc::new(World::load(&config.train_map).unwrap());
    let envs: Vec<NavEnv> =
        (0..2).map(|i| NavEnv::new(world.clone(), config.task, spec, i).unwrap()).collect();
    let eval_world = Arc::new(World::load(&config.eval_maps[0]).unwrap());
    let eval_task = TaskConfig { random_spawn_prob: 0.0, ..config.task };
    let eval_envs = vec![NavEnv::new(eval_world, eval_task, spec, 9).unwrap()];
    assert_eq!(envs[0].observation_len(), spec.observation_len());

    let summary = d3qn::train(&config, envs, eval_envs, &dir, None, false).unwrap();
    assert_eq!(summary.global_step, 400);
    assert!(summary.updates > 0 && summary.episodes > 0);

    let ckpt = dir.join("checkpoint");
    let net = checkpoint::load_net(&ckpt, "online", &config, &Device::flex()).unwrap();
    let model = dir.join("d3qn.onnx");
    onnx::export(&[net.weights(&config.net_shape())], &model).unwrap();
    let mut policy = eval::EvalPolicy::Onnx(QNetwork::load(&model, &spec).unwrap());
    let result =
        eval::evaluate_map(&mut policy, &map("map_a.toml"), 1, 30, 7, Default::default()).unwrap();
    assert_eq!(result.total, 1);
    let trial = &result.trials[0];
    assert!(trial.steps >= 1 && trial.steps <= 30);
    assert_eq!(trial.complete, trial.steps == 30 && trial.collision.is_none());
    assert_eq!(trial.path.len(), trial.steps + 1);
    eval::draw_trajectories(&map("map_a.toml"), &result, &dir.join("map_a.png")).unwrap();
    assert!(dir.join("map_a.png").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_reward_follows_the_lidar_on_the_simulator() {
    // Fly straight from the centre of the training map: every step pays +0.8 while the nearest
    // obstacle is at least 1.5 m away and −0.8 once it is nearer, until the collision pays −10.
    let world = Arc::new(World::load(&map("train.toml")).unwrap());
    let mut env =
        NavEnv::new(world.clone(), TaskConfig::default(), ObservationSpec::DEFAULT, 3).unwrap();
    let mut obs = vec![0.0; env.observation_len()];
    env.reset_at(world.map().spawn.position, 0.0, 3, &mut obs);
    assert!(obs.iter().all(|v| (0.0..=1.0).contains(v)));
    let mut rewards = Vec::new();
    loop {
        let out = env.step(2, &mut obs);
        rewards.push(out.reward);
        if out.terminated || out.truncated {
            break;
        }
    }
    for r in &rewards[..rewards.len() - 1] {
        assert!((r.abs() - 0.8).abs() < 1e-6, "reward {r}");
    }
    // Straight on for 500 steps (80 m) in a closed room always ends in something.
    assert!(env.stats().collision.is_some(), "flying straight on never hit anything");
    assert_eq!(*rewards.last().unwrap(), -10.0);
    assert!(
        rewards.iter().any(|&r| r < 0.0 && r > -1.0),
        "no turning-zone reward before the crash"
    );
}
