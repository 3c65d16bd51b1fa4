//! The headless stepping API: one world, one vehicle, its sensors, and simulated time.
//!
//! The trainer calls it directly — set a setpoint, advance time, read sensors and collisions — with no
//! sockets or threads; the SITL binary wraps the same type in MAVLink. Stepping allocates nothing, and
//! the same world, seed and commands give a bit-identical trajectory. A `Simulator` is cheap to clone
//! (the world is shared behind an `Arc`), so a trainer can run several.

use std::sync::Arc;

use depthnav_contract::DepthImage;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::sensors::{CameraConfig, DepthCamera, Lidar, LidarConfig, NoiseConfig};
use crate::vehicle::{ControllerGains, FrameParams, Quadrotor, Setpoint, VehicleState};
use crate::world::{Surface, World};

/// Everything about a simulator that is not the world.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Physics steps per simulated second (200).
    pub physics_hz: u32,
    /// Radius of the sphere that stands for the vehicle's body in contact tests, m (0.3).
    pub body_radius_m: f32,
    /// Depth camera.
    pub camera: CameraConfig,
    /// Planar lidar.
    pub lidar: LidarConfig,
    /// Sensor noise and faults (off by default).
    pub noise: NoiseConfig,
    /// Airframe.
    pub frame: FrameParams,
    /// Flight controller gains and limits.
    pub gains: ControllerGains,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            physics_hz: 200,
            body_radius_m: 0.3,
            camera: CameraConfig::default(),
            lidar: LidarConfig::default(),
            noise: NoiseConfig::default(),
            frame: FrameParams::default(),
            gains: ControllerGains::default(),
        }
    }
}

/// A contact between the vehicle's body and the world: the vehicle has crashed.
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    /// What it hit: the obstacle's name from the map, "north wall", "ceiling"…
    pub obstacle: String,
    /// What it hit, as a world surface.
    pub surface: Surface,
    /// Simulated time of the contact, s.
    pub time_s: f64,
    /// Body centre at the contact, world ENU, m.
    pub position: [f32; 3],
}

/// One simulated vehicle in one world.
#[derive(Clone)]
pub struct Simulator {
    world: Arc<World>,
    config: SimConfig,
    vehicle: Quadrotor,
    camera: DepthCamera,
    lidar: Lidar,
    rng: ChaCha8Rng,
    /// Whole physics steps taken since the last reset; time is derived from it so it never drifts.
    steps: u64,
    collision: Option<Collision>,
    /// Rendered frames, oldest first when latency is on: `depth_latency_frames + 1` of them.
    depth_frames: Vec<DepthImage>,
    /// Simulated capture time of each slot of `depth_frames`, s.
    depth_times_s: Vec<f64>,
    /// Capture time of the frame the last [`Simulator::depth_frame`] returned, s.
    delivered_time_s: f64,
    /// The slot of `depth_frames` written by the last render.
    depth_slot: usize,
    /// The slot the last [`Simulator::depth_frame`] returned.
    delivered_slot: usize,
    /// Copies of `depth_frames` before the noise model, slot for slot, while kept
    /// ([`Simulator::keep_clean_frames`]); empty otherwise.
    clean_frames: Vec<DepthImage>,
    depth_rendered: usize,
    lidar_ranges: Vec<f32>,
}

impl Simulator {
    /// A simulator with the vehicle disarmed on the floor at the map's spawn point (facing east, or
    /// the spawn's yaw).
    pub fn new(world: Arc<World>, config: SimConfig, seed: u64) -> Self {
        let camera = DepthCamera::new(config.camera);
        let lidar = Lidar::new(config.lidar);
        let frames = config.noise.depth_latency_frames + 1;
        let mut sim = Simulator {
            vehicle: Quadrotor::new(config.frame, config.gains),
            depth_frames: vec![camera.blank_image(); frames],
            depth_times_s: vec![0.0; frames],
            delivered_time_s: 0.0,
            lidar_ranges: vec![config.lidar.max_range_m; config.lidar.beams],
            camera,
            lidar,
            rng: ChaCha8Rng::seed_from_u64(seed),
            steps: 0,
            collision: None,
            depth_slot: 0,
            delivered_slot: 0,
            clean_frames: Vec::new(),
            depth_rendered: 0,
            world,
            config,
        };
        let spawn = sim.world.map().spawn;
        sim.reset_on_ground(spawn.position, spawn.yaw.unwrap_or(0.0), seed);
        sim
    }

