//! The ArduCopter-compatible MAVLink front end of the `sitl` binary (see docs/sitl-mavlink.md).
//!
//! # Layout
//! - [`options`]: the run mode's command-line options; [`server`]: the vehicle loop that ties the
//!   simulator to the links (pacing, dispatch, depth frames out, logs).
//! - [`links`]: TCP/UDP/serial links, one framing buffer each; [`framing`]: MAVLink 1/2 frame
//!   boundaries and encoding; [`raw`]: hand codecs for messages that carry a `MAV_CMD`.
//! - [`autopilot`]: the ArduCopter mode machine (plain structs in, a setpoint out);
//!   [`guided`]: SET_POSITION_TARGET_LOCAL_NED's frames and type masks.
//! - [`params`]: the parameter table; [`mission`]: mission store and protocol;
//!   [`telemetry`]: streamed messages and rates; [`geo`]: home and lat/lon ↔ metres;
//!   [`tlog`]: the telemetry log; [`outbox`]: replies on their way to links;
//!   [`routing`]: frames passed between links, as ArduPilot routes them; [`faults`]: the
//!   `SIM_DEPTH_*`/`SIM_LINK_*` fault injection.

pub mod autopilot;
pub mod faults;
pub mod framing;
pub mod geo;
pub mod guided;
pub mod links;
pub mod mission;
pub mod options;
pub mod outbox;
pub mod params;
pub mod raw;
pub mod routing;
pub mod server;
pub mod telemetry;
pub mod tlog;

pub use options::RunArgs;
pub use server::{RunConfig, RunError, run};
