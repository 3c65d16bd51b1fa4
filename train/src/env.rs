//! The paper's MDP on the in-process simulator.
//!
//! One step holds one of the ten [`ACTIONS`] for [`POLICY_PERIOD_S`] at the spawn altitude, then
//! renders a depth frame into the shared [`FrameStack`]. Reward, with `d` the lidar's nearest
//! return after the step: `v_x − |yaw_rate|` when `d ≥ 1.5 m`, `|yaw_rate| − v_x` when nearer,
//! −10 on collision (which terminates). Episodes are truncated, not terminated, at 500 steps.
//! `v_x` and `yaw_rate` are the commanded action's, as in the paper where the reward scores the
//! choice of action.

use std::path::Path;
use std::sync::Arc;

use crate::oracle::{ClearanceField, Oracle};
use crate::task::{TaskConfig, reward};
use depthnav_contract::{
    ACTIONS, Action, FrameStack, NUM_ACTIONS, ObservationSpec, POLICY_PERIOD_S,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sitl::map::families::{Family, family_room};
use sitl::map::generate::{RoomConfig, random_room};
use sitl::sensors::InvalidPixels;
use sitl::sim::{Collision, SimConfig, Simulator};
use sitl::vehicle::{HorizontalSetpoint, Setpoint, turn_accel};
use sitl::world::World;

/// What one step returned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// The paper's reward.
    pub reward: f32,
    /// The episode ended in a collision: no bootstrapping past this step.
    pub terminated: bool,
    /// The episode hit the step limit: it ends, but the value of the state is not zero.
    pub truncated: bool,
}

/// Running figures of the current episode.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EpisodeStats {
    /// Policy steps taken.
    pub steps: usize,
    /// Sum of rewards.
    pub return_: f32,
    /// Horizontal distance flown, m.
    pub distance_m: f32,
    /// Steps whose action was the fast speed (0.8 m/s).
    pub fast_steps: usize,
    /// Name of the obstacle hit, if the episode ended in a collision.
    pub collision: Option<String>,
}

impl EpisodeStats {
    /// Whether the episode lasted the full step limit without a collision (the paper's success).
    pub fn success(&self, max_steps: usize) -> bool {
        self.collision.is_none() && self.steps >= max_steps
    }
}

/// An environment the D3QN loop can train on: the simulator, or a fake in tests.
pub trait Env {
    /// Floats in one observation.
    fn observation_len(&self) -> usize;
    /// Starts an episode and writes its first observation into `obs`.
    fn reset(&mut self, rng: &mut ChaCha8Rng, obs: &mut [f32]);
    /// Takes action `action` (an index into [`ACTIONS`]) and writes the next observation.
    fn step(&mut self, action: usize, obs: &mut [f32]) -> StepOutcome;
    /// Figures of the episode so far.
    fn stats(&self) -> &EpisodeStats;
    /// Writes the last observation as it would be without sensor noise into `obs`; false (and
    /// `obs` untouched) where the environment keeps no such twin.
    fn clean_observation(&self, _obs: &mut [f32]) -> bool {
        false
    }
    /// The privileged teacher's scores for the vehicle as it is now ([`crate::oracle`]); `None`
    /// where the environment has no map to plan on (a fake in tests).
    fn oracle_scores(&mut self, _oracle: &Oracle) -> Option<[f32; NUM_ACTIONS]> {
        None
    }
}

/// The world of a map file, of `room:SEED` (the random training room of that seed,
/// [`random_room`]) or of `FAMILY:SEED` (a layout family's room, [`family_room`], e.g. `hall:7`):
/// layouts that are neither the training map nor an unseen map, for choosing checkpoints.
pub fn load_world(path: &Path) -> Result<World, String> {
    if let Some((family, seed)) = path.to_str().and_then(|p| p.split_once(':'))
        && let Ok(family) = family.parse::<Family>()
    {
        let seed: u64 = seed
            .parse()
            .map_err(|_| format!("{}: {family}:SEED needs a number", path.display()))?;
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
        return Ok(World::from_map(family_room(&mut rng, family, &seed.to_string())));
    }
    if let Some(seed) = path.to_str().and_then(|p| p.strip_prefix("room:")) {
        let seed: u64 =
            seed.parse().map_err(|_| format!("{}: room:SEED needs a number", path.display()))?;
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
        let room = random_room(&mut rng, &RoomConfig::default(), &seed.to_string());
        return Ok(World::from_map(room));
    }
    World::load(path).map_err(|e| e.to_string())
}

