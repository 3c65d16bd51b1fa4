//! Gains and limits of the cascaded controller (ArduCopter's `PSC_*` and `ATC_*` parameters).

/// Gains and limits of [`super::Controller`]. Acceleration-valued terms are in m/s² (linear) or rad/s²
/// (angular); the controller turns them into force and torque with the frame's mass and inertia.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerGains {
    /// Horizontal position P: velocity setpoint per metre of position error, 1/s.
    pub position_p: f32,
    /// Horizontal velocity P: acceleration per m/s of velocity error, 1/s.
    pub velocity_p: f32,
    /// Horizontal velocity I: acceleration per m of integrated velocity error, 1/s².
    pub velocity_i: f32,
    /// Largest acceleration the velocity integrator may hold, m/s² (it only has to cancel drag).
    pub velocity_i_max_mps2: f32,
    /// Scale from desired horizontal acceleration to tilt, as `tilt = atan(accel_to_tilt · a / g)`:
    /// 1.0 is the exact rigid-body relation.
    pub accel_to_tilt: f32,
    /// Roll/pitch attitude P: body rate per radian of tilt error, 1/s.
    pub attitude_p: f32,
    /// Yaw attitude P: yaw rate per radian of error to the heading target, 1/s.
    pub yaw_attitude_p: f32,
    /// Heading setpoint P: rate at which the heading target turns toward a `Heading` setpoint, per
    /// radian of error, 1/s (capped at `max_yaw_rate_rps`).
    pub heading_p: f32,
    /// Roll/pitch rate P: angular acceleration per rad/s of rate error, 1/s.
    pub rate_p: f32,
    /// Roll/pitch rate I: angular acceleration per radian of integrated rate error, 1/s².
    pub rate_i: f32,
    /// Roll/pitch rate D: angular acceleration per rad/s² of rate change (on the measurement), unitless.
    pub rate_d: f32,
    /// Yaw rate P: angular acceleration per rad/s of yaw-rate error, 1/s.
    pub yaw_rate_p: f32,
    /// Yaw rate I: angular acceleration per radian of integrated yaw-rate error, 1/s².
    pub yaw_rate_i: f32,
    /// Largest angular acceleration any rate integrator may hold, rad/s².
    pub rate_i_max_rps2: f32,
    /// Altitude P: climb rate per metre of altitude error, 1/s.
    pub altitude_p: f32,
    /// Climb-rate P: vertical acceleration per m/s of climb-rate error, 1/s.
    pub climb_p: f32,
    /// Climb-rate I: vertical acceleration per m of integrated climb-rate error, 1/s².
    pub climb_i: f32,
    /// Largest horizontal speed the controller commands, m/s (any horizontal setpoint is capped to it).
    pub max_speed_mps: f32,
    /// Largest climb rate, m/s.
    pub max_climb_mps: f32,
    /// Largest descent rate, m/s (a positive number).
    pub max_descent_mps: f32,
    /// Largest tilt from level, rad.
    pub max_tilt_rad: f32,
    /// Largest commanded yaw rate, rad/s.
    pub max_yaw_rate_rps: f32,
}

impl Default for ControllerGains {
    /// Gains tuned for [`super::FrameParams::default`]: 0.8 m/s forward reached (95%) in 0.5 s
    /// with about 1% overshoot; limits for indoor flight.
    fn default() -> Self {
        Self {
            position_p: 1.0,
            velocity_p: 4.0,
            velocity_i: 1.0,
            velocity_i_max_mps2: 2.0,
            accel_to_tilt: 1.0,
            attitude_p: 12.0,
            yaw_attitude_p: 5.0,
            heading_p: 2.0,
            rate_p: 40.0,
            rate_i: 20.0,
            rate_d: 0.5,
            yaw_rate_p: 20.0,
            yaw_rate_i: 10.0,
            rate_i_max_rps2: 20.0,
            altitude_p: 1.5,
            climb_p: 5.0,
            climb_i: 2.0,
            max_speed_mps: 2.0,
            max_climb_mps: 1.0,
            max_descent_mps: 0.7,
            max_tilt_rad: 30f32.to_radians(),
            max_yaw_rate_rps: 1.5,
        }
    }
}
