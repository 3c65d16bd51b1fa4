//! Flying into an obstacle or a wall is reported as a collision naming it, at the moment the
//! 0.3 m body touches it; the vehicle is then disarmed and falls.

mod common;

use std::sync::Arc;

use sitl::map::ObstacleShape;
use sitl::sim::{SimConfig, Simulator};
use sitl::vehicle::Setpoint;
use sitl::world::{Surface, World};

fn world() -> Arc<World> {
    common::one_obstacle_room(
        "collision",
        "bin-7",
        ObstacleShape::Cylinder { center: [2.0, 0.0], radius: 0.4, height: 3.0 },
    )
}

#[test]
fn flying_into_a_cylinder_names_it() {
    let mut sim = Simulator::new(world(), SimConfig::default(), 0);
    sim.reset_hovering([0.0, 0.0], 1.5, 0.0, 0);
    sim.set_setpoint(Setpoint::body(0.8, 0.0, 1.5));
    let mut hit = None;
    for _ in 0..50 {
        if let Some(c) = sim.step(0.2) {
            hit = Some(c);
            break;
        }
    }
    let hit = hit.expect("flying at a cylinder 2 m ahead must collide within 10 s");
    assert_eq!(hit.obstacle, "bin-7");
    assert_eq!(hit.surface, Surface::Obstacle(0));
    // The body's surface meets the cylinder's: centre ~0.7 m from the axis.
    let gap = (hit.position[0] - 2.0).hypot(hit.position[1]) - 0.4 - 0.3;
    assert!(gap.abs() < 0.02, "contact reported {gap} m from touching");
    assert!(!sim.vehicle().armed(), "a crash disarms");
    assert_eq!(sim.collision(), Some(&hit));
    // Later steps report nothing new; the vehicle falls to the floor.
    for _ in 0..20 {
        assert!(sim.step(0.2).is_none());
    }
    assert!(
        sim.state().position.z < 0.5,
        "a crashed vehicle falls, z = {}",
        sim.state().position.z
    );
}

#[test]
fn flying_into_the_boundary_names_the_wall() {
    let mut sim = Simulator::new(world(), SimConfig::default(), 0);
    sim.reset_hovering([0.0, 3.0], 1.5, std::f32::consts::FRAC_PI_2, 0);
    sim.set_setpoint(Setpoint::body(0.8, 0.0, 1.5));
    let hit = (0..50).find_map(|_| sim.step(0.2)).expect("must reach the north wall");
    assert_eq!(hit.obstacle, "north wall");
}

#[test]
fn hovering_in_free_space_and_standing_on_the_floor_are_not_collisions() {
    let mut sim = Simulator::new(world(), SimConfig::default(), 0);
    assert!(sim.step(2.0).is_none(), "resting on the floor is not a crash");
    sim.reset_hovering([0.0, 0.0], 1.5, 0.0, 0);
    assert!(sim.step(5.0).is_none());
    assert!((sim.time_s() - 5.0).abs() < 1e-9);
}
