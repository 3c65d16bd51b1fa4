//! Settings: `companion [--config companion.toml] [--flag value]...`. Every setting is a flag and a
//! key of the TOML file (same name, `snake_case` in the file); flags win over the file, the file over
//! the defaults.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::Parser;
use depthnav_contract::link::LinkAddress;
use depthnav_contract::wire::DEFAULT_DEPTH_PORT;
use depthnav_contract::{CAMERA, POLICY_PERIOD_S};
use serde::Deserialize;

use crate::depth_check::CheckConfig;
use crate::link::SigningKey;
use crate::messages::COMPANION_COMPONENT_ID;

/// The autopilot link used when none is given: the SITL's companion port.
pub const DEFAULT_MAVLINK: &str = "tcpout:127.0.0.1:5762";
/// The model flown when none is given.
pub const DEFAULT_MODEL: &str = "models/d3qn.onnx";
/// The depth recording's default size cap, MB (10^6 bytes): 12,332-byte frames at 15 Hz are about
/// 666 MB an hour, so about 1.5 h.
pub const DEFAULT_RECORD_MAX_MB: u64 = 1024;

/// depthnav companion: flies the D3QN depth policy over MAVLink.
///
/// Every setting may also be given in the TOML file named by --config (key = flag name with `_`).
#[derive(Debug, Clone, Default, Parser, Deserialize)]
#[command(name = "companion", version)]
#[serde(deny_unknown_fields)]
pub struct Args {
    /// TOML file with any of the settings below; flags override it.
    #[arg(long)]
    #[serde(skip)]
    pub config: Option<PathBuf>,

    /// What to log to stderr: a tracing filter, such as `info` or `companion=debug,info`
    /// [default: $RUST_LOG, else info]. A flag only, not a key of the file.
    #[arg(long, value_name = "FILTER")]
    #[serde(skip)]
    pub log: Option<String>,

    /// Autopilot link: tcpout:HOST:PORT, udpin:IP:PORT, udpout:HOST:PORT or serial:DEVICE:BAUD
    /// [default: tcpout:127.0.0.1:5762, the SITL's companion port].
    #[arg(long)]
    pub mavlink: Option<String>,

    /// UDP address to receive depth frames on [default: 127.0.0.1:14600].
    #[arg(long)]
    pub depth_listen: Option<SocketAddr>,

    /// Play depth frames from this recorded file instead of listening on UDP.
    #[arg(long)]
    pub replay: Option<PathBuf>,

    /// Replay speed: 1 plays in recorded time, 2 twice as fast, 0 as fast as possible [default: 1].
    #[arg(long)]
    pub replay_speed: Option<f64>,

    /// Record every valid received depth frame to this file (wire format, back to back). `{start}`
    /// in the path becomes the UTC start time (YYYYMMDDTHHMMSSZ); an existing file is never
    /// overwritten (`.1`, `.2`, … are added before the extension).
    #[arg(long)]
    pub record_depth: Option<PathBuf>,

    /// Stop recording depth frames (the flight goes on) before the file passes this many MB; 0 for
    /// no cap [default: 1024, about 1.5 h of a 64x48 camera at 15 Hz].
    #[arg(long)]
    pub record_max_mb: Option<u64>,

    /// ONNX model: input float32 [N, 4, 24, 32], output float32 [N, 10] [default: models/d3qn.onnx].
    #[arg(long)]
    pub model: Option<PathBuf>,

    /// Seconds of camera time between decisions [default: 0.2, the training rate].
    #[arg(long)]
    pub policy_period_s: Option<f64>,

    /// Altitude to hold, m above home, by small vertical corrections; unset: vz = 0 and the autopilot
    /// holds the altitude it has.
    #[arg(long)]
    pub hold_altitude_m: Option<f32>,

    /// Longest gap between depth frames before commanding a stop, wall seconds [default: 0.5].
    #[arg(long)]
    pub frame_timeout_s: Option<f64>,

    /// Autopilot heartbeat age that counts as lost, wall seconds [default: 3].
    #[arg(long)]
    pub heartbeat_timeout_s: Option<f64>,

