//! The cascaded ArduCopter-style controller. It reads the vehicle's state and a setpoint, and returns
//! motor thrust commands; it lives outside the physical model and shares only plain structs with it.
//!
//! Horizontal: (position P →) velocity PI → desired acceleration → tilt, limited to `max_tilt_rad`.
//! Vertical: altitude P → climb-rate PI → vertical acceleration → collective thrust divided by the
//! cosine of the actual tilt. Yaw: a heading target advanced by the yaw-rate setpoint (or turned toward
//! a heading setpoint). The tilt and the heading target form the attitude target; attitude P plus the
//! yaw-rate feedforward gives body rates; a body-rate PID (PI on yaw) gives angular accelerations,
//! scaled by the inertia into torques; the mixer turns collective and torques into motor thrusts.

use nalgebra::{UnitQuaternion, Vector2, Vector3};

use super::frame::{FrameParams, GRAVITY_MPS2};
use super::gains::ControllerGains;
use super::mixer::mix;
use super::setpoint::{HorizontalSetpoint, Setpoint, VerticalSetpoint, YawSetpoint, turn_accel};
use super::state::VehicleState;
use depthnav_contract::frames::wrap_pi;

/// Farthest the heading target may run ahead of the actual heading, rad: stops it winding up when the
/// yaw motors saturate or the vehicle sits on the floor.
const MAX_HEADING_LEAD_RAD: f32 = 0.5;
/// Largest roll/pitch rate the attitude loop commands, rad/s.
const MAX_TILT_RATE_RPS: f32 = 3.5;
/// On the floor, a climb demand at or below this (m/s) spools the motors down instead of taking off.
const TAKEOFF_CLIMB_MPS: f32 = 0.05;
/// Time to spool the collective from hover down to zero once landed, s.
const SPOOL_DOWN_S: f32 = 0.5;
/// Largest vertical acceleration the climb integrator may hold in flight, m/s².
const CLIMB_I_MAX_MPS2: f32 = 0.5 * GRAVITY_MPS2;
/// Tilt is computed as if at least this fraction of gravity were lifted, so that a hard descent
/// demand does not make the tilt undefined.
const MIN_LIFT_FRACTION: f32 = 0.1;
/// Largest tilt any limit may ask for, rad (80°).
const TILT_CEILING_RAD: f32 = 1.396;
/// The collective's tilt compensation stops growing beyond this tilt's cosine (60°).
const MIN_TILT_COSINE: f32 = 0.5;

/// Integrator and target state of the cascaded controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller {
    /// Horizontal velocity integrator, m/s², world ENU.
    velocity_integral: Vector2<f32>,
    /// Climb-rate integrator, m/s².
    climb_integral: f32,
    /// Body-rate integrators, rad/s², body FLU.
    rate_integral: Vector3<f32>,
    /// Body rates at the previous update, rad/s, for the D term.
    previous_rates: Vector3<f32>,
    /// Heading the attitude loop steers to, rad, ENU.
    heading_target: f32,
}

impl Controller {
    /// A controller primed for `state`: integrators empty, heading target at the current heading.
    pub fn new(state: &VehicleState) -> Self {
        Self {
            velocity_integral: Vector2::zeros(),
            climb_integral: 0.0,
            rate_integral: Vector3::zeros(),
            previous_rates: state.body_rates,
            heading_target: state.heading(),
        }
    }

    /// Empties the integrators and moves the heading target to the current heading.
    pub fn reset(&mut self, state: &VehicleState) {
        *self = Self::new(state);
    }

    /// The heading the attitude loop is steering to, rad, ENU, in (−π, π].
    pub fn heading_target(&self) -> f32 {
        self.heading_target
    }

