//! `train`: the D3QN trainer's command line.
//!
//! - `train run [--config FILE] [--resume CHECKPOINT] [flags]`: trains, with live figures,
//!   periodic evaluation, checkpoints, CSV logs and `curves.png`.
//! - `train export CHECKPOINT -o models/d3qn.onnx`: writes the ONNX policy.
//! - `train eval --model models/d3qn.onnx [--maps …] [--trials 20] [--seed S]`: the paper's Table 1;
//!   `--shard I/N` flies one share of the trials, `train eval-merge` joins the shares ([`shard`]).
//! - `train bench`: env steps/s, updates/s, wall time per 100k env steps.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use burn::module::Module;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use depthnav_contract::{NUM_ACTIONS, ObservationSpec};
use depthnav_policy::QNetwork;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sitl::sensors::InvalidPixels;
use sitl::world::World;
use train::config::Config;
use train::env::{Env, NavEnv, Timing};
use train::net::{QNet, observations_tensor};
use train::{checkpoint, d3qn, eval, onnx, plot, replay};

mod shard;

#[derive(Parser)]
#[command(name = "train", about = "D3QN trainer, ONNX export and evaluation for depthnav")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train a policy.
    Run {
        /// TOML file of config fields; flags given on the command line win over it.
        #[arg(long = "config")]
        config_file: Option<PathBuf>,
        /// Continue the run whose checkpoint directory this is (its config is used; only
        /// `--total-steps`, `--eval-every` and `--eval-episodes` on the command line change it).
        #[arg(long)]
        resume: Option<PathBuf>,
        /// No progress bar (logs only).
        #[arg(long)]
        quiet: bool,
        #[command(flatten)]
        config: Box<Config>,
    },
    /// Write a checkpoint's online network as ONNX.
    Export {
        /// Checkpoint directory (`runs/NAME/checkpoint`); several make one model whose Q-values
        /// are the mean of theirs (an ensemble of the same architecture).
        checkpoints: Vec<PathBuf>,
        /// Export freshly initialised networks with these seeds instead of checkpoints (tests;
        /// comma-separated, several make an ensemble).
        #[arg(long, value_delimiter = ',', conflicts_with = "checkpoints")]
        random_init: Vec<u64>,
        /// The ONNX file to write.
        #[arg(short, long)]
        output: PathBuf,
        /// Average the checkpoints' weights into one network (stochastic weight averaging,
        /// Izmailov et al. 2018) instead of averaging their Q-values in an ensemble: the
        /// snapshots of one run's tail lie close enough for their mean to be a network itself.
        #[arg(long, requires = "checkpoints")]
        average: bool,
        /// Also write a JSON of random inputs and the trainer's Q-values for them.
        #[arg(long)]
        golden: Option<PathBuf>,
    },
    /// Evaluate an ONNX policy: the paper's Table 1 on our maps.
    Eval {
        /// The ONNX model.
        #[arg(long, required_unless_present = "policy")]
        model: Option<PathBuf>,
        /// Fly a built-in policy instead of a model: `reactive`, the classical baseline, or
        /// `oracle`, the privileged planner that sees the map (a teacher, not flyable).
        #[arg(long, conflicts_with = "model", value_parser = ["reactive", "oracle"])]
        policy: Option<String>,
        /// Maps, comma-separated.
        #[arg(long, value_delimiter = ',', default_values = ["maps/train.toml", "maps/map_a.toml", "maps/map_b.toml", "maps/map_c.toml"])]
        maps: Vec<PathBuf>,
        /// Trials per map, each with a random heading.
        #[arg(long, default_value_t = 20)]
        trials: usize,
        /// Seed of the headings.
        #[arg(long, default_value_t = 7)]
        seed: u64,
        /// Steps of a complete trial.
        #[arg(long, default_value_t = 500)]
        max_steps: usize,
        /// Directory for `eval.json` and one trajectory PNG per map.
        #[arg(long, default_value = "runs/eval")]
        out: PathBuf,
        /// Draw invalid pixels into the camera's frames, `PIXEL_MAX,BLOB,BAND,BLANK` (the
        /// training augmentation's four settings); default a clean camera.
        #[arg(long, value_delimiter = ',')]
        invalid: Option<Vec<f32>>,
        /// Fly with randomised timing, `FRAME_AGE_MAX_S,CONTROL_DELAY_MAX_S` (drawn per step, as
        /// the training's `frame_age_max_s`, `control_delay_max_s`); default the nominal timing.
        #[arg(long, value_delimiter = ',')]
        timing: Option<Vec<f32>>,
        /// Fly only shard I of N (0-based): the trials whose number, map-major (map k, trial t →
        /// k × trials + t), is I modulo N, exactly as the whole evaluation flies them. Join the
        /// shards' directories with `train eval-merge`.
        #[arg(long, value_name = "I/N")]
        shard: Option<shard::Shard>,
    },
    /// Join the `eval.json` of every shard of one `train eval --shard I/N` split into the
    /// `eval.json` and `table.md` the whole evaluation writes (no trajectory PNGs).
    EvalMerge {
        /// Where the merged files go; without it, the first directory given is the output.
        #[arg(long)]
        out: Option<PathBuf>,
        /// The shards' `--out` directories (after the output, without `--out`).
        #[arg(required = true, value_name = "DIR")]
        dirs: Vec<PathBuf>,
    },
    /// Teach one network an ensemble's Q-values (policy distillation with DAgger rounds), in the
    /// worlds of a training config; writes a checkpoint directory for `train export`.
    Distill {
        /// The teacher: an ONNX model, usually an ensemble written by `train export A B …`.
        #[arg(long)]
        teacher: PathBuf,
        /// Checkpoints whose weights, averaged, start the student (`train export --average`'s
        /// mean); none: a fresh network of the config's shape from `--distill-seed`.
        #[arg(long, value_delimiter = ',')]
        init: Vec<PathBuf>,
        /// The training config whose worlds the states come from (task, map, rooms, camera).
        #[arg(long = "config")]
        config_file: PathBuf,
        #[command(flatten)]
        distill: train::distill::DistillConfig,
        /// The checkpoint directory to write.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Draw a run's `curves.png` from its CSV logs (also done at the end of `run`).
    Curves {
        /// The run directory (`runs/NAME`).
        run_dir: PathBuf,
    },
    /// Measure env steps/s, forward passes and gradient updates/s.
    Bench {
        /// Map to step.
        #[arg(long, default_value = "maps/train.toml")]
        map: PathBuf,
        /// Environment steps timed per measurement.
        #[arg(long, default_value_t = 2000)]
        env_steps: usize,
        /// Gradient updates timed.
        #[arg(long, default_value_t = 50)]
        updates: usize,
        /// Training config whose network, batch and worlds are measured (defaults otherwise).
        #[arg(long = "config")]
        config_file: Option<PathBuf>,
    },
}

