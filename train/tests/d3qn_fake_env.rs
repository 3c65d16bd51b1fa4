//! The D3QN loop on a tiny fake environment, where the right action is known: the learner must
//! find it, write its logs and checkpoint, and resume from the checkpoint.
//!
//! The fake world shows one of two pictures (all pixels 0.2 or all 0.9). On the bright one action
//! 2 pays 1, on the dark one action 7 does; everything else pays 0. Episodes last 8 steps and
//! the picture is redrawn at every step, so the optimal greedy policy is exactly "bright → 2,
//! dark → 7" whatever gamma is.

use burn::tensor::Device;
use depthnav_contract::ObservationSpec;
use depthnav_contract::action::argmax;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use train::checkpoint;
use train::config::Config;
use train::env::{Env, EpisodeStats, StepOutcome};
use train::net::observations_tensor;
use train::task::TaskConfig;
use train::{d3qn, learner};

struct TwoPictures {
    rng: ChaCha8Rng,
    bright: bool,
    stats: EpisodeStats,
    len: usize,
}

impl TwoPictures {
    fn new(seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            bright: false,
            stats: EpisodeStats::default(),
            len: 8,
        }
    }

    fn draw(&mut self, obs: &mut [f32]) {
        self.bright = self.rng.random::<bool>();
        obs.fill(if self.bright { 0.9 } else { 0.2 });
    }
}

impl Env for TwoPictures {
    fn observation_len(&self) -> usize {
        ObservationSpec::DEFAULT.observation_len()
    }

    fn reset(&mut self, _rng: &mut ChaCha8Rng, obs: &mut [f32]) {
        self.stats = EpisodeStats::default();
        self.draw(obs);
    }

    fn step(&mut self, action: usize, obs: &mut [f32]) -> StepOutcome {
        let right = if self.bright { 2 } else { 7 };
        let reward = if action == right { 1.0 } else { 0.0 };
        self.stats.steps += 1;
        self.stats.return_ += reward;
        self.draw(obs);
        StepOutcome { reward, terminated: false, truncated: self.stats.steps >= self.len }
    }

    fn stats(&self) -> &EpisodeStats {
        &self.stats
    }
}

/// burn's Flex backend keeps one random generator per process: tests that seed it and build
/// networks take turns, or their weights would depend on how the test threads interleave.
static FLEX_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn flex_rng() -> std::sync::MutexGuard<'static, ()> {
    FLEX_RNG.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn small_config(total_steps: usize) -> Config {
    Config {
        total_steps,
        num_envs: 2,
        learning_starts: 200,
        buffer_size: 5_000,
        batch_size: 32,
        train_frequency: 2,
        target_network_frequency: 200,
        learning_rate: 1e-3,
        gamma: 0.5,
        exploration_fraction: 0.5,
        end_e: 0.05,
        conv_channels: vec![4, 8, 8],
        hidden: 32,
        eval_every: 1_000,
        eval_episodes: 2,
        task: TaskConfig { max_steps: 8, ..TaskConfig::default() },
        checkpoint_every_s: 3600,
        ..Config::default()
    }
}

/// The checkpoint's greedy policy is "bright → 2, dark → 7", and the run's last evaluation
/// earned nearly all of the 8 reward an episode holds.
fn assert_greedy_is_optimal(ckpt: &std::path::Path, config: &Config, summary: &d3qn::Summary) {
    let device = Device::flex();
    let net = checkpoint::load_net(ckpt, "online", config, &device).unwrap();
    let shape = config.net_shape();
    for (pixel, right) in [(0.9f32, 2usize), (0.2, 7)] {
        let obs = vec![pixel; shape.input_len()];
        let q = net
            .forward(observations_tensor(&obs, 1, &shape, &device))
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        assert_eq!(argmax(&q), Some(right), "picture {pixel}: Q = {q:?}");
    }
    let greedy = summary.last_eval[0].mean_return;
    assert!(greedy > 7.0, "greedy return {greedy}");
}

