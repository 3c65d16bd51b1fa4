//! OBSTACLE_DISTANCE, as ArduPilot's MAVLink proximity backend (`AP_Proximity_MAV`) reads it: the
//! sectors from `angle_offset` in steps of `increment_f` (else `increment`) degrees, clockwise
//! from the nose whatever `frame` says (as ArduPilot); 0, 65535 and distances outside
//! `min_distance`–`max_distance` are no obstacle. Taken only with a MAVLink proximity sensor
//! configured (PRX1_TYPE 2); the scan feeds simple avoidance (autopilot::avoid).

use mavlink::dialects::ardupilotmega::OBSTACLE_DISTANCE_DATA;

use super::Context;
use crate::mavlink::autopilot::{Obstacle, ProximityScan};

/// Stores the scan in `m` for the autopilot.
pub fn obstacle_distance(cx: &mut Context, m: &OBSTACLE_DISTANCE_DATA) {
    if !cx.params.avoid().sensor {
        return;
    }
    if let Some(scan) = scan(m, cx.view.time_s) {
        cx.autopilot.on_proximity(scan);
    }
}

/// The obstacles in `m`, received at `now_s`; `None` for a message without a sector width (which
/// ArduPilot drops whole).
pub fn scan(m: &OBSTACLE_DISTANCE_DATA, now_s: f64) -> Option<ProximityScan> {
    let increment_deg = if m.increment_f != 0.0 && m.increment_f.is_finite() {
        m.increment_f
    } else if m.increment != 0 {
        m.increment as f32
    } else {
        return None;
    };
    if !m.angle_offset.is_finite() {
        return None;
    }
    // As many sectors as fit in a turn, at most the 72 the message has.
    let count = ((360.0 / increment_deg.abs()) + 0.5).min(m.distances.len() as f32) as usize;
    let obstacles = m.distances[..count]
        .iter()
        .enumerate()
        .filter(|&(_, &cm)| {
            cm != 0 && cm != u16::MAX && cm >= m.min_distance && cm <= m.max_distance
        })
        .map(|(j, &cm)| Obstacle {
            bearing_rad: (j as f32 * increment_deg + m.angle_offset).to_radians(),
            distance_m: cm as f32 * 0.01,
        })
        .collect();
    Some(ProximityScan { obstacles, received_s: now_s })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sectors_out_of_range_are_no_obstacle_and_bearings_count_clockwise_from_the_offset() {
        let mut distances = [u16::MAX; 72];
        distances[0] = 150; // the left edge
        distances[35] = 9; // below min_distance
        distances[36] = 1001; // max_distance + 1: nothing in range
        distances[40] = 300;
        let m = OBSTACLE_DISTANCE_DATA {
            distances,
            min_distance: 10,
            max_distance: 1000,
            increment_f: 1.25,
            angle_offset: -44.375,
            ..Default::default()
        };
        let s = scan(&m, 3.0).unwrap();
        assert_eq!(s.obstacles.len(), 2, "{s:?}");
        assert!((s.obstacles[0].bearing_rad.to_degrees() + 44.375).abs() < 1e-4);
        assert!((s.obstacles[1].bearing_rad.to_degrees() - 5.625).abs() < 1e-4);
        assert_eq!(s.obstacles[1].distance_m, 3.0);
        assert!(scan(&OBSTACLE_DISTANCE_DATA { increment: 0, ..m }, 3.0).is_some());
        let no_width = OBSTACLE_DISTANCE_DATA { increment: 0, increment_f: 0.0, ..m };
        assert!(scan(&no_width, 3.0).is_none());
    }
}