    fn reset_common(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.steps = 0;
        self.collision = None;
        self.depth_rendered = 0;
        self.depth_slot = 0;
        self.delivered_slot = 0;
    }

    /// Puts the vehicle disarmed on the floor at `position_xy` (m) facing `yaw_rad`; time restarts at 0.
    pub fn reset_on_ground(&mut self, position_xy: [f32; 2], yaw_rad: f32, seed: u64) {
        self.reset_common(seed);
        self.vehicle.reset_on_ground(position_xy, yaw_rad);
    }

    /// Puts the vehicle armed and hovering at `altitude_m` over `position_xy`, facing `yaw_rad`: an
    /// episode start. Time restarts at 0.
    pub fn reset_hovering(
        &mut self,
        position_xy: [f32; 2],
        altitude_m: f32,
        yaw_rad: f32,
        seed: u64,
    ) {
        self.reset_common(seed);
        let position = Vector3::new(position_xy[0], position_xy[1], altitude_m);
        self.vehicle.reset_hovering(position, yaw_rad);
        self.vehicle.set_setpoint(Setpoint::hover(altitude_m));
    }

    /// The shared world.
    pub fn world(&self) -> &Arc<World> {
        &self.world
    }

    /// The settings this simulator was built with.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The vehicle (arming, setpoints, state).
    pub fn vehicle(&self) -> &Quadrotor {
        &self.vehicle
    }

    /// The vehicle, to arm, disarm, or change its controller limits.
    pub fn vehicle_mut(&mut self) -> &mut Quadrotor {
        &mut self.vehicle
    }

    /// Sensor noise and faults, changeable between steps (the SITL's parameters).
    pub fn noise_mut(&mut self) -> &mut NoiseConfig {
        &mut self.config.noise
    }

    /// Sets what the flight controller tracks from the next physics step on.
    pub fn set_setpoint(&mut self, setpoint: Setpoint) {
        self.vehicle.set_setpoint(setpoint);
    }

    /// The setpoint the vehicle's controller tracks.
    pub fn setpoint(&self) -> &Setpoint {
        self.vehicle.setpoint()
    }

    /// The vehicle's state: position, velocity, attitude… (world ENU, body FLU).
    pub fn state(&self) -> &VehicleState {
        self.vehicle.state()
    }

    /// Heading, rad, counter-clockwise from east, in (−π, π].
    pub fn heading(&self) -> f32 {
        self.vehicle.heading()
    }

    /// Simulated seconds since the last reset.
    pub fn time_s(&self) -> f64 {
        self.steps as f64 / self.config.physics_hz as f64
    }

    /// The first collision since the last reset, if the vehicle has crashed.
    pub fn collision(&self) -> Option<&Collision> {
        self.collision.as_ref()
    }

    /// Advances simulated time by `duration_s`, rounded to whole physics steps. Returns the collision
    /// if the body touched anything during this call; the vehicle is then crashed — disarmed, motors
    /// stopped — and falls, until the next reset. Later calls keep simulating but report nothing new.
    pub fn step(&mut self, duration_s: f32) -> Option<Collision> {
        let hz = self.config.physics_hz as f32;
        let dt = 1.0 / hz;
        let steps = (duration_s * hz).round().max(0.0) as u64;
        let mut new_collision = None;
        for _ in 0..steps {
            self.vehicle.step(dt);
            self.steps += 1;
            if self.collision.is_none() {
                let p = self.vehicle.state().position;
                if let Some(surface) =
                    self.world.contact([p.x, p.y, p.z], self.config.body_radius_m)
                {
                    let collision = Collision {
                        obstacle: self.world.surface_name(surface).to_owned(),
                        surface,
                        time_s: self.time_s(),
                        position: [p.x, p.y, p.z],
                    };
                    self.vehicle.set_armed(false);
                    self.collision = Some(collision.clone());
                    new_collision = Some(collision);
                }
            }
        }
        new_collision
    }