#[test]
fn prioritised_replay_learns_the_right_action() {
    let _turn = flex_rng();
    let dir = std::env::temp_dir().join(format!("train-fake-per-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = Config { priority_alpha: 0.6, ..small_config(3_000) };
    let envs = vec![TwoPictures::new(1), TwoPictures::new(2)];
    let summary = d3qn::train(&config, envs, vec![TwoPictures::new(3)], &dir, None, false).unwrap();
    assert_greedy_is_optimal(&dir.join("checkpoint"), &config, &summary);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn learns_the_right_action_and_resumes() {
    let _turn = flex_rng();
    let dir = std::env::temp_dir().join(format!("train-fake-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = small_config(3_000);
    let envs = vec![TwoPictures::new(1), TwoPictures::new(2)];
    let summary = d3qn::train(&config, envs, vec![TwoPictures::new(3)], &dir, None, false).unwrap();
    assert_eq!(summary.global_step, 3_000);
    assert!(summary.updates > 1000, "{} updates", summary.updates);
    assert_eq!(summary.last_eval.len(), 1);
    for f in ["episodes.csv", "updates.csv", "eval.csv", "config.toml"] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }

    // The greedy policy of the checkpoint is the optimal one.
    let ckpt = dir.join("checkpoint");
    let (saved, state) = checkpoint::load_meta(&ckpt).unwrap();
    assert_eq!(saved, config);
    assert_eq!(state.global_step, 3_000);
    assert_greedy_is_optimal(&ckpt, &config, &summary);

    // Resume for 600 more steps: counters go on, the logs grow.
    let rows_before = std::fs::read_to_string(dir.join("episodes.csv")).unwrap().lines().count();
    let longer = Config { total_steps: 3_600, ..config };
    let resumed = d3qn::train(
        &longer,
        vec![TwoPictures::new(4), TwoPictures::new(5)],
        vec![],
        &dir,
        Some(&ckpt),
        false,
    )
    .unwrap();
    assert_eq!(resumed.global_step, 3_600);
    assert!(resumed.updates > summary.updates);
    assert!(resumed.episodes > summary.episodes);
    let rows_after = std::fs::read_to_string(dir.join("episodes.csv")).unwrap().lines().count();
    assert!(rows_after > rows_before);
    train::plot::draw_curves(&dir, &dir.join("curves.png")).unwrap();
    assert!(std::fs::metadata(dir.join("curves.png")).unwrap().len() > 10_000);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_damaged_checkpoint_is_a_clear_error() {
    let _turn = flex_rng();
    let dir = std::env::temp_dir().join(format!("train-badckpt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        checkpoint::load_meta(&dir).unwrap_err().to_string().contains("no checkpoint directory")
    );
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("config.toml"), Config::default().to_toml()).unwrap();
    std::fs::write(dir.join("state.json"), "{}").unwrap();
    std::fs::write(dir.join("online.bpk"), b"garbage").unwrap();
    let err =
        checkpoint::load_net(&dir, "online", &Config::default(), &Device::flex()).unwrap_err();
    assert!(err.to_string().contains("online.bpk"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// DQfD's large-margin term: on rows the teacher labelled the loss is the TD loss plus
/// `λ · mean(max_a [Q(s, a) + m·(a ≠ a_E)] − Q(s, a_E))`, computed here by hand from the network's
/// Q-values; without labelled rows it is the TD loss alone; and updates on labelled rows put the
/// teacher's action on top by about the margin. The rows here took another action than the
/// teacher's (a learner's own step, labelled as DAgger does): the term follows the label.
#[test]
fn the_large_margin_term_teaches_the_teachers_action() {
    let _turn = flex_rng();
    use burn::module::Module;
    use train::net::QNet;
    use train::replay::Batch;

    let config = Config {
        conv_channels: vec![4, 8, 8],
        hidden: 32,
        learning_rate: 1e-3,
        demo_margin: 0.8,
        demo_margin_weight: 1.0,
        ..Config::default()
    };
    let shape = config.net_shape();
    let device = Device::flex();
    device.seed(3);
    let ad_device = device.clone().autodiff();
    let online = QNet::new(&shape, &ad_device);
    let target = online.valid();
    let n = shape.input_len();
    let mut batch = Batch::new(8, n);
    batch.obs.fill(0.5);
    batch.next_obs.fill(0.5);
    batch.actions.fill(2);
    batch.discounts.fill(0.0);
    let first_obs = batch.obs[..n].to_vec();
    let q_of = |net: &QNet| -> Vec<f32> {
        net.forward(observations_tensor(&first_obs, 1, &shape, &device))
            .into_data()
            .try_to_vec::<f32>()
            .unwrap()
    };
    let q = q_of(&online.valid());
    let by_hand = q
        .iter()
        .enumerate()
        .map(|(a, &v)| v + if a == 4 { 0.0 } else { config.demo_margin })
        .fold(f32::NEG_INFINITY, f32::max)
        - q[4];

    let (mut td_learner, mut demo_learner) = (
        learner::Learner::new(&config, device.clone()),
        learner::Learner::new(&config, device.clone()),
    );
    let td_only =
        td_learner.update(online.clone(), &target, config.learning_rate, &mut batch, &config).1;
    batch.labels.fill(4);
    let (mut online, with_margin, _) =
        demo_learner.update(online, &target, config.learning_rate, &mut batch, &config);
    assert!(by_hand > 0.0, "a fresh network does not already lead by the margin: {q:?}");
    assert!(
        (with_margin - td_only - by_hand).abs() < 1e-4,
        "margin term {} vs {by_hand} by hand",
        with_margin - td_only
    );

    for _ in 0..300 {
        (online, _, _) =
            demo_learner.update(online, &target, config.learning_rate, &mut batch, &config);
    }
    let q = q_of(&online.valid());
    let best_other = q.iter().enumerate().filter(|(a, _)| *a != 4).map(|(_, &v)| v);
    let lead = q[4] - best_other.fold(f32::NEG_INFINITY, f32::max);
    assert_eq!(argmax(&q), Some(4), "{q:?}");
    assert!(lead > 0.5, "the demonstrated action leads by {lead}: {q:?}");
}

#[test]
fn distillation_teaches_the_teachers_q_values() {
    use train::distill::{DistillConfig, distill};
    let _flex = flex_rng();
    let config = small_config(0);
    let shape = config.net_shape();
    let device = Device::flex();
    // The teacher: a network of its own, run through tract from its ONNX file as `train distill`
    // runs an ensemble.
    device.seed(3);
    let teacher_net = train::net::QNet::new(&shape, &device);
    let dir = std::env::temp_dir().join(format!("train-distill-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("teacher.onnx");
    train::onnx::export(&[teacher_net.weights(&shape)], &path).unwrap();
    let mut teacher = depthnav_policy::QNetwork::load(&path, &ObservationSpec::DEFAULT).unwrap();

    device.seed(4);
    let mut learner = learner::Learner::new(&config, device.clone());
    let student = train::net::QNet::new(&shape, learner.ad_device());
    let mut envs: Vec<TwoPictures> = (0..2).map(TwoPictures::new).collect();
    let settings = DistillConfig {
        rounds: 2,
        states_per_round: 256,
        epsilon: 0.1,
        epochs: 8,
        batch_size: 32,
        temperature: 0.0,
        learning_rate: 1e-3,
        seed: 5,
        privileged: false,
    };
    let mut seen = Vec::new();
    let (student, rounds) =
        distill(&settings, &mut teacher, student, &shape, &mut learner, &mut envs, 8, |r| {
            seen.push(r.round)
        })
        .unwrap();
    assert_eq!(seen, [0, 1], "every round reported as it ends");
    assert_eq!(rounds[1].agreement_after, 1.0, "{rounds:?}");
    assert!(rounds[1].loss < rounds[0].loss, "{rounds:?}");
    use burn::module::Module;
    let student = student.valid();
    for level in [0.2f32, 0.9] {
        let obs = vec![level; shape.input_len()];
        let want = teacher.q_values(&obs).unwrap();
        let got = student.forward(observations_tensor(&obs, 1, &shape, &device));
        let got = got.into_data().try_to_vec::<f32>().unwrap();
        let worst = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(worst < 0.05, "picture {level}: student {got:?}, teacher {want:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// [`TwoPictures`] behind a covered lens: every observation is one grey level, and only the clean
/// twin shows the picture.
struct Covered(TwoPictures, Vec<f32>);

impl Env for Covered {
    fn observation_len(&self) -> usize {
        self.0.observation_len()
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng, obs: &mut [f32]) {
        self.0.reset(rng, &mut self.1);
        obs.fill(0.5);
    }

    fn step(&mut self, action: usize, obs: &mut [f32]) -> StepOutcome {
        let outcome = self.0.step(action, &mut self.1);
        obs.fill(0.5);
        outcome
    }

    fn stats(&self) -> &EpisodeStats {
        self.0.stats()
    }

    fn clean_observation(&self, obs: &mut [f32]) -> bool {
        obs.copy_from_slice(&self.1);
        true
    }
}

#[test]
fn a_privileged_teacher_labels_the_clean_twin_and_the_student_keeps_what_it_saw() {
    use train::distill::{Dataset, collect};
    let _flex = flex_rng();
    let shape = small_config(0).net_shape();
    let device = Device::flex();
    device.seed(6);
    let teacher_net = train::net::QNet::new(&shape, &device);
    let dir = std::env::temp_dir().join(format!("train-privileged-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("teacher.onnx");
    train::onnx::export(&[teacher_net.weights(&shape)], &path).unwrap();
    let mut teacher = depthnav_policy::QNetwork::load(&path, &ObservationSpec::DEFAULT).unwrap();
    let len = ObservationSpec::DEFAULT.observation_len();
    let q_of = |teacher: &mut depthnav_policy::QNetwork, level: f32| {
        teacher.q_values(&vec![level; len]).unwrap()
    };
    let (dark, bright, grey) =
        (q_of(&mut teacher, 0.2), q_of(&mut teacher, 0.9), q_of(&mut teacher, 0.5));
    let run = |teacher: &mut depthnav_policy::QNetwork, privileged: bool| {
        let mut envs: Vec<Covered> =
            (0..2).map(|i| Covered(TwoPictures::new(i), vec![0.0; len])).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut data = Dataset::default();
        collect(&mut envs, teacher, None, 64, 0.1, privileged, 8, &mut rng, &mut data).unwrap();
        data
    };
    let data = run(&mut teacher, true);
    assert_eq!(data.len(), 64);
    assert!(data.obs.iter().all(|&x| x == 0.5), "the student learns from what the camera gave");
    let rows: Vec<&[f32]> = data.q.chunks(depthnav_contract::NUM_ACTIONS).collect();
    assert!(
        rows.iter().all(|q| *q == &dark[..] || *q == &bright[..]),
        "labels from the clean twin"
    );
    assert!(rows.contains(&&dark[..]) && rows.contains(&&bright[..]), "both pictures labelled");
    let plain = run(&mut teacher, false);
    assert!(
        plain.q.chunks(depthnav_contract::NUM_ACTIONS).all(|q| q == &grey[..]),
        "without: labels of the grey frame"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
