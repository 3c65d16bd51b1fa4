//! depthnav's simulator: one world and vehicle, two front ends.
//!
//! The trainer steps [`sim::Simulator`] in-process; the `sitl` binary wraps the same simulator in an
//! ArduCopter-compatible MAVLink front end. A policy sees the same depth frames in both.
//!
//! # Layout
//! - [`map`]: the TOML map format, its validation, and obstacle geometry as vertical prisms.
//! - [`world`]: rapier colliders built from a map; collision queries.
//! - [`vehicle`]: quadrotor rigid body, motors, and the cascaded ArduCopter-style controller.
//! - [`sensors`]: depth camera and planar lidar by ray casting, with an optional noise model.
//! - [`sim`]: the headless stepping API (setpoint in, time advanced, sensors and collisions out).
//! - [`render`]: top-down map pictures with trajectories.
//! - [`mavlink`]: the ArduCopter-compatible MAVLink front end of the `sitl` binary.
#![warn(missing_docs)]

pub mod map;
pub mod mavlink;
pub mod render;
pub mod sensors;
pub mod sim;
pub mod vehicle;
pub mod world;
