//! The nearest obstacle in each column of a depth image, over the band of rows the vehicle flies
//! through: what the classical baseline steers by (on the network's normalised frame) and what the
//! companion reports to the autopilot as OBSTACLE_DISTANCE (on the camera's metres). One rule for
//! both, so the autopilot's avoidance sees what the baseline would.

use std::ops::Range;

/// The rows a level camera sees the flight altitude's band in: the middle third (±14° at the
/// 64×48, 90° camera), so the floor and the ceiling do not count as obstacles ahead.
pub fn middle_rows(height: usize) -> Range<usize> {
    height / 3..height - height / 3
}

/// Where `column` of an image `width` wide looks, as the tangent of its angle from the optical
/// axis (positive to the right), for a camera of horizontal field of view `hfov_deg`.
#[inline]
pub fn column_tangent(column: usize, width: usize, hfov_deg: f32) -> f32 {
    let half_fov = (hfov_deg / 2.0).to_radians();
    (column as f32 + 0.5 - width as f32 / 2.0) / (width as f32 / 2.0) * half_fov.tan()
}

/// Planar depth (along the optical axis) to horizontal range along `column`'s ray: a wall square
/// ahead is nearer straight ahead than to the side, as it is.
#[inline]
pub fn ray_stretch(column: usize, width: usize, hfov_deg: f32) -> f32 {
    let u = column_tangent(column, width, hfov_deg);
    (1.0 + u * u).sqrt()
}

/// The nearest depth in `column` over `rows` of a row-major image `width` columns wide, in the
/// image's own units; `None` (blocked) when at least half the band is invalid (`is_invalid`), since
/// invalid is never far. Fewer invalid pixels are skipped (sparse dropouts); a band with no valid
/// depth below +∞ gives +∞.
pub fn nearest_in_column(
    pixels: &[f32],
    width: usize,
    column: usize,
    rows: Range<usize>,
    is_invalid: impl Fn(f32) -> bool,
) -> Option<f32> {
    let band = rows.clone().map(|r| pixels[r * width + column]);
    let invalid = band.clone().filter(|&d| is_invalid(d)).count();
    if 2 * invalid >= rows.len() {
        return None;
    }
    Some(band.filter(|&d| !is_invalid(d)).fold(f32::INFINITY, f32::min))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Pixel;

    #[test]
    fn the_nearest_valid_pixel_counts_and_a_mostly_invalid_band_is_blocked() {
        // 2 columns × 6 rows; the band is rows 2..4.
        let mut px = vec![5.0f32; 12];
        px[2 * 2] = 3.0; // column 0, row 2
        px[3 * 2 + 1] = 0.0; // column 1, row 3: one of two invalid
        assert_eq!(middle_rows(6), 2..4);
        assert_eq!(nearest_in_column(&px, 2, 0, 2..4, Pixel::is_invalid), Some(3.0));
        assert_eq!(nearest_in_column(&px, 2, 1, 2..4, Pixel::is_invalid), None);
        px[3 * 2 + 1] = f32::INFINITY;
        px[2 * 2 + 1] = f32::INFINITY;
        assert_eq!(nearest_in_column(&px, 2, 1, 2..4, Pixel::is_invalid), Some(f32::INFINITY));
    }

    #[test]
    fn the_edge_columns_look_out_at_nearly_half_the_field_of_view() {
        let u = column_tangent(63, 64, 90.0);
        assert!((u.atan().to_degrees() - 44.55).abs() < 0.01, "{}", u.atan().to_degrees());
        assert!((column_tangent(0, 64, 90.0) + u).abs() < 1e-6);
        assert!((ray_stretch(63, 64, 90.0) - (1.0 + u * u).sqrt()).abs() < 1e-6);
    }
}
