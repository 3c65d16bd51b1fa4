//! The vehicle the front end flies: the simulator and the mode machine, stepped together
//! (ArduPilot SITL's order: mode machine → setpoint → physics → sensors), with the spawn a reboot
//! returns to and the lidar's sampling. What telemetry reports of it is its [`Snapshot`].

use std::sync::Arc;
use std::time::{SystemTime, UNIX_EPOCH};

use super::autopilot::{Autopilot, FenceZones, MissionCommand, Settings, VehicleView};
use super::geo::GeoOrigin;
use super::options::RunConfig;
use super::params::Params;
use super::telemetry::{self, MissionStatus, Snapshot};
use crate::sim::{Collision, SimConfig, Simulator};
use crate::vehicle::HorizontalSetpoint;
use crate::world::World;

/// Simulated seconds per vehicle-loop step (100 Hz, ArduCopter's fast loop is 400 Hz but the
/// controller inside the simulator runs at the physics rate anyway).
pub const STEP_S: f64 = 0.01;
/// Lidar scans per simulated second (DISTANCE_SENSOR is never sent faster than this changes).
pub const LIDAR_HZ: f64 = 10.0;

/// The simulated vehicle and its autopilot.
pub struct Vehicle {
    /// Physics and sensors.
    pub sim: Simulator,
    /// The mode machine.
    pub autopilot: Autopilot,
    /// Home's geodetic position.
    pub geo: GeoOrigin,
    /// Where a reboot puts the vehicle: floor position (m) and heading (rad).
    spawn: ([f32; 2], f32),
    /// The simulator's seed; each reboot takes the next.
    seed: u64,
    /// Unix time at (re)boot, µs: simulated time counts from here.
    boot_unix_us: u64,
    /// WPNAV_SPEED, m/s: the controller's horizontal speed limit unless DO_CHANGE_SPEED set
    /// another for position moves.
    wp_speed_mps: f32,
    /// The last lidar scan's nearest return, m.
    lidar_min_m: f32,
    next_lidar_s: f64,
}

fn unix_now_us() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_micros() as u64)
}

fn position(sim: &Simulator) -> [f32; 3] {
    let p = sim.state().position;
    [p.x, p.y, p.z]
}

impl Vehicle {
    /// On the floor at the map's spawn, facing as `config` says (printed, for scripts), disarmed.
    pub fn new(world: Arc<World>, sim_config: SimConfig, config: &RunConfig) -> Self {
        let spawn = world.map().spawn;
        let (yaw, source) = config.heading.heading(spawn.yaw);
        // Scripts read the heading from this line (docs/sitl-mavlink.md).
        println!(
            "sitl: spawn at x {:.2} y {:.2}, yaw_deg {:.3} ({source})",
            spawn.position[0],
            spawn.position[1],
            yaw.to_degrees()
        );
        let mut sim = Simulator::new(world, sim_config, config.seed);
        sim.reset_on_ground(spawn.position, yaw, config.seed);
        Self {
            autopilot: Autopilot::new(position(&sim)),
            geo: config.home,
            spawn: (spawn.position, yaw),
            seed: config.seed,
            boot_unix_us: unix_now_us(),
            lidar_min_m: sim.lidar_min_m(),
            next_lidar_s: 0.0,
            wp_speed_mps: sim.vehicle().gains().max_speed_mps,
            sim,
        }
    }

    /// Simulated time since boot, s.
    pub fn time_s(&self) -> f64 {
        self.sim.time_s()
    }

    /// Unix time at boot, µs.
    pub fn boot_unix_us(&self) -> u64 {
        self.boot_unix_us
    }

    /// The simulated clock as Unix time, µs (tlog stamps, SYSTEM_TIME).
    pub fn unix_us(&self) -> u64 {
        self.boot_unix_us + (self.sim.time_s() * 1e6) as u64
    }

    /// The vehicle as the autopilot sees it.
    pub fn view(&self) -> VehicleView {
        let st = self.sim.state();
        VehicleView {
            time_s: self.sim.time_s(),
            position: [st.position.x, st.position.y, st.position.z],
            velocity: [st.velocity.x, st.velocity.y, st.velocity.z],
            yaw: self.sim.heading(),
            landed: self.sim.vehicle().is_landed(),
        }
    }

