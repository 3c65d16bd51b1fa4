//! Depth camera and planar lidar by ray casting, and their noise model.
//!
//! Every obstacle is a vertical prism (see [`crate::map::prism`]), so a level sensor needs only one
//! 2D ray per image column (or lidar beam) and a height test per row: [`columns`] does that, tens of
//! microseconds a frame. The general 3D path casts every pixel through the rapier world and serves a
//! camera that tilts with the body; the two are tested against each other.

pub mod camera;
pub mod columns;
pub mod lidar;
pub mod noise;

pub use camera::{CameraConfig, DepthCamera};
pub use lidar::{Lidar, LidarConfig};
pub use noise::{INVALID_DEPTH, InvalidPixels, NoiseConfig};
