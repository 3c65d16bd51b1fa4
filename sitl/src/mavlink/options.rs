//! The run mode's command-line options (flattened into the `sitl` binary's top level).

use std::path::PathBuf;

use depthnav_contract::link::LinkAddress;
use depthnav_contract::wire::DEFAULT_DEPTH_PORT;

use super::geo::GeoOrigin;
use super::server::RunConfig;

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
    /// Seed for the sensor-noise generator.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,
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
}

impl RunArgs {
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
            seed: self.seed,
            links,
            depth_out: self.depth_out,
            home: self.home,
            log_dir: (!self.no_logs).then_some(self.log_dir),
        })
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
