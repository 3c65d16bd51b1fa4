//! ArduCopter's MAVLink names for the autopilot's own types: the `custom_mode` of each mode
//! ([`CopterMode`]), HEARTBEAT's GUIDED_ENABLED flag, status-text severities and the landed
//! state. The autopilot never sees these numbers; the front end maps them here, in one place.

use mavlink::dialects::ardupilotmega::{CopterMode, MavLandedState, MavSeverity};
use num_traits::FromPrimitive;

use super::autopilot::{LandedState, Mode, Severity};

/// The mode's ArduCopter number (HEARTBEAT's `custom_mode`).
pub fn custom_mode(mode: Mode) -> u32 {
    copter_mode(mode) as u32
}

/// The ArduCopter mode `mode`.
pub fn copter_mode(mode: Mode) -> CopterMode {
    match mode {
        Mode::Stabilize => CopterMode::COPTER_MODE_STABILIZE,
        Mode::AltHold => CopterMode::COPTER_MODE_ALT_HOLD,
        Mode::Auto => CopterMode::COPTER_MODE_AUTO,
        Mode::Guided => CopterMode::COPTER_MODE_GUIDED,
        Mode::Loiter => CopterMode::COPTER_MODE_LOITER,
        Mode::Rtl => CopterMode::COPTER_MODE_RTL,
        Mode::Land => CopterMode::COPTER_MODE_LAND,
        Mode::PosHold => CopterMode::COPTER_MODE_POSHOLD,
        Mode::Brake => CopterMode::COPTER_MODE_BRAKE,
    }
}

/// The mode with ArduCopter number `custom_mode`, if this vehicle flies it.
pub fn mode(custom_mode: u32) -> Option<Mode> {
    Some(match CopterMode::from_u32(custom_mode)? {
        CopterMode::COPTER_MODE_STABILIZE => Mode::Stabilize,
        CopterMode::COPTER_MODE_ALT_HOLD => Mode::AltHold,
        CopterMode::COPTER_MODE_AUTO => Mode::Auto,
        CopterMode::COPTER_MODE_GUIDED => Mode::Guided,
        CopterMode::COPTER_MODE_LOITER => Mode::Loiter,
        CopterMode::COPTER_MODE_RTL => Mode::Rtl,
        CopterMode::COPTER_MODE_LAND => Mode::Land,
        CopterMode::COPTER_MODE_POSHOLD => Mode::PosHold,
        CopterMode::COPTER_MODE_BRAKE => Mode::Brake,
        _ => return None,
    })
}

/// Whether HEARTBEAT's base_mode carries GUIDED_ENABLED in this mode (as ArduCopter sets it).
pub fn guided_enabled(mode: Mode) -> bool {
    matches!(
        mode,
        Mode::Auto | Mode::Guided | Mode::Loiter | Mode::Rtl | Mode::PosHold | Mode::Brake
    )
}

/// A status text's `MAV_SEVERITY`.
pub fn severity(severity: Severity) -> MavSeverity {
    match severity {
        Severity::Critical => MavSeverity::MAV_SEVERITY_CRITICAL,
        Severity::Warning => MavSeverity::MAV_SEVERITY_WARNING,
        Severity::Notice => MavSeverity::MAV_SEVERITY_NOTICE,
        Severity::Info => MavSeverity::MAV_SEVERITY_INFO,
    }
}

/// EXTENDED_SYS_STATE's `MAV_LANDED_STATE`.
pub fn landed_state(state: LandedState) -> MavLandedState {
    match state {
        LandedState::OnGround => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
        LandedState::Takeoff => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
        LandedState::InAir => MavLandedState::MAV_LANDED_STATE_IN_AIR,
        LandedState::Landing => MavLandedState::MAV_LANDED_STATE_LANDING,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mode_numbers_are_arducopters_and_round_trip() {
        let flown: Vec<u32> = (0..40).filter(|n| mode(*n).is_some()).collect();
        assert_eq!(flown, [0, 2, 3, 4, 5, 6, 9, 16, 17]);
        for n in flown {
            assert_eq!(custom_mode(mode(n).unwrap()), n);
        }
        assert_eq!(mode(4), Some(Mode::Guided));
        assert_eq!(mode(1), None, "ACRO is not flown");
    }
}