    /// Everything telemetry reports, now; `params` says which sensors have failed, and the
    /// mission has `mission_count` items.
    pub fn snapshot(&self, params: &Params, mission_count: usize) -> Snapshot {
        let st = self.sim.state();
        let (attitude_ned, rates_frd) = telemetry::attitude_ned(
            &st.attitude,
            [st.body_rates.x, st.body_rates.y, st.body_rates.z],
        );
        let frame = self.sim.vehicle().params();
        let full = 4.0 * frame.max_thrust_per_motor_n;
        let thrust: f32 = st.motor_thrust.iter().sum();
        let lidar = self.sim.config().lidar;
        let view = self.view();
        let ap = &self.autopilot;
        Snapshot {
            time_s: self.sim.time_s(),
            boot_unix_us: self.boot_unix_us,
            position: view.position,
            velocity: view.velocity,
            attitude_ned,
            rates_frd,
            home: ap.home(),
            origin: ap.origin(),
            geo: self.geo,
            armed: ap.armed(),
            mode: ap.mode(),
            critical: ap.crashed(),
            landed: ap.landed(),
            landed_state: ap.landed_state(),
            throttle_pct: ((thrust / full).clamp(0.0, 1.0) * 100.0).round() as u16,
            motor_share: st.motor_thrust.map(|t| t / frame.max_thrust_per_motor_n),
            guided: ap.guided_now(),
            lidar_min_m: (!params.lidar_failed()).then_some(self.lidar_min_m),
            lidar_range_m: [lidar.min_range_m, lidar.max_range_m],
            depth_healthy: !params.depth_failed(),
            prearm_ok: !ap.crashed() && view.landed,
            mission: MissionStatus::of(ap, mission_count),
            fence: ap.fence_status(&params.fence()),
        }
    }

    /// One step of [`STEP_S`]: the autopilot decides, the physics moves, the lidar samples. A
    /// collision crashes the autopilot and is returned.
    pub fn step(&mut self, settings: &Settings, mission: &[MissionCommand]) -> Option<Collision> {
        let view = self.view();
        let setpoint = self.autopilot.update(&view, settings, mission);
        if self.autopilot.armed() != self.sim.vehicle().armed() {
            self.sim.vehicle_mut().set_armed(self.autopilot.armed());
        }
        // DO_CHANGE_SPEED: position moves fly at its speed, everything else at WPNAV_SPEED.
        let speed = match (setpoint.horizontal, self.autopilot.position_speed_mps()) {
            (HorizontalSetpoint::Position { .. }, Some(mps)) => mps,
            _ => self.wp_speed_mps,
        };
        self.sim.vehicle_mut().gains_mut().max_speed_mps = speed;
        self.sim.set_setpoint(setpoint);
        let collision = self.sim.step(STEP_S as f32);
        if let Some(c) = &collision {
            self.autopilot.crash(&c.obstacle);
        }
        let now = self.sim.time_s();
        if now + 1e-9 >= self.next_lidar_s {
            self.next_lidar_s = now + 1.0 / LIDAR_HZ;
            self.lidar_min_m = self.sim.lidar_min_m();
        }
        collision
    }

    /// The parameters' controller limits and sensor noise, into the simulator.
    pub fn apply(&mut self, params: &Params) {
        params.apply_gains(self.sim.vehicle_mut().gains_mut());
        self.wp_speed_mps = self.sim.vehicle().gains().max_speed_mps;
        params.apply_noise(self.sim.noise_mut());
    }

    /// A reboot: back on the floor at the spawn, disarmed, time from zero (the Unix clock goes
    /// on), the next seed; the stored `mission` and `fence` come back, as from ArduPilot's storage.
    pub fn reboot(&mut self, mission: &[MissionCommand], fence: &FenceZones) {
        self.boot_unix_us = self.unix_us();
        self.seed = self.seed.wrapping_add(1);
        self.sim.reset_on_ground(self.spawn.0, self.spawn.1, self.seed);
        self.autopilot.reboot(position(&self.sim));
        self.autopilot.mission_changed(mission);
        self.autopilot.fence_changed(fence);
        self.next_lidar_s = 0.0;
    }
}
