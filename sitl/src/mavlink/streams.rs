//! Per-link stream rates: which telemetry messages a link gets, and when.
//!
//! Unlike ArduCopter, whose streams are silent until a ground station asks (its SRn_* defaults
//! are 0; MAVProxy then asks for every group at 4 Hz), every link gets [`DEFAULT_RATES`] from the
//! start, so a bare pymavlink script (or MAVSDK, DroneKit) sees positions, GPS, battery, EKF and RC
//! without asking. REQUEST_DATA_STREAM sets ArduPilot's stream groups ([`stream_group`], as
//! `GCS_MAVLink_Parameters.cpp` groups them, [`StreamGroup`]); SET_MESSAGE_INTERVAL sets one
//! message; both per link. The `SRn_*` parameters set a group on every link of an endpoint
//! ([`link_params`](super::link_params)).
//! Rates are in simulated time. The messages themselves are built by
//! [`telemetry`](super::telemetry).

// REQUEST_DATA_STREAM is deprecated in MAVLink but ArduPilot and MAVProxy still use it.
#![allow(deprecated)]

use mavlink::MessageData;
use mavlink::dialects::ardupilotmega::{
    ATTITUDE_DATA, ATTITUDE_QUATERNION_DATA, BATTERY_STATUS_DATA, DISTANCE_SENSOR_DATA,
    EKF_STATUS_REPORT_DATA, EXTENDED_SYS_STATE_DATA, FENCE_STATUS_DATA, GLOBAL_POSITION_INT_DATA,
    GPS_RAW_INT_DATA, HEARTBEAT_DATA, HOME_POSITION_DATA, LOCAL_POSITION_NED_DATA,
    MISSION_CURRENT_DATA, MavDataStream, POSITION_TARGET_LOCAL_NED_DATA, RC_CHANNELS_DATA,
    SERVO_OUTPUT_RAW_DATA, SYS_STATUS_DATA, SYSTEM_TIME_DATA, VFR_HUD_DATA,
};

/// Messages that can be streamed, each with its unrequested rate, Hz (0 = off until asked).
/// GPS_RAW_INT goes with SYS_STATUS (one group, SR_EXT_STAT, one rate); RC_CHANNELS and
/// SERVO_OUTPUT_RAW (SR_RC_CHAN) at 2 Hz; BATTERY_STATUS and EKF_STATUS_REPORT (SR_EXTRA3),
/// slow-changing, at 1 Hz; POSITION_TARGET_LOCAL_NED (in no group on ArduCopter: asked for by
/// SET_MESSAGE_INTERVAL) at 2 Hz while in GUIDED, since nothing is built outside it;
/// FENCE_STATUS (SR_EXT_STAT) at SYS_STATUS's rate, built only while FENCE_ENABLE is 1 (as
/// ArduPilot sends it only with the fence enabled), so a SITL with default parameters sends none.
/// ATTITUDE_QUATERNION, in no group on ArduCopter either, is off until SET_MESSAGE_INTERVAL asks
/// (MAVSDK's `set_rate_attitude_quaternion`; its quaternion telemetry comes from nothing else).
pub const DEFAULT_RATES: [(u32, f32); 19] = [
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
    (FENCE_STATUS_DATA::ID, 2.0),
    (ATTITUDE_QUATERNION_DATA::ID, 0.0),
];