/// [`load_world`], shared between environments, its error naming the file.
pub fn open_world(path: &Path) -> Result<Arc<World>, String> {
    load_world(path).map(Arc::new).map_err(|e| format!("{}: {e}", path.display()))
}

/// The nearest of the lidar `ranges` (beam 0 straight ahead, evenly spaced counter-clockwise)
/// within `fov_deg` centred straight ahead, m.
pub fn nearest_in_sector(ranges: &[f32], fov_deg: f32) -> f32 {
    let half = 0.5 * fov_deg;
    let per_beam = 360.0 / ranges.len().max(1) as f32;
    ranges
        .iter()
        .enumerate()
        .filter(|&(i, _)| {
            let angle = i as f32 * per_beam;
            angle <= half || 360.0 - angle <= half
        })
        .map(|(_, &r)| r)
        .fold(f32::INFINITY, f32::min)
}

/// Why an environment cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The camera produces frames smaller than the observation.
    #[error("camera {cam_w}x{cam_h} is smaller than the observation {obs_w}x{obs_h}")]
    CameraTooSmall {
        /// Camera width, pixels.
        cam_w: usize,
        /// Camera height, pixels.
        cam_h: usize,
        /// Observation width, pixels.
        obs_w: usize,
        /// Observation height, pixels.
        obs_h: usize,
    },
}

/// The simulator as an [`Env`].
#[derive(Clone)]
pub struct NavEnv {
    sim: Simulator,
    world: Arc<World>,
    /// The map the environment was made for; `world` differs while an episode flies a random room.
    home_world: Arc<World>,
    rooms_made: u64,
    task: TaskConfig,
    stack: FrameStack,
    /// The noise-free twin of `stack`, while kept ([`NavEnv::keep_clean_observations`]).
    clean_stack: Option<FrameStack>,
    stats: EpisodeStats,
    altitude_m: f32,
    last_xy: [f32; 2],
    /// Horizontal positions of the current episode, when recording (eval plots).
    trajectory: Option<Vec<[f32; 2]>>,
    /// The privileged teacher's clearance field and the world it was built for.
    clearance: Option<(Arc<World>, ClearanceField)>,
    /// Draws of [`TaskConfig::timing`], reseeded with each episode.
    timing_rng: ChaCha8Rng,
    /// GUIDED's velocity-and-acceleration target being flown (with
    /// [`TaskConfig::guided_accel_feedforward`]): world velocity and acceleration at arrival, and
    /// the simulated time it arrived, s.
    velocity_accel: Option<([f32; 2], [f32; 2], f64)>,
}

impl NavEnv {
    /// `n` environments on `world` with `task`, seeded `first_seed`, `first_seed + 1`, …: the
    /// side-by-side worlds of a training run, a distillation or the benchmark.
    pub fn worlds(
        world: &Arc<World>,
        task: TaskConfig,
        n: usize,
        first_seed: u64,
    ) -> Result<Vec<Self>, EnvError> {
        (0..n)
            .map(|i| {
                Self::new(world.clone(), task, ObservationSpec::DEFAULT, first_seed + i as u64)
            })
            .collect()
    }

    /// An environment on `world` with the default simulator and the shared observation pipeline.
    pub fn new(
        world: Arc<World>,
        task: TaskConfig,
        spec: ObservationSpec,
        seed: u64,
    ) -> Result<Self, EnvError> {
        let mut config = SimConfig::default();
        config.noise.invalid = task.invalid();
        let (cam_w, cam_h) = (config.camera.width, config.camera.height);
        if cam_w < spec.width || cam_h < spec.height {
            return Err(EnvError::CameraTooSmall {
                cam_w,
                cam_h,
                obs_w: spec.width,
                obs_h: spec.height,
            });
        }
        let altitude_m = world.map().spawn.altitude;
        let sim = Simulator::new(world.clone(), config, seed);
        Ok(Self {
            sim,
            home_world: world.clone(),
            rooms_made: 0,
            world,
            task,
            stack: FrameStack::new(spec),
            clean_stack: None,
            stats: EpisodeStats::default(),
            altitude_m,
            last_xy: [0.0; 2],
            trajectory: None,
            clearance: None,
            timing_rng: ChaCha8Rng::seed_from_u64(seed),
            velocity_accel: None,
        })
    }

