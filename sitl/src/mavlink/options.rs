//! The run mode's command-line options (flattened into the `sitl` binary's top level), and the
//! [`RunConfig`] they become.

use std::path::PathBuf;

use depthnav_contract::link::LinkAddress;
use depthnav_contract::wire::DEFAULT_DEPTH_PORT;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::geo::GeoOrigin;
use super::links::DEFAULT_MAX_CLIENTS;
use super::signing::SigningKey;

/// How the run mode was asked to run.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Map file.
    pub map: PathBuf,
    /// Simulated seconds per wall second.
    pub speedup: f32,
    /// Seed of the simulator's noise generator.
    pub seed: u64,
    /// How the start heading is chosen.
    pub heading: HeadingRule,
    /// MAVLink links to serve.
    pub links: Vec<LinkAddress>,
    /// Where depth frames go, `host:port` (UDP).
    pub depth_out: String,
    /// Home's geodetic position.
    pub home: GeoOrigin,
    /// Directory for the .tlog and trajectory CSV; `None` writes no logs.
    pub log_dir: Option<PathBuf>,
    /// TCP clients of each `tcpin` endpoint, and peers of each `udpin` one, served at once.
    pub max_clients: usize,
}

/// The links ArduPilot SITL serves under sim_vehicle.py: the ground station's TCP port, the
/// companion's, and UDP out to a ground station on 14550.
pub const DEFAULT_LINKS: [&str; 3] =
    ["tcpin:127.0.0.1:5760", "tcpin:127.0.0.1:5762", "udpout:127.0.0.1:14550"];

/// Options of the simulator run mode: `sitl --map maps/map_a.toml [--speedup N] ...`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// The map to fly in (TOML, see maps/README.md). Required to run the simulator.
    #[arg(long, value_name = "TOML")]
    pub map: Option<PathBuf>,
    /// Simulated seconds per wall-clock second (ArduPilot's --speedup); also the SIM_SPEEDUP
    /// parameter.
    #[arg(long, default_value_t = 1.0, value_name = "N")]
    pub speedup: f32,
    /// Seed for the sensor-noise and fault generators and, on a map without `yaw_deg`, the start
    /// heading (uniform in [0°, 360°), as training draws it). Without it: seed 0, facing east (or
    /// the map's `yaw_deg`).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Draw the start heading from --seed even when the map sets `yaw_deg` (as `train eval` does
    /// on every map).
    #[arg(long, requires = "seed")]
    pub random_yaw: bool,
    /// A MAVLink link: tcpin:IP:PORT, tcpout:HOST:PORT, udpin:IP:PORT, udpout:HOST:PORT,
    /// serial:DEV:BAUD. Repeat for several; any given replaces the defaults (tcpin:127.0.0.1:5760,
    /// tcpin:127.0.0.1:5762, udpout:127.0.0.1:14550).
    #[arg(long = "mavlink", value_name = "CONN")]
    pub mavlink: Vec<LinkAddress>,
    /// Where depth frames go, HOST:PORT (UDP, one frame per datagram, contract::wire format).
    #[arg(long, default_value_t = format!("127.0.0.1:{DEFAULT_DEPTH_PORT}"), value_name = "HOST:PORT")]
    pub depth_out: String,
    /// Home (the spawn point) as LAT,LON[,ALT_AMSL]; ArduPilot SITL's default location (CMAC).
    #[arg(long, default_value = "-35.363261,149.165230,584", value_name = "LAT,LON,ALT")]
    pub home: GeoOrigin,
    /// Directory for this run's .tlog and trajectory CSV (runs/ is git-ignored).
    #[arg(long, default_value = "runs/sitl", value_name = "DIR")]
    pub log_dir: PathBuf,
    /// Write no logs.
    #[arg(long)]
    pub no_logs: bool,
    /// TCP clients of each tcpin endpoint, and peers of each udpin endpoint, served at once;
    /// more are refused (and logged).
    #[arg(long, default_value_t = DEFAULT_MAX_CLIENTS, value_name = "N", value_parser = at_least_one)]
    pub max_clients: usize,
    /// MAVLink 2 signing key file: 32 raw bytes, or a passphrase (hashed with SHA-256, as
    /// MAVProxy's `signing setup`), readable by its owner only. Every frame in must then be
    /// signed with it (RADIO_STATUS excepted) and every frame out is.
    #[arg(long, value_name = "FILE")]
    pub signing_key: Option<PathBuf>,
}

