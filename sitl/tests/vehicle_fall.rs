//! Disarming in flight.
//!
//! Expected physics: disarmed at 1.5 m, the motors spin down with their lag and the vehicle falls; the
//! floor stops it at its gear height, levels it and friction brings it to rest. It is then landed. A
//! hard touchdown is not a crash here: the world, not the vehicle, decides collisions.

use nalgebra::Vector3;
use sitl::vehicle::{ControllerGains, FrameParams, Quadrotor, Setpoint};

const DT: f32 = 0.005;

#[test]
fn disarmed_in_flight_falls_and_comes_to_rest_on_the_floor() {
    let mut quad = Quadrotor::new(FrameParams::default(), ControllerGains::default());
    quad.reset_hovering(Vector3::new(0.0, 0.0, 1.5), 0.0);
    quad.set_setpoint(Setpoint::body(0.8, 0.5, 1.5));
    for _ in 0..200 {
        quad.step(DT);
    }
    quad.set_armed(false);
    let mut impact_speed = 0.0f32;
    for _ in 0..800 {
        let falling = quad.state().velocity.z;
        quad.step(DT);
        if quad.state().on_ground && impact_speed == 0.0 {
            impact_speed = -falling;
        }
    }
    println!("disarmed at 1.5 m: hit the floor at {impact_speed:.2} m/s");
    let state = quad.state();
    assert!(impact_speed > 3.0, "fell too slowly: {impact_speed} m/s");
    assert!(state.on_ground && quad.is_landed());
    assert_eq!(state.position.z, quad.params().gear_height_m);
    assert_eq!(state.velocity.norm(), 0.0, "still sliding");
    assert_eq!(state.body_rates.norm(), 0.0, "still turning");
    let up = state.attitude * Vector3::z();
    assert!((up.z - 1.0).abs() < 1e-6, "not level");
}