/// `--invalid PIXEL_MAX,BLOB,BAND,BLANK`: four shares in [0, 1].
fn invalid_pixels(v: &[f32]) -> Result<InvalidPixels, String> {
    match *v {
        [pixel_max, blob_prob, band_prob, blank_prob]
            if v.iter().all(|p| (0.0..=1.0).contains(p)) =>
        {
            Ok(InvalidPixels { pixel_max, blob_prob, band_prob, blank_prob })
        }
        _ => {
            Err(format!("--invalid takes PIXEL_MAX,BLOB,BAND,BLANK, four shares in [0, 1]: {v:?}"))
        }
    }
}

/// `--timing FRAME_AGE_MAX_S,CONTROL_DELAY_MAX_S`: two non-negative times that fit in a step.
fn timing_of(v: &[f32]) -> Result<Timing, String> {
    match *v {
        [frame_age_max_s, control_delay_max_s] => Some(Timing { frame_age_max_s, control_delay_max_s }),
        _ => None,
    }
    .filter(Timing::fits)
    .ok_or_else(|| {
        format!(
            "--timing takes FRAME_AGE_MAX_S,CONTROL_DELAY_MAX_S, two times ≥ 0 s that fit in one 0.2 s step together: {v:?}"
        )
    })
}

fn main() -> ExitCode {
    let matches = Cli::command().get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    let run_matches = matches.subcommand_matches("run");
    let result = match cli.command {
        Command::Run { config_file, resume, quiet, config } => {
            run(*config, config_file, resume, quiet, run_matches.expect("run subcommand"))
        }
        Command::Export { checkpoints, random_init, output, average, golden } => {
            export(&checkpoints, &random_init, &output, average, golden)
        }
        Command::Eval {
            model,
            policy,
            maps,
            trials,
            seed,
            max_steps,
            out,
            invalid,
            timing,
            shard,
        } => {
            let invalid = invalid.as_deref().map_or(Ok(InvalidPixels::default()), invalid_pixels);
            let timing = timing.as_deref().map_or(Ok(Timing::default()), timing_of);
            match (invalid, timing) {
                (Ok(invalid), Ok(timing)) => evaluate(
                    model.as_deref(),
                    policy.as_deref(),
                    &maps,
                    trials,
                    seed,
                    max_steps,
                    &out,
                    eval::Conditions { invalid, timing },
                    shard,
                ),
                (Err(e), _) | (_, Err(e)) => Err(e.into()),
            }
        }
        Command::EvalMerge { out, mut dirs } => {
            let out = out.unwrap_or_else(|| dirs.remove(0));
            if dirs.is_empty() {
                Err("eval-merge: no shard directories after the output".into())
            } else {
                shard::merge_dirs(&out, &dirs).map_err(Into::into)
            }
        }
        Command::Distill { teacher, init, config_file, distill, output } => {
            distill_into(&teacher, &init, &config_file, &distill, &output)
        }
        Command::Curves { run_dir } => {
            let out = run_dir.join("curves.png");
            plot::draw_curves(&run_dir, &out)
                .map(|()| println!("wrote {}", out.display()))
                .map_err(Into::into)
        }
        Command::Bench { map, env_steps, updates, config_file } => {
            bench(&map, env_steps, updates, config_file)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

type AnyError = Box<dyn std::error::Error>;

fn load_world(path: &Path) -> Result<Arc<World>, AnyError> {
    Ok(Arc::new(train::env::load_world(path).map_err(|e| format!("{}: {e}", path.display()))?))
}

fn make_envs(config: &Config) -> Result<(Vec<NavEnv>, Vec<NavEnv>), AnyError> {
    let spec = ObservationSpec::DEFAULT;
    let world = load_world(&config.train_map)?;
    let envs = (0..config.num_envs)
        .map(|i| NavEnv::new(world.clone(), config.task(), spec, config.seed + i as u64))
        .collect::<Result<Vec<_>, _>>()?;
    // The periodic evaluation (and so `checkpoint_best`) flies the clean camera and the nominal
    // timing that maps a–c and the validation suite are reported with.
    let eval_task = train::env::TaskConfig {
        random_spawn_prob: 0.0,
        room_prob: 0.0,
        invalid: Default::default(),
        timing: Default::default(),
        ..config.task()
    };
    let eval_envs = config
        .eval_maps
        .iter()
        .map(|p| Ok(NavEnv::new(load_world(p)?, eval_task, spec, config.seed)?))
        .collect::<Result<Vec<_>, AnyError>>()?;
    Ok((envs, eval_envs))
}

fn run(
    config: Config,
    config_file: Option<PathBuf>,
    resume: Option<PathBuf>,
    quiet: bool,
    matches: &clap::ArgMatches,
) -> Result<(), AnyError> {
    let (config, run_dir) = match &resume {
        Some(dir) => {
            let (mut saved, state) = checkpoint::load_meta(dir)?;
            // A resumed run may go on longer and evaluate differently; it learns as before.
            let given =
                |id: &str| matches.value_source(id) == Some(clap::parser::ValueSource::CommandLine);
            if given("total_steps") {
                saved.total_steps = config.total_steps;
            }
            if given("eval_every") {
                saved.eval_every = config.eval_every;
            }
            if given("eval_episodes") {
                saved.eval_episodes = config.eval_episodes;
            }
            let config = saved;
            let run_dir = dir.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."));
            println!(
                "resuming {} at step {} ({} episodes)",
                run_dir.display(),
                state.global_step,
                state.episodes
            );
            (config, run_dir)
        }
        None => {
            let config = match &config_file {
                Some(f) => config.with_file(f, matches)?,
                None => {
                    config.validate()?;
                    config
                }
            };
            let stamp =
                SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
            let name = format!("{}__{}__{}", config.exp_name, config.seed, stamp);
            (config.clone(), config.runs_dir.join(name))
        }
    };
    // Hyperparameters first, as CleanRL logs them.
    println!(
        "run directory: {}\n--- config ---\n{}--------------",
        run_dir.display(),
        config.to_toml()
    );
    let shape = config.net_shape();
    println!("network: {:?}, {} MACs per observation", shape, shape.macs());
    let (envs, eval_envs) = make_envs(&config)?;
    let summary = d3qn::train(&config, envs, eval_envs, &run_dir, resume.as_deref(), !quiet)?;
    let curves = run_dir.join("curves.png");
    plot::draw_curves(&run_dir, &curves)?;
    let summary_path = run_dir.join("summary.json");
    std::fs::write(&summary_path, serde_json::to_string_pretty(&summary)?)?;
    println!(
        "done: {} steps, {} episodes, {} updates in {:.0} s; checkpoint {}, curves {}",
        summary.global_step,
        summary.episodes,
        summary.updates,
        summary.wall_s,
        run_dir.join("checkpoint").display(),
        curves.display()
    );
    for p in &summary.last_eval {
        println!(
            "last eval on {}: success {:.0}%, mean steps {:.0}",
            config.eval_maps[p.map].display(),
            100.0 * p.success_rate,
            p.mean_steps
        );
    }
    Ok(())
}

fn export(
    checkpoints: &[PathBuf],
    random_init: &[u64],
    output: &Path,
    average: bool,
    golden: Option<PathBuf>,
) -> Result<(), AnyError> {
    let device = burn::tensor::Device::flex();
    let mut members = Vec::new();
    for dir in checkpoints {
        let (config, state) = checkpoint::load_meta(dir)?;
        println!(
            "checkpoint {} at step {} ({} updates)",
            dir.display(),
            state.global_step,
            state.updates
        );
        let net = checkpoint::load_net(dir, "online", &config, &device)?;
        members.push((config.net_shape(), net));
    }
    for &seed in random_init {
        let shape = Config::default().net_shape();
        device.seed(seed);
        members.push((shape, QNet::new(&shape, &device)));
    }
    let Some(&(shape, _)) = members.first() else {
        return Err("give CHECKPOINT directories or --random-init SEED[,SEED…]".into());
    };
    if let Some((other, _)) = members.iter().find(|(s, _)| *s != shape) {
        return Err(format!("an ensemble needs one architecture: {shape:?} and {other:?}").into());
    }
    if average {
        let averaged = QNet::mean_of(members.iter().map(|(_, net)| net)).expect("members");
        println!("averaged the weights of {} checkpoints into one network", members.len());
        members = vec![(shape, averaged)];
    }
    let weights: Vec<_> = members.iter().map(|(_, net)| net.weights(&shape)).collect();
    onnx::export(&weights, output).map_err(|e| format!("writing {}: {e}", output.display()))?;
    println!(
        "wrote {} ({} network{}; input depth [N,{},{},{}], output q [N,{NUM_ACTIONS}])",
        output.display(),
        members.len(),
        if members.len() == 1 { "" } else { "s, Q averaged" },
        shape.in_channels,
        shape.height,
        shape.width
    );
    if let Some(golden) = golden {
        let n = 4;
        let mut rng = ChaCha8Rng::seed_from_u64(0x601d);
        let input: Vec<f32> = (0..n * shape.input_len()).map(|_| rng.random::<f32>()).collect();
        // The members' mean, as the ensemble's Mean node computes it.
        let mut q = vec![0.0f32; n * NUM_ACTIONS];
        for (_, net) in &members {
            let member = net.forward(observations_tensor(&input, n, &shape, &device));
            let member = member.into_data().try_to_vec::<f32>().map_err(|e| format!("{e:?}"))?;
            for (sum, x) in q.iter_mut().zip(member) {
                *sum += x / members.len() as f32;
            }
        }
        let json = serde_json::json!({
            "input_shape": [n, shape.in_channels, shape.height, shape.width],
            "input": input,
            "q_shape": [n, NUM_ACTIONS],
            "q": q,
        });
        std::fs::write(&golden, json.to_string())
            .map_err(|e| format!("writing {}: {e}", golden.display()))?;
        println!("wrote {}", golden.display());
    }
    Ok(())
}

fn distill_into(
    teacher: &Path,
    init: &[PathBuf],
    config_file: &Path,
    settings: &train::distill::DistillConfig,
    output: &Path,
) -> Result<(), AnyError> {
    let config = Config::from_toml_file(config_file)?;
    let shape = config.net_shape();
    let mut teacher_net = QNetwork::load(teacher, &ObservationSpec::DEFAULT)
        .map_err(|e| format!("{}: {e}", teacher.display()))?;
    let device = burn::tensor::Device::flex();
    device.seed(settings.seed);
    let mut learner = train::d3qn::Learner::new(&config, device.clone());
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
    let world = load_world(&config.train_map)?;
    let mut envs = (0..config.num_envs)
        .map(|i| {
            NavEnv::new(
                world.clone(),
                config.task(),
                ObservationSpec::DEFAULT,
                settings.seed + i as u64,
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    println!(
        "distilling {} into one network ({}) in {}'s worlds: {} rounds of {} states",
        teacher.display(),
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
    let (student, rounds) = train::distill::distill(
        settings,
        &mut teacher_net,
        student,
        &shape,
        &mut learner,
        &mut envs,
        config.max_steps,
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

#[allow(clippy::too_many_arguments)]
fn evaluate(
    model: Option<&Path>,
    builtin: Option<&str>,
    maps: &[PathBuf],
    trials: usize,
    seed: u64,
    max_steps: usize,
    out: &Path,
    conditions: eval::Conditions,
    shard: Option<shard::Shard>,
) -> Result<(), AnyError> {
    let eval::Conditions { invalid, timing } = conditions;
    let (mut policy, label) = match (builtin, model) {
        (Some("oracle"), _) => {
            (eval::EvalPolicy::Oracle(train::oracle::Oracle::default()), "oracle".to_string())
        }
        (Some(_), _) | (None, None) => (
            eval::EvalPolicy::Reactive(train::reactive::Reactive::new(ObservationSpec::DEFAULT)),
            "reactive".to_string(),
        ),
        (None, Some(path)) => (
            eval::EvalPolicy::Onnx(QNetwork::load(path, &ObservationSpec::DEFAULT)?),
            path.display().to_string(),
        ),
    };
    std::fs::create_dir_all(out).map_err(|e| format!("creating {}: {e}", out.display()))?;
    if let Some(s) = shard {
        println!("shard {s}: trials k × {trials} + t ≡ {} (mod {})", s.index, s.count);
    }
    let started = Instant::now();
    let mut results = Vec::new();
    for (k, map) in maps.iter().enumerate() {
        let starts = eval::trial_starts(seed, trials)
            .into_iter()
            .filter(|t| shard.is_none_or(|s| s.flies(k, t.index, trials)));
        let r = eval::fly_trials(&mut policy, map, starts, max_steps, conditions)?;
        // Named after the map (`room-7` for `room:7`), a name safe in any file system.
        let png = out.join(format!("{}.png", r.name));
        eval::draw_trajectories(map, &r, &png)?;
        println!(
            "{}: {}/{} complete, {:.0} average steps -> {}",
            r.name,
            r.complete,
            r.total,
            r.average_steps,
            png.display()
        );
        if let Some(yaw) = r.map_yaw_deg {
            println!(
                "  note: {} sets yaw_deg {yaw:.0}; as in the paper, each trial draws its own heading",
                map.display()
            );
        }
        results.push(r);
    }
    let report = shard::Report {
        model: label,
        trials,
        seed,
        max_steps,
        invalid_pixels: if invalid.any() {
            format!(
                "{},{},{},{}",
                invalid.pixel_max, invalid.blob_prob, invalid.band_prob, invalid.blank_prob
            )
        } else {
            "off".into()
        },
        timing: if timing.any() {
            format!("{},{}", timing.frame_age_max_s, timing.control_delay_max_s)
        } else {
            "off".into()
        },
        wall_s: started.elapsed().as_secs_f64(),
        wall_s_note: None,
        shard,
        maps: results,
    };
    let table = shard::write(&report, out)?;
    println!("\n{table}");
    println!(
        "wrote {} in {:.1} s",
        out.join("eval.json").display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn bench(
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
    let world = load_world(map)?;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let shape = config.net_shape();
    println!("network {:?}: {} MACs per observation", shape, shape.macs());

    // Env steps, random actions, one world and `num_envs` worlds stepped in turn.
    let mut results = Vec::new();
    for worlds in [1, config.num_envs] {
        let mut envs: Vec<NavEnv> = (0..worlds)
            .map(|i| NavEnv::new(world.clone(), config.task(), spec, i as u64))
            .collect::<Result<_, _>>()?;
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
    let mut learner = d3qn::Learner::new(&config, device.clone());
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
        (online, _, _) = learner.update(online, &target, config.learning_rate, &batch, &config);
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
