//! The task: what an episode is and how it is scored (the paper's reward, the step limit), which
//! worlds it flies (random spawns, random rooms, layout families), what the camera suffers
//! (invalid pixels) and the timing (frame age, control delay). One struct, [`TaskConfig`],
//! flattened into the training [`Config`](crate::config::Config) and built by the evaluation.

use depthnav_contract::{Action, POLICY_PERIOD_S};
use serde::{Deserialize, Serialize};
use sitl::map::generate::RoomConfig;
use sitl::sensors::InvalidPixels;

/// When a step's depth frame is taken and when its action's setpoint starts to act, drawn per step
/// uniformly from `[0, max]`: a camera's frames are up to one camera period old when the policy
/// reads them (67 ms for the SITL's 15 Hz), and a setpoint reaches the controller after the
/// companion, the link and the autopilot's loop. All zero (the default): the frame is taken at the
/// end of the step and the setpoint acts at once, as the paper's simulator does.
#[derive(Debug, Clone, Copy, PartialEq, Default, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct Timing {
    /// Timing randomisation: each step's depth frame is up to this old when the policy reads it,
    /// s, drawn per step (0 = taken at the decision, the paper's simulator; the SITL's 15 Hz
    /// camera: up to 0.067). Below [`POLICY_PERIOD_S`].
    #[arg(long, default_value_t = Timing::default().frame_age_max_s)]
    pub frame_age_max_s: f32,
    /// Timing randomisation: each step's setpoint starts to act up to this late, s, drawn per step;
    /// the previous one acts until then (0 = at once).
    #[arg(long, default_value_t = Timing::default().control_delay_max_s)]
    pub control_delay_max_s: f32,
}

impl Timing {
    /// Whether any timing is drawn.
    pub fn any(&self) -> bool {
        self.frame_age_max_s > 0.0 || self.control_delay_max_s > 0.0
    }

    /// Whether the ages and delays fit in a step: frame age + control delay ≤ the policy period.
    pub fn fits(&self) -> bool {
        self.frame_age_max_s >= 0.0
            && self.control_delay_max_s >= 0.0
            && self.frame_age_max_s + self.control_delay_max_s <= POLICY_PERIOD_S
    }
}

/// Shares of a random room's obstacle kinds: cylinder, person, pillar, wall
/// ([`RoomConfig::kind_weights`]); `15,60,10,15` on the command line, an array of four in TOML.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct KindWeights(pub [u32; 4]);

impl Default for KindWeights {
    fn default() -> Self {
        Self(RoomConfig::default().kind_weights)
    }
}

impl std::fmt::Display for KindWeights {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [a, b, c, d] = self.0;
        write!(f, "{a},{b},{c},{d}")
    }
}

impl std::str::FromStr for KindWeights {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let shares: Vec<u32> = s
            .split(',')
            .map(|x| x.trim().parse().map_err(|_| format!("{x:?} is not a whole number")))
            .collect::<Result<_, _>>()?;
        let shares: [u32; 4] = shares.try_into().map_err(|v: Vec<u32>| {
            format!("four shares (cylinder, person, pillar, wall), not {}", v.len())
        })?;
        Ok(Self(shares))
    }
}

