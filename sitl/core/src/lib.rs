//! depthnav's simulator core: one world and vehicle, stepped in-process.
//!
//! The trainer steps [`sim::Simulator`] directly (its `Cargo.toml` names this crate `sitl`, so its
//! paths read `sitl::sim`, `sitl::map`); the `sitl` crate re-exports these modules and wraps the
//! same simulator in its ArduCopter-compatible MAVLink front end. A policy sees the same depth
//! frames in both. This crate compiles without tokio or MAVLink.
//!
//! # Layout
//! - [`map`]: the TOML map format, its validation, obstacle geometry as vertical prisms, the room
//!   generators and the design rules.
//! - [`world`]: rapier colliders built from a map; collision queries.
//! - [`vehicle`]: quadrotor rigid body, motors, and the cascaded ArduCopter-style controller.
//! - [`sensors`]: depth camera and planar lidar by ray casting, with an optional noise model.
//! - [`sim`]: the headless stepping API (setpoint in, time advanced, sensors and collisions out).
//! - [`render`]: top-down map pictures with trajectories, the trajectory CSV and the plotters font.
#![warn(missing_docs)]

pub mod map;
pub mod render;
pub mod sensors;
pub mod sim;
pub mod vehicle;
pub mod world;
