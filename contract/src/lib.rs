//! The contract between depthnav's trainer, simulator and companion.
//!
//! Whatever a policy's behaviour depends on is defined here once, so that the network sees the same
//! numbers in training (simulator stepped in-process) and in flight (companion fed over a link).
//!
//! # Layout
//! - [`action`]: the ten discrete actions (forward speed × yaw rate) and the policy rate.
//! - [`observation`]: depth normalisation, resizing and frame stacking, and the network's input shape.
//! - [`wire`]: the depth-frame wire format the SITL (or a camera driver) sends to the companion.
//! - [`frames`]: conversions between the simulator's ENU/FLU frames and MAVLink's NED/FRD.
//! - [`link`]: MAVLink connection strings (`tcpin:`, `udpout:`, `serial:DEV:BAUD`…) shared by the
//!   SITL and the companion.
//! - [`logging`]: the SITL's and the companion's log set-up (`tracing`).
#![warn(missing_docs)]

pub mod action;
pub mod frames;
pub mod link;
pub mod logging;
pub mod observation;
pub mod wire;

pub use action::{ACTIONS, Action, NUM_ACTIONS, POLICY_PERIOD_S};
pub use observation::{
    DepthImage, FrameStack, INVALID_NORMALISED, InvalidShares, ObservationSpec, Pixel,
};
pub use wire::{DepthFrame, FrameClock, WireError};
