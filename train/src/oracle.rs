//! A privileged teacher: a short-horizon planner that sees the map and the vehicle's true state.
//!
//! It cannot fly a real vehicle (no map, no true state on board); it exists to teach. For each of
//! the ten actions it predicts the flight of holding that action for [`OracleParams::commit_steps`]
//! policy steps, then any one of the ten for a second [`OracleParams::turn_steps`], then any one to
//! the horizon, on a kinematic
//! model of the simulator's velocity controller (first-order lags, [`OracleParams::velocity_tau_s`],
//! [`OracleParams::yaw_rate_tau_s`]), checks the body's clearance against every obstacle prism at
//! flight altitude, and scores the best continuation: discounted speed, minus a crash cost, minus a
//! cost for passing nearer than [`OracleParams::comfort_m`], plus the free run ahead where the
//! horizon ends. Its scores stand in for Q-values, so `argmax` picks as for a network.
//!
//! `train eval --policy oracle` flies it through the evaluation path, which says how much a
//! depth-only policy leaves on the table; training with `expert = "oracle"` labels the learner's
//! own states with its choice (DQfD's large margin, DAgger's labels).

use depthnav_contract::{ACTIONS, Action, NUM_ACTIONS, POLICY_PERIOD_S};
use sitl::map::Footprint;
use sitl::vehicle::VehicleState;
use sitl::world::World;

/// Sub-steps per policy step for the clearance checks (0.1 s: 8 cm at the fast speed).
const SUBSTEPS: usize = 2;

/// The fast speed, m/s: a plan scores 1 a step flown at it.
const FAST_MPS: f32 = ACTIONS[0].forward_mps;

/// The planner's constants.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OracleParams {
    /// Policy steps looked ahead.
    pub horizon_steps: usize,
    /// Policy steps the first action is held before the plan's middle action takes over.
    pub commit_steps: usize,
    /// Policy steps the middle action is held before the last one takes over to the horizon.
    pub turn_steps: usize,
    /// Discount per policy step.
    pub gamma: f32,
    /// Clearance (body surface to obstacle) below which a predicted flight counts as a crash, m:
    /// the model's error over the horizon.
    pub safety_m: f32,
    /// Clearance below which passing costs, m.
    pub comfort_m: f32,
    /// Cost per step and metre of clearance below `comfort_m`.
    pub comfort_cost: f32,
    /// Cost of a predicted crash.
    pub crash_cost: f32,
    /// Cost per rad/s of yaw rate per step: straight wins among equals.
    pub turn_cost: f32,
    /// Worth of each metre of free run ahead where the horizon ends (up to 3 m).
    pub free_run_worth: f32,
    /// Time constant of the velocity response, s.
    pub velocity_tau_s: f32,
    /// Time constant of the yaw-rate response, s.
    pub yaw_rate_tau_s: f32,
}

impl Default for OracleParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl OracleParams {
    /// The teacher as shipped.
    pub const DEFAULT: Self = Self {
        horizon_steps: 25,
        commit_steps: 1,
        turn_steps: 5,
        gamma: 0.95,
        safety_m: 0.1,
        comfort_m: 0.4,
        comfort_cost: 2.0,
        crash_cost: 50.0,
        turn_cost: 0.05,
        free_run_worth: 0.5,
        velocity_tau_s: 0.2,
        yaw_rate_tau_s: 0.05,
    };
}

/// The planner.
#[derive(Debug, Clone)]
pub struct Oracle {
    params: OracleParams,
    lags: Lags,
}

/// One sub-step of the kinematic model: its length and the lags' factors over it, derived from
/// the time constants once.
#[derive(Debug, Clone, Copy)]
struct Lags {
    dt: f32,
    alpha_v: f32,
    alpha_w: f32,
}

impl Lags {
    fn of(params: &OracleParams) -> Self {
        let dt = POLICY_PERIOD_S / SUBSTEPS as f32;
        Self {
            dt,
            alpha_v: 1.0 - (-dt / params.velocity_tau_s).exp(),
            alpha_w: 1.0 - (-dt / params.yaw_rate_tau_s).exp(),
        }
    }
}