/// Reward and episode settings (the paper's values by default): the task part of a training
/// [`Config`](crate::config::Config), flattened into it (the same flags and TOML keys), and what
/// an evaluation flies.
#[derive(Debug, Clone, Copy, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct TaskConfig {
    /// Steps after which an episode is truncated (a success).
    #[arg(long, default_value_t = TaskConfig::default().max_steps)]
    pub max_steps: usize,
    /// Nearest lidar return below which the turning reward applies, m.
    #[arg(long, default_value_t = TaskConfig::default().turn_zone_m)]
    pub turn_zone_m: f32,
    /// Width of the lidar sector ahead whose nearest return decides the turning zone, degrees
    /// (360 = the paper: beside and behind count too).
    #[arg(long, default_value_t = TaskConfig::default().turn_zone_fov_deg)]
    pub turn_zone_fov_deg: f32,
    /// Reward of a collision.
    #[arg(long, default_value_t = TaskConfig::default().collision_reward, allow_negative_numbers = true)]
    pub collision_reward: f32,
    /// Chance that an episode starts at a random free point instead of the map centre (0 = the
    /// paper).
    #[arg(long, default_value_t = TaskConfig::default().random_spawn_prob)]
    pub random_spawn_prob: f32,
    /// Clearance of a random spawn from obstacles and walls, m.
    #[arg(long, default_value_t = TaskConfig::default().spawn_clearance_m)]
    pub spawn_clearance_m: f32,
    /// Chance that an episode flies in a freshly generated random room ([`sitl::map::generate`])
    /// instead of the environment's own map: layouts the policy cannot memorise (0 = the paper).
    #[arg(long, default_value_t = TaskConfig::default().room_prob)]
    pub room_prob: f32,
    /// Chance that a random room has a corridor, two walls 2.4–3 m apart
    /// ([`RoomConfig::corridor_prob`]).
    #[arg(long, default_value_t = TaskConfig::default().room_corridor_prob)]
    pub room_corridor_prob: f32,
    /// Shares of the random rooms' obstacle kinds, comma-separated: cylinder, person, pillar, wall.
    #[arg(long, default_value_t = TaskConfig::default().room_kind_weights)]
    pub room_kind_weights: KindWeights,
    /// Chance that a random room is instead a room of a layout family ([`sitl::map::families`]:
    /// aisles, offices, crowds, colonnades, halls, L-shaped, two rooms), drawn uniformly (0 = off).
    #[arg(long, default_value_t = TaskConfig::default().room_family_prob)]
    pub room_family_prob: f32,
    /// Invalid-pixel augmentation: per frame, a hole rate drawn from [0, this] (0 = off, the
    /// paper's clean camera).
    #[arg(long, default_value_t = TaskConfig::default().invalid_pixel_max)]
    pub invalid_pixel_max: f32,
    /// Invalid-pixel augmentation: chance per frame of one invalid blob.
    #[arg(long, default_value_t = TaskConfig::default().invalid_blob_prob)]
    pub invalid_blob_prob: f32,
    /// Invalid-pixel augmentation: chance per frame of one invalid band of columns or rows.
    #[arg(long, default_value_t = TaskConfig::default().invalid_band_prob)]
    pub invalid_band_prob: f32,
    /// Invalid-pixel augmentation: chance per frame that the whole frame is invalid.
    #[arg(long, default_value_t = TaskConfig::default().invalid_blank_prob)]
    pub invalid_blank_prob: f32,
    /// Invalid-pixel augmentation: chance that an episode's camera draws invalid pixels at all;
    /// the other episodes fly a clean camera, so clean frames stay in the training distribution
    /// (1 = every episode).
    #[arg(long, default_value_t = TaskConfig::default().invalid_episode_prob)]
    pub invalid_episode_prob: f32,
    /// Frame age and control delay, drawn per step (off by default).
    #[command(flatten)]
    #[serde(flatten)]
    pub timing: Timing,
    /// Each step's forward speed becomes a world-frame velocity once, along the heading the
    /// vehicle has when the setpoint starts to act, and stays so for the step while the vehicle
    /// yaws: what ArduCopter's GUIDED does with a body-frame SET_POSITION_TARGET_LOCAL_NED (it
    /// rotates the velocity at receipt), so the vehicle flies chords where the paper's simulator
    /// (false) turns the velocity with the heading and flies arcs.
    #[arg(long, default_value_t = TaskConfig::default().guided_world_velocity)]
    pub guided_world_velocity: bool,
    /// With `guided_world_velocity`: the held action arrives again this many times a second, each
    /// time turned into the world frame along the heading then (the companion's
    /// `resend_setpoints` sends it with each frame of the 15 Hz camera); 0 = once a step.
    #[arg(long, default_value_t = TaskConfig::default().guided_resend_hz)]
    pub guided_resend_hz: f32,
    /// With `guided_world_velocity`: each setpoint also carries the turn's centripetal
    /// acceleration (yaw rate × forward speed, sideways), which GUIDED feeds forward and moves
    /// the held velocity on by (ArduCopter's velocity-and-acceleration target): the vehicle flies
    /// the arc again. The companion's `accel_feedforward` sends it.
    #[arg(long, default_value_t = TaskConfig::default().guided_accel_feedforward)]
    pub guided_accel_feedforward: bool,
}

impl Default for TaskConfig {
    fn default() -> Self {
        let clean = InvalidPixels::default();
        Self {
            max_steps: 500,
            turn_zone_m: 1.5,
            turn_zone_fov_deg: 360.0,
            collision_reward: -10.0,
            random_spawn_prob: 0.0,
            spawn_clearance_m: 1.0,
            room_prob: 0.0,
            room_corridor_prob: RoomConfig::default().corridor_prob,
            room_kind_weights: KindWeights::default(),
            room_family_prob: 0.0,
            invalid_pixel_max: clean.pixel_max,
            invalid_blob_prob: clean.blob_prob,
            invalid_band_prob: clean.band_prob,
            invalid_blank_prob: clean.blank_prob,
            invalid_episode_prob: 1.0,
            timing: Timing::default(),
            guided_world_velocity: false,
            guided_resend_hz: 0.0,
            guided_accel_feedforward: false,
        }
    }
}

