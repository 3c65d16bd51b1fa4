//! The `crowd` family: groups of 3–6 people (rings, queues, clusters), people alone and a few
//! columns.

use std::f32::consts::PI;

use rand::{Rng, RngExt};

use super::{CEILING_M, cm, empty_room, margins, person_height, scatter, side};
use crate::map::layout::{MIN_GAP_M, random_point};
use crate::map::model::{Map, ObstacleShape};

/// Groups of 3–6 people, 1.2–1.45 m apart within a group (rings, sometimes around one more in the
/// middle; queues; loose clusters) and 2–3 m from other groups, and a few people alone and columns.
pub(super) fn crowd(rng: &mut impl Rng, name: String) -> Map {
    let size = [side(rng, 14.0, 26.0), side(rng, 14.0, 26.0)];
    let mut room = empty_room(name, size);
    let half = room.half;
    let groups = (size[0] * size[1] * rng.random_range(0.015..0.03)).round().max(3.0) as usize;
    let least = 2.0 * crate::map::prism::PERSON_BODY_RADIUS + MIN_GAP_M;
    // Free space between groups, wider than within them.
    let between = cm(rng.random_range(2.0..3.0));
    let mut placed = 0;
    for _ in 0..groups * 30 {
        if placed == groups {
            break;
        }
        let n = rng.random_range(3..=6usize);
        let spacing = rng.random_range(least + 0.01..least + 0.25);
        let layout = rng.random_range(0..3);
        let mut at: Vec<[f32; 2]> = match layout {
            0 => {
                // A ring, around one more when it is large.
                let (ring, middle) = if n <= 4 { (n, false) } else { (n - 1, true) };
                let r = (spacing / (2.0 * (PI / ring as f32).sin())).max(if middle {
                    spacing
                } else {
                    0.0
                });
                let mut v: Vec<[f32; 2]> = (0..ring)
                    .map(|k| {
                        let a = k as f32 / ring as f32 * 2.0 * PI;
                        [r * a.cos(), r * a.sin()]
                    })
                    .collect();
                if middle {
                    v.push([0.0, 0.0]);
                }
                v
            }
            1 => (0..n)
                .map(|k| {
                    let along = (k as f32 - (n - 1) as f32 / 2.0) * spacing;
                    [along, rng.random_range(-0.3..0.3)]
                })
                .collect(),
            _ => {
                let radius = spacing * (n as f32).sqrt() * 0.75;
                let mut v: Vec<[f32; 2]> = Vec::new();
                for _ in 0..300 {
                    if v.len() == n {
                        break;
                    }
                    let p = [rng.random_range(-radius..radius), rng.random_range(-radius..radius)];
                    if v.iter().all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= spacing) {
                        v.push(p);
                    }
                }
                v
            }
        };
        let turn = rng.random_range(0.0..2.0 * PI);
        let (s, c) = turn.sin_cos();
        let reach = at.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f32::max) + 0.25;
        let centre = random_point(rng, half, MIN_GAP_M + reach);
        for p in &mut at {
            *p = [cm(centre[0] + c * p[0] - s * p[1]), cm(centre[1] + s * p[0] + c * p[1])];
        }
        let apart = at.iter().enumerate().all(|(i, p)| {
            at[i + 1..].iter().all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= least + 0.005)
        });
        if !apart || at.len() < 3 {
            continue;
        }
        let people: Vec<ObstacleShape> = at
            .iter()
            .map(|&position| ObstacleShape::Person { position, height: person_height(rng) })
            .collect();
        let [boundary, _] = margins(&people);
        if room.add_spaced(None, &people, [boundary, between]) {
            placed += 1;
        }
    }
    // People alone, a column or two.
    let extra = rng.random_range(0..=5);
    scatter(rng, &mut room, extra, |rng| {
        let c = random_point(rng, half, MIN_GAP_M + 0.5).map(cm);
        if rng.random_range(0..4) == 0 {
            let radius = cm(rng.random_range(0.2..0.4));
            ObstacleShape::Cylinder { center: c, radius, height: CEILING_M }
        } else {
            ObstacleShape::Person { position: c, height: person_height(rng) }
        }
    });
    room.map
}