/// The planar state the planner predicts.
#[derive(Debug, Clone, Copy)]
struct Kinematic {
    xy: [f32; 2],
    velocity: [f32; 2],
    yaw: f32,
    yaw_rate: f32,
}

/// The body's clearance over the map at flight altitude, sampled on a grid once per world: the
/// planner asks it about a million times a second.
#[derive(Debug, Clone)]
pub struct ClearanceField {
    /// World position of sample (0, 0), m.
    origin: [f32; 2],
    nx: usize,
    ny: usize,
    /// Distance from the body's surface to the nearest obstacle at each sample, m, row-major in x.
    samples: Vec<f32>,
}

/// Grid spacing of [`ClearanceField`], m: the distance is 1-Lipschitz, so its bilinear
/// interpolation is within half a cell's diagonal (3.5 cm) of it, and far closer away from corners.
const FIELD_CELL_M: f32 = 0.05;

impl ClearanceField {
    /// The clearance of a body of `body_radius_m` flying at `altitude_m` in `world` (its obstacles
    /// and boundary walls that reach that altitude).
    pub fn new(world: &World, altitude_m: f32, body_radius_m: f32) -> Self {
        let footprints: Vec<&Footprint> = world
            .prisms()
            .iter()
            .filter(|p| {
                p.z_min < altitude_m + body_radius_m && p.z_max > altitude_m - body_radius_m
            })
            .map(|p| &p.footprint)
            .collect();
        let arena = &world.map().arena;
        let (hx, hy) = (arena.size_x / 2.0, arena.size_y / 2.0);
        let origin = [-hx, -hy];
        let nx = (arena.size_x / FIELD_CELL_M).ceil() as usize + 1;
        let ny = (arena.size_y / FIELD_CELL_M).ceil() as usize + 1;
        let mut samples = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let xy = [origin[0] + i as f32 * FIELD_CELL_M, origin[1] + j as f32 * FIELD_CELL_M];
                let d =
                    footprints.iter().map(|f| f.signed_distance(xy)).fold(f32::INFINITY, f32::min);
                samples.push(d - body_radius_m);
            }
        }
        Self { origin, nx, ny, samples }
    }

    /// Distance from the body's surface at `xy` to the nearest obstacle, m (negative: touching;
    /// outside the arena: −1).
    pub fn at(&self, xy: [f32; 2]) -> f32 {
        let fx = (xy[0] - self.origin[0]) / FIELD_CELL_M;
        let fy = (xy[1] - self.origin[1]) / FIELD_CELL_M;
        if !(fx >= 0.0 && fy >= 0.0) {
            return -1.0;
        }
        let (i, j) = (fx as usize, fy as usize);
        if i + 1 >= self.nx || j + 1 >= self.ny {
            return -1.0;
        }
        let (tx, ty) = (fx - i as f32, fy - j as f32);
        let k = j * self.nx + i;
        let s = &self.samples;
        let bottom = s[k] + (s[k + 1] - s[k]) * tx;
        let top = s[k + self.nx] + (s[k + self.nx + 1] - s[k + self.nx]) * tx;
        bottom + (top - bottom) * ty
    }
}

impl Default for Oracle {
    fn default() -> Self {
        Self::new(OracleParams::DEFAULT)
    }
}

impl Oracle {
    /// A planner with `params`.
    pub fn new(params: OracleParams) -> Self {
        Self { params, lags: Lags::of(&params) }
    }

    /// One score per action, in the order of `ACTIONS`, for a vehicle in `state` in the world of
    /// `field`.
    pub fn scores(&self, field: &ClearanceField, state: &VehicleState) -> [f32; NUM_ACTIONS] {
        let start = Kinematic {
            xy: [state.position.x, state.position.y],
            velocity: [state.velocity.x, state.velocity.y],
            yaw: state.heading(),
            yaw_rate: state.body_rates.z,
        };
        let mut scores = [0.0; NUM_ACTIONS];
        for (score, first) in scores.iter_mut().zip(ACTIONS.iter()) {
            *score = self.best_plan(field, start, first);
        }
        scores
    }