    /// Write every decision (time, action, Q-values, latency) as CSV to this file (`{start}` and
    /// never overwriting, as for record_depth).
    #[arg(long)]
    pub decision_log: Option<PathBuf>,

    /// Stop after this many decisions and hold the vehicle (for scripted runs) [default: no limit].
    #[arg(long)]
    pub max_steps: Option<u64>,

    /// MAVLink system id to send as (the vehicle's, as companions do) [default: 1].
    #[arg(long)]
    pub system_id: Option<u8>,

    /// MAVLink component id to send as [default: 191, MAV_COMP_ID_ONBOARD_COMPUTER].
    #[arg(long)]
    pub component_id: Option<u8>,

    /// MAVLink 2 signing key file (32 raw bytes, or a passphrase hashed with SHA-256 as MAVProxy's
    /// `signing setup`), accessible by its owner only (chmod 600): every message is signed with
    /// it [default: unsigned].
    #[arg(long, value_name = "FILE")]
    pub signing_key_file: Option<PathBuf>,

    /// Seconds between status lines on stderr; 0 for none [default: 5].
    #[arg(long)]
    pub status_interval_s: Option<f64>,

    // Depth checks (docs/companion.md, "Depth checks").
    /// Oldest frame flown on, seconds since capture on the frame's clock (the autopilot's, through
    /// TIMESYNC, or this computer's CLOCK_MONOTONIC); 0 = no age check [default: 0.25].
    #[arg(long)]
    pub max_frame_age_s: Option<f64>,

    /// Hold when more than this share of the frame's pixels, or of any band of columns as wide as
    /// the body at 1 m, is invalid (0 or NaN) [default: 0.4].
    #[arg(long)]
    pub max_invalid_share: Option<f32>,

    /// Width of the vehicle, m, for the invalid-pixel band [default: 0.6].
    #[arg(long)]
    pub body_width_m: Option<f32>,

    /// The depth camera's horizontal field of view, degrees [default: 90].
    #[arg(long)]
    pub camera_hfov_deg: Option<f32>,

    /// OBSTACLE_DISTANCE messages a second, from the depth frames that pass the checks, for the
    /// autopilot's own avoidance (PRX1_TYPE 2); 0 = none [default: 10; ArduPilot drops the data
    /// after 0.5 s without one].
    #[arg(long)]
    pub obstacle_distance_hz: Option<f64>,

    /// Send each turn's centripetal acceleration (yaw rate × forward speed, sideways) with the
    /// velocity, so GUIDED flies the arc the policy was trained on rather than a lagging chord
    /// (ArduCopter 4.1+ feeds it forward; docs/companion.md, "Setpoints") [default: true].
    #[arg(long)]
    pub accel_feedforward: Option<bool>,

    /// Identical frames in a row, while flying, that mean a frozen camera; 0 = no check [default: 5].
    #[arg(long)]
    pub frozen_frames: Option<u32>,

    /// Good frames in a row that end a hold for an unfit frame [default: 5].
    #[arg(long)]
    pub resume_good_frames: Option<u32>,
}

/// The companion's settings, complete and checked.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Autopilot link.
    pub mavlink: LinkAddress,
    /// Where depth frames come from.
    pub depth: DepthInput,
    /// Record valid depth frames here (a template: `{start}` not yet expanded).
    pub record_depth: Option<PathBuf>,
    /// Size cap of the depth recording, bytes (None: no cap).
    pub record_max_bytes: Option<u64>,
    /// ONNX model path.
    pub model: PathBuf,
    /// Camera-time seconds between decisions.
    pub policy_period_s: f64,
    /// Altitude to hold, m above home (None: vz = 0).
    pub hold_altitude_m: Option<f32>,
    /// Frame gap that triggers a stop.
    pub frame_timeout: Duration,
    /// Heartbeat age that counts as lost.
    pub heartbeat_timeout: Duration,
    /// CSV decision log path (a template, as `record_depth`).
    pub decision_log: Option<PathBuf>,
    /// Decision budget.
    pub max_steps: Option<u64>,
    /// Own MAVLink system id.
    pub system_id: u8,
    /// Own MAVLink component id.
    pub component_id: u8,
    /// Signs every message with this key (None: unsigned). Its `Debug` shows no key.
    pub signing_key: Option<SigningKey>,
    /// Status line interval (None: silent).
    pub status_interval: Option<Duration>,
    /// Depth checks' thresholds.
    pub checks: CheckConfig,
    /// Good frames in a row that end a hold for an unfit frame.
    pub resume_good_frames: u32,
    /// The depth camera's horizontal field of view, degrees.
    pub camera_hfov_deg: f32,
    /// Least time between OBSTACLE_DISTANCE messages (None: none sent).
    pub obstacle_distance_period: Option<Duration>,
    /// Whether turning setpoints carry the turn's centripetal acceleration.
    pub accel_feedforward: bool,
}