    /// Keep a noise-free twin of every observation ([`Env::clean_observation`]): what a
    /// privileged teacher labels while the student reads the damaged frames. The episodes and
    /// their random draws stay as they were.
    pub fn keep_clean_observations(&mut self, on: bool) {
        self.sim.keep_clean_frames(on);
        self.clean_stack = on.then(|| FrameStack::new(*self.stack.spec()));
    }

    /// Keep the horizontal path of each episode (see [`NavEnv::trajectory`]).
    pub fn record_trajectories(&mut self, on: bool) {
        self.trajectory = on.then(Vec::new);
    }

    /// The current episode's path `[x, y]` (m, ENU), when recording; starts at the spawn.
    pub fn trajectory(&self) -> Option<&[[f32; 2]]> {
        self.trajectory.as_deref()
    }

    /// The world this environment flies in.
    pub fn world(&self) -> &Arc<World> {
        &self.world
    }

    /// Starts an episode at `position_xy` with heading `yaw_rad` (ENU, CCW from east).
    pub fn reset_at(
        &mut self,
        position_xy: [f32; 2],
        yaw_rad: f32,
        sim_seed: u64,
        obs: &mut [f32],
    ) {
        self.sim.reset_hovering(position_xy, self.altitude_m, yaw_rad, sim_seed);
        // Its own stream, so timing draws leave the simulator's sensor noise as it was.
        self.timing_rng = ChaCha8Rng::seed_from_u64(sim_seed ^ 0x7469_6d69_6e67);
        self.stats = EpisodeStats::default();
        self.velocity_accel = None;
        self.last_xy = position_xy;
        if let Some(t) = &mut self.trajectory {
            t.clear();
            t.push(position_xy);
        }
        self.stack.clear();
        if let Some(clean) = &mut self.clean_stack {
            clean.clear();
        }
        self.observe(obs);
    }

    /// Moves the environment to another world (a new simulator on it, same settings).
    fn fly_in(&mut self, world: Arc<World>) {
        self.altitude_m = world.map().spawn.altitude;
        self.sim = Simulator::new(world.clone(), self.sim.config().clone(), 0);
        self.sim.keep_clean_frames(self.clean_stack.is_some());
        self.world = world;
    }

    fn observe(&mut self, obs: &mut [f32]) {
        self.push_frame();
        self.stack.write_observation(obs);
    }

    /// Sends the action to the vehicle: a body-frame velocity, or with `guided_world_velocity` the
    /// world-frame velocity along the current heading that GUIDED makes of it on arrival (and
    /// with `guided_accel_feedforward` the turn's centripetal acceleration, rotated the same way).
    fn command(&mut self, a: &Action) {
        let mut setpoint = Setpoint::body(a.forward_mps, a.yaw_rate_rps, self.altitude_m);
        if self.task.guided_world_velocity {
            let (sin, cos) = self.sim.heading().sin_cos();
            let velocity = [a.forward_mps * cos, a.forward_mps * sin];
            setpoint.horizontal = if self.task.guided_accel_feedforward {
                let accel = turn_accel(velocity, a.yaw_rate_rps);
                self.velocity_accel = Some((velocity, accel, self.sim.time_s()));
                HorizontalSetpoint::velocity_accel(velocity, accel, 0.0)
            } else {
                HorizontalSetpoint::World { east_mps: velocity[0], north_mps: velocity[1] }
            };
        }
        self.sim.set_setpoint(setpoint);
    }

    /// Steps the simulator `duration_s`; while a velocity-and-acceleration target is held, one
    /// physics step at a time with the target moved on by its age, as GUIDED moves it each loop.
    fn advance(&mut self, duration_s: f32) -> Option<Collision> {
        let Some((velocity, accel, since_s)) = self.velocity_accel else {
            return self.sim.step(duration_s);
        };
        let hz = self.sim.config().physics_hz as f32;
        let mut collision = None;
        for _ in 0..(duration_s * hz).round() as u32 {
            let mut setpoint = *self.sim.setpoint();
            let age_s = (self.sim.time_s() - since_s) as f32;
            setpoint.horizontal = HorizontalSetpoint::velocity_accel(velocity, accel, age_s);
            self.sim.set_setpoint(setpoint);
            collision = collision.or(self.sim.step(1.0 / hz));
        }
        collision
    }

