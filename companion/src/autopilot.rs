//! What the companion knows about the autopilot, from its HEARTBEAT, EXTENDED_SYS_STATE and
//! LOCAL_POSITION_NED.

use std::time::{Duration, Instant};

use mavlink::MavHeader;
use mavlink::dialects::common::{
    HEARTBEAT_DATA, MavAutopilot, MavLandedState, MavMessage, MavModeFlag, MavState, MavType,
};

use crate::safety::Vehicle;

/// ArduCopter's GUIDED mode number (HEARTBEAT custom_mode).
pub const COPTER_MODE_GUIDED: u32 = 4;

/// The autopilot as last heard.
#[derive(Debug, Clone, Default)]
pub struct Autopilot {
    /// System and component of the autopilot, from its first heartbeat; setpoints go there.
    pub target: Option<(u8, u8)>,
    last_heartbeat: Option<(Instant, HEARTBEAT_DATA)>,
    /// Height above home, m (−z of LOCAL_POSITION_NED), if the autopilot streams it.
    pub altitude_m: Option<f32>,
    /// When `altitude_m` was last updated.
    pub altitude_at: Option<Instant>,
    /// Heartbeats received from the autopilot.
    pub heartbeats: u64,
    /// EXTENDED_SYS_STATE's landed state, once the autopilot has sent one: ArduCopter reports
    /// TAKEOFF during a takeoff and IN_AIR after it, which tells a finished takeoff from a climb.
    pub landed_state: Option<(Instant, MavLandedState)>,
}

impl Autopilot {
    /// Takes note of one message received at `now`.
    pub fn on_message(&mut self, header: &MavHeader, msg: &MavMessage, now: Instant) {
        match msg {
            MavMessage::HEARTBEAT(hb) if is_autopilot(hb) => {
                let Ok(system) = u8::try_from(header.system_id) else { return };
                let from = (system, header.component_id);
                if *self.target.get_or_insert(from) == from {
                    self.last_heartbeat = Some((now, hb.clone()));
                    self.heartbeats += 1;
                }
            }
            MavMessage::EXTENDED_SYS_STATE(e) if self.is_target(header) => {
                self.landed_state = Some((now, e.landed_state));
            }
            MavMessage::LOCAL_POSITION_NED(p) if self.is_target(header) => {
                self.altitude_m = Some(-p.z);
                self.altitude_at = Some(now);
            }
            _ => {}
        }
    }

    /// The vehicle as the safety supervisor sees it at `now`: heartbeat older than `timeout` → lost.
    pub fn vehicle(&self, now: Instant, timeout: Duration) -> Vehicle {
        match &self.last_heartbeat {
            None => Vehicle::Unknown,
            Some((at, _)) if now.saturating_duration_since(*at) > timeout => Vehicle::HeartbeatLost,
            Some((_, hb)) if ready(hb) && self.airborne() => Vehicle::Ready,
            Some(_) => Vehicle::NotReady,
        }
    }

    /// Whether `header` is from the autopilot this companion commands.
    pub fn is_target(&self, header: &MavHeader) -> bool {
        self.target
            .is_some_and(|(s, c)| u32::from(s) == header.system_id && c == header.component_id)
    }

    /// In the air and not taking off or landing. Without EXTENDED_SYS_STATE, system_status ACTIVE
    /// (checked in [`ready`]) is all there is to go by.
    fn airborne(&self) -> bool {
        self.landed_state.is_none_or(|(_, s)| s == MavLandedState::MAV_LANDED_STATE_IN_AIR)
    }

    /// One line for the status log: armed, mode, state.
    pub fn describe(&self) -> String {
        match &self.last_heartbeat {
            None => "no heartbeat".into(),
            Some((_, hb)) => format!(
                "{} mode {} {:?} {:?}",
                if hb.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED) {
                    "armed"
                } else {
                    "disarmed"
                },
                hb.custom_mode,
                hb.system_status,
                self.landed_state.map(|(_, s)| s)
            ),
        }
    }
}

/// A heartbeat from a flight controller (not a ground station, another companion or a gimbal).
fn is_autopilot(hb: &HEARTBEAT_DATA) -> bool {
    hb.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID
        && !matches!(
            hb.mavtype,
            MavType::MAV_TYPE_GCS | MavType::MAV_TYPE_ONBOARD_CONTROLLER | MavType::MAV_TYPE_GIMBAL
        )
}

/// Armed, GUIDED and in flight (ArduCopter reports ACTIVE only while flying).
fn ready(hb: &HEARTBEAT_DATA) -> bool {
    hb.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED)
        && hb.custom_mode == COPTER_MODE_GUIDED
        && hb.system_status == MavState::MAV_STATE_ACTIVE
}

