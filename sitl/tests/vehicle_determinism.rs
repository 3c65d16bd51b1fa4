//! Determinism: the model is plain f32 arithmetic with no randomness or hidden state, so two clones fed
//! the same commands, and a reset vehicle replaying them, give bit-identical states.

use nalgebra::Vector3;
use sitl::vehicle::{ControllerGains, FrameParams, Quadrotor, Setpoint, VehicleState};

const DT: f32 = 0.005;

fn fly(quad: &mut Quadrotor) -> Vec<VehicleState> {
    let mut trace = Vec::new();
    for k in 0..400 {
        let forward = if k % 3 == 0 { 0.8 } else { 0.4 };
        let yaw_rate = [0.5, -0.25, 0.0, 0.25, -0.5][k % 5];
        quad.set_setpoint(Setpoint::body(forward, yaw_rate, 1.5));
        for _ in 0..8 {
            quad.step(DT);
            trace.push(*quad.state());
        }
    }
    trace
}

fn bits(state: &VehicleState) -> Vec<u32> {
    let q = state.attitude.quaternion();
    let mut out: Vec<u32> = [state.position, state.velocity, state.body_rates]
        .iter()
        .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
        .collect();
    out.extend([q.w, q.i, q.j, q.k].map(f32::to_bits));
    out.extend(state.motor_thrust.map(f32::to_bits));
    out.push(state.on_ground as u32);
    out
}

#[test]
fn clones_fed_the_same_commands_stay_bit_identical() {
    let mut first = Quadrotor::new(FrameParams::default(), ControllerGains::default());
    first.reset_hovering(Vector3::new(0.5, -1.0, 1.5), 0.2);
    let mut second = first.clone();
    let a = fly(&mut first);
    let b = fly(&mut second);
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(bits(x), bits(y), "diverged at step {i}");
    }
}

#[test]
fn reset_replays_the_same_trajectory() {
    let mut quad = Quadrotor::new(FrameParams::default(), ControllerGains::default());
    quad.reset_hovering(Vector3::new(0.5, -1.0, 1.5), 0.2);
    let a = fly(&mut quad);
    quad.reset_hovering(Vector3::new(0.5, -1.0, 1.5), 0.2);
    let b = fly(&mut quad);
    assert!(a.iter().zip(&b).all(|(x, y)| bits(x) == bits(y)));
}
