//! Quadrotor rigid body, motors, and the cascaded ArduCopter-style controller.
