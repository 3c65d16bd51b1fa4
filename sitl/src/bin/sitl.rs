//! The `sitl` binary: the simulator's MAVLink run mode (flags, no subcommand) and map tools.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sitl::map::Map;
use sitl::map::families::{Family, family_room};
use sitl::map::generate::{RoomConfig, random_room};
use sitl::render::{Trajectory, read_trajectories, render_map};

/// depthnav's simulator.
#[derive(Debug, Parser)]
#[command(name = "sitl", version, about)]
struct Cli {
    /// A tool to run instead of the simulator.
    #[command(subcommand)]
    command: Option<Command>,
    /// The simulator run mode's options (used when no subcommand is given).
    #[command(flatten)]
    run: sitl::mavlink::RunArgs,
    /// What to log to stderr: a tracing filter, such as `info` or `sitl::mavlink=debug,info`
    /// [default: $RUST_LOG, else info].
    #[arg(long, global = true, value_name = "FILTER")]
    log: Option<String>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Draw a map seen from above into a PNG, optionally with flown trajectories.
    RenderMap(RenderMapArgs),
    /// Write the validation suite: rooms of every layout family (`sitl::map::families`) as map
    /// files `OUT/FAMILY-K.toml`, each checked against the design rules of maps/README.md.
    GenSuite(GenSuiteArgs),
}

#[derive(Debug, clap::Args)]
struct GenSuiteArgs {
    /// The directory to write the map files to.
    #[arg(long, default_value = "maps/validation")]
    out: PathBuf,
    /// Rooms per family; room K (from 1) of the family listed I-th (from 0) in
    /// `sitl::map::families::Family::ALL` is drawn from seed SEED + 100 I + K − 1.
    #[arg(long, default_value_t = 8)]
    per_family: u64,
    /// The first room's seed.
    #[arg(long, default_value_t = 5000)]
    seed: u64,
    /// Only these families (default: all).
    #[arg(long = "family", value_name = "NAME")]
    families: Vec<Family>,
}

#[derive(Debug, clap::Args)]
struct RenderMapArgs {
    /// The map file (TOML, see maps/README.md).
    #[arg(required_unless_present = "room")]
    map: Option<PathBuf>,
    /// Draw the random training room of this seed instead of a map file (`sitl::map::generate`).
    #[arg(long, conflicts_with = "map")]
    room: Option<u64>,
    /// With --room: the room of this layout family instead (`sitl::map::families`).
    #[arg(long, requires = "room", value_name = "NAME")]
    family: Option<Family>,
    /// The PNG to write.
    #[arg(short, long)]
    out: PathBuf,
    /// A trajectory CSV (`trial,time_s,x,y,z,yaw,collided`) to draw; may be repeated.
    #[arg(long = "trajectory", value_name = "CSV")]
    trajectories: Vec<PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(message) = depthnav_contract::logging::init(cli.log.as_deref()) {
        eprintln!("sitl: {message}");
        return ExitCode::from(2);
    }
    let result = match cli.command {
        Some(Command::RenderMap(args)) => render(&args),
        Some(Command::GenSuite(args)) => gen_suite(&args),
        None => {
            if cli.run.map.is_none() {
                let _ = Cli::command().print_help();
                return ExitCode::from(2);
            }
            cli.run.load_signing_key().and_then(|key| {
                let config = cli.run.into_config()?;
                let shutdown = sitl::mavlink::server::shutdown_signal();
                sitl::mavlink::server::run_signed(config, key, shutdown).map_err(|e| e.to_string())
            })
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            tracing::error!("sitl: {message}");
            ExitCode::from(1)
        }
    }
}

fn render(args: &RenderMapArgs) -> Result<(), String> {
    let map = match (&args.map, args.room) {
        (_, Some(seed)) => {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            match args.family {
                Some(family) => family_room(&mut rng, family, &seed.to_string()),
                None => random_room(&mut rng, &RoomConfig::default(), &seed.to_string()),
            }
        }
        (Some(path), None) => Map::load(path).map_err(|e| e.to_string())?,
        (None, None) => return Err("a map file or --room SEED is needed".into()),
    };
    let mut trajectories: Vec<Trajectory> = Vec::new();
    for csv in &args.trajectories {
        trajectories.extend(read_trajectories(csv).map_err(|e| e.to_string())?);
    }
    render_map(&map, &trajectories, &args.out).map_err(|e| e.to_string())?;
    println!("{}", args.out.display());
    Ok(())
}

fn gen_suite(args: &GenSuiteArgs) -> Result<(), String> {
    if args.per_family > 100 {
        return Err("--per-family is at most 100 (each family's seeds start 100 apart)".into());
    }
    let families =
        if args.families.is_empty() { Family::ALL.to_vec() } else { args.families.clone() };
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    println!(
        "{:<24} {:>11} {:>9} {:>7} {:>8} {:>7} {:>6}",
        "file", "size m", "obstacles", "gap m", "spawn m", "viable", "open"
    );
    let mut broken = 0;
    for family in families {
        let index = Family::ALL.iter().position(|f| *f == family).unwrap_or(0) as u64;
        for k in 1..=args.per_family {
            let seed = args.seed + 100 * index + k - 1;
            let map = family_room(&mut ChaCha8Rng::seed_from_u64(seed), family, &k.to_string());
            let path = args.out.join(format!("{}.toml", map.name));
            let header = format!(
                "# Validation suite (maps/validation/README.md): layout family \"{family}\", room {k}.\n\
                 # Written by `sitl gen-suite --out {} --per-family {} --seed {}` (family_room seed {seed}).\n\
                 # Kept fixed on purpose and never trained on: do not regenerate or edit.\n",
                args.out.display(),
                args.per_family,
                args.seed,
            );
            std::fs::write(&path, header + &map.to_toml())
                .map_err(|e| format!("{}: {e}", path.display()))?;
            // What is checked is the file as read back.
            let written = Map::load(&path).map_err(|e| e.to_string())?;
            let report = sitl::map::rules::check(&written);
            println!(
                "{:<24} {:>11} {:>9} {:>7.2} {:>8.2} {:>6.1}% {:>5.1}%",
                path.file_name().map_or(String::new(), |n| n.to_string_lossy().into_owned()),
                format!("{:.1} × {:.1}", written.arena.size_x, written.arena.size_y),
                written.obstacles.len(),
                report.narrowest_m,
                report.spawn_clearance_m,
                100.0 * report.viability.share(),
                100.0 * report.viability.open_share(),
            );
            for problem in report.problems() {
                println!("    {problem}");
                broken += 1;
            }
        }
    }
    if broken > 0 {
        return Err(format!("{broken} problems with the design rules (above)"));
    }
    Ok(())
}