    /// One control update of `dt` seconds: motor thrust commands, N, in the frame's motor order.
    ///
    /// `params` are the controller's model of the airframe (mass and inertia scale accelerations into
    /// force and torque). Non-finite setpoints are the caller's to reject (see
    /// [`super::Quadrotor::set_setpoint`]).
    pub fn update(
        &mut self,
        state: &VehicleState,
        setpoint: &Setpoint,
        params: &FrameParams,
        gains: &ControllerGains,
        dt: f32,
    ) -> [f32; 4] {
        let heading = state.heading();
        let yaw_rate = self.advance_heading_target(state, setpoint.yaw, heading, gains, dt);
        let accel_xy =
            self.horizontal_accel(state, setpoint.horizontal, heading, yaw_rate, gains, dt);
        let accel_z = self.vertical_accel(state, setpoint.vertical, gains, dt);

        // Thrust direction from the demanded acceleration, tilt limited (altitude keeps priority).
        let lift = (GRAVITY_MPS2 + accel_z).max(MIN_LIFT_FRACTION * GRAVITY_MPS2);
        let max_tilt = gains.max_tilt_rad.clamp(0.0, TILT_CEILING_RAD);
        let max_accel_xy = lift * max_tilt.tan();
        let mut tilt_accel = accel_xy * gains.accel_to_tilt;
        let tilt_norm = tilt_accel.norm();
        if tilt_norm > max_accel_xy {
            tilt_accel *= max_accel_xy / tilt_norm;
        }
        let thrust_direction = Vector3::new(tilt_accel.x, tilt_accel.y, lift).normalize();
        let tilt = UnitQuaternion::rotation_between(&Vector3::z(), &thrust_direction)
            .unwrap_or_else(UnitQuaternion::identity);
        let target =
            tilt * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.heading_target);

        // Attitude P plus the yaw-rate feedforward → body-rate setpoint.
        let error = (state.attitude.inverse() * target).scaled_axis();
        let feedforward =
            state.attitude.inverse_transform_vector(&Vector3::new(0.0, 0.0, yaw_rate));
        let max_yaw_rate = gains.max_yaw_rate_rps.max(0.0);
        let rate_setpoint = Vector3::new(
            (gains.attitude_p * error.x + feedforward.x)
                .clamp(-MAX_TILT_RATE_RPS, MAX_TILT_RATE_RPS),
            (gains.attitude_p * error.y + feedforward.y)
                .clamp(-MAX_TILT_RATE_RPS, MAX_TILT_RATE_RPS),
            (gains.yaw_attitude_p * error.z + feedforward.z).clamp(-max_yaw_rate, max_yaw_rate),
        );

        let angular_accel = self.rate_pid(state, &rate_setpoint, gains, dt);
        let inertia = params.inertia_kgm2;
        let rates = state.body_rates;
        let torque =
            inertia.component_mul(&angular_accel) + rates.cross(&inertia.component_mul(&rates));

