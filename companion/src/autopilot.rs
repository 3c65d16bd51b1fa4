//! What the companion knows about the autopilot, from its HEARTBEAT and LOCAL_POSITION_NED.

use std::time::{Duration, Instant};

use mavlink::MavHeader;
use mavlink::dialects::common::{HEARTBEAT_DATA, MavAutopilot, MavMessage, MavModeFlag, MavState, MavType};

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
    /// Heartbeats received from the autopilot.
    pub heartbeats: u64,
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
            MavMessage::LOCAL_POSITION_NED(p) if self.target.is_none_or(|t| u32::from(t.0) == header.system_id) => {
                self.altitude_m = Some(-p.z);
            }
            _ => {}
        }
    }

    /// The vehicle as the safety supervisor sees it at `now`: heartbeat older than `timeout` → lost.
    pub fn vehicle(&self, now: Instant, timeout: Duration) -> Vehicle {
        match &self.last_heartbeat {
            None => Vehicle::Unknown,
            Some((at, _)) if now.saturating_duration_since(*at) > timeout => Vehicle::HeartbeatLost,
            Some((_, hb)) if ready(hb) => Vehicle::Ready,
            Some(_) => Vehicle::NotReady,
        }
    }

    /// One line for the status log: armed, mode, state.
    pub fn describe(&self) -> String {
        match &self.last_heartbeat {
            None => "no heartbeat".into(),
            Some((_, hb)) => format!(
                "{} mode {} {:?}",
                if hb.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED) { "armed" } else { "disarmed" },
                hb.custom_mode,
                hb.system_status
            ),
        }
    }
}

/// A heartbeat from a flight controller (not a ground station, another companion or a gimbal).
fn is_autopilot(hb: &HEARTBEAT_DATA) -> bool {
    hb.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID
        && !matches!(hb.mavtype, MavType::MAV_TYPE_GCS | MavType::MAV_TYPE_ONBOARD_CONTROLLER | MavType::MAV_TYPE_GIMBAL)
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
    fn heartbeat_times_out_and_others_are_ignored() {
        let t0 = Instant::now();
        let mut ap = Autopilot::default();
        assert_eq!(ap.vehicle(t0, TIMEOUT), Vehicle::Unknown);
        let gcs = MavHeader { system_id: 255, component_id: 190, sequence: 0 };
        ap.on_message(&gcs, &heartbeat(true, 4, MavState::MAV_STATE_ACTIVE, MavType::MAV_TYPE_GCS), t0);
        assert_eq!(ap.vehicle(t0, TIMEOUT), Vehicle::Unknown, "a ground station is not the autopilot");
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
