//! maps/README.md's design rules ("Designing a map"), measured on a map's exact geometry: gaps
//! between obstacles (closed, or at least [`MIN_GAP_M`]), the free radius around the spawn point,
//! and viability — from where some sequence of slow left / straight / right turns flies for ever.
//!
//! The policy cannot stop, hover or reverse: it always flies forward at 0.4 or 0.8 m/s and turns at
//! most 0.5 rad/s (a 0.8 m turning radius at 0.4 m/s), and its body is [`BODY_RADIUS_M`] in radius.
//! The shipped maps (`sitl/tests/map_shipped.rs`), the validation suite and the layout families
//! ([`super::families`]) are checked with these functions.

use std::f32::consts::TAU;

use super::model::Map;
use super::prism::Prism;
use super::validate::{BOUNDARY_NAMES, nearest_obstacle};

pub use super::layout::{MIN_GAP_M, TOUCH_M};

/// Radius of the vehicle's body, m.
pub const BODY_RADIUS_M: f32 = 0.3;

/// The free distance between two obstacles (or an obstacle and a boundary wall).
#[derive(Debug, Clone, PartialEq)]
pub struct Gap {
    /// One obstacle's name (a boundary wall: `boundary-north` etc.).
    pub a: String,
    /// The other's.
    pub b: String,
    /// Least distance between their outlines seen from above, m (≤ 0 where they touch or overlap).
    pub gap: f32,
}

/// The footprint at flight level of every obstacle seen from above (a person's body, not the head
/// on it), with its name; the boundary walls first.
fn footprints(map: &Map) -> Vec<(&str, Prism)> {
    let mut all: Vec<(&str, Prism)> =
        BOUNDARY_NAMES.iter().copied().zip(map.arena.boundary_prisms()).collect();
    for o in &map.obstacles {
        all.extend(o.shape.prisms().into_iter().take(1).map(|p| (o.name.as_str(), p)));
    }
    all
}

/// The gap between every two obstacles, and between every obstacle and each boundary wall
/// ([`super::prism::Footprint::gap`]).
pub fn gaps(map: &Map) -> Vec<Gap> {
    let all = footprints(map);
    let mut out = Vec::new();
    for (i, (name_a, a)) in all.iter().enumerate() {
        // The boundary walls meet at the corners: only obstacles are paired with them.
        for (name_b, b) in all[(i + 1).max(BOUNDARY_NAMES.len())..].iter() {
            let gap = a.footprint.gap(&b.footprint);
            out.push(Gap { a: name_a.to_string(), b: name_b.to_string(), gap });
        }
    }
    out
}

/// The gaps that break the rule: neither closed (≤ [`TOUCH_M`]) nor at least [`MIN_GAP_M`] wide
/// (less [`TOUCH_M`]): slots the body does not fit through but can fly into.
pub fn slots(map: &Map) -> Vec<Gap> {
    gaps(map).into_iter().filter(Gap::is_slot).collect()
}

impl Gap {
    /// Neither closed nor wide enough ([`slots`]).
    pub fn is_slot(&self) -> bool {
        self.gap > TOUCH_M && self.gap < MIN_GAP_M - TOUCH_M
    }
}

/// Free radius around the spawn point, m: the distance to the nearest obstacle or boundary wall.
pub fn spawn_clearance(map: &Map) -> f32 {
    nearest_obstacle(map, map.spawn.position).map_or(f32::INFINITY, |(_, d)| d)
}

/// Grid cell of the viability check, m.
pub const CELL_M: f32 = 0.1;
/// Heading bins; with the step length a full-rate turn moves exactly 3 bins.
pub const HEADINGS: usize = 36;
const TURN_RATE: f32 = 0.5;
const SPEED: f32 = 0.4;
const STEP_S: f32 = 3.0 * (TAU / HEADINGS as f32) / TURN_RATE;
/// Extra clearance on top of the body radius, m: covers the grid's rounding of positions.
pub const VIABILITY_MARGIN_M: f32 = 0.1;
/// Cells at least this far from anything count as open ([`Viability::open_share`]), m.
pub const OPEN_M: f32 = 1.3;