    /// Flies `duration_s` on the action, sent again every `guided_resend_hz`-th of a second when
    /// GUIDED holds it in the world frame (in whole physics steps).
    fn fly(&mut self, duration_s: f32, a: &Action) -> Option<Collision> {
        let hz = self.sim.config().physics_hz as f32;
        let resend = self.task.guided_world_velocity && self.task.guided_resend_hz > 0.0;
        if !resend {
            return self.advance(duration_s);
        }
        let mut left = (duration_s * hz).round() as u32;
        let piece = (hz / self.task.guided_resend_hz).round().max(1.0) as u32;
        let mut collision = None;
        while left > 0 {
            let steps = piece.min(left);
            collision = collision.or(self.advance(steps as f32 / hz));
            left -= steps;
            if left > 0 {
                self.command(a);
            }
        }
        collision
    }

    /// This step's control delay and frame age, s ([`TaskConfig::timing`]; 0, 0 when off), in
    /// whole physics steps so that the three parts of a step add up to exactly one policy step.
    fn draw_timing(&mut self) -> (f32, f32) {
        let t = self.task.timing;
        if !t.any() {
            return (0.0, 0.0);
        }
        let hz = self.sim.config().physics_hz as f32;
        let mut draw = |max_s: f32| (self.timing_rng.random::<f32>() * max_s * hz).round() / hz;
        let delay = draw(t.control_delay_max_s);
        (delay, draw(t.frame_age_max_s))
    }

    /// Takes a depth frame now and stacks it.
    fn push_frame(&mut self) {
        let frame = self.sim.depth_frame();
        // The camera size was checked against the spec in `new`.
        self.stack.push_image(frame).expect("camera frame fits the observation spec");
        if let Some(clean) = &mut self.clean_stack {
            let twin = self.sim.clean_depth_frame().expect("kept with the stack");
            clean.push_image(twin).expect("camera frame fits the observation spec");
        }
    }

    /// A free point at least `spawn_clearance_m` from every obstacle and wall, or the map's spawn
    /// if 200 tries find none.
    fn random_free_point(&self, rng: &mut ChaCha8Rng) -> [f32; 2] {
        let map = self.world.map();
        let clearance = self.task.spawn_clearance_m;
        let (hx, hy) = (map.arena.size_x / 2.0 - clearance, map.arena.size_y / 2.0 - clearance);
        if hx <= 0.0 || hy <= 0.0 {
            return map.spawn.position;
        }
        for _ in 0..200 {
            let p = [rng.random_range(-hx..hx), rng.random_range(-hy..hy)];
            let clear = map
                .obstacles
                .iter()
                .flat_map(|o| o.shape.prisms())
                .all(|prism| prism.footprint.signed_distance(p) >= clearance);
            if clear {
                return p;
            }
        }
        map.spawn.position
    }
}

impl Env for NavEnv {
    fn observation_len(&self) -> usize {
        self.stack.spec().observation_len()
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng, obs: &mut [f32]) {
        if self.task.room_prob > 0.0 && rng.random::<f32>() < self.task.room_prob {
            let rooms = RoomConfig {
                corridor_prob: self.task.room_corridor_prob,
                kind_weights: self.task.room_kind_weights.0,
                ..RoomConfig::default()
            };
            let name = self.rooms_made.to_string();
            let room = if self.task.room_family_prob > 0.0
                && rng.random::<f32>() < self.task.room_family_prob
            {
                let family = Family::ALL[rng.random_range(0..Family::ALL.len())];
                family_room(rng, family, &name)
            } else {
                random_room(rng, &rooms, &name)
            };
            self.rooms_made += 1;
            self.fly_in(Arc::new(World::from_map(room)));
        } else if !Arc::ptr_eq(&self.world, &self.home_world) {
            self.fly_in(self.home_world.clone());
        }
        let position = if self.task.random_spawn_prob > 0.0
            && rng.random::<f32>() < self.task.random_spawn_prob
        {
            self.random_free_point(rng)
        } else {
            self.world.map().spawn.position
        };
        let yaw = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
        let seed = rng.random::<u64>();
        // Drawn only when some episodes are clean, so runs with every episode augmented replay.
        let invalid = self.task.invalid();
        if invalid.any() && self.task.invalid_episode_prob < 1.0 {
            let augmented = rng.random::<f32>() < self.task.invalid_episode_prob;
            self.sim.noise_mut().invalid =
                if augmented { invalid } else { InvalidPixels::default() };
        }
        self.reset_at(position, yaw, seed, obs);
    }

