//! GUIDED: the takeoff climb, then the last target received (a position or a world velocity),
//! with ArduCopter's velocity timeout (GUID_TIMEOUT) and a zero climb rate holding the height.

use super::setpoints::{HEIGHT_TOLERANCE_M, climb_to, hold_at};
use super::types::{Settings, VehicleView};
use crate::vehicle::{HorizontalSetpoint, Setpoint, VerticalSetpoint, YawSetpoint};

/// How the vehicle's heading should move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum YawTarget {
    /// Keep the heading (yaw rate 0).
    Hold,
    /// Turn to this heading, rad, ENU.
    Heading(f32),
    /// Turn at this rate, rad/s, counter-clockwise positive (ENU).
    Rate(f32),
}

/// What GUIDED flies, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GuidedTarget {
    /// Fly to and hold a position: `[east, north, z]`, m, z the body-centre height (world).
    Position {
        /// Target, m, ENU.
        position: [f32; 3],
        /// Heading demand.
        yaw: YawTarget,
    },
    /// Fly at a world velocity: `[east, north, up]`, m/s. Zero `up` holds the altitude.
    Velocity {
        /// Velocity, m/s, ENU.
        velocity: [f32; 3],
        /// Horizontal acceleration `[east, north]`, m/s² (zero for a velocity alone): fed
        /// forward, and the velocity moved on by it as the target ages, as ArduCopter's
        /// velocity-and-acceleration target is (`HorizontalSetpoint::velocity_accel`).
        accel: [f32; 2],
        /// Heading demand.
        yaw: YawTarget,
    },
}

/// Climb rates under this are "hold the altitude", m/s.
const CLIMB_DEADBAND_MPS: f32 = 1e-3;