const EXTENDED_STATUS: &[u32] = &[
    SYS_STATUS_DATA::ID,
    GPS_RAW_INT_DATA::ID,
    MISSION_CURRENT_DATA::ID,
    EXTENDED_SYS_STATE_DATA::ID,
    FENCE_STATUS_DATA::ID,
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

/// ArduPilot's stream groups, in the order of its `SRn_*` parameters (`GCS_MAVLink_Parameters.cpp`):
/// each is one `SRn_<suffix>` rate and one `MAV_DATA_STREAM`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum StreamGroup {
    /// SRn_RAW_SENS: RAW_IMU, SCALED_PRESSURE … (none sent here).
    RawSens,
    /// SRn_EXT_STAT: SYS_STATUS, GPS_RAW_INT, MISSION_CURRENT, FENCE_STATUS (and here
    /// EXTENDED_SYS_STATE).
    ExtStat,
    /// SRn_RC_CHAN: SERVO_OUTPUT_RAW, RC_CHANNELS.
    RcChan,
    /// SRn_RAW_CTRL: nothing on Copter (Rover's SERVO_OUT).
    RawCtrl,
    /// SRn_POSITION: GLOBAL_POSITION_INT, LOCAL_POSITION_NED.
    Position,
    /// SRn_EXTRA1: ATTITUDE.
    Extra1,
    /// SRn_EXTRA2: VFR_HUD.
    Extra2,
    /// SRn_EXTRA3: SYSTEM_TIME, DISTANCE_SENSOR, BATTERY_STATUS, EKF_STATUS_REPORT.
    Extra3,
    /// SRn_PARAMS: the pace of a parameter download (here the list goes out at once).
    Params,
    /// SRn_ADSB: ADSB_VEHICLE (none sent here).
    Adsb,
}

impl StreamGroup {
    /// Every group, in `SRn_*` order.
    pub const ALL: [StreamGroup; 10] = [
        StreamGroup::RawSens,
        StreamGroup::ExtStat,
        StreamGroup::RcChan,
        StreamGroup::RawCtrl,
        StreamGroup::Position,
        StreamGroup::Extra1,
        StreamGroup::Extra2,
        StreamGroup::Extra3,
        StreamGroup::Params,
        StreamGroup::Adsb,
    ];

    /// The streamed messages of the group (empty for those this SITL sends none of).
    pub fn messages(self) -> &'static [u32] {
        match self {
            StreamGroup::ExtStat => EXTENDED_STATUS,
            StreamGroup::Position => POSITION,
            StreamGroup::RcChan => RC_CHANNELS,
            StreamGroup::Extra1 => EXTRA1,
            StreamGroup::Extra2 => EXTRA2,
            StreamGroup::Extra3 => EXTRA3,
            StreamGroup::RawSens
            | StreamGroup::RawCtrl
            | StreamGroup::Params
            | StreamGroup::Adsb => &[],
        }
    }

    /// The rate a link gets without asking, Hz: that of the group's messages that are on by
    /// default ([`DEFAULT_RATES`]); 0 for groups with none.
    pub fn default_hz(self) -> f32 {
        self.messages()
            .iter()
            .filter_map(|id| DEFAULT_RATES.iter().find(|(m, _)| m == id))
            .map(|(_, hz)| *hz)
            .fold(0.0, f32::max)
    }
}