    fn step(&mut self, action: usize, obs: &mut [f32]) -> StepOutcome {
        assert!(action < NUM_ACTIONS, "action index {action} out of range");
        let a = ACTIONS[action];
        // The previous setpoint acts for the delay; the next frame is taken `age` before the next
        // decision (both 0 with nominal timing: the setpoint acts at once, the frame ends the step).
        let (delay, age) = self.draw_timing();
        let mut collision = self.advance(delay);
        self.command(&a);
        collision = collision.or(self.fly(POLICY_PERIOD_S - delay - age, &a));
        self.push_frame();
        collision = collision.or(self.fly(age, &a));
        let p = self.sim.state().position;
        let xy = [p.x, p.y];
        self.stats.distance_m += (xy[0] - self.last_xy[0]).hypot(xy[1] - self.last_xy[1]);
        self.last_xy = xy;
        if let Some(t) = &mut self.trajectory {
            t.push(xy);
        }
        self.stack.write_observation(obs);
        let nearest = self.sim.lidar_min_m();
        let nearest = if self.task.turn_zone_fov_deg < 360.0 {
            nearest_in_sector(self.sim.lidar_scan(), self.task.turn_zone_fov_deg)
        } else {
            nearest
        };
        let collided = collision.is_some();
        let r = reward(&self.task, &a, nearest, collided);
        self.stats.steps += 1;
        self.stats.return_ += r;
        if a.forward_mps > 0.6 {
            self.stats.fast_steps += 1;
        }
        if let Some(c) = collision {
            self.stats.collision = Some(c.obstacle);
        }
        StepOutcome {
            reward: r,
            terminated: collided,
            truncated: !collided && self.stats.steps >= self.task.max_steps,
        }
    }

    fn stats(&self) -> &EpisodeStats {
        &self.stats
    }

    fn clean_observation(&self, obs: &mut [f32]) -> bool {
        self.clean_stack.as_ref().map(|clean| clean.write_observation(obs)).is_some()
    }