/// Where depth frames come from.
#[derive(Debug, Clone, PartialEq)]
pub enum DepthInput {
    /// One frame per UDP datagram on this address.
    Udp(SocketAddr),
    /// A recorded file, played at `speed` × recorded time (0: as fast as possible).
    Replay {
        /// File path.
        path: PathBuf,
        /// Playback speed.
        speed: f64,
    },
}

/// Why the settings are unusable.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The config file cannot be read.
    #[error("config {path}: {source}")]
    Read {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The config file is not valid TOML for these settings.
    #[error("config {path}: {message}")]
    Parse {
        /// File.
        path: PathBuf,
        /// toml's explanation (line, key).
        message: String,
    },
    /// A value is out of range or malformed.
    #[error("setting {name}: {message}")]
    Invalid {
        /// Setting name.
        name: &'static str,
        /// What is wrong.
        message: String,
    },
}

impl Args {
    /// Reads the TOML file at `path` as settings.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| ConfigError::Read { path: path.to_owned(), source })?;
        toml::from_str(&text)
            .map_err(|e| ConfigError::Parse { path: path.to_owned(), message: e.to_string() })
    }

    /// These settings with `over`'s set values taking precedence.
    pub fn overridden_by(self, over: Args) -> Args {
        Args {
            config: over.config.or(self.config),
            log: over.log.or(self.log),
            mavlink: over.mavlink.or(self.mavlink),
            depth_listen: over.depth_listen.or(self.depth_listen),
            replay: over.replay.or(self.replay),
            replay_speed: over.replay_speed.or(self.replay_speed),
            record_depth: over.record_depth.or(self.record_depth),
            record_max_mb: over.record_max_mb.or(self.record_max_mb),
            model: over.model.or(self.model),
            policy_period_s: over.policy_period_s.or(self.policy_period_s),
            hold_altitude_m: over.hold_altitude_m.or(self.hold_altitude_m),
            frame_timeout_s: over.frame_timeout_s.or(self.frame_timeout_s),
            heartbeat_timeout_s: over.heartbeat_timeout_s.or(self.heartbeat_timeout_s),
            decision_log: over.decision_log.or(self.decision_log),
            max_steps: over.max_steps.or(self.max_steps),
            system_id: over.system_id.or(self.system_id),
            component_id: over.component_id.or(self.component_id),
            signing_key_file: over.signing_key_file.or(self.signing_key_file),
            status_interval_s: over.status_interval_s.or(self.status_interval_s),
            max_frame_age_s: over.max_frame_age_s.or(self.max_frame_age_s),
            max_invalid_share: over.max_invalid_share.or(self.max_invalid_share),
            body_width_m: over.body_width_m.or(self.body_width_m),
            camera_hfov_deg: over.camera_hfov_deg.or(self.camera_hfov_deg),
            frozen_frames: over.frozen_frames.or(self.frozen_frames),
            obstacle_distance_hz: over.obstacle_distance_hz.or(self.obstacle_distance_hz),
            accel_feedforward: over.accel_feedforward.or(self.accel_feedforward),
            resume_good_frames: over.resume_good_frames.or(self.resume_good_frames),
        }
    }

    /// Command-line flags merged over the `--config` file, if any.
    pub fn load(flags: Args) -> Result<Settings, ConfigError> {
        let merged = match &flags.config {
            Some(path) => Args::from_file(path)?.overridden_by(flags),
            None => flags,
        };
        merged.resolve()
    }

    /// Fills in defaults and checks every value.
    pub fn resolve(self) -> Result<Settings, ConfigError> {
        let checks = self.depth_checks()?;
        let mavlink_text = self.mavlink.as_deref().unwrap_or(DEFAULT_MAVLINK);
        let mavlink = mavlink_text
            .parse::<LinkAddress>()
            .map_err(|e| ConfigError::Invalid { name: "mavlink", message: e.to_string() })?;
        if matches!(mavlink, LinkAddress::TcpIn(_)) {
            return Err(ConfigError::Invalid {
                name: "mavlink",
                message: format!(
                    "{mavlink}: the companion connects to the autopilot; use tcpout:HOST:PORT (the SITL serves 127.0.0.1:5762)"
                ),
            });
        }
        let speed = self.replay_speed.unwrap_or(1.0);
        let depth = match self.replay {
            Some(path) => {
                if self.depth_listen.is_some() {
                    return Err(ConfigError::Invalid {
                        name: "replay",
                        message: "give either depth_listen or replay, not both".into(),
                    });
                }
                DepthInput::Replay { path, speed: positive_or_zero("replay_speed", speed)? }
            }
            None => DepthInput::Udp(
                self.depth_listen
                    .unwrap_or_else(|| SocketAddr::from(([127, 0, 0, 1], DEFAULT_DEPTH_PORT))),
            ),
        };
        if let Some(alt) = self.hold_altitude_m
            && !(alt.is_finite() && alt > 0.0)
        {
            return Err(ConfigError::Invalid {
                name: "hold_altitude_m",
                message: format!("{alt} is not a height above home"),
            });
        }
        let status = positive_or_zero("status_interval_s", self.status_interval_s.unwrap_or(5.0))?;
        let signing_key = match &self.signing_key_file {
            Some(path) => Some(SigningKey::load(path).map_err(|e| ConfigError::Invalid {
                name: "signing_key_file",
                message: e.to_string(),
            })?),
            None => None,
        };
        Ok(Settings {
            mavlink,
            depth,
            record_depth: self.record_depth,
            record_max_bytes: match self.record_max_mb.unwrap_or(DEFAULT_RECORD_MAX_MB) {
                0 => None,
                mb => Some(mb.saturating_mul(1_000_000)),
            },
            model: self.model.unwrap_or_else(|| PathBuf::from(DEFAULT_MODEL)),
            policy_period_s: positive(
                "policy_period_s",
                self.policy_period_s.unwrap_or(POLICY_PERIOD_S as f64),
            )?,
            hold_altitude_m: self.hold_altitude_m,
            frame_timeout: Duration::from_secs_f64(positive(
                "frame_timeout_s",
                self.frame_timeout_s.unwrap_or(0.5),
            )?),
            heartbeat_timeout: Duration::from_secs_f64(positive(
                "heartbeat_timeout_s",
                self.heartbeat_timeout_s.unwrap_or(3.0),
            )?),
            decision_log: self.decision_log,
            max_steps: self.max_steps,
            system_id: self.system_id.unwrap_or(1),
            component_id: self.component_id.unwrap_or(COMPANION_COMPONENT_ID),
            signing_key,
            status_interval: (status > 0.0).then(|| Duration::from_secs_f64(status)),
            checks,
            resume_good_frames: self.resume_good_frames.unwrap_or(5).max(1),
            camera_hfov_deg: self.camera_hfov_deg.unwrap_or(CAMERA.hfov_deg),
            accel_feedforward: self.accel_feedforward.unwrap_or(true),
            obstacle_distance_period: match self.obstacle_distance_hz.unwrap_or(10.0) {
                0.0 => None,
                hz if hz.is_finite() && (0.1..=100.0).contains(&hz) => {
                    Some(Duration::from_secs_f64(1.0 / hz))
                }
                hz => {
                    return Err(ConfigError::Invalid {
                        name: "obstacle_distance_hz",
                        message: format!("{hz} is not 0 (off) or a rate of 0.1 to 100 Hz"),
                    });
                }
            },
        })
    }

    fn depth_checks(&self) -> Result<CheckConfig, ConfigError> {
        let share = self.max_invalid_share.unwrap_or(0.4);
        if !(0.0..=1.0).contains(&share) {
            return Err(ConfigError::Invalid {
                name: "max_invalid_share",
                message: format!("{share} is not a share between 0 and 1"),
            });
        }
        let body = self.body_width_m.unwrap_or(0.6);
        let hfov = self.camera_hfov_deg.unwrap_or(CAMERA.hfov_deg);
        let body_ok = body.is_finite() && body > 0.0;
        let hfov_ok = hfov > 0.0 && hfov < 180.0;
        if !body_ok || !hfov_ok {
            return Err(ConfigError::Invalid {
                name: "body_width_m",
                message: format!("body {body} m with a {hfov}° camera: need > 0 m and 0–180°"),
            });
        }
        Ok(CheckConfig {
            max_frame_age_s: positive_or_zero(
                "max_frame_age_s",
                self.max_frame_age_s.unwrap_or(0.25),
            )?,
            max_invalid_share: share,
            band_fraction: CheckConfig::band_fraction(body, hfov),
            frozen_frames: self.frozen_frames.unwrap_or(5),
        })
    }
}

