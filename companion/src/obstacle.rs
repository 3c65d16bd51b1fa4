//! OBSTACLE_DISTANCE from the depth frame the policy flies on: 72 sectors over the camera's field of
//! view, so an ArduCopter with a MAVLink proximity sensor (PRX1_TYPE 2) and simple avoidance
//! (AVOID_ENABLE) can stop on its own if the policy errs — a second safety layer beside the
//! companion's holds (docs/companion.md, "Avoidance").
//!
//! Each sector reports the nearest range along its bearing over the flight altitude's rows, by the
//! same rule as the classical baseline ([`depthnav_contract::clearance`]): invalid pixels are
//! skipped unless they are half the column's band, which then reads as an obstacle at the
//! camera's minimum range (invalid is never far); nothing within range is `max_distance + 1`.

use depthnav_contract::{DepthImage, Pixel, clearance};
use mavlink::dialects::common::{MavDistanceSensor, MavFrame, MavMessage, OBSTACLE_DISTANCE_DATA};

/// Sectors in one OBSTACLE_DISTANCE.
pub const SECTORS: usize = 72;
/// Nearest range reported, cm: the wire format's clamp (0.1 m). ArduPilot ignores a distance of 0.
pub const MIN_DISTANCE_CM: u16 = 10;
/// Farthest range reported, cm: the observation's 10 m.
pub const MAX_DISTANCE_CM: u16 = 1000;

/// The 72 sectors' distances (cm) seen in `image` by a camera of horizontal field of view
/// `hfov_deg`, sector 0 at the left edge.
pub fn sector_distances(image: &DepthImage, hfov_deg: f32) -> [u16; SECTORS] {
    let (w, h) = (image.width, image.height);
    let rows = clearance::middle_rows(h);
    let columns: Vec<u16> = (0..w)
        .map(|c| {
            match clearance::nearest_in_column(&image.data, w, c, rows.clone(), Pixel::is_invalid) {
                None => MIN_DISTANCE_CM,
                Some(depth_m) => {
                    let range_cm = depth_m * clearance::ray_stretch(c, w, hfov_deg) * 100.0;
                    if range_cm > MAX_DISTANCE_CM as f32 {
                        MAX_DISTANCE_CM + 1
                    } else {
                        (range_cm as u16).max(MIN_DISTANCE_CM)
                    }
                }
            }
        })
        .collect();
    let half_fov = (hfov_deg / 2.0).to_radians();
    let mut out = [0u16; SECTORS];
    for (i, d) in out.iter_mut().enumerate() {
        // The column the sector's middle bearing falls in.
        let bearing = -half_fov + (i as f32 + 0.5) * 2.0 * half_fov / SECTORS as f32;
        let u = bearing.tan() / half_fov.tan();
        let column = (((u + 1.0) / 2.0 * w as f32) as usize).min(w - 1);
        *d = columns[column];
    }
    out
}

/// OBSTACLE_DISTANCE in the body frame (forward = 0°, clockwise positive), `angle_offset` the
/// middle of sector 0, as ArduPilot's MAVLink proximity backend reads it.
pub fn obstacle_distance(image: &DepthImage, hfov_deg: f32, time_usec: u64) -> MavMessage {
    let increment = hfov_deg / SECTORS as f32;
    MavMessage::OBSTACLE_DISTANCE(OBSTACLE_DISTANCE_DATA {
        time_usec,
        distances: sector_distances(image, hfov_deg),
        min_distance: MIN_DISTANCE_CM,
        max_distance: MAX_DISTANCE_CM,
        sensor_type: MavDistanceSensor::MAV_DISTANCE_SENSOR_LASER,
        increment: increment.round() as u8,
        increment_f: increment,
        angle_offset: -hfov_deg / 2.0 + increment / 2.0,
        frame: MavFrame::MAV_FRAME_BODY_FRD,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wall_square_ahead_is_nearest_in_the_middle_sectors() {
        let image = DepthImage::filled(64, 48, 2.0);
        let d = sector_distances(&image, 90.0);
        assert_eq!(d[35], 200, "{d:?}");
        assert!(d[0] > 270 && d[0] <= 283, "the edge looks out at ~44°: {}", d[0]);
        assert_eq!(d[0], d[71]);
    }

    #[test]
    fn far_is_no_obstacle_and_a_covered_half_is_an_obstacle_at_minimum_range() {
        let mut image = DepthImage::filled(64, 48, f32::INFINITY);
        for row in 0..48 {
            for col in 0..32 {
                image.data[row * 64 + col] = 0.0;
            }
        }
        let d = sector_distances(&image, 90.0);
        assert!(d[..36].iter().all(|&x| x == MIN_DISTANCE_CM), "{d:?}");
        assert!(d[36..].iter().all(|&x| x == MAX_DISTANCE_CM + 1), "{d:?}");
    }

    #[test]
    fn the_message_covers_the_field_of_view_from_its_left_edge() {
        let MavMessage::OBSTACLE_DISTANCE(m) =
            obstacle_distance(&DepthImage::filled(64, 48, 3.0), 90.0, 7)
        else {
            unreachable!()
        };
        assert_eq!(m.increment_f, 1.25);
        assert_eq!(m.angle_offset, -44.375);
        assert_eq!(m.time_usec, 7);
        assert_eq!(m.frame, MavFrame::MAV_FRAME_BODY_FRD);
    }
}
