//! Per-link stream rates: which telemetry messages a link gets, and when.
//!
//! Unlike ArduCopter, whose streams are silent until a ground station asks (its SRn_* defaults
//! are 0; MAVProxy then asks for every group at 4 Hz), every link gets [`DEFAULT_RATES`] from the
//! start, so a bare pymavlink script (or MAVSDK, DroneKit) sees positions, GPS, battery, EKF and RC
//! without asking. REQUEST_DATA_STREAM sets ArduPilot's stream groups ([`stream_group`], as
//! `GCS_MAVLink_Parameters.cpp` groups them); SET_MESSAGE_INTERVAL sets one message; both per link.
//! Rates are in simulated time. The messages themselves are built by
//! [`telemetry`](super::telemetry).

// REQUEST_DATA_STREAM is deprecated in MAVLink but ArduPilot and MAVProxy still use it.
#![allow(deprecated)]

use mavlink::MessageData;
use mavlink::dialects::ardupilotmega::{
    ATTITUDE_DATA, BATTERY_STATUS_DATA, DISTANCE_SENSOR_DATA, EKF_STATUS_REPORT_DATA,
    EXTENDED_SYS_STATE_DATA, GLOBAL_POSITION_INT_DATA, GPS_RAW_INT_DATA, HEARTBEAT_DATA,
    HOME_POSITION_DATA, LOCAL_POSITION_NED_DATA, MISSION_CURRENT_DATA, MavDataStream,
    POSITION_TARGET_LOCAL_NED_DATA, RC_CHANNELS_DATA, SERVO_OUTPUT_RAW_DATA, SYS_STATUS_DATA,
    SYSTEM_TIME_DATA, VFR_HUD_DATA,
};

/// Messages that can be streamed, each with its unrequested rate, Hz (0 = off until asked).
/// GPS_RAW_INT goes with SYS_STATUS (one group, SR_EXT_STAT, one rate); RC_CHANNELS and
/// SERVO_OUTPUT_RAW (SR_RC_CHAN) at 2 Hz; BATTERY_STATUS and EKF_STATUS_REPORT (SR_EXTRA3),
/// slow-changing, at 1 Hz; POSITION_TARGET_LOCAL_NED (in no group on ArduCopter: asked for by
/// SET_MESSAGE_INTERVAL) at 2 Hz while in GUIDED, since nothing is built outside it.
pub const DEFAULT_RATES: [(u32, f32); 17] = [
    (HEARTBEAT_DATA::ID, 1.0),
    (SYS_STATUS_DATA::ID, 2.0),
    (ATTITUDE_DATA::ID, 4.0),
    (LOCAL_POSITION_NED_DATA::ID, 4.0),
    (GLOBAL_POSITION_INT_DATA::ID, 4.0),
    (VFR_HUD_DATA::ID, 4.0),
    (GPS_RAW_INT_DATA::ID, 2.0),
    (BATTERY_STATUS_DATA::ID, 1.0),
    (EKF_STATUS_REPORT_DATA::ID, 1.0),
    (RC_CHANNELS_DATA::ID, 2.0),
    (SERVO_OUTPUT_RAW_DATA::ID, 2.0),
    (POSITION_TARGET_LOCAL_NED_DATA::ID, 2.0),
    (SYSTEM_TIME_DATA::ID, 0.0),
    (MISSION_CURRENT_DATA::ID, 0.0),
    (DISTANCE_SENSOR_DATA::ID, 0.0),
    (EXTENDED_SYS_STATE_DATA::ID, 0.0),
    (HOME_POSITION_DATA::ID, 0.0),
];

const EXTENDED_STATUS: &[u32] = &[
    SYS_STATUS_DATA::ID,
    GPS_RAW_INT_DATA::ID,
    MISSION_CURRENT_DATA::ID,
    EXTENDED_SYS_STATE_DATA::ID,
];
const POSITION: &[u32] = &[GLOBAL_POSITION_INT_DATA::ID, LOCAL_POSITION_NED_DATA::ID];
const RC_CHANNELS: &[u32] = &[SERVO_OUTPUT_RAW_DATA::ID, RC_CHANNELS_DATA::ID];
const EXTRA1: &[u32] = &[ATTITUDE_DATA::ID];
const EXTRA2: &[u32] = &[VFR_HUD_DATA::ID];
const EXTRA3: &[u32] = &[
    SYSTEM_TIME_DATA::ID,
    DISTANCE_SENSOR_DATA::ID,
    BATTERY_STATUS_DATA::ID,
    EKF_STATUS_REPORT_DATA::ID,
];