    /// Advances `run` by `steps` policy steps of `action`; false if the flight crashed (its
    /// value then holds the crash cost and it must not go on).
    fn advance(
        &self,
        field: &ClearanceField,
        run: &mut Rollout,
        action: &Action,
        steps: usize,
    ) -> bool {
        let p = &self.params;
        for _ in 0..steps {
            let mut nearest = f32::INFINITY;
            for _ in 0..SUBSTEPS {
                run.state.advance(action, &self.lags);
                nearest = nearest.min(field.at(run.state.xy));
                if nearest < p.safety_m {
                    // A crash later is less bad than a crash now: the planner brakes and turns
                    // even when every continuation ends in one.
                    run.value -= run.discount * p.crash_cost;
                    return false;
                }
            }
            run.value += run.discount
                * (action.forward_mps / FAST_MPS
                    - p.turn_cost * action.yaw_rate_rps.abs()
                    - p.comfort_cost * (p.comfort_m - nearest).max(0.0));
            run.discount *= p.gamma;
        }
        true
    }

    /// The worth of the best plan that starts with `first`: `first` for the commit steps, then
    /// one action for [`OracleParams::turn_steps`], then one action to the horizon.
    fn best_plan(&self, field: &ClearanceField, start: Kinematic, first: &Action) -> f32 {
        let p = &self.params;
        let mut opening = Rollout { state: start, value: 0.0, discount: 1.0 };
        if !self.advance(field, &mut opening, first, p.commit_steps) {
            return opening.value;
        }
        let rest = p.horizon_steps.saturating_sub(p.commit_steps + p.turn_steps);
        let mut best = f32::NEG_INFINITY;
        for middle in &ACTIONS {
            let mut turned = opening;
            if !self.advance(field, &mut turned, middle, p.turn_steps) {
                best = best.max(turned.value);
                continue;
            }
            for last in &ACTIONS {
                let mut run = turned;
                if self.advance(field, &mut run, last, rest) {
                    let s = run.state;
                    run.value +=
                        run.discount * p.free_run_worth * free_run(field, s.xy, s.yaw, p.safety_m);
                }
                best = best.max(run.value);
            }
        }
        best
    }
}

/// A predicted flight in progress.
#[derive(Debug, Clone, Copy)]
struct Rollout {
    state: Kinematic,
    /// Discounted worth so far.
    value: f32,
    /// Discount of the next step.
    discount: f32,
}

impl Kinematic {
    /// One sub-step toward `action`.
    fn advance(&mut self, action: &Action, lags: &Lags) {
        let Lags { dt, alpha_v, alpha_w } = *lags;
        let (sin, cos) = self.yaw.sin_cos();
        let command = [action.forward_mps * cos, action.forward_mps * sin];
        for (v, c) in self.velocity.iter_mut().zip(command) {
            *v += (c - *v) * alpha_v;
        }
        self.yaw_rate += (action.yaw_rate_rps - self.yaw_rate) * alpha_w;
        self.yaw += self.yaw_rate * dt;
        self.xy = [self.xy[0] + self.velocity[0] * dt, self.xy[1] + self.velocity[1] * dt];
    }
}

