//! `train run`: a new run's config (flags over a TOML file) and directory, or a resumed run's, its
//! training and evaluation worlds, the D3QN loop ([`crate::d3qn::train`]), `summary.json` and
//! `curves.png`.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use depthnav_contract::ObservationSpec;

use crate::config::Config;
use crate::env::{NavEnv, open_world};
use crate::task::TaskConfig;
use crate::{AnyError, checkpoint, d3qn, plot};

/// Trains: `config` (defaults and flags) over `config_file`'s keys, or the run `resume` points
/// into, with its saved config (only `--total-steps`, `--eval-every` and `--eval-episodes` given
/// on the command line, as `matches` shows, change it).
pub fn run(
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

/// The training worlds (`num_envs` of the training map) and the evaluation worlds (one per eval
/// map).
fn make_envs(config: &Config) -> Result<(Vec<NavEnv>, Vec<NavEnv>), AnyError> {
    let spec = ObservationSpec::DEFAULT;
    let world = open_world(&config.train_map)?;
    let envs = NavEnv::worlds(&world, config.task, config.num_envs, config.seed)?;
    // The periodic evaluation (and so `checkpoint_best`) flies the clean camera and the nominal
    // timing that maps a–c and the validation suite are reported with.
    let eval_task = TaskConfig {
        random_spawn_prob: 0.0,
        room_prob: 0.0,
        timing: Default::default(),
        ..config.task
    }
    .with_invalid(Default::default());
    let eval_envs = config
        .eval_maps
        .iter()
        .map(|p| Ok(NavEnv::new(open_world(p)?, eval_task, spec, config.seed)?))
        .collect::<Result<Vec<_>, AnyError>>()?;
    Ok((envs, eval_envs))
}