        let body_up = state.attitude * Vector3::z();
        let collective =
            (params.mass_kg * (GRAVITY_MPS2 + accel_z) / body_up.z.max(MIN_TILT_COSINE)).max(0.0);
        mix(collective, &torque, params)
    }

    /// Moves the heading target by the yaw setpoint; returns the yaw-rate feedforward, rad/s (CCW +).
    fn advance_heading_target(
        &mut self,
        state: &VehicleState,
        yaw: YawSetpoint,
        heading: f32,
        gains: &ControllerGains,
        dt: f32,
    ) -> f32 {
        if state.on_ground {
            // The floor holds the heading: steer to where the vehicle points (ArduCopter does the same
            // while landed).
            self.heading_target = heading;
            return 0.0;
        }
        let max_rate = gains.max_yaw_rate_rps.max(0.0);
        let rate = match yaw {
            YawSetpoint::Rate { rps } => rps,
            YawSetpoint::Heading { rad } => gains.heading_p * wrap_pi(rad - self.heading_target),
        }
        .clamp(-max_rate, max_rate);
        let target = wrap_pi(self.heading_target + rate * dt);
        let lead = wrap_pi(target - heading);
        self.heading_target = if lead.abs() > MAX_HEADING_LEAD_RAD {
            wrap_pi(heading + MAX_HEADING_LEAD_RAD.copysign(lead))
        } else {
            target
        };
        rate
    }

    /// Horizontal velocity PI (after position P, if asked): desired acceleration, m/s², world ENU.
    fn horizontal_accel(
        &mut self,
        state: &VehicleState,
        horizontal: HorizontalSetpoint,
        heading: f32,
        yaw_rate: f32,
        gains: &ControllerGains,
        dt: f32,
    ) -> Vector2<f32> {
        let max_speed = gains.max_speed_mps.max(0.0);
        let (velocity_setpoint, feedforward) = match horizontal {
            HorizontalSetpoint::Body { forward_mps, left_mps } => {
                let (sin, cos) = heading.sin_cos();
                let world = Vector2::new(
                    forward_mps * cos - left_mps * sin,
                    forward_mps * sin + left_mps * cos,
                );
                let velocity = cap_norm(world, max_speed);
                // A body-frame velocity turns with the vehicle: feed forward its centripetal term.
                let [east_mps2, north_mps2] = turn_accel([velocity.x, velocity.y], yaw_rate);
                (velocity, Vector2::new(east_mps2, north_mps2))
            }
            HorizontalSetpoint::World { east_mps, north_mps } => {
                (cap_norm(Vector2::new(east_mps, north_mps), max_speed), Vector2::zeros())
            }
            HorizontalSetpoint::WorldAccel { east_mps, north_mps, east_mps2, north_mps2 } => (
                cap_norm(Vector2::new(east_mps, north_mps), max_speed),
                Vector2::new(east_mps2, north_mps2),
            ),
            HorizontalSetpoint::Position { east_m, north_m } => {
                let error = Vector2::new(east_m, north_m) - state.position.xy();
                (cap_norm(error * gains.position_p, max_speed), Vector2::zeros())
            }
        };
        if state.on_ground {
            // Level on the floor; friction holds the vehicle, so integrating would only wind up.
            self.velocity_integral = Vector2::zeros();
            return Vector2::zeros();
        }
        let error = velocity_setpoint - state.velocity.xy();
        self.velocity_integral = cap_norm(
            self.velocity_integral + error * (gains.velocity_i * dt),
            gains.velocity_i_max_mps2,
        );
        error * gains.velocity_p + self.velocity_integral + feedforward
    }

    /// Altitude P → climb-rate PI: desired vertical acceleration, m/s², positive up. On the floor
    /// without a climb demand it spools the collective down to zero.
    fn vertical_accel(
        &mut self,
        state: &VehicleState,
        vertical: VerticalSetpoint,
        gains: &ControllerGains,
        dt: f32,
    ) -> f32 {
        let climb_setpoint = match vertical {
            VerticalSetpoint::Altitude { metres } => gains.altitude_p * (metres - state.position.z),
            VerticalSetpoint::ClimbRate { mps } => mps,
        }
        .clamp(-gains.max_descent_mps.max(0.0), gains.max_climb_mps.max(0.0));

        if state.on_ground && climb_setpoint <= TAKEOFF_CLIMB_MPS {
            self.climb_integral =
                (self.climb_integral - GRAVITY_MPS2 * dt / SPOOL_DOWN_S).max(-GRAVITY_MPS2);
            return self.climb_integral;
        }
        if state.on_ground {
            // Taking off: start from the hover feedforward, not from a spooled-down integrator.
            self.climb_integral = self.climb_integral.max(0.0);
        }
        let error = climb_setpoint - state.velocity.z;
        self.climb_integral = (self.climb_integral + gains.climb_i * error * dt)
            .clamp(-CLIMB_I_MAX_MPS2, CLIMB_I_MAX_MPS2);
        (gains.climb_p * error + self.climb_integral).clamp(-GRAVITY_MPS2, GRAVITY_MPS2)
    }

    /// Body-rate PID (PI on yaw, D on the measurement): desired angular acceleration, rad/s², body FLU.
    fn rate_pid(
        &mut self,
        state: &VehicleState,
        rate_setpoint: &Vector3<f32>,
        gains: &ControllerGains,
        dt: f32,
    ) -> Vector3<f32> {
        let rates = state.body_rates;
        let error = rate_setpoint - rates;
        if state.on_ground {
            self.rate_integral = Vector3::zeros();
        } else {
            let limit = gains.rate_i_max_rps2.max(0.0);
            let step = Vector3::new(
                gains.rate_i * error.x,
                gains.rate_i * error.y,
                gains.yaw_rate_i * error.z,
            );
            self.rate_integral = (self.rate_integral + step * dt).map(|v| v.clamp(-limit, limit));
        }
        let rate_change = (rates - self.previous_rates) / dt;
        self.previous_rates = rates;
        Vector3::new(
            gains.rate_p * error.x - gains.rate_d * rate_change.x,
            gains.rate_p * error.y - gains.rate_d * rate_change.y,
            gains.yaw_rate_p * error.z,
        ) + self.rate_integral
    }
}

/// `v` scaled down to length `max` if longer.
fn cap_norm(v: Vector2<f32>, max: f32) -> Vector2<f32> {
    let norm = v.norm();
    if norm > max && norm > 0.0 { v * (max / norm) } else { v }
}
