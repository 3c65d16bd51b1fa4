//! The ArduCopter mode machine: arming, modes, takeoff, GUIDED targets, LAND, RTL, AUTO missions,
//! auto-disarm and crashes. Its own types in ([`VehicleView`], [`Settings`], [`MissionCommand`],
//! [`GuidedTarget`]), a [`Setpoint`](crate::vehicle::Setpoint) out, [`Event`]s for the MAVLink
//! layer to report; no physics, no sockets, no MAVLink numbers (the front end decodes frames,
//! commands and modes at its boundary, as ArduPilot's `AP_Mission::Mission_Command`).
//!
//! Heights: `z` is the world height of the body centre (m); home is where the vehicle rested when
//! the simulator started, so "altitude" in MAVLink (relative to home) is `z - home[2]`.
//!
//! # Layout
//! - [`machine`]: [`Autopilot`], the mode machine (arming, mode changes, the land detector's
//!   latch, auto-disarm, one step per mode).
//! - [`guided`]: GUIDED's targets, takeoff climb and velocity timeout.
//! - [`mission`]: the mission executor (AUTO) and the items it flies.
//! - [`rtl`]: return to launch (climb, return, land).
//! - [`fence`]: the geofence (the cylinder around home, FENCE_ALT_MAX and FENCE_RADIUS; the
//!   uploaded zones; FENCE_ALT_MIN), its breaches and pre-arm checks; the machine takes
//!   FENCE_ACTION on a new breach. [`fence_zones`]: the uploaded inclusion and exclusion polygons
//!   and circles, and the geometry that checks them.
//! - [`avoid`]: simple avoidance (AC_Avoid) in GUIDED velocity control, from a proximity
//!   sensor's OBSTACLE_DISTANCE (PRX1_TYPE 2, AVOID_*).
//! - [`types`]: what goes in and out ([`VehicleView`], [`Settings`], [`Event`], [`Mode`], …);
//!   [`setpoints`]: the setpoints the modes share.

pub mod avoid;
pub mod fence;
pub mod fence_zones;
pub mod guided;
pub mod machine;
pub mod mission;
pub mod rtl;
pub mod setpoints;
pub mod types;

#[cfg(test)]
mod tests;

pub use avoid::{AvoidBehaviour, AvoidConfig, Obstacle, ProximityScan};
pub use fence::{Breaches, Fence, FenceAction, FenceConfig, FenceStatus};
pub use fence_zones::{Circle, FenceZones};
pub use guided::{GuidedTarget, YawTarget};
pub use machine::Autopilot;
pub use mission::{Location, MissionCommand, NavItem};
pub use types::{Event, LandedState, Mode, Settings, Severity, VehicleView};
