//! Takeoff from the floor and landing.
//!
//! Expected physics: disarmed on the floor the vehicle rests on its gear (body centre at
//! `gear_height_m`), landed. Armed with a 1.5 m altitude setpoint it climbs at up to `max_climb_mps`
//! and settles at 1.5 m within about 5 s without passing 1.65 m. A descent at a constant climb rate
//! brings it down onto the floor (not a crash): the floor stops it, the controller spools the motors
//! down, and after about a second of low thrust on the floor the land detector reports landed.
//! Disarmed, the motors spin down to zero with their lag.

use sitl::vehicle::{ControllerGains, FrameParams, Quadrotor, Setpoint, VerticalSetpoint};

const DT: f32 = 0.005;

fn on_floor() -> Quadrotor {
    let mut quad = Quadrotor::new(FrameParams::default(), ControllerGains::default());
    quad.reset_on_ground([1.0, -2.0], 0.7);
    quad
}

#[test]
fn disarmed_vehicle_rests_on_its_gear() {
    let mut quad = on_floor();
    assert!(quad.is_landed() && !quad.armed());
    for _ in 0..400 {
        quad.step(DT);
    }
    let state = quad.state();
    assert!(state.on_ground && quad.is_landed());
    assert_eq!(state.position.z, quad.params().gear_height_m);
    assert_eq!(state.velocity.norm(), 0.0);
    assert_eq!(state.motor_thrust, [0.0; 4]);
}

#[test]
fn takes_off_to_1_5m_within_5s_without_overshoot() {
    let mut quad = on_floor();
    quad.set_armed(true);
    quad.set_setpoint(Setpoint::hover(1.5));
    let mut settled_at_s = None;
    let mut max_altitude_m = f32::MIN;
    for i in 1..=2000 {
        quad.step(DT);
        let z = quad.state().position.z;
        max_altitude_m = max_altitude_m.max(z);
        if (z - 1.5).abs() > 0.05 {
            settled_at_s = None;
        } else if settled_at_s.is_none() {
            settled_at_s = Some(i as f32 * DT);
        }
    }
    println!("takeoff to 1.5 m: within 5 cm from {settled_at_s:?} s on, max {max_altitude_m:.3} m");
    let settled_at_s = settled_at_s.expect("did not settle at 1.5 m");
    assert!(settled_at_s <= 5.0, "settled within 5 cm at {settled_at_s} s");
    assert!(max_altitude_m < 1.65, "climbed to {max_altitude_m} m");
    assert!(!quad.state().on_ground && !quad.is_landed());
    let [x, y] = [quad.state().position.x, quad.state().position.y];
    assert!((x - 1.0).hypot(y + 2.0) < 0.05, "drifted to ({x}, {y})");
}

#[test]
fn descent_lands_and_disarming_stops_the_motors() {
    let mut quad = on_floor();
    quad.set_armed(true);
    quad.set_setpoint(Setpoint::hover(1.5));
    for _ in 0..1200 {
        quad.step(DT);
    }
    let mut descend = *quad.setpoint();
    descend.vertical = VerticalSetpoint::ClimbRate { mps: -0.5 };
    quad.set_setpoint(descend);
    let mut touchdown_s = None;
    let mut landed_s = None;
    let mut touchdown_speed_mps = 0.0;
    for i in 1..=2000 {
        let vertical_speed = quad.state().velocity.z;
        quad.step(DT);
        if touchdown_s.is_none() && quad.state().on_ground {
            touchdown_s = Some(i as f32 * DT);
            touchdown_speed_mps = vertical_speed;
        }
        if quad.is_landed() {
            landed_s = Some(i as f32 * DT);
            break;
        }
    }
    println!(
        "descent at 0.5 m/s: touchdown at {touchdown_s:?} s ({touchdown_speed_mps:.2} m/s), landed at {landed_s:?} s"
    );
    let touchdown_s = touchdown_s.expect("never touched the floor");
    let landed_s = landed_s.expect("land detector never triggered");
    assert!(
        (0.9..3.0).contains(&(landed_s - touchdown_s)),
        "landed {} s after touchdown",
        landed_s - touchdown_s
    );
    assert!(quad.state().on_ground);
    assert_eq!(quad.state().position.z, quad.params().gear_height_m);

    quad.set_armed(false);
    for _ in 0..200 {
        quad.step(DT);
    }
    let thrust: f32 = quad.state().motor_thrust.iter().sum();
    assert!(thrust < 1e-6, "motors still give {thrust} N after 1 s disarmed");
    assert!(quad.is_landed() && quad.state().on_ground);
}

#[test]
fn armed_on_the_floor_without_a_climb_demand_stays_down() {
    let mut quad = on_floor();
    quad.set_armed(true);
    for _ in 0..400 {
        quad.step(DT);
    }
    assert!(quad.state().on_ground && quad.is_landed());
}
