//! The contract between depthnav's trainer, simulator and companion.
//!
//! Whatever a policy's behaviour depends on is defined here once, so that the network sees the same
//! numbers in training (simulator stepped in-process) and in flight (companion fed over a link).
//!
//! # Layout
//! - [`action`]: the ten discrete actions (forward speed × yaw rate) and the policy rate.
//! - [`clearance`]: the nearest obstacle per image column over the flight altitude's rows (the
//!   classical baseline's input, the companion's OBSTACLE_DISTANCE).
//! - [`observation`]: depth normalisation, resizing and frame stacking, the network's input shape,
//!   and the [`CAMERA`] the shipped model is trained behind.
//! - [`wire`]: the depth-frame wire format the SITL (or a camera driver) sends to the companion.
//! - [`fragment`]: frames larger than one UDP datagram, split and put back together.
//! - [`stream`]: splitting a byte stream of back-to-back depth frames (TCP, a recorded file) into
//!   frames, resynchronising after damaged bytes.
//! - [`frames`]: conversions between the simulator's ENU/FLU frames and MAVLink's NED/FRD.
//! - [`link`]: MAVLink connection strings (`tcpin:`, `udpout:`, `serial:DEV:BAUD`…) shared by the
//!   SITL and the companion.
//! - [`logging`]: the SITL's and the companion's log set-up (`tracing`).
#![warn(missing_docs)]

pub mod action;
pub mod clearance;
pub mod fragment;
pub mod frames;
pub mod link;
pub mod logging;
pub mod observation;
pub mod signing_key;
pub mod stream;
pub mod wire;

pub use action::{ACTIONS, Action, NUM_ACTIONS, POLICY_PERIOD_S};
pub use observation::{
    CAMERA, CameraShape, DepthImage, FrameStack, INVALID_NORMALISED, InvalidShares,
    ObservationSpec, Pixel,
};
pub use stream::StreamDecoder;
pub use wire::{DepthFrame, Encoding, FrameClock, Intrinsics, WireError};
