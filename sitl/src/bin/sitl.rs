//! The `sitl` binary: the simulator's MAVLink run mode (flags, no subcommand) and map tools.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sitl::map::Map;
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
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Draw a map seen from above into a PNG, optionally with flown trajectories.
    RenderMap(RenderMapArgs),
}

#[derive(Debug, clap::Args)]
struct RenderMapArgs {
    /// The map file (TOML, see maps/README.md).
    #[arg(required_unless_present = "room")]
    map: Option<PathBuf>,
    /// Draw the random training room of this seed instead of a map file (`sitl::map::generate`).
    #[arg(long, conflicts_with = "map")]
    room: Option<u64>,
    /// The PNG to write.
    #[arg(short, long)]
    out: PathBuf,
    /// A trajectory CSV (`trial,time_s,x,y,z,yaw,collided`) to draw; may be repeated.
    #[arg(long = "trajectory", value_name = "CSV")]
    trajectories: Vec<PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::RenderMap(args)) => render(&args),
        None => {
            if cli.run.map.is_none() {
                let _ = Cli::command().print_help();
                return ExitCode::from(2);
            }
            cli.run
                .into_config()
                .and_then(|config| sitl::mavlink::run(config).map_err(|e| e.to_string()))
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("sitl: {message}");
            ExitCode::from(1)
        }
    }
}

fn render(args: &RenderMapArgs) -> Result<(), String> {
    let map = match (&args.map, args.room) {
        (_, Some(seed)) => {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            random_room(&mut rng, &RoomConfig::default(), &seed.to_string())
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
