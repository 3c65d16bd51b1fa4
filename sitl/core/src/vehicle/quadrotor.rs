//! The quadrotor: the physical model under its controller, the object the simulator steps.

use nalgebra::Vector3;

use super::controller::Controller;
use super::dynamics;
use super::frame::FrameParams;
use super::gains::ControllerGains;
use super::land_detector::LandDetector;
use super::setpoint::Setpoint;
use super::state::VehicleState;

/// A quadrotor flying under its cascaded controller: cheap to clone (plain data, no heap), and
/// deterministic: the same commands give bit-identical states.
#[derive(Debug, Clone)]
pub struct Quadrotor {
    params: FrameParams,
    gains: ControllerGains,
    state: VehicleState,
    setpoint: Setpoint,
    controller: Controller,
    land_detector: LandDetector,
    armed: bool,
}

impl Quadrotor {
    /// A disarmed quadrotor resting on the floor at the origin, facing east.
    pub fn new(params: FrameParams, gains: ControllerGains) -> Self {
        let state = VehicleState::at_rest(Vector3::new(0.0, 0.0, params.gear_height_m), 0.0);
        Self {
            params,
            gains,
            state,
            setpoint: Setpoint::still(),
            controller: Controller::new(&state),
            land_detector: LandDetector::landed(),
            armed: false,
        }
    }

    /// Places the vehicle on the floor at `position_xy` (m, `[east, north]`) facing `yaw` (rad, ENU):
    /// disarmed, motors stopped, landed, setpoint [`Setpoint::still`].
    pub fn reset_on_ground(&mut self, position_xy: [f32; 2], yaw: f32) {
        let position = Vector3::new(position_xy[0], position_xy[1], self.params.gear_height_m);
        self.state = VehicleState::at_rest(position, yaw);
        self.setpoint = Setpoint::still();
        self.controller.reset(&self.state);
        self.land_detector = LandDetector::landed();
        self.armed = false;
    }

    /// Places the vehicle hovering at `position` (m, world ENU, the body centre) facing `yaw` (rad,
    /// ENU): armed, level and still, each motor at hover thrust, the controller primed and the setpoint
    /// [`Setpoint::hover`] at `position.z`. The start of a training episode.
    pub fn reset_hovering(&mut self, position: Vector3<f32>, yaw: f32) {
        self.state = VehicleState::at_rest(position, yaw);
        self.state.on_ground = false;
        self.state.motor_thrust = [self.params.hover_thrust_per_motor_n(); 4];
        self.setpoint = Setpoint::hover(position.z);
        self.controller.reset(&self.state);
        self.land_detector = LandDetector::flying();
        self.armed = true;
    }

    /// Arms or disarms. Disarmed, the motors are commanded to zero and spin down with their lag; either
    /// change empties the controller's integrators.
    pub fn set_armed(&mut self, armed: bool) {
        if armed != self.armed {
            self.controller.reset(&self.state);
            self.armed = armed;
        }
    }

    /// True while armed.
    pub fn armed(&self) -> bool {
        self.armed
    }

    /// Sets what the controller tracks from the next step on. A setpoint holding any non-finite number
    /// (NaN, ±∞) is ignored and the previous setpoint kept: validation belongs to the caller (the MAVLink
    /// layer rejects such commands), this only keeps the state finite. Out-of-range values are fine:
    /// the controller caps them at its limits.
    pub fn set_setpoint(&mut self, setpoint: Setpoint) {
        if setpoint.is_finite() {
            self.setpoint = setpoint;
        }
    }

    /// The setpoint being tracked.
    pub fn setpoint(&self) -> &Setpoint {
        &self.setpoint
    }

    /// One physics step of `dt` seconds (0.005 s, 200 Hz, or less): controller → motor lag →
    /// forces and torques → integration → floor contact → land detector. A `dt` that is not a
    /// positive finite number does nothing.
    pub fn step(&mut self, dt: f32) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let command = if self.armed {
            self.controller.update(&self.state, &self.setpoint, &self.params, &self.gains, dt)
        } else {
            [0.0; 4]
        };
        dynamics::step(&mut self.state, &command, &self.params, dt);
        self.land_detector.update(&self.state, &self.params, dt);
    }

    /// The physical state after the last step.
    pub fn state(&self) -> &VehicleState {
        &self.state
    }

    /// Yaw, rad, counter-clockwise from east, in (−π, π].
    pub fn heading(&self) -> f32 {
        self.state.heading()
    }

    /// ArduCopter-like land detector: true once the vehicle has rested on the floor with total thrust
    /// under a quarter of its weight for about 1 s (true right after [`Self::reset_on_ground`]).
    pub fn is_landed(&self) -> bool {
        self.land_detector.is_landed()
    }

    /// The frame's physical parameters.
    pub fn params(&self) -> &FrameParams {
        &self.params
    }

    /// The controller's gains and limits.
    pub fn gains(&self) -> &ControllerGains {
        &self.gains
    }

    /// The controller's gains and limits, to change (the MAVLink layer maps parameters such as the
    /// speed and tilt limits here). Takes effect on the next step.
    pub fn gains_mut(&mut self) -> &mut ControllerGains {
        &mut self.gains
    }

    /// The controller's internal state (integrators, heading target).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }
}