impl RunArgs {
    /// The `--signing-key` file's key, if one was given, or why it gave none (never the key).
    pub fn load_signing_key(&self) -> Result<Option<SigningKey>, String> {
        self.signing_key
            .as_deref()
            .map(|path| SigningKey::load(path).map_err(|e| e.to_string()))
            .transpose()
    }

    /// The run configuration, or why these options cannot run.
    pub fn into_config(self) -> Result<RunConfig, String> {
        let map = self
            .map
            .ok_or("--map is required to run the simulator (or give a subcommand, see --help)")?;
        let links = if self.mavlink.is_empty() {
            DEFAULT_LINKS.iter().map(|s| s.parse().expect("default links parse")).collect()
        } else {
            self.mavlink
        };
        Ok(RunConfig {
            map,
            speedup: self.speedup,
            seed: self.seed.unwrap_or(0),
            heading: match (self.seed, self.random_yaw) {
                (None, _) => HeadingRule::MapOrEast,
                (Some(seed), false) => HeadingRule::MapOrSeed(seed),
                (Some(seed), true) => HeadingRule::Seed(seed),
            },
            links,
            depth_out: self.depth_out,
            home: self.home,
            log_dir: (!self.no_logs).then_some(self.log_dir),
            max_clients: self.max_clients,
        })
    }
}

/// A count of 1 or more.
fn at_least_one(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("expected a whole number of at least 1, got \"{text}\"")),
    }
}

/// Where the start heading comes from (`--seed`, `--random-yaw`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeadingRule {
    /// The map's `yaw_deg`, or east without one (no `--seed`: as before seeds chose headings).
    MapOrEast,
    /// The map's `yaw_deg`, or drawn from this seed without one.
    MapOrSeed(u64),
    /// Drawn from this seed whatever the map says (`--random-yaw`).
    Seed(u64),
}

/// How a start heading was chosen, for the start-up line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeadingSource {
    /// The map's `yaw_deg`.
    Map,
    /// Neither a map yaw nor a seed: east.
    East,
    /// Drawn from this seed.
    Seed(u64),
}

/// Mixed into the seed for the heading's generator (the noise generators have their own).
const HEADING_STREAM: u64 = 0x6865_6164_696e_6721;

/// The start heading drawn from `seed`: rad, counter-clockwise from east (the map's `yaw_deg`
/// convention), uniform in [0, 2π). The same seed always gives the same heading.
pub fn draw_heading(seed: u64) -> f32 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ HEADING_STREAM);
    rng.random_range(0.0..std::f32::consts::TAU)
}

impl HeadingRule {
    /// The start heading (rad, counter-clockwise from east) on a map whose spawn yaw is `map_yaw`.
    pub fn heading(self, map_yaw: Option<f32>) -> (f32, HeadingSource) {
        match (self, map_yaw) {
            (Self::Seed(seed), _) | (Self::MapOrSeed(seed), None) => {
                (draw_heading(seed), HeadingSource::Seed(seed))
            }
            (_, Some(yaw)) => (yaw, HeadingSource::Map),
            (Self::MapOrEast, None) => (0.0, HeadingSource::East),
        }
    }
}