/// States (cell, heading) from which some sequence of slow (0.4 m/s) left / straight / right
/// moves flies for ever without coming within body radius + margin of anything.
#[derive(Debug, Clone)]
pub struct Viability {
    /// Cells along x and y; cell `iy * nx + ix`, state `cell * HEADINGS + heading`.
    pub cells: [usize; 2],
    // Per state: there is a way on. Per cell: the body fits there (with the margin); free by at
    // least OPEN_M. The arena's size, m.
    viable: Vec<bool>,
    free: Vec<bool>,
    open: Vec<bool>,
    size: [f32; 2],
}

impl Viability {
    /// The check on `map`'s arena and obstacles (about a second for a 26 × 26 m room).
    pub fn of(map: &Map) -> Viability {
        let size = [map.arena.size_x, map.arena.size_y];
        let (nx, ny) = ((size[0] / CELL_M).round() as usize, (size[1] / CELL_M).round() as usize);
        let centre = |ix: usize, iy: usize| {
            [
                -size[0] / 2.0 + (ix as f32 + 0.5) * CELL_M,
                -size[1] / 2.0 + (iy as f32 + 0.5) * CELL_M,
            ]
        };
        let mut free = vec![false; nx * ny];
        let mut open = vec![false; nx * ny];
        for iy in 0..ny {
            for ix in 0..nx {
                let d = nearest_obstacle(map, centre(ix, iy)).map_or(f32::INFINITY, |(_, d)| d);
                free[iy * nx + ix] = d >= BODY_RADIUS_M + VIABILITY_MARGIN_M;
                open[iy * nx + ix] = d >= OPEN_M;
            }
        }
        let cell_of = |p: [f32; 2]| -> Option<usize> {
            let fx = (p[0] + size[0] / 2.0) / CELL_M;
            let fy = (p[1] + size[1] / 2.0) / CELL_M;
            if fx < 0.0 || fy < 0.0 || fx >= nx as f32 || fy >= ny as f32 {
                return None;
            }
            Some(fy as usize * nx + fx as usize)
        };
        const NONE: u32 = u32::MAX;
        let turns = [TURN_RATE, 0.0, -TURN_RATE];
        let mut successors = vec![NONE; nx * ny * HEADINGS * 3];
        for iy in 0..ny {
            for ix in 0..nx {
                if !free[iy * nx + ix] {
                    continue;
                }
                let p0 = centre(ix, iy);
                for h in 0..HEADINGS {
                    let yaw0 = h as f32 / HEADINGS as f32 * TAU;
                    'action: for (a, &w) in turns.iter().enumerate() {
                        let mut end = None;
                        for k in 1..=8 {
                            let t = STEP_S * k as f32 / 8.0;
                            let p = if w == 0.0 {
                                [p0[0] + SPEED * t * yaw0.cos(), p0[1] + SPEED * t * yaw0.sin()]
                            } else {
                                let r = SPEED / w;
                                let yaw = yaw0 + w * t;
                                [
                                    p0[0] + r * (yaw.sin() - yaw0.sin()),
                                    p0[1] - r * (yaw.cos() - yaw0.cos()),
                                ]
                            };
                            match cell_of(p) {
                                Some(c) if free[c] => end = Some(c),
                                _ => continue 'action,
                            }
                        }
                        let dh = [3, 0, HEADINGS - 3][a];
                        if let Some(end) = end {
                            let state = end * HEADINGS + (h + dh) % HEADINGS;
                            successors[((iy * nx + ix) * HEADINGS + h) * 3 + a] = state as u32;
                        }
                    }
                }
            }
        }
        let mut viable: Vec<bool> = (0..nx * ny * HEADINGS).map(|s| free[s / HEADINGS]).collect();
        loop {
            let mut changed = false;
            for s in 0..viable.len() {
                if viable[s]
                    && !successors[s * 3..s * 3 + 3]
                        .iter()
                        .any(|&n| n != NONE && viable[n as usize])
                {
                    viable[s] = false;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        Viability { cells: [nx, ny], viable, free, open, size }
    }

    /// The cell holding `p`.
    fn cell(&self, p: [f32; 2]) -> usize {
        let fx = ((p[0] + self.size[0] / 2.0) / CELL_M) as usize;
        let fy = ((p[1] + self.size[1] / 2.0) / CELL_M) as usize;
        let [nx, ny] = self.cells;
        fy.min(ny - 1) * nx + fx.min(nx - 1)
    }

    /// The heading bins (of [`HEADINGS`], bin h = h × 10° from east) facing which there is no
    /// way on from `p`; empty = the vehicle may start there facing any way.
    pub fn stuck_headings(&self, p: [f32; 2]) -> Vec<usize> {
        let c = self.cell(p);
        (0..HEADINGS).filter(|h| !self.viable[c * HEADINGS + h]).collect()
    }

    /// Share of the free states (cell, heading) that have a way on.
    pub fn share(&self) -> f32 {
        let free = self.free.iter().filter(|&&f| f).count() * HEADINGS;
        self.viable.iter().filter(|&&v| v).count() as f32 / free.max(1) as f32
    }

    /// Share of the open cells (at least [`OPEN_M`] from anything) with a way on in every
    /// direction. Pockets and dead ends show up as losses here.
    pub fn open_share(&self) -> f32 {
        let open: Vec<usize> =
            (0..self.cells[0] * self.cells[1]).filter(|&c| self.open[c]).collect();
        let all = |c: usize| (0..HEADINGS).all(|h| self.viable[c * HEADINGS + h]);
        open.iter().filter(|&&c| all(c)).count() as f32 / open.len().max(1) as f32
    }

    /// A picture, as PGM text: black = obstacle, grey level = share of headings with a way on
    /// (white = all). For designing maps.
    pub fn to_pgm(&self) -> String {
        let [nx, ny] = self.cells;
        let mut out = format!("P2\n{nx} {ny}\n255\n");
        for iy in (0..ny).rev() {
            for ix in 0..nx {
                let c = iy * nx + ix;
                let v = if self.free[c] {
                    let ways = (0..HEADINGS).filter(|h| self.viable[c * HEADINGS + h]).count();
                    60 + 195 * ways / HEADINGS
                } else {
                    0
                };
                out.push_str(&format!("{v} "));
            }
            out.push('\n');
        }
        out
    }
}

/// What [`check`] measures of a room.
#[derive(Debug, Clone)]
pub struct Report {
    /// Slots ([`slots`]).
    pub slots: Vec<Gap>,
    /// Narrowest open gap, m (closed gaps left out).
    pub narrowest_m: f32,
    /// Free radius around the spawn point, m.
    pub spawn_clearance_m: f32,
    /// Heading bins facing which the vehicle has no way on from the spawn point.
    pub stuck_at_spawn: Vec<usize>,
    /// The viability grid ([`Viability::share`], [`Viability::open_share`], a picture).
    pub viability: Viability,
}

/// Least [`Viability::share`] a room must have (the shipped maps have 0.75 and more).
pub const MIN_VIABLE_SHARE: f32 = 0.6;
/// Least [`Viability::open_share`] a room must have. What is lost is mostly open cells near
/// concave corners, facing into them; a room of several spaces has more corners (the shipped maps
/// have 97 % and more, the layout families 95 %).
pub const MIN_OPEN_SHARE: f32 = 0.95;
/// Least free radius around the spawn point, m.
pub const MIN_SPAWN_CLEARANCE_M: f32 = 1.5;

impl Report {
    /// What is wrong with the room, if anything, in words.
    pub fn problems(&self) -> Vec<String> {
        let mut out: Vec<String> = self
            .slots
            .iter()
            .map(|g| format!("{} and {} leave a {:.2} m slot", g.a, g.b, g.gap))
            .collect();
        if self.spawn_clearance_m < MIN_SPAWN_CLEARANCE_M - TOUCH_M {
            out.push(format!("only {:.2} m free around the spawn", self.spawn_clearance_m));
        }
        if !self.stuck_at_spawn.is_empty() {
            out.push(format!("no way on from the spawn facing bins {:?}", self.stuck_at_spawn));
        }
        let (share, open) = (self.viability.share(), self.viability.open_share());
        if share <= MIN_VIABLE_SHARE {
            out.push(format!("only {:.1}% of free states fly on", 100.0 * share));
        }
        if open <= MIN_OPEN_SHARE {
            out.push(format!("only {:.1}% of open cells fly on in every direction", 100.0 * open));
        }
        out
    }
}

/// Every rule measured on `map`.
pub fn check(map: &Map) -> Report {
    let gaps = gaps(map);
    let narrowest_m =
        gaps.iter().map(|g| g.gap).filter(|&g| g > TOUCH_M).fold(f32::INFINITY, f32::min);
    let viability = Viability::of(map);
    Report {
        slots: gaps.into_iter().filter(Gap::is_slot).collect(),
        narrowest_m,
        spawn_clearance_m: spawn_clearance(map),
        stuck_at_spawn: viability.stuck_headings(map.spawn.position),
        viability,
    }
}