impl TaskConfig {
    /// The invalid pixels drawn into the depth frames ([`InvalidPixels`]; all zero = a clean
    /// camera).
    pub fn invalid(&self) -> InvalidPixels {
        InvalidPixels {
            pixel_max: self.invalid_pixel_max,
            blob_prob: self.invalid_blob_prob,
            band_prob: self.invalid_band_prob,
            blank_prob: self.invalid_blank_prob,
        }
    }

    /// Checks ranges that would otherwise fail deep inside a run; says which.
    pub fn validate(&self) -> Result<(), String> {
        if self.max_steps == 0 {
            return Err("max_steps must be positive".into());
        }
        if !(self.turn_zone_fov_deg > 0.0 && self.turn_zone_fov_deg <= 360.0) {
            return Err("turn_zone_fov_deg must lie in (0, 360]".into());
        }
        if !(self.guided_resend_hz >= 0.0 && self.guided_resend_hz <= 100.0) {
            return Err("guided_resend_hz must lie in [0, 100]".into());
        }
        // Summed in u64: the room generator draws below their u32 sum, which must not overflow.
        let total: u64 = self.room_kind_weights.0.iter().map(|&w| u64::from(w)).sum();
        if total == 0 {
            return Err("room_kind_weights must not all be 0".into());
        }
        if total > u64::from(u32::MAX) {
            return Err(format!("room_kind_weights must add up to at most {}", u32::MAX));
        }
        let shares = [
            ("random_spawn_prob", self.random_spawn_prob),
            ("room_prob", self.room_prob),
            ("room_corridor_prob", self.room_corridor_prob),
            ("room_family_prob", self.room_family_prob),
            ("invalid_pixel_max", self.invalid_pixel_max),
            ("invalid_blob_prob", self.invalid_blob_prob),
            ("invalid_band_prob", self.invalid_band_prob),
            ("invalid_blank_prob", self.invalid_blank_prob),
            ("invalid_episode_prob", self.invalid_episode_prob),
        ];
        if let Some((name, value)) = shares.iter().find(|(_, p)| !(0.0..=1.0).contains(p)) {
            return Err(format!("{name} must lie in [0, 1], not {value}"));
        }
        if !self.timing.fits() {
            return Err("frame_age_max_s and control_delay_max_s must be ≥ 0 and fit in one 0.2 s step together".into());
        }
        Ok(())
    }

    /// `self` drawing `invalid` into every episode's frames.
    pub fn with_invalid(self, invalid: InvalidPixels) -> Self {
        Self {
            invalid_pixel_max: invalid.pixel_max,
            invalid_blob_prob: invalid.blob_prob,
            invalid_band_prob: invalid.band_prob,
            invalid_blank_prob: invalid.blank_prob,
            ..self
        }
    }
}

/// The paper's reward for taking `action` and ending `nearest_m` from the nearest obstacle.
pub fn reward(task: &TaskConfig, action: &Action, nearest_m: f32, collided: bool) -> f32 {
    if collided {
        task.collision_reward
    } else if nearest_m >= task.turn_zone_m {
        action.forward_mps - action.yaw_rate_rps.abs()
    } else {
        action.yaw_rate_rps.abs() - action.forward_mps
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use depthnav_contract::ACTIONS;

    #[test]
    fn reward_is_the_papers() {
        let task = TaskConfig::default();
        let fast_left = ACTIONS[0]; // 0.8 m/s, +0.5 rad/s
        let straight = ACTIONS[2]; // 0.8 m/s, 0
        assert!((reward(&task, &straight, 3.0, false) - 0.8).abs() < 1e-6);
        assert!((reward(&task, &fast_left, 3.0, false) - 0.3).abs() < 1e-6);
        assert!((reward(&task, &fast_left, 1.0, false) + 0.3).abs() < 1e-6);
        assert!(
            (reward(&task, &straight, 1.5, false) - 0.8).abs() < 1e-6,
            "1.5 m is the high-speed zone"
        );
        assert_eq!(reward(&task, &straight, 3.0, true), -10.0);
    }

    #[test]
    fn kind_weights_must_draw_something_and_add_up_in_u32() {
        let with = |w| TaskConfig { room_kind_weights: KindWeights(w), ..TaskConfig::default() };
        assert!(with([0, 0, 0, 0]).validate().unwrap_err().contains("not all be 0"));
        let err = with([u32::MAX, 1, 0, 0]).validate().unwrap_err();
        assert!(err.contains("add up to at most"), "{err}");
        with([u32::MAX, 0, 0, 0]).validate().expect("the largest sum the generator draws below");
    }
}