    /// Takes a depth frame now and returns the frame due now: the newest, or the one taken
    /// `depth_latency_frames` frames ago when latency is on (the first frames after a reset repeat
    /// the oldest available).
    pub fn depth_frame(&mut self) -> &DepthImage {
        let p = self.vehicle.state().position;
        let yaw = self.vehicle.heading();
        let latency = self.config.noise.depth_latency_frames;
        if self.depth_frames.len() < latency + 1 {
            // Latency raised at run time (a SITL parameter): grow the ring once, keeping its order.
            // The new blank slots go just after the newest frame, so they count as the oldest and
            // are never delivered: only frames really taken are.
            let blank = self.camera.blank_image();
            let old_len = self.depth_frames.len();
            let at = if self.depth_rendered == 0 { 0 } else { self.depth_slot + 1 };
            self.depth_frames.splice(at..at, std::iter::repeat_n(blank, latency + 1 - old_len));
            self.depth_times_s.splice(at..at, std::iter::repeat_n(0.0, latency + 1 - old_len));
            if !self.clean_frames.is_empty() {
                let blank = self.camera.blank_image();
                let new = std::iter::repeat_n(blank, latency + 1 - old_len);
                self.clean_frames.splice(at..at, new);
            }
            self.depth_rendered = self.depth_rendered.min(old_len);
        }
        let slots = self.depth_frames.len();
        self.depth_slot = if self.depth_rendered == 0 { 0 } else { (self.depth_slot + 1) % slots };
        self.depth_times_s[self.depth_slot] = self.time_s();
        let frame = &mut self.depth_frames[self.depth_slot];
        self.camera.render_level(&self.world, [p.x, p.y, p.z], yaw, frame);
        if let Some(clean) = self.clean_frames.get_mut(self.depth_slot) {
            clean.clone_from(frame);
        }
        let cam = self.camera.config();
        if self.config.noise.depth_noisy() {
            self.config.noise.apply_depth(
                &mut self.rng,
                &mut frame.data,
                cam.width,
                cam.min_range_m,
                cam.max_range_m,
            );
        }
        self.depth_rendered += 1;
        let back = latency.min(self.depth_rendered - 1);
        let delivered = (self.depth_slot + slots - back) % slots;
        self.delivered_slot = delivered;
        self.delivered_time_s = self.depth_times_s[delivered];
        &self.depth_frames[delivered]
    }

    /// Keep a copy of every depth frame as rendered, before the noise model (invalid pixels,
    /// dropout, range noise): a privileged view for a teacher that labels what the camera would
    /// have seen. Neither the frames nor the random draws of the noise change.
    pub fn keep_clean_frames(&mut self, on: bool) {
        self.clean_frames = if on { self.depth_frames.clone() } else { Vec::new() };
    }

    /// The noise-free twin of the frame the last [`Simulator::depth_frame`] returned, while
    /// [`Simulator::keep_clean_frames`] is on.
    pub fn clean_depth_frame(&self) -> Option<&DepthImage> {
        self.clean_frames.get(self.delivered_slot)
    }

    /// Simulated time at which the frame the last [`Simulator::depth_frame`] returned was taken, s:
    /// with latency on, earlier than now. A depth frame's wire timestamp is this capture time.
    pub fn depth_frame_time_s(&self) -> f64 {
        self.delivered_time_s
    }

    /// Scans the lidar now and returns its nearest return, m (max range if nothing is in range).
    pub fn lidar_min_m(&mut self) -> f32 {
        let p = self.vehicle.state().position;
        let yaw = self.vehicle.heading();
        self.lidar.scan(&self.world, [p.x, p.y, p.z], yaw, &mut self.lidar_ranges);
        let cfg = self.lidar.config();
        self.config.noise.apply_lidar(
            &mut self.rng,
            &mut self.lidar_ranges,
            cfg.min_range_m,
            cfg.max_range_m,
        );
        self.lidar_ranges.iter().copied().fold(cfg.max_range_m, f32::min)
    }

    /// The ranges of the last lidar scan, m, beam 0 straight ahead, counter-clockwise.
    pub fn lidar_scan(&self) -> &[f32] {
        &self.lidar_ranges
    }
}