#[cfg(test)]
mod tests {
    use super::*;

    fn heartbeat(armed: bool, mode: u32, status: MavState, mavtype: MavType) -> MavMessage {
        let mut base_mode = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        if armed {
            base_mode |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: mode,
            mavtype,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode,
            system_status: status,
            mavlink_version: 3,
        })
    }

    const FROM_AUTOPILOT: MavHeader = MavHeader { system_id: 1, component_id: 1, sequence: 0 };
    const TIMEOUT: Duration = Duration::from_secs(3);

    #[test]
    fn ready_only_when_armed_guided_and_flying() {
        let t0 = Instant::now();
        let quad = MavType::MAV_TYPE_QUADROTOR;
        for (armed, mode, status, expected) in [
            (true, COPTER_MODE_GUIDED, MavState::MAV_STATE_ACTIVE, Vehicle::Ready),
            (false, COPTER_MODE_GUIDED, MavState::MAV_STATE_STANDBY, Vehicle::NotReady),
            (true, COPTER_MODE_GUIDED, MavState::MAV_STATE_STANDBY, Vehicle::NotReady),
            (true, 5, MavState::MAV_STATE_ACTIVE, Vehicle::NotReady),
            (true, COPTER_MODE_GUIDED, MavState::MAV_STATE_CRITICAL, Vehicle::NotReady),
        ] {
            let mut ap = Autopilot::default();
            ap.on_message(&FROM_AUTOPILOT, &heartbeat(armed, mode, status, quad), t0);
            assert_eq!(ap.vehicle(t0, TIMEOUT), expected, "{armed} {mode} {status:?}");
        }
    }

    #[test]
    fn not_ready_while_taking_off() {
        let t0 = Instant::now();
        let mut ap = Autopilot::default();
        let ready = heartbeat(true, 4, MavState::MAV_STATE_ACTIVE, MavType::MAV_TYPE_QUADROTOR);
        ap.on_message(&FROM_AUTOPILOT, &ready, t0);
        assert_eq!(ap.vehicle(t0, TIMEOUT), Vehicle::Ready, "no landed state: ACTIVE is enough");
        let landed = |s| {
            MavMessage::EXTENDED_SYS_STATE(mavlink::dialects::common::EXTENDED_SYS_STATE_DATA {
                vtol_state: mavlink::dialects::common::MavVtolState::MAV_VTOL_STATE_UNDEFINED,
                landed_state: s,
            })
        };
        ap.on_message(&FROM_AUTOPILOT, &landed(MavLandedState::MAV_LANDED_STATE_TAKEOFF), t0);
        assert_eq!(ap.vehicle(t0, TIMEOUT), Vehicle::NotReady);
        ap.on_message(&FROM_AUTOPILOT, &landed(MavLandedState::MAV_LANDED_STATE_IN_AIR), t0);
        assert_eq!(ap.vehicle(t0, TIMEOUT), Vehicle::Ready);
        ap.on_message(&FROM_AUTOPILOT, &landed(MavLandedState::MAV_LANDED_STATE_LANDING), t0);
        assert_eq!(ap.vehicle(t0, TIMEOUT), Vehicle::NotReady);
    }

    #[test]
    fn heartbeat_times_out_and_others_are_ignored() {
        let t0 = Instant::now();
        let mut ap = Autopilot::default();
        assert_eq!(ap.vehicle(t0, TIMEOUT), Vehicle::Unknown);
        let gcs = MavHeader { system_id: 255, component_id: 190, sequence: 0 };
        ap.on_message(
            &gcs,
            &heartbeat(true, 4, MavState::MAV_STATE_ACTIVE, MavType::MAV_TYPE_GCS),
            t0,
        );
        assert_eq!(
            ap.vehicle(t0, TIMEOUT),
            Vehicle::Unknown,
            "a ground station is not the autopilot"
        );
        let ready = heartbeat(true, 4, MavState::MAV_STATE_ACTIVE, MavType::MAV_TYPE_QUADROTOR);
        ap.on_message(&FROM_AUTOPILOT, &ready, t0);
        assert_eq!(ap.target, Some((1, 1)));
        assert_eq!(ap.vehicle(t0 + Duration::from_secs(2), TIMEOUT), Vehicle::Ready);
        assert_eq!(ap.vehicle(t0 + Duration::from_secs(4), TIMEOUT), Vehicle::HeartbeatLost);
        // A second vehicle on the link does not refresh ours.
        let other = MavHeader { system_id: 2, component_id: 1, sequence: 0 };
        ap.on_message(&other, &ready, t0 + Duration::from_secs(4));
        assert_eq!(ap.vehicle(t0 + Duration::from_secs(4), TIMEOUT), Vehicle::HeartbeatLost);
    }
}