/// ArduCopter's stream groups (`MAV_DATA_STREAM`), limited to the messages above; ALL is every
/// group. (EXTENDED_SYS_STATE is in EXTENDED_STATUS here; ArduPilot's table has it in none.)
pub fn stream_group(stream: MavDataStream) -> &'static [StreamGroup] {
    use StreamGroup as G;
    match stream {
        MavDataStream::MAV_DATA_STREAM_RAW_SENSORS => &[G::RawSens],
        MavDataStream::MAV_DATA_STREAM_EXTENDED_STATUS => &[G::ExtStat],
        MavDataStream::MAV_DATA_STREAM_POSITION => &[G::Position],
        MavDataStream::MAV_DATA_STREAM_RAW_CONTROLLER => &[G::RawCtrl],
        MavDataStream::MAV_DATA_STREAM_RC_CHANNELS => &[G::RcChan],
        MavDataStream::MAV_DATA_STREAM_EXTRA1 => &[G::Extra1],
        MavDataStream::MAV_DATA_STREAM_EXTRA2 => &[G::Extra2],
        MavDataStream::MAV_DATA_STREAM_EXTRA3 => &[G::Extra3],
        MavDataStream::MAV_DATA_STREAM_ALL => &StreamGroup::ALL,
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
        for group in stream_group(stream) {
            self.set_group(*group, if start { rate_hz as f32 } else { 0.0 }, now_s);
        }
    }

    /// Every message of `group` at `rate_hz` (0: off), as an `SRn_*` parameter sets it.
    pub fn set_group(&mut self, group: StreamGroup, rate_hz: f32, now_s: f64) {
        for id in group.messages() {
            if let Some(i) = Self::slot(*id) {
                self.interval_s[i] = rate_to_interval(rate_hz);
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
        assert_eq!(s.interval_us(ATTITUDE_QUATERNION_DATA::ID), -1, "streamable, off");
    }

    #[test]
    fn groups_hold_the_new_messages_as_arducopter_does() {
        let mut s = Streams::default();
        let group = |stream| {
            stream_group(stream)
                .iter()
                .flat_map(|g| g.messages().iter().copied())
                .collect::<Vec<_>>()
        };
        assert!(
            group(MavDataStream::MAV_DATA_STREAM_EXTENDED_STATUS).contains(&GPS_RAW_INT_DATA::ID)
        );
        assert_eq!(
            group(MavDataStream::MAV_DATA_STREAM_RC_CHANNELS),
            [SERVO_OUTPUT_RAW_DATA::ID, RC_CHANNELS_DATA::ID]
        );
        assert!(
            group(MavDataStream::MAV_DATA_STREAM_EXTENDED_STATUS).contains(&FENCE_STATUS_DATA::ID)
        );
        let extra3 = group(MavDataStream::MAV_DATA_STREAM_EXTRA3);
        assert!(extra3.contains(&BATTERY_STATUS_DATA::ID));
        assert!(extra3.contains(&EKF_STATUS_REPORT_DATA::ID));
        // Every group message is streamable, and ALL is every group.
        let all = group(MavDataStream::MAV_DATA_STREAM_ALL);
        assert!(all.iter().all(|id| Streams::streamable(*id)));
        assert!(
            !all.contains(&POSITION_TARGET_LOCAL_NED_DATA::ID)
                && !all.contains(&ATTITUDE_QUATERNION_DATA::ID)
                && all.contains(&RC_CHANNELS_DATA::ID)
        );
        s.request_data_stream(MavDataStream::MAV_DATA_STREAM_RC_CHANNELS, 0, false, 0.0);
        assert_eq!(s.interval_us(RC_CHANNELS_DATA::ID), -1);
        assert_eq!(s.interval_us(SERVO_OUTPUT_RAW_DATA::ID), -1);
        s.request_data_stream(MavDataStream::MAV_DATA_STREAM_ALL, 10, true, 0.0);
        assert_eq!(s.interval_us(EKF_STATUS_REPORT_DATA::ID), 100_000);
        assert_eq!(s.interval_us(SERVO_OUTPUT_RAW_DATA::ID), 100_000);
    }

    #[test]
    fn group_defaults_are_the_default_column() {
        let hz: Vec<f32> = StreamGroup::ALL.iter().map(|g| g.default_hz()).collect();
        assert_eq!(hz, [0.0, 2.0, 2.0, 0.0, 4.0, 4.0, 4.0, 1.0, 0.0, 0.0]);
        let mut s = Streams::default();
        s.set_group(StreamGroup::ExtStat, 5.0, 0.0);
        assert_eq!(s.interval_us(MISSION_CURRENT_DATA::ID), 200_000, "every message of the group");
        assert_eq!(s.interval_us(SYS_STATUS_DATA::ID), 200_000);
        s.set_group(StreamGroup::Position, 0.0, 0.0);
        assert_eq!(s.interval_us(LOCAL_POSITION_NED_DATA::ID), -1);
        assert_eq!(s.interval_us(ATTITUDE_DATA::ID), 250_000, "other groups untouched");
    }
}