    /// The privileged teacher's scores for the vehicle as it is now ([`crate::oracle`]); the
    /// world's clearance field is built on the first call in each world.
    fn oracle_scores(&mut self, oracle: &Oracle) -> Option<[f32; NUM_ACTIONS]> {
        let fresh = self.clearance.as_ref().is_some_and(|(w, _)| Arc::ptr_eq(w, &self.world));
        if !fresh {
            let field =
                ClearanceField::new(&self.world, self.altitude_m, self.sim.config().body_radius_m);
            self.clearance = Some((self.world.clone(), field));
        }
        let (_, field) = self.clearance.as_ref().expect("built above");
        Some(oracle.scores(field, self.sim.state()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::Timing;

    #[test]
    fn random_rooms_replace_the_map_for_an_episode_and_the_map_comes_back() {
        use rand::SeedableRng;
        let path = &format!(
            "{}/../maps/train.toml",
            std::env::var("CARGO_MANIFEST_DIR").expect("run by cargo")
        );
        let home = Arc::new(World::load(std::path::Path::new(path)).expect("training map"));
        let spec = ObservationSpec::DEFAULT;
        let mut obs = vec![0.0; spec.observation_len()];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let rooms = TaskConfig { room_prob: 1.0, ..TaskConfig::default() };
        let mut env = NavEnv::new(home.clone(), rooms, spec, 1).expect("env");
        let mut names = std::collections::HashSet::new();
        for _ in 0..5 {
            env.reset(&mut rng, &mut obs);
            names.insert(env.world().map().name.clone());
            assert!(env.world().map().name.starts_with("room-"));
            for _ in 0..10 {
                env.step(2, &mut obs);
            }
            assert!(obs.iter().all(|x| (0.0..=1.0).contains(x)));
        }
        assert_eq!(names.len(), 5, "a new room every episode: {names:?}");
        env.task.room_prob = 0.0;
        env.reset(&mut rng, &mut obs);
        assert!(Arc::ptr_eq(env.world(), &home), "back on the training map");
    }

    #[test]
    fn randomised_timing_ages_the_frame_and_delays_the_setpoint_within_a_step() {
        let path = &format!(
            "{}/../maps/train.toml",
            std::env::var("CARGO_MANIFEST_DIR").expect("run by cargo")
        );
        let world = Arc::new(load_world(Path::new(path)).expect("train map"));
        let spec = ObservationSpec::DEFAULT;
        let fly = |timing: Timing| {
            let task = TaskConfig { timing, ..TaskConfig::default() };
            let mut env = NavEnv::new(world.clone(), task, spec, 1).expect("env");
            let mut obs = vec![0.0; spec.observation_len()];
            env.reset_at([0.0, 0.0], 0.3, 9, &mut obs);
            let mut ages = Vec::new();
            for k in 0..20 {
                env.step(if k < 10 { 2 } else { 0 }, &mut obs);
                let now = env.sim.time_s();
                assert!((now - 0.2 * (k + 1) as f64).abs() < 1e-6, "a step is 0.2 s: {now}");
                ages.push(now - env.sim.depth_frame_time_s());
            }
            let p = env.sim.state().position;
            (ages, [p.x, p.y], obs)
        };
        let (nominal_ages, nominal_xy, nominal_obs) = fly(Timing::default());
        assert!(nominal_ages.iter().all(|&a| a.abs() < 1e-9), "{nominal_ages:?}");

        let aged = Timing { frame_age_max_s: 0.1, control_delay_max_s: 0.0 };
        let (ages, xy, obs) = fly(aged);
        assert!(ages.iter().all(|&a| (0.0..=0.1 + 1e-6).contains(&a)), "{ages:?}");
        assert!(ages.iter().any(|&a| a > 0.02), "ages drawn: {ages:?}");
        assert_eq!(xy, nominal_xy, "the frame's age alone changes nothing of the flight");
        assert_ne!(obs, nominal_obs, "older frames show the room from earlier poses");
        assert_eq!(fly(aged).2, obs, "the draws come from the episode's seed");

        let late = Timing { frame_age_max_s: 0.0, control_delay_max_s: 0.1 };
        let (_, xy, _) = fly(late);
        assert_ne!(xy, nominal_xy, "late setpoints change the path");
        // Both at once: the three parts of each step still add up to 0.2 s (checked in `fly`).
        fly(Timing { frame_age_max_s: 0.067, control_delay_max_s: 0.03 });
    }

    #[test]
    fn guided_velocity_holds_the_world_frame_and_lags_the_heading_in_a_turn() {
        let path = &format!(
            "{}/../maps/train.toml",
            std::env::var("CARGO_MANIFEST_DIR").expect("run by cargo")
        );
        let world = Arc::new(load_world(Path::new(path)).expect("train map"));
        let spec = ObservationSpec::DEFAULT;
        // Course minus heading after 1 s of 0.8 m/s turning left at 0.5 rad/s (action 0), rad.
        let lag = |guided: bool, resend_hz: f32, accel: bool| {
            let task = TaskConfig {
                guided_world_velocity: guided,
                guided_resend_hz: resend_hz,
                guided_accel_feedforward: accel,
                ..TaskConfig::default()
            };
            let mut env = NavEnv::new(world.clone(), task, spec, 1).expect("env");
            let mut obs = vec![0.0; spec.observation_len()];
            env.reset_at([0.0, 0.0], 0.3, 9, &mut obs);
            for _ in 0..5 {
                assert!(!env.step(0, &mut obs).terminated, "the turn is in free space");
            }
            let v = env.sim.state().velocity;
            let course = v.y.atan2(v.x);
            let d = course - env.sim.heading();
            d.sin().atan2(d.cos())
        };
        let (body, once, resent) =
            (lag(false, 0.0, false), lag(true, 0.0, false), lag(true, 15.0, false));
        // The body-frame setpoint turns with the vehicle (with the controller's centripetal
        // feed-forward): the course keeps to the heading. GUIDED's world-frame one does not.
        assert!(body.abs() < 0.05, "body frame: course {body} rad off the heading");
        assert!(once < -0.1, "world frame once a step: the course lags the left turn ({once} rad)");
        assert!(resent < -0.05 && resent > once, "resent at 15 Hz: less lag ({resent} vs {once})");
        // With the turn's acceleration, GUIDED moves the held velocity on and feeds it forward:
        // the course keeps to the heading again, once a step or resent.
        let (accel, accel_resent) = (lag(true, 0.0, true), lag(true, 15.0, true));
        assert!(accel.abs() < 0.05, "with the acceleration: course {accel} rad off the heading");
        assert!(accel_resent.abs() < 0.05, "resent with it: {accel_resent} rad off");
    }

    #[test]
    fn the_clean_twin_is_the_observation_without_invalid_pixels() {
        use rand::SeedableRng;
        let path = &format!(
            "{}/../maps/train.toml",
            std::env::var("CARGO_MANIFEST_DIR").expect("run by cargo")
        );
        let world = Arc::new(load_world(Path::new(path)).expect("train map"));
        let spec = ObservationSpec::DEFAULT;
        let damaged = TaskConfig {
            invalid_pixel_max: 0.2,
            invalid_blob_prob: 0.8,
            invalid_band_prob: 0.5,
            room_prob: 0.5,
            ..TaskConfig::default()
        };
        let clean_task = TaskConfig {
            invalid_pixel_max: 0.0,
            invalid_blob_prob: 0.0,
            invalid_band_prob: 0.0,
            invalid_blank_prob: 0.0,
            ..damaged
        };
        let fly = |task: TaskConfig, keep: bool| {
            let mut env = NavEnv::new(world.clone(), task, spec, 1).expect("env");
            env.keep_clean_observations(keep);
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            let (mut obs, mut twin) =
                (vec![0.0; spec.observation_len()], vec![-1.0; spec.observation_len()]);
            let mut seen = Vec::new();
            for episode in 0..3 {
                env.reset(&mut rng, &mut obs);
                for k in 0..30 {
                    let kept = env.clean_observation(&mut twin);
                    assert_eq!(kept, keep);
                    seen.push((obs.clone(), twin.clone()));
                    if env.step((k + episode) % NUM_ACTIONS, &mut obs).terminated {
                        break;
                    }
                }
            }
            seen
        };
        let plain = fly(damaged, false);
        let kept = fly(damaged, true);
        let clean = fly(clean_task, false);
        assert_eq!(plain.len(), kept.len());
        let mut differs = 0;
        for ((p, _), ((k, twin), (c, _))) in plain.iter().zip(kept.iter().zip(&clean)) {
            assert_eq!(p, k, "keeping twins changes nothing the policy sees");
            assert_eq!(twin, c, "the twin is the observation of a clean camera");
            differs += (k != twin) as usize;
        }
        assert!(
            differs > plain.len() / 4,
            "invalid pixels were drawn: {differs} of {}",
            plain.len()
        );
    }

    #[test]
    fn the_zone_sector_sees_only_ahead() {
        let mut ranges = vec![5.0; 360];
        ranges[180] = 0.5; // behind
        ranges[100] = 0.7; // left, beyond ±45°
        ranges[350] = 2.0; // 10° right of ahead
        assert_eq!(nearest_in_sector(&ranges, 90.0), 2.0);
        assert_eq!(nearest_in_sector(&ranges, 210.0), 0.7);
        assert_eq!(nearest_in_sector(&ranges, 360.0), 0.5);
        ranges[45] = 1.0; // the sector's edge counts
        assert_eq!(nearest_in_sector(&ranges, 90.0), 1.0);
    }

    #[test]
    fn family_rooms_come_from_every_layout_family_and_load_by_name() {
        use rand::SeedableRng;
        let path = &format!(
            "{}/../maps/train.toml",
            std::env::var("CARGO_MANIFEST_DIR").expect("run by cargo")
        );
        let home = Arc::new(World::load(std::path::Path::new(path)).expect("training map"));
        let spec = ObservationSpec::DEFAULT;
        let mut obs = vec![0.0; spec.observation_len()];
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let rooms = TaskConfig { room_prob: 1.0, room_family_prob: 1.0, ..TaskConfig::default() };
        let mut env = NavEnv::new(home, rooms, spec, 1).expect("env");
        let mut seen = std::collections::HashSet::new();
        for _ in 0..40 {
            env.reset(&mut rng, &mut obs);
            let name = env.world().map().name.clone();
            let family = Family::ALL.into_iter().find(|f| name.starts_with(f.name()));
            seen.insert(family.unwrap_or_else(|| panic!("{name} is not a family room")));
        }
        assert_eq!(seen.len(), Family::ALL.len(), "every family drawn in 40 rooms: {seen:?}");
        let hall = load_world(std::path::Path::new("hall:7")).expect("hall:7");
        assert!(hall.map().name.starts_with("hall-"), "{}", hall.map().name);
        let err = load_world(std::path::Path::new("hall:x")).err().expect("a bad seed");
        assert!(err.contains("hall:SEED needs a number"), "{err}");
    }
}
