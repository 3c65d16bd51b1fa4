//! Quadrotor rigid body, motors, and the cascaded ArduCopter-style controller.
//!
//! Layered as ArduPilot's SITL: the frame table ([`FrameParams`]) → motors ([`motor`]) → rigid body
//! and floor contact ([`dynamics`]); the [`Controller`] sits outside the model and exchanges plain
//! structs with it ([`VehicleState`] in, motor thrusts out). [`Quadrotor`] ties them together.
//! See docs/vehicle.md for the parameters, the controller structure and the measured step response.

pub mod controller;
pub mod dynamics;
pub mod frame;
pub mod gains;
pub mod land_detector;
pub mod mixer;
pub mod motor;
pub mod quadrotor;
pub mod setpoint;
pub mod state;

pub use controller::Controller;
pub use frame::{FrameParams, GRAVITY_MPS2, MOTOR_YAW_SIGN};
pub use gains::ControllerGains;
pub use land_detector::LandDetector;
pub use quadrotor::Quadrotor;
pub use setpoint::{HorizontalSetpoint, Setpoint, VerticalSetpoint, YawSetpoint, turn_accel};
pub use state::VehicleState;