/// ArduCopter's stream groups (`MAV_DATA_STREAM`), limited to the messages above; ALL is every
/// group. (EXTENDED_SYS_STATE is in EXTENDED_STATUS here; ArduPilot's table has it in none.)
fn stream_group(stream: MavDataStream) -> &'static [&'static [u32]] {
    match stream {
        MavDataStream::MAV_DATA_STREAM_EXTENDED_STATUS => &[EXTENDED_STATUS],
        MavDataStream::MAV_DATA_STREAM_POSITION => &[POSITION],
        MavDataStream::MAV_DATA_STREAM_RC_CHANNELS => &[RC_CHANNELS],
        MavDataStream::MAV_DATA_STREAM_EXTRA1 => &[EXTRA1],
        MavDataStream::MAV_DATA_STREAM_EXTRA2 => &[EXTRA2],
        MavDataStream::MAV_DATA_STREAM_EXTRA3 => &[EXTRA3],
        MavDataStream::MAV_DATA_STREAM_ALL => {
            &[EXTENDED_STATUS, POSITION, RC_CHANNELS, EXTRA1, EXTRA2, EXTRA3]
        }
        _ => &[],
    }
}

/// One link's stream schedule.
#[derive(Debug, Clone)]
pub struct Streams {
    /// Interval per [`DEFAULT_RATES`] entry, s of simulated time; `None` = off.
    interval_s: [Option<f64>; DEFAULT_RATES.len()],
    next_s: [f64; DEFAULT_RATES.len()],
}

fn rate_to_interval(hz: f32) -> Option<f64> {
    (hz > 0.0 && hz.is_finite()).then(|| 1.0 / hz as f64)
}

impl Default for Streams {
    fn default() -> Self {
        Self {
            interval_s: DEFAULT_RATES.map(|(_, hz)| rate_to_interval(hz)),
            next_s: [0.0; DEFAULT_RATES.len()],
        }
    }
}

impl Streams {
    fn slot(message_id: u32) -> Option<usize> {
        DEFAULT_RATES.iter().position(|(id, _)| *id == message_id)
    }

    /// Whether `message_id` can be streamed.
    pub fn streamable(message_id: u32) -> bool {
        Self::slot(message_id).is_some()
    }

    /// SET_MESSAGE_INTERVAL: `interval_us` > 0 sets it, 0 restores the default, −1 stops it.
    /// Returns `false` for a message that cannot be streamed or a bad interval.
    pub fn set_interval(&mut self, message_id: u32, interval_us: f32, now_s: f64) -> bool {
        let Some(i) = Self::slot(message_id) else { return false };
        self.interval_s[i] = if interval_us == -1.0 {
            None
        } else if interval_us == 0.0 {
            rate_to_interval(DEFAULT_RATES[i].1)
        } else if interval_us.is_finite() && interval_us > 0.0 {
            Some(interval_us as f64 * 1e-6)
        } else {
            return false;
        };
        self.next_s[i] = now_s;
        true
    }

    /// The interval of `message_id`, µs: −1 when off, 0 when it cannot be streamed (as
    /// MESSAGE_INTERVAL reports it).
    pub fn interval_us(&self, message_id: u32) -> i32 {
        match Self::slot(message_id) {
            None => 0,
            Some(i) => self.interval_s[i].map_or(-1, |s| (s * 1e6).round() as i32),
        }
    }

    /// REQUEST_DATA_STREAM: sets every message of the group to `rate_hz` (or off when `start` is
    /// false or the rate is 0).
    pub fn request_data_stream(
        &mut self,
        stream: MavDataStream,
        rate_hz: u16,
        start: bool,
        now_s: f64,
    ) {
        for id in stream_group(stream).iter().copied().flatten() {
            if let Some(i) = Self::slot(*id) {
                self.interval_s[i] = if start { rate_to_interval(rate_hz as f32) } else { None };
                self.next_s[i] = now_s;
            }
        }
    }