fn positive(name: &'static str, v: f64) -> Result<f64, ConfigError> {
    if v.is_finite() && v > 0.0 && v < 1e6 {
        Ok(v)
    } else {
        Err(ConfigError::Invalid {
            name,
            message: format!("{v} must be a positive number of seconds"),
        })
    }
}

fn positive_or_zero(name: &'static str, v: f64) -> Result<f64, ConfigError> {
    if v == 0.0 { Ok(0.0) } else { positive(name, v) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flags(argv: &[&str]) -> Args {
        Args::try_parse_from(std::iter::once("companion").chain(argv.iter().copied())).unwrap()
    }

    #[test]
    fn defaults_fly_the_sitl() {
        let s = flags(&[]).resolve().unwrap();
        assert_eq!(s.mavlink, LinkAddress::TcpOut("127.0.0.1:5762".into()));
        assert_eq!(s.depth, DepthInput::Udp("127.0.0.1:14600".parse().unwrap()));
        assert_eq!(s.model, PathBuf::from("models/d3qn.onnx"));
        assert!((s.policy_period_s - 0.2).abs() < 1e-6);
        assert_eq!(s.frame_timeout, Duration::from_millis(500));
        assert_eq!(s.component_id, 191);
        assert_eq!(s.checks.max_frame_age_s, 0.25);
        assert_eq!(s.checks.max_invalid_share, 0.4);
        assert!((s.checks.band_fraction - 0.3).abs() < 1e-6);
        assert_eq!((s.checks.frozen_frames, s.resume_good_frames), (5, 5));
        let e = flags(&["--max-invalid-share", "1.5"]).resolve().unwrap_err();
        assert!(e.to_string().starts_with("setting max_invalid_share:"), "{e}");
        let off = flags(&["--max-frame-age-s", "0"]).resolve().unwrap();
        assert_eq!(off.checks.max_frame_age_s, 0.0);
    }

    #[test]
    fn obstacle_distance_is_sent_at_10_hz_unless_turned_off() {
        let period = |argv: &[&str]| flags(argv).resolve().map(|s| s.obstacle_distance_period);
        assert_eq!(period(&[]).unwrap(), Some(Duration::from_millis(100)));
        assert_eq!(period(&["--obstacle-distance-hz", "0"]).unwrap(), None);
        for bad in ["-1", "NaN", "1000"] {
            let e = period(&[&format!("--obstacle-distance-hz={bad}")]).unwrap_err();
            assert!(e.to_string().starts_with("setting obstacle_distance_hz:"), "{e}");
        }
    }

    #[test]
    fn turns_carry_their_acceleration_unless_turned_off() {
        let accel = |argv: &[&str]| flags(argv).resolve().unwrap().accel_feedforward;
        assert!(accel(&[]));
        assert!(!accel(&["--accel-feedforward", "false"]));
        let bad = Args::try_parse_from(["companion", "--accel-feedforward", "sometimes"]);
        assert!(bad.is_err(), "not a bool");
    }

    #[test]
    fn the_deploy_config_is_valid() {
        let path = Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
            .join("../deploy/companion.toml");
        let s = Args::from_file(&path).unwrap().resolve().unwrap();
        assert_eq!(s.mavlink, LinkAddress::Serial { path: "/dev/serial0".into(), baud: 921_600 });
        assert_eq!(s.obstacle_distance_period, Some(Duration::from_millis(100)));
        assert!(s.accel_feedforward);
    }

    #[test]
    fn record_cap_defaults_to_1024_mb_and_zero_means_none() {
        assert_eq!(flags(&[]).resolve().unwrap().record_max_bytes, Some(1_024_000_000));
        assert_eq!(flags(&["--record-max-mb", "0"]).resolve().unwrap().record_max_bytes, None);
        let s = toml::from_str::<Args>("record_max_mb = 5").unwrap().resolve().unwrap();
        assert_eq!(s.record_max_bytes, Some(5_000_000));
    }

    #[test]
    fn flags_override_the_file() {
        let dir = std::env::temp_dir().join(format!("companion-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("companion.toml");
        std::fs::write(
            &path,
            "mavlink = \"serial:/dev/ttyAMA0:921600\"\nmodel = \"/opt/d3qn.onnx\"\nframe_timeout_s = 0.3\nmax_steps = 10\n",
        )
        .unwrap();
        let s =
            Args::load(flags(&["--config", path.to_str().unwrap(), "--max-steps", "99"])).unwrap();
        assert_eq!(s.mavlink, LinkAddress::Serial { path: "/dev/ttyAMA0".into(), baud: 921_600 });
        assert_eq!(s.model, PathBuf::from("/opt/d3qn.onnx"));
        assert_eq!(s.frame_timeout, Duration::from_millis(300));
        assert_eq!(s.max_steps, Some(99));
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn bad_values_are_named() {
        let e = flags(&["--mavlink", "carrier-pigeon:1"]).resolve().unwrap_err();
        assert!(e.to_string().starts_with("setting mavlink:"), "{e}");
        let e = flags(&["--mavlink", "tcpin:0.0.0.0:5762"]).resolve().unwrap_err();
        assert!(e.to_string().contains("tcpout"), "{e}");
        let e = flags(&["--policy-period-s=-1"]).resolve().unwrap_err();
        assert!(e.to_string().starts_with("setting policy_period_s:"), "{e}");
        let e =
            flags(&["--replay", "x.dndf", "--depth-listen", "127.0.0.1:1"]).resolve().unwrap_err();
        assert!(e.to_string().contains("not both"), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn the_signing_key_file_is_read_owner_only_and_never_shown() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("companion-signing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let key = dir.join("signing.key");
        std::fs::write(&key, "open-sesame\n").unwrap();
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o640)).unwrap();
        let path = key.to_str().unwrap();
        let e = flags(&["--signing-key-file", path]).resolve().unwrap_err().to_string();
        assert!(e.starts_with("setting signing_key_file:") && e.contains("too open"), "{e}");
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).unwrap();
        let config = dir.join("companion.toml");
        std::fs::write(&config, format!("signing_key_file = \"{path}\"\n")).unwrap();
        let s = Args::load(flags(&["--config", config.to_str().unwrap()])).unwrap();
        assert_eq!(s.signing_key, Some(SigningKey::from_passphrase(b"open-sesame")));
        assert!(!format!("{s:?}").contains("sesame"));
        assert_eq!(flags(&[]).resolve().unwrap().signing_key, None);
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn unknown_keys_in_the_file_are_refused() {
        let e = toml::from_str::<Args>("modle = \"x\"").unwrap_err();
        assert!(e.to_string().contains("modle"), "{e}");
    }
}
