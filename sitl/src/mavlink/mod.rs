//! The ArduCopter-compatible MAVLink front end of the `sitl` binary (see docs/sitl-mavlink.md),
//! in layers as ArduPilot separates GCS_MAVLink from the vehicle code: a thin loop, protocol
//! handlers over narrow state, and an autopilot that never sees a MAVLink number.
//!
//! # Layout
//! - The loop: [`server`] paces the vehicle, moves messages and schedules telemetry, over
//!   [`vehicle`] (simulator + autopilot), [`link_table`] (per-link queues, sequences, streams,
//!   routes), [`depth_out`] (depth frames to UDP) and [`logs`] (tlog and trajectory CSV);
//!   [`options`]: the command line and [`RunConfig`].
//! - The protocol: [`gcs`] dispatches each message to its handler (commands, parameters,
//!   missions, guided targets, telemetry requests, MAVFTP), replies going to an [`outbox`];
//!   [`mission`]: the mission and fence stores and their protocol, [`mission_command`]: mission
//!   items decoded for the autopilot, [`fence_items`]: fence items read, checked and made zones; [`params`]: the parameter table, [`link_params`]: its per-endpoint
//!   part (`SRn_*`, `SERIALn_*`);
//!   [`streams`]: per-link rates; [`telemetry`]: messages built from a snapshot;
//!   [`routing`]: ArduPilot's routing rules; [`faults`]: `SIM_DEPTH_*`/`SIM_LINK_*` injection;
//!   [`request_limits`]: per-link rate limits on requests with expensive answers.
//! - The wire: [`links`] (TCP/UDP/serial sockets, bounded both ways, client caps), [`framing`]
//!   (MAVLink 1/2 frames: the crate's reader, our encoder), [`signing`]
//!   (MAVLink 2 signing: the key, the check of every frame, the refusals), [`raw`]
//!   (the messages that carry a `MAV_CMD`, read raw), [`tlog`]; the boundary's mappings:
//!   [`copter`] (modes, severities, landed state), [`mav_frame`] (`MAV_FRAME`), [`geo`]
//!   (lat/lon ↔ metres).
//! - [`autopilot`]: the ArduCopter mode machine, mission executor and RTL, on its own types.

pub mod autopilot;
pub mod copter;
pub mod depth_out;
pub mod faults;
pub mod fence_items;
pub mod framing;
pub mod gcs;
pub mod geo;
pub mod link_params;
pub mod link_table;
pub mod links;
pub mod logs;
pub mod mav_frame;
pub mod mission;
pub mod mission_command;
pub mod options;
pub mod outbox;
pub mod params;
pub mod raw;
pub mod request_limits;
pub mod routing;
pub mod server;
pub mod signing;
pub mod streams;
pub mod telemetry;
pub mod tlog;
pub mod vehicle;

pub use options::{RunArgs, RunConfig};
pub use server::{RunError, Server};

/// Runs the SITL until SIGINT or SIGTERM: [`server::run`] with [`server::shutdown_signal`].
pub fn run(config: RunConfig) -> Result<(), RunError> {
    server::run(config, server::shutdown_signal())
}
