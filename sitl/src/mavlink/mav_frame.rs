//! `MAV_FRAME` as this vehicle reads it: the one place that says which frames carry latitude and
//! longitude and which altitudes are above mean sea level. Frames arrive as numbers (mission items
//! and COMMAND_INT are read raw); the crate's [`MavFrame`] names them.

// The `_INT` frames are deprecated in MAVLink (2024) but ground stations still send them, and the
// body frames (2019) are what the companion and ArduPilot's own tools send.
#![allow(deprecated)]

use mavlink::dialects::ardupilotmega::MavFrame;
use num_traits::FromPrimitive;

/// The frame with number `frame`, if MAVLink has one.
pub fn of(frame: u8) -> Option<MavFrame> {
    MavFrame::from_u8(frame)
}

/// Whether x and y are latitude and longitude (degrees ×1e7): the GLOBAL frames, with altitudes
/// above sea level, above home or above the terrain (here the flat floor, so above home).
pub fn is_global(frame: u8) -> bool {
    use MavFrame::*;
    matches!(
        of(frame),
        Some(
            MAV_FRAME_GLOBAL
                | MAV_FRAME_GLOBAL_RELATIVE_ALT
                | MAV_FRAME_GLOBAL_INT
                | MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
                | MAV_FRAME_GLOBAL_TERRAIN_ALT
                | MAV_FRAME_GLOBAL_TERRAIN_ALT_INT
        )
    )
}

/// Whether the altitude is above mean sea level (GLOBAL, GLOBAL_INT); the other global frames'
/// altitudes are above home (the terrain is the floor).
pub fn is_amsl(frame: u8) -> bool {
    matches!(of(frame), Some(MavFrame::MAV_FRAME_GLOBAL | MavFrame::MAV_FRAME_GLOBAL_INT))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn global_and_amsl_frames() {
        let global: Vec<u8> = (0..=21).filter(|f| is_global(*f)).collect();
        assert_eq!(global, [0, 3, 5, 6, 10, 11]);
        let amsl: Vec<u8> = (0..=21).filter(|f| is_amsl(*f)).collect();
        assert_eq!(amsl, [0, 5]);
        assert!(!is_global(200) && of(200).is_none());
        assert_eq!(of(9), Some(MavFrame::MAV_FRAME_BODY_OFFSET_NED));
    }
}