fn is_level(velocity: [f32; 3]) -> bool {
    velocity[2].abs() < CLIMB_DEADBAND_MPS
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Command {
    target: GuidedTarget,
    received_s: f64,
    /// Height held while the target's climb rate is zero.
    hold_z: f32,
}

/// GUIDED's state: a takeoff climbing, and the target flown after it.
#[derive(Debug, Clone, Default)]
pub struct Guided {
    /// NAV_TAKEOFF's target while the climb lasts, world ENU, m.
    takeoff: Option<[f32; 3]>,
    command: Option<Command>,
}

impl Guided {
    /// Whether a takeoff climb is under way.
    pub fn taking_off(&self) -> bool {
        self.takeoff.is_some()
    }

    /// Forgets the takeoff and the target.
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// Starts a takeoff climb to `target` (world ENU, m); any target is forgotten.
    pub fn start_takeoff(&mut self, target: [f32; 3]) {
        self.takeoff = Some(target);
        self.command = None;
    }

    /// Ends the takeoff climb (a new target does, once off the floor, as in ArduCopter).
    pub fn end_takeoff(&mut self) {
        self.takeoff = None;
    }

    /// What GUIDED flies now: the takeoff climb's target, else the last target, else `hold` (the
    /// position held without a target). POSITION_TARGET_LOCAL_NED reports it.
    pub fn target(&self, hold: [f32; 3]) -> GuidedTarget {
        match (self.takeoff, self.command) {
            (Some(position), _) => GuidedTarget::Position { position, yaw: YawTarget::Hold },
            (None, Some(cmd)) => cmd.target,
            (None, None) => GuidedTarget::Position { position: hold, yaw: YawTarget::Hold },
        }
    }

    /// Flies `target` from now. A level velocity target after another keeps that one's height.
    pub fn set_target(&mut self, target: GuidedTarget, view: &VehicleView) {
        let keep_height = match (self.command, target) {
            (Some(prev), GuidedTarget::Velocity { velocity, .. })
                if is_level(velocity)
                    && matches!(prev.target, GuidedTarget::Velocity { velocity: p, .. } if is_level(p)) =>
            {
                prev.hold_z
            }
            _ => view.position[2],
        };
        self.command = Some(Command { target, received_s: view.time_s, hold_z: keep_height });
    }

    /// Drops the target; returns where to hold: here, at the held height of a level velocity
    /// target.
    pub fn stop(&mut self, view: &VehicleView) -> [f32; 3] {
        let mut hold = view.position;
        if let Some(Command { target: GuidedTarget::Velocity { velocity, .. }, hold_z, .. }) =
            self.command
            && is_level(velocity)
        {
            hold[2] = hold_z;
        }
        self.command = None;
        hold
    }

    /// CONDITION_YAW: keep flying the target (or hold the takeoff target or `hold`) facing
    /// `heading` (rad, ENU).
    pub fn face(&mut self, heading: f32, view: &VehicleView, hold: [f32; 3]) {
        let target = match self.command {
            Some(Command { target: GuidedTarget::Velocity { velocity, accel, .. }, .. }) => {
                GuidedTarget::Velocity { velocity, accel, yaw: YawTarget::Heading(heading) }
            }
            Some(Command { target: GuidedTarget::Position { position, .. }, .. }) => {
                GuidedTarget::Position { position, yaw: YawTarget::Heading(heading) }
            }
            None => {
                let position = self.takeoff.unwrap_or(hold);
                GuidedTarget::Position { position, yaw: YawTarget::Heading(heading) }
            }
        };
        let (received_s, hold_z) =
            self.command.map_or((view.time_s, view.position[2]), |c| (c.received_s, c.hold_z));
        self.command = Some(Command { target, received_s, hold_z });
    }

    /// One step of GUIDED in flight. `hold` is where to stay without a target; a finished
    /// takeoff or a timed-out velocity target moves it.
    pub fn setpoint(
        &mut self,
        view: &VehicleView,
        settings: &Settings,
        hold: &mut [f32; 3],
    ) -> Setpoint {
        if let Some(t) = self.takeoff {
            if view.position[2] >= t[2] - HEIGHT_TOLERANCE_M {
                self.takeoff = None;
                *hold = t;
            } else {
                return climb_to(t);
            }
        }
        let Some(cmd) = self.command else {
            return hold_at(*hold);
        };
        match cmd.target {
            GuidedTarget::Velocity { velocity, accel, yaw } => {
                if view.time_s - cmd.received_s > settings.guided_timeout_s as f64 {
                    // ArduCopter stops (velocity zero) and holds where it is.
                    self.command = None;
                    *hold = [view.position[0], view.position[1], cmd.hold_z];
                    if !is_level(velocity) {
                        hold[2] = view.position[2];
                    }
                    return hold_at(*hold);
                }
                let vertical = if is_level(velocity) {
                    VerticalSetpoint::Altitude { metres: cmd.hold_z }
                } else {
                    VerticalSetpoint::ClimbRate { mps: velocity[2] }
                };
                let horizontal = if accel == [0.0; 2] {
                    HorizontalSetpoint::World { east_mps: velocity[0], north_mps: velocity[1] }
                } else {
                    let age_s = (view.time_s - cmd.received_s) as f32;
                    HorizontalSetpoint::velocity_accel([velocity[0], velocity[1]], accel, age_s)
                };
                Setpoint { horizontal, vertical, yaw: yaw_setpoint(yaw) }
            }
            GuidedTarget::Position { position, yaw } => Setpoint {
                horizontal: HorizontalSetpoint::Position {
                    east_m: position[0],
                    north_m: position[1],
                },
                vertical: VerticalSetpoint::Altitude { metres: position[2] },
                yaw: yaw_setpoint(yaw),
            },
        }
    }
}

fn yaw_setpoint(yaw: YawTarget) -> YawSetpoint {
    match yaw {
        YawTarget::Hold => YawSetpoint::Rate { rps: 0.0 },
        YawTarget::Heading(rad) => YawSetpoint::Heading { rad },
        YawTarget::Rate(rps) => YawSetpoint::Rate { rps },
    }
}
