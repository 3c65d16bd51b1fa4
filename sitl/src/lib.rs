//! depthnav's SITL: the simulator core ([`depthnav_sim`], re-exported here module by module) and
//! its ArduCopter-compatible MAVLink front end, served by the `sitl` binary.
//!
//! The trainer steps the same [`sim::Simulator`] in-process through `depthnav-sim` alone; this
//! crate adds [`mavlink`] (and with it tokio and the mavlink crate). A policy sees the same depth
//! frames in both.
//!
//! # Layout
//! - [`map`], [`world`], [`vehicle`], [`sensors`], [`sim`], [`render`]: the simulator core
//!   (`sitl/core/`, crate `depthnav-sim`).
//! - [`mavlink`]: the ArduCopter-compatible MAVLink front end of the `sitl` binary.
#![warn(missing_docs)]

pub use depthnav_sim::{map, render, sensors, sim, vehicle, world};

pub mod mavlink;