    /// Calls `send` with each message id due at `now_s`, and schedules its next time.
    pub fn due(&mut self, now_s: f64, mut send: impl FnMut(u32)) {
        for (i, (id, _)) in DEFAULT_RATES.iter().enumerate() {
            let Some(interval) = self.interval_s[i] else { continue };
            if now_s + 1e-9 >= self.next_s[i] {
                send(*id);
                // Keep the phase; after a stall (or a rate change) restart from now, never burst.
                self.next_s[i] = (self.next_s[i] + interval).max(now_s);
                if self.next_s[i] <= now_s {
                    self.next_s[i] = now_s + interval;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_default_on_and_follow_requests() {
        let mut s = Streams::default();
        let mut sent = Vec::new();
        s.due(0.0, |id| sent.push(id));
        assert!(
            sent.contains(&ATTITUDE_DATA::ID)
                && sent.contains(&HEARTBEAT_DATA::ID)
                && !sent.contains(&SYSTEM_TIME_DATA::ID)
        );
        assert_eq!(s.interval_us(ATTITUDE_DATA::ID), 250_000);
        assert!(s.set_interval(ATTITUDE_DATA::ID, 50_000.0, 0.0));
        assert_eq!(s.interval_us(ATTITUDE_DATA::ID), 50_000);
        let mut n = 0;
        for step in 0..100 {
            s.due(step as f64 * 0.01, |id| n += usize::from(id == ATTITUDE_DATA::ID));
        }
        assert_eq!(n, 20); // 1 s at 20 Hz
        assert!(s.set_interval(ATTITUDE_DATA::ID, -1.0, 1.0));
        assert_eq!(s.interval_us(ATTITUDE_DATA::ID), -1);
        assert!(!s.set_interval(12345, 1000.0, 1.0));
        s.request_data_stream(MavDataStream::MAV_DATA_STREAM_EXTRA3, 2, true, 1.0);
        assert_eq!(s.interval_us(SYSTEM_TIME_DATA::ID), 500_000);
    }

    #[test]
    fn defaults_stream_what_arducopter_sitl_tools_wait_on() {
        let s = Streams::default();
        for (id, us) in [
            (GPS_RAW_INT_DATA::ID, 500_000),
            (BATTERY_STATUS_DATA::ID, 1_000_000),
            (EKF_STATUS_REPORT_DATA::ID, 1_000_000),
            (RC_CHANNELS_DATA::ID, 500_000),
            (SERVO_OUTPUT_RAW_DATA::ID, 500_000),
            (POSITION_TARGET_LOCAL_NED_DATA::ID, 500_000),
        ] {
            assert_eq!(s.interval_us(id), us, "message {id}");
        }
        assert_eq!(s.interval_us(HOME_POSITION_DATA::ID), -1, "streamable, off");
    }

    #[test]
    fn groups_hold_the_new_messages_as_arducopter_does() {
        let mut s = Streams::default();
        let group = |stream| stream_group(stream).concat();
        assert!(
            group(MavDataStream::MAV_DATA_STREAM_EXTENDED_STATUS).contains(&GPS_RAW_INT_DATA::ID)
        );
        assert_eq!(
            group(MavDataStream::MAV_DATA_STREAM_RC_CHANNELS),
            [SERVO_OUTPUT_RAW_DATA::ID, RC_CHANNELS_DATA::ID]
        );
        let extra3 = group(MavDataStream::MAV_DATA_STREAM_EXTRA3);
        assert!(extra3.contains(&BATTERY_STATUS_DATA::ID));
        assert!(extra3.contains(&EKF_STATUS_REPORT_DATA::ID));
        // Every group message is streamable, and ALL is every group.
        let all = group(MavDataStream::MAV_DATA_STREAM_ALL);
        assert!(all.iter().all(|id| Streams::streamable(*id)));
        assert!(
            !all.contains(&POSITION_TARGET_LOCAL_NED_DATA::ID)
                && all.contains(&RC_CHANNELS_DATA::ID)
        );
        s.request_data_stream(MavDataStream::MAV_DATA_STREAM_RC_CHANNELS, 0, false, 0.0);
        assert_eq!(s.interval_us(RC_CHANNELS_DATA::ID), -1);
        assert_eq!(s.interval_us(SERVO_OUTPUT_RAW_DATA::ID), -1);
        s.request_data_stream(MavDataStream::MAV_DATA_STREAM_ALL, 10, true, 0.0);
        assert_eq!(s.interval_us(EKF_STATUS_REPORT_DATA::ID), 100_000);
        assert_eq!(s.interval_us(SERVO_OUTPUT_RAW_DATA::ID), 100_000);
    }
}