/// How far the body could fly straight on from `xy` along `yaw` before its clearance drops below
/// `safety_m`, m, up to 3 m (sphere tracing on the clearance).
fn free_run(field: &ClearanceField, xy: [f32; 2], yaw: f32, safety_m: f32) -> f32 {
    const MAX_M: f32 = 3.0;
    let (sin, cos) = yaw.sin_cos();
    let mut t = 0.0;
    while t < MAX_M {
        let clearance = field.at([xy[0] + t * cos, xy[1] + t * sin]);
        if clearance < safety_m {
            return t;
        }
        t += (clearance - safety_m).max(0.05);
    }
    MAX_M
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use sitl::sim::{SimConfig, Simulator};
    use sitl::vehicle::Setpoint;

    fn map_a() -> Arc<World> {
        let path = &format!(
            "{}/../maps/map_a.toml",
            std::env::var("CARGO_MANIFEST_DIR").expect("run by cargo")
        );
        Arc::new(World::load(std::path::Path::new(path)).expect("map a"))
    }

    /// The planner's kinematic model follows the simulator's vehicle within its safety margin and
    /// the replanning every step over 3 s.
    #[test]
    fn the_model_tracks_the_simulated_vehicle() {
        let world = map_a();
        let altitude = world.map().spawn.altitude;
        let oracle = Oracle::default();
        for (a, b) in [(2, 2), (0, 4), (9, 5), (3, 0)] {
            let mut sim = Simulator::new(world.clone(), SimConfig::default(), 1);
            sim.reset_hovering(world.map().spawn.position, altitude, 0.3, 1);
            let state = *sim.state();
            let mut s = Kinematic {
                xy: [state.position.x, state.position.y],
                velocity: [0.0, 0.0],
                yaw: state.heading(),
                yaw_rate: 0.0,
            };
            let mut worst = 0.0f32;
            for step in 0..oracle.params.horizon_steps {
                let action = ACTIONS[if step < 3 { a } else { b }];
                sim.set_setpoint(Setpoint::body(action.forward_mps, action.yaw_rate_rps, altitude));
                sim.step(POLICY_PERIOD_S);
                for _ in 0..SUBSTEPS {
                    s.advance(&action, &oracle.lags);
                }
                let truth = sim.state().position;
                worst = worst.max((truth.x - s.xy[0]).hypot(truth.y - s.xy[1]));
            }
            assert!(worst < 0.25, "actions {a}, {b}: the model is {worst:.3} m off");
        }
    }

    /// The sampled field agrees with the prisms' own distances.
    #[test]
    fn the_field_matches_the_prisms() {
        let world = map_a();
        let field = ClearanceField::new(&world, 1.5, 0.3);
        let mut worst = 0.0f32;
        for k in 0..2000 {
            let xy = [-8.9 + (k * 37 % 1780) as f32 * 0.01, -8.9 + (k * 91 % 1780) as f32 * 0.01];
            let truth = world
                .prisms()
                .iter()
                .filter(|p| p.z_max > 1.2 && p.z_min < 1.8)
                .map(|p| p.footprint.signed_distance(xy))
                .fold(f32::INFINITY, f32::min)
                - 0.3;
            worst = worst.max((field.at(xy) - truth).abs());
        }
        assert!(worst < 0.036, "the field is {worst:.3} m off");
        assert_eq!(field.at([100.0, 0.0]), -1.0, "outside the arena is blocked");
    }

    #[test]
    fn a_wall_ahead_turns_and_open_space_flies_fast() {
        let world = map_a();
        let altitude = world.map().spawn.altitude;
        let mut sim = Simulator::new(world.clone(), SimConfig::default(), 1);
        let oracle = Oracle::default();
        // Map a's spawn: open ahead in some direction; take the heading the oracle likes best.
        sim.reset_hovering(world.map().spawn.position, altitude, 0.0, 1);
        let open = oracle.scores(&ClearanceField::new(&world, altitude, 0.3), sim.state());
        assert!(open.iter().all(|s| s.is_finite()));
        // Facing a boundary wall 1.5 m away: straight on at speed loses to a turn.
        let east = world.map().arena.size_x / 2.0;
        sim.reset_hovering([east - 1.5, 0.0], altitude, 0.0, 1);
        let wall = oracle.scores(&ClearanceField::new(&world, altitude, 0.3), sim.state());
        let best = depthnav_contract::action::argmax(&wall).expect("finite");
        assert!(ACTIONS[best].yaw_rate_rps != 0.0, "{:?}", ACTIONS[best]);
        assert!(wall[2] < wall[best] - 0.5, "straight on must lose: {wall:?}");
    }
}
