//! depthnav's companion: the program that runs on the drone's onboard computer. It reads depth frames,
//! runs the D3QN policy through tract and flies the vehicle with MAVLink velocity setpoints while the
//! autopilot is armed, airborne and in GUIDED.
//!
//! # Layout
//! - [`config`]: settings from `companion.toml` and flags.
//! - [`source`]: depth sources (UDP stream, recorded file) and the recorder.
//! - [`pacing`]: which frames the policy decides on, by the frames' timestamps.
//! - [`depth_check`]: whether a well-formed frame is fit to fly on (age, invalid pixels, frozen).
//! - [`clock`]: the autopilot's clock through TIMESYNC, for frame age.
//! - [`safety`]: the supervisor state machine (fly / stop / silent).
//! - [`autopilot`]: the autopilot's state from its heartbeat.
//! - [`messages`]: heartbeat, STATUSTEXT and the BODY_NED velocity setpoint.
//! - [`link`]: the MAVLink link (TCP, UDP, serial) with a reader thread.
//! - [`decision_log`]: the CSV decision log.
//! - [`run`]: the control loop tying them together.
//!
//! The Q-network is [`depthnav_policy::QNetwork`], the runtime `train eval` measures too.
#![warn(missing_docs)]

pub mod autopilot;
pub mod clock;
pub mod config;
pub mod decision_log;
pub mod depth_check;
pub mod link;
pub mod messages;
pub mod obstacle;
pub mod pacing;
pub mod run;
pub mod safety;
pub mod source;
