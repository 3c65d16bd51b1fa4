//! `train`: the D3QN trainer's command line.
//!
//! - `train run [--config FILE] [--resume CHECKPOINT] [flags]`: trains, with live figures,
//!   periodic evaluation, checkpoints, CSV logs and `curves.png`.
//! - `train export CHECKPOINT -o models/d3qn.onnx`: writes the ONNX policy.
//! - `train eval --model models/d3qn.onnx [--maps …] [--trials 20] [--seed S]`: the paper's Table 1;
//!   `--shard I/N` flies one share of the trials, `train eval-merge` joins the shares ([`shard`]).
//! - `train bench`: env steps/s, updates/s, wall time per 100k env steps.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use sitl::sensors::InvalidPixels;
use train::config::Config;
use train::eval::shard::{self, Shard};
use train::task::Timing;
use train::{bench, distill, eval, export, plot, run};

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
        /// Hold each step's velocity in the world frame, along the heading the setpoint arrives
        /// at, as ArduCopter's GUIDED holds a body-frame setpoint (default: the velocity turns
        /// with the heading, the paper's simulator); with a rate, the setpoint arrives again that
        /// many times a second (the companion's resends: 15).
        #[arg(long, value_name = "RESEND_HZ", num_args = 0..=1, default_missing_value = "0")]
        guided_velocity: Option<f32>,
        /// With `--guided-velocity`: each setpoint also carries the turn's centripetal
        /// acceleration, which GUIDED feeds forward and moves the held velocity on by (the
        /// companion's `accel_feedforward`, on by default).
        #[arg(long, requires = "guided_velocity")]
        guided_accel: bool,
        /// Fly only shard I of N (0-based): the trials whose number, map-major (map k, trial t →
        /// k × trials + t), is I modulo N, exactly as the whole evaluation flies them. Join the
        /// shards' directories with `train eval-merge`.
        #[arg(long, value_name = "I/N")]
        shard: Option<Shard>,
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
        distill: distill::DistillConfig,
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

/// Lets a closed pipe end the process, as it ends other Unix tools (`train eval … | head`): Rust
/// starts with SIGPIPE ignored, so the next print would panic with "Broken pipe" instead.
fn end_on_broken_pipe() {
    #[cfg(unix)]
    // SAFETY: called first thing in `main`, before any thread starts; SIG_DFL is a valid action.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    end_on_broken_pipe();
    let matches = Cli::command().get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    let run_matches = matches.subcommand_matches("run");
    let result = match cli.command {
        Command::Run { config_file, resume, quiet, config } => {
            run::run(*config, config_file, resume, quiet, run_matches.expect("run subcommand"))
        }
        Command::Export { checkpoints, random_init, output, average, golden } => {
            export::export(&checkpoints, &random_init, &output, average, golden)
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
            guided_velocity,
            guided_accel,
            shard,
        } => {
            let invalid = invalid.as_deref().map_or(Ok(InvalidPixels::default()), invalid_pixels);
            let timing = timing.as_deref().map_or(Ok(Timing::default()), timing_of);
            match (invalid, timing) {
                (Ok(invalid), Ok(timing)) => eval::job::run(
                    model.as_deref(),
                    policy.as_deref(),
                    &maps,
                    trials,
                    seed,
                    max_steps,
                    &out,
                    eval::Conditions { invalid, timing, guided: guided_velocity, guided_accel },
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
            distill::run(&teacher, &init, &config_file, &distill, &output)
        }
        Command::Curves { run_dir } => {
            let out = run_dir.join("curves.png");
            plot::draw_curves(&run_dir, &out)
                .map(|()| println!("wrote {}", out.display()))
                .map_err(Into::into)
        }
        Command::Bench { map, env_steps, updates, config_file } => {
            bench::run(&map, env_steps, updates, config_file)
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