impl std::fmt::Display for HeadingSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Map => write!(f, "the map's yaw_deg"),
            Self::East => write!(f, "east: no --seed and no yaw_deg in the map"),
            Self::Seed(seed) => write!(f, "drawn from --seed {seed}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        run: RunArgs,
    }

    #[test]
    fn defaults_are_sim_vehicles() {
        let cli = Cli::try_parse_from(["sitl", "--map", "maps/map_a.toml"]).unwrap();
        let config = cli.run.into_config().unwrap();
        let links: Vec<String> = config.links.iter().map(ToString::to_string).collect();
        assert_eq!(links, DEFAULT_LINKS);
        assert_eq!(config.depth_out, "127.0.0.1:14600");
        assert_eq!(config.speedup, 1.0);
        assert_eq!(config.log_dir, Some(PathBuf::from("runs/sitl")));
        assert_eq!(config.seed, 0);
        assert_eq!(config.heading, HeadingRule::MapOrEast);
    }

    #[test]
    fn seed_and_random_yaw_choose_the_heading_rule() {
        let rule = |args: &[&str]| {
            let argv = [&["sitl", "--map", "m.toml"][..], args].concat();
            Cli::try_parse_from(argv).map(|c| c.run.into_config().unwrap().heading)
        };
        assert_eq!(rule(&["--seed", "5"]).unwrap(), HeadingRule::MapOrSeed(5));
        assert_eq!(rule(&["--seed", "5", "--random-yaw"]).unwrap(), HeadingRule::Seed(5));
        assert!(rule(&["--random-yaw"]).is_err(), "--random-yaw needs --seed");
    }

    #[test]
    fn the_same_seed_draws_the_same_heading_and_seeds_spread_over_the_circle() {
        assert_eq!(draw_heading(8), draw_heading(8));
        assert_ne!(draw_heading(8), draw_heading(9));
        let headings: Vec<f32> = (0..400).map(draw_heading).collect();
        assert!(headings.iter().all(|h| (0.0..std::f32::consts::TAU).contains(h)));
        // Uniform: every quarter of the circle gets about a quarter of 400 draws.
        for q in 0..4 {
            let lo = q as f32 * std::f32::consts::FRAC_PI_2;
            let n = headings.iter().filter(|&&h| h >= lo && h < lo + std::f32::consts::FRAC_PI_2);
            let n = n.count();
            assert!((70..=130).contains(&n), "quarter {q}: {n} of 400");
        }
    }

    #[test]
    fn the_map_yaw_wins_unless_random_yaw() {
        let yaw = 0.25 * std::f32::consts::PI;
        let map_yaw = Some(yaw);
        assert_eq!(HeadingRule::MapOrSeed(3).heading(map_yaw), (yaw, HeadingSource::Map));
        assert_eq!(HeadingRule::MapOrEast.heading(map_yaw), (yaw, HeadingSource::Map));
        assert_eq!(HeadingRule::MapOrEast.heading(None), (0.0, HeadingSource::East));
        assert_eq!(
            HeadingRule::MapOrSeed(3).heading(None),
            (draw_heading(3), HeadingSource::Seed(3))
        );
        assert_eq!(
            HeadingRule::Seed(3).heading(map_yaw),
            (draw_heading(3), HeadingSource::Seed(3))
        );
    }

    #[test]
    fn links_replace_the_defaults_and_bad_ones_are_refused() {
        let cli = Cli::try_parse_from([
            "sitl",
            "--map",
            "m.toml",
            "--mavlink",
            "udpin:0.0.0.0:14550",
            "--no-logs",
        ])
        .unwrap();
        let config = cli.run.into_config().unwrap();
        assert_eq!(config.links, vec!["udpin:0.0.0.0:14550".parse().unwrap()]);
        assert_eq!(config.log_dir, None);
        let err = Cli::try_parse_from(["sitl", "--map", "m.toml", "--mavlink", "foo:1.2.3.4:5"])
            .unwrap_err();
        assert!(err.to_string().contains("unknown scheme \"foo\""), "{err}");
        let err = Cli::try_parse_from(["sitl", "--home", "north,2"]).unwrap_err();
        assert!(err.to_string().contains("latitude"), "{err}");
        let no_map = Cli::try_parse_from(["sitl"]).unwrap().run.into_config().unwrap_err();
        assert!(no_map.contains("--map"));
    }
}
