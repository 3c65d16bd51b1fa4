//! What the controller is asked to do: horizontal, vertical and yaw setpoints.

/// Horizontal motion demanded of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HorizontalSetpoint {
    /// Velocity in the yaw-aligned level frame (forward = the heading, left = 90° CCW of it), m/s.
    Body {
        /// Forward speed, m/s.
        forward_mps: f32,
        /// Leftward speed, m/s.
        left_mps: f32,
    },
    /// Velocity in the world ENU frame, m/s.
    World {
        /// Eastward speed, m/s.
        east_mps: f32,
        /// Northward speed, m/s.
        north_mps: f32,
    },
    /// Velocity in the world ENU frame, m/s, and an acceleration fed forward, m/s²: ArduCopter
    /// GUIDED's velocity-and-acceleration target. Build it with [`HorizontalSetpoint::velocity_accel`],
    /// which moves the velocity on by the acceleration as the target ages.
    WorldAccel {
        /// Eastward speed, m/s.
        east_mps: f32,
        /// Northward speed, m/s.
        north_mps: f32,
        /// Eastward acceleration, m/s².
        east_mps2: f32,
        /// Northward acceleration, m/s².
        north_mps2: f32,
    },
    /// Position to hold or fly to, m, world ENU: P on the position error gives the velocity setpoint,
    /// capped at `max_speed_mps`.
    Position {
        /// East coordinate, m.
        east_m: f32,
        /// North coordinate, m.
        north_m: f32,
    },
}

impl HorizontalSetpoint {
    /// GUIDED's velocity-and-acceleration target `age_s` seconds after it arrived (`velocity`,
    /// `accel`: world `[east, north]`, m/s and m/s²): ArduCopter projects the velocity forward by
    /// the acceleration every loop (`AC_PosControl::input_vel_accel_xy`) and feeds the
    /// acceleration forward, so a target with the turn's centripetal acceleration flies an arc
    /// where a velocity alone flies a chord. The one place this projection is computed, for the
    /// SITL's GUIDED and the trainer's emulation of it.
    pub fn velocity_accel(velocity: [f32; 2], accel: [f32; 2], age_s: f32) -> Self {
        Self::WorldAccel {
            east_mps: velocity[0] + accel[0] * age_s,
            north_mps: velocity[1] + accel[1] * age_s,
            east_mps2: accel[0],
            north_mps2: accel[1],
        }
    }
}

/// The centripetal acceleration `ω × v` of a horizontal velocity (world `[east, north]`, m/s)
/// turning counter-clockwise at `yaw_rate` rad/s: the velocity turned 90° left, times ω. What a
/// velocity that turns with the vehicle needs fed forward: in the controller's body-frame
/// setpoints and in the acceleration a GUIDED setpoint carries.
pub fn turn_accel(velocity: [f32; 2], yaw_rate: f32) -> [f32; 2] {
    [-velocity[1] * yaw_rate, velocity[0] * yaw_rate]
}

/// Vertical motion demanded of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VerticalSetpoint {
    /// Height of the body centre above the floor (world z), m. Resting on the floor is
    /// `gear_height_m` (0.1 m by default), not 0.
    Altitude {
        /// Target world z of the body centre, m.
        metres: f32,
    },
    /// Climb rate, m/s, positive up; clamped to `[-max_descent_mps, max_climb_mps]`.
    ClimbRate {
        /// Vertical speed, m/s.
        mps: f32,
    },
}

/// Yaw motion demanded of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum YawSetpoint {
    /// Yaw rate, rad/s, counter-clockwise seen from above positive (turn left).
    Rate {
        /// Yaw rate, rad/s.
        rps: f32,
    },
    /// Heading to turn to, rad, counter-clockwise from east (ENU); any value, wrapped internally.
    Heading {
        /// Target yaw, rad.
        rad: f32,
    },
}

/// A complete setpoint: one horizontal, one vertical and one yaw demand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    /// Horizontal velocity or position.
    pub horizontal: HorizontalSetpoint,
    /// Altitude or climb rate.
    pub vertical: VerticalSetpoint,
    /// Yaw rate or heading.
    pub yaw: YawSetpoint,
}

impl Setpoint {
    /// Hold still at `altitude_m` (world z of the body centre, m): zero horizontal velocity, zero yaw rate.
    pub fn hover(altitude_m: f32) -> Self {
        Self::body(0.0, 0.0, altitude_m)
    }

    /// The policy's command: `forward_mps` along the heading, `yaw_rate_rps` (CCW positive), altitude held
    /// at `altitude_m` (m).
    pub fn body(forward_mps: f32, yaw_rate_rps: f32, altitude_m: f32) -> Self {
        Self {
            horizontal: HorizontalSetpoint::Body { forward_mps, left_mps: 0.0 },
            vertical: VerticalSetpoint::Altitude { metres: altitude_m },
            yaw: YawSetpoint::Rate { rps: yaw_rate_rps },
        }
    }

    /// No motion demanded: zero velocity, zero climb rate, zero yaw rate. On the floor it keeps the
    /// vehicle there (motors at idle) once armed.
    pub fn still() -> Self {
        Self {
            horizontal: HorizontalSetpoint::World { east_mps: 0.0, north_mps: 0.0 },
            vertical: VerticalSetpoint::ClimbRate { mps: 0.0 },
            yaw: YawSetpoint::Rate { rps: 0.0 },
        }
    }

    /// True if every number in the setpoint is finite (no NaN or infinity).
    pub fn is_finite(&self) -> bool {
        let horizontal = match self.horizontal {
            HorizontalSetpoint::Body { forward_mps: a, left_mps: b }
            | HorizontalSetpoint::World { east_mps: a, north_mps: b }
            | HorizontalSetpoint::Position { east_m: a, north_m: b } => {
                a.is_finite() && b.is_finite()
            }
            HorizontalSetpoint::WorldAccel { east_mps, north_mps, east_mps2, north_mps2 } => {
                [east_mps, north_mps, east_mps2, north_mps2].iter().all(|v| v.is_finite())
            }
        };
        let vertical = match self.vertical {
            VerticalSetpoint::Altitude { metres: v } | VerticalSetpoint::ClimbRate { mps: v } => {
                v.is_finite()
            }
        };
        let yaw = match self.yaw {
            YawSetpoint::Rate { rps: v } | YawSetpoint::Heading { rad: v } => v.is_finite(),
        };
        horizontal && vertical && yaw
    }
}
