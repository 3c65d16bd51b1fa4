//! Telemetry: the vehicle's state, gathered once per step into a [`Snapshot`], as MAVLink
//! messages. [`build`] is the one place a streamed or requested message id becomes a message;
//! which ids a link gets, and when, is [`streams`](super::streams)'. Navigation messages
//! (positions, attitude, GPS, lidar, home) and HEARTBEAT are here; [`status`] has the health
//! reports (SYS_STATUS, BATTERY_STATUS, EKF_STATUS_REPORT), [`control`] what the controller is
//! asked and does (POSITION_TARGET_LOCAL_NED, RC_CHANNELS, SERVO_OUTPUT_RAW).

mod control;
mod status;

use std::f32::consts::TAU;

use mavlink::MessageData;
use mavlink::dialects::ardupilotmega::{
    ATTITUDE_DATA, ATTITUDE_QUATERNION_DATA, AUTOPILOT_VERSION_DATA, BATTERY_STATUS_DATA,
    DISTANCE_SENSOR_DATA, EKF_STATUS_REPORT_DATA, EXTENDED_SYS_STATE_DATA, FENCE_STATUS_DATA,
    GLOBAL_POSITION_INT_DATA, GPS_GLOBAL_ORIGIN_DATA, GPS_RAW_INT_DATA, GpsFixType, HEARTBEAT_DATA,
    HOME_POSITION_DATA, LOCAL_POSITION_NED_DATA, MISSION_CURRENT_DATA, MavAutopilot,
    MavDistanceSensor, MavMessage, MavModeFlag, MavProtocolCapability, MavSensorOrientation,
    MavState, MavType, MavVtolState, MissionState, POSITION_TARGET_LOCAL_NED_DATA,
    RC_CHANNELS_DATA, SERVO_OUTPUT_RAW_DATA, SYS_STATUS_DATA, SYSTEM_TIME_DATA, VFR_HUD_DATA,
};

use depthnav_contract::frames::{enu_to_ned, enu_yaw_to_ned};

use super::autopilot::{Autopilot, FenceStatus, GuidedTarget, LandedState, Mode};
use super::copter;
use super::geo::GeoOrigin;

/// What MISSION_CURRENT reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionStatus {
    /// Mission item AUTO flies next.
    pub seq: u16,
    /// Mission items, home included.
    pub count: u16,
    /// AUTO is flying the mission.
    pub running: bool,
    /// The vehicle is in AUTO.
    pub auto: bool,
}

impl MissionStatus {
    /// The status of `autopilot` flying a mission of `count` items (home included).
    pub fn of(autopilot: &Autopilot, count: usize) -> Self {
        Self {
            seq: autopilot.mission_seq(),
            count: count as u16,
            running: autopilot.mission_running(),
            auto: autopilot.mode() == Mode::Auto,
        }
    }
}

/// Everything telemetry reports, gathered once per step (world ENU unless stated).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapshot {
    /// Simulated time since boot, s.
    pub time_s: f64,
    /// Unix time at boot, µs (SYSTEM_TIME adds the simulated time to it).
    pub boot_unix_us: u64,
    /// Body centre, m.
    pub position: [f32; 3],
    /// Velocity, m/s.
    pub velocity: [f32; 3],
    /// Roll, pitch, yaw in MAVLink's convention (FRD body in NED: yaw clockwise from north), rad.
    pub attitude_ned: [f32; 3],
    /// Body rates, FRD, rad/s.
    pub rates_frd: [f32; 3],
    /// Home, m (DO_SET_HOME or arming moves it).
    pub home: [f32; 3],
    /// The local origin (ArduPilot's EKF origin: home at boot), m.
    pub origin: [f32; 3],
    /// The origin's geodetic position.
    pub geo: GeoOrigin,
    /// Motors armed.
    pub armed: bool,
    /// Flight mode.
    pub mode: Mode,
    /// Crashed (or in failsafe): system_status CRITICAL.
    pub critical: bool,
    /// ArduCopter's `land_complete`: on the floor (armed or not).
    pub landed: bool,
    /// Landed state.
    pub landed_state: LandedState,
    /// Throttle, percent of full thrust.
    pub throttle_pct: u16,
    /// Each motor's thrust as a share of its full thrust (0–1), in ArduCopter's QUAD/X order
    /// (1 front-right, 2 back-left, 3 front-left, 4 back-right).
    pub motor_share: [f32; 4],
    /// What GUIDED flies now (world ENU); `None` outside GUIDED.
    pub guided: Option<GuidedTarget>,
    /// Lidar nearest return, m; `None` when the lidar has failed.
    pub lidar_min_m: Option<f32>,
    /// Lidar range, m.
    pub lidar_range_m: [f32; 2],
    /// Depth camera healthy.
    pub depth_healthy: bool,
    /// Pre-arm checks pass.
    pub prearm_ok: bool,
    /// The mission.
    pub mission: MissionStatus,
    /// The geofence.
    pub fence: FenceStatus,
}

impl Snapshot {
    fn time_boot_ms(&self) -> u32 {
        (self.time_s * 1000.0) as u32
    }

    /// A world ENU point in the local NED frame (from the origin), m.
    fn relative_ned(&self, p: [f32; 3]) -> [f32; 3] {
        enu_to_ned([p[0] - self.origin[0], p[1] - self.origin[1], p[2] - self.origin[2]])
    }

    fn local_ned(&self) -> [f32; 3] {
        self.relative_ned(self.position)
    }

    /// A world ENU point's latitude and longitude (×1e7) and AMSL altitude (mm).
    fn geodetic(&self, p: [f32; 3]) -> (i32, i32, i32) {
        let o = self.origin;
        self.geo.to_geodetic([p[0] - o[0], p[1] - o[1], p[2] - o[2]])
    }

    /// The vehicle's latitude, longitude, AMSL altitude (mm) and height above home (mm).
    fn global(&self) -> (i32, i32, i32, i32) {
        let (lat, lon, alt_mm) = self.geodetic(self.position);
        let rel_mm = ((self.position[2] - self.home[2]) * 1000.0).round() as i32;
        (lat, lon, alt_mm, rel_mm)
    }

    fn heading_cdeg(&self) -> u16 {
        let deg = self.attitude_ned[2].to_degrees().rem_euclid(360.0);
        ((deg * 100.0).round() as u32 % 36000) as u16
    }
}

/// Builds one streamed message from the snapshot; `None` when it has nothing to say (a failed
/// lidar sends no DISTANCE_SENSOR).
pub fn build(message_id: u32, s: &Snapshot) -> Option<MavMessage> {
    Some(match message_id {
        HEARTBEAT_DATA::ID => heartbeat(s),
        SYS_STATUS_DATA::ID => status::sys_status(s),
        BATTERY_STATUS_DATA::ID => status::battery_status(s),
        EKF_STATUS_REPORT_DATA::ID => status::ekf_status_report(),
        FENCE_STATUS_DATA::ID => status::fence_status(s)?,
        POSITION_TARGET_LOCAL_NED_DATA::ID => control::position_target_local_ned(s)?,
        RC_CHANNELS_DATA::ID => control::rc_channels(s),
        SERVO_OUTPUT_RAW_DATA::ID => control::servo_output_raw(s),
        SYSTEM_TIME_DATA::ID => MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
            time_unix_usec: s.boot_unix_us + (s.time_s * 1e6) as u64,
            time_boot_ms: s.time_boot_ms(),
        }),
        GPS_RAW_INT_DATA::ID => {
            let (lat, lon, alt, _) = s.global();
            let v = enu_to_ned(s.velocity);
            let ground = (v[0] * v[0] + v[1] * v[1]).sqrt();
            let cog = v[1].atan2(v[0]).to_degrees().rem_euclid(360.0);
            MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                time_usec: (s.time_s * 1e6) as u64,
                lat,
                lon,
                alt,
                eph: 121,
                epv: 200,
                vel: (ground * 100.0).round() as u16,
                cog: ((cog * 100.0).round() as u32 % 36000) as u16,
                fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
                satellites_visible: 10,
                alt_ellipsoid: alt,
                h_acc: 300,
                v_acc: 500,
                vel_acc: 100,
                hdg_acc: 0,
                yaw: 0,
            })
        }
        ATTITUDE_DATA::ID => MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: s.time_boot_ms(),
            roll: s.attitude_ned[0],
            pitch: s.attitude_ned[1],
            yaw: s.attitude_ned[2],
            rollspeed: s.rates_frd[0],
            pitchspeed: s.rates_frd[1],
            yawspeed: s.rates_frd[2],
        }),
        ATTITUDE_QUATERNION_DATA::ID => attitude_quaternion(s),
        LOCAL_POSITION_NED_DATA::ID => {
            let p = s.local_ned();
            let v = enu_to_ned(s.velocity);
            MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: s.time_boot_ms(),
                x: p[0],
                y: p[1],
                z: p[2],
                vx: v[0],
                vy: v[1],
                vz: v[2],
            })
        }
        GLOBAL_POSITION_INT_DATA::ID => {
            let (lat, lon, alt, relative_alt) = s.global();
            let v = enu_to_ned(s.velocity);
            let cms = |x: f32| (x * 100.0).round().clamp(i16::MIN as f32, i16::MAX as f32) as i16;
            MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                time_boot_ms: s.time_boot_ms(),
                lat,
                lon,
                alt,
                relative_alt,
                vx: cms(v[0]),
                vy: cms(v[1]),
                vz: cms(v[2]),
                hdg: s.heading_cdeg(),
            })
        }
        MISSION_CURRENT_DATA::ID => mission_current(&s.mission),
        VFR_HUD_DATA::ID => {
            let ground = (s.velocity[0].powi(2) + s.velocity[1].powi(2)).sqrt();
            MavMessage::VFR_HUD(VFR_HUD_DATA {
                airspeed: ground,
                groundspeed: ground,
                alt: (s.global().2 as f32) / 1000.0,
                climb: s.velocity[2],
                heading: (s.heading_cdeg() / 100) as i16,
                throttle: s.throttle_pct,
            })
        }
        DISTANCE_SENSOR_DATA::ID => {
            let d = s.lidar_min_m?;
            let cm = |m: f32| (m * 100.0).round().clamp(0.0, u16::MAX as f32) as u16;
            MavMessage::DISTANCE_SENSOR(DISTANCE_SENSOR_DATA {
                time_boot_ms: s.time_boot_ms(),
                min_distance: cm(s.lidar_range_m[0]),
                max_distance: cm(s.lidar_range_m[1]),
                current_distance: cm(d),
                mavtype: MavDistanceSensor::MAV_DISTANCE_SENSOR_LASER,
                id: 0,
                // The nearest return of a 360° scan has no fixed direction.
                orientation: MavSensorOrientation::MAV_SENSOR_ROTATION_NONE,
                covariance: 0,
                horizontal_fov: TAU,
                vertical_fov: 0.0,
                quaternion: [0.0; 4],
                signal_quality: 0,
            })
        }
        EXTENDED_SYS_STATE_DATA::ID => MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
            vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
            landed_state: copter::landed_state(s.landed_state),
        }),
        HOME_POSITION_DATA::ID => home_position(s),
        GPS_GLOBAL_ORIGIN_DATA::ID => gps_global_origin(s),
        AUTOPILOT_VERSION_DATA::ID => autopilot_version(),
        _ => return None,
    })
}

/// HEARTBEAT as ArduCopter sends it.
pub fn heartbeat(s: &Snapshot) -> MavMessage {
    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        | MavModeFlag::MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
    if copter::guided_enabled(s.mode) {
        base |= MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED;
    }
    if s.armed {
        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    // As `GCS_MAVLINK_Copter::vehicle_system_status`: failsafe/crash, else landed, else flying.
    let system_status = if s.critical {
        MavState::MAV_STATE_CRITICAL
    } else if s.landed {
        MavState::MAV_STATE_STANDBY
    } else {
        MavState::MAV_STATE_ACTIVE
    };
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: copter::custom_mode(s.mode),
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        base_mode: base,
        system_status,
        mavlink_version: 3,
    })
}

/// MISSION_CURRENT, with its MAVLink 2 extensions.
pub fn mission_current(m: &MissionStatus) -> MavMessage {
    let state = if m.count <= 1 {
        MissionState::MISSION_STATE_NO_MISSION
    } else if m.running {
        MissionState::MISSION_STATE_ACTIVE
    } else if m.auto {
        MissionState::MISSION_STATE_PAUSED
    } else {
        MissionState::MISSION_STATE_NOT_STARTED
    };
    MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
        seq: m.seq,
        total: m.count.saturating_sub(1),
        mission_state: state,
        mission_mode: u8::from(m.auto),
        mission_id: 0,
        fence_id: 0,
        rally_points_id: 0,
    })
}

/// ATTITUDE_QUATERNION as ArduPilot's `send_attitude_quaternion`: ATTITUDE's roll, pitch and yaw as
/// the FRD body's rotation from NED (w, x, y, z), its body rates, and no display offset
/// (`repr_offset_q` all 0).
fn attitude_quaternion(s: &Snapshot) -> MavMessage {
    let [roll, pitch, yaw] = s.attitude_ned;
    let q = nalgebra::UnitQuaternion::from_euler_angles(roll, pitch, yaw);
    MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
        time_boot_ms: s.time_boot_ms(),
        q1: q.w,
        q2: q.i,
        q3: q.j,
        q4: q.k,
        rollspeed: s.rates_frd[0],
        pitchspeed: s.rates_frd[1],
        yawspeed: s.rates_frd[2],
        repr_offset_q: [0.0; 4],
    })
}

/// HOME_POSITION: home's latitude, longitude and AMSL altitude, and its place in the local
/// NED frame (x, y, z from the origin), as ArduPilot sends it.
pub fn home_position(s: &Snapshot) -> MavMessage {
    let (latitude, longitude, altitude) = s.geodetic(s.home);
    let [x, y, z] = s.relative_ned(s.home);
    MavMessage::HOME_POSITION(HOME_POSITION_DATA {
        latitude,
        longitude,
        altitude,
        x,
        y,
        z,
        q: [1.0, 0.0, 0.0, 0.0],
        approach_x: 0.0,
        approach_y: 0.0,
        approach_z: 0.0,
        time_usec: (s.time_s * 1e6) as u64,
    })
}

/// GPS_GLOBAL_ORIGIN: the EKF origin (the spawn, on the floor: home at boot), as ArduPilot
/// answers a request for it.
pub fn gps_global_origin(s: &Snapshot) -> MavMessage {
    let (latitude, longitude) = s.geo.origin_e7();
    MavMessage::GPS_GLOBAL_ORIGIN(GPS_GLOBAL_ORIGIN_DATA {
        latitude,
        longitude,
        altitude: (s.geo.alt_amsl_m * 1000.0).round() as i32,
        time_usec: (s.time_s * 1e6) as u64,
    })
}

/// The firmware version reported: ArduCopter 4.5.0, official.
pub const FLIGHT_SW_VERSION: u32 = (4 << 24) | (5 << 16) | 255;

/// AUTOPILOT_VERSION with the capabilities this vehicle has.
pub fn autopilot_version() -> MavMessage {
    use MavProtocolCapability as C;
    #[allow(deprecated)]
    let capabilities = C::MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
        | C::MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
        | C::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | C::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | C::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | C::MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | C::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST;
    MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
        capabilities,
        uid: 0x6465_7074_686e_6176, // "depthnav"
        flight_sw_version: FLIGHT_SW_VERSION,
        middleware_sw_version: 0,
        os_sw_version: 0,
        board_version: 0,
        vendor_id: 0,
        product_id: 0,
        flight_custom_version: [0; 8],
        middleware_custom_version: [0; 8],
        os_custom_version: [0; 8],
        uid2: [0; 18],
    })
}

/// Roll, pitch, yaw (MAVLink convention) and FRD rates from an FLU→ENU attitude and FLU rates.
pub fn attitude_ned(
    attitude: &nalgebra::UnitQuaternion<f32>,
    rates_flu: [f32; 3],
) -> ([f32; 3], [f32; 3]) {
    // Rz(yaw)·Ry(pitch)·Rx(roll) in ENU/FLU: roll is the same about the forward axis, pitch about
    // the left axis is nose-down positive (FRD: nose-up), yaw turns from CCW-from-east to CW-from-north.
    let (roll, pitch, yaw) = attitude.euler_angles();
    ([roll, -pitch, enu_yaw_to_ned(yaw)], depthnav_contract::frames::flu_frd(rates_flu))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    /// A vehicle in GUIDED flight, 1.5 m above home, motors at hover.
    pub(super) fn snapshot() -> Snapshot {
        Snapshot {
            time_s: 12.5,
            boot_unix_us: 1_700_000_000_000_000,
            position: [1.0, 2.0, 1.6],
            velocity: [0.5, 0.0, 0.1],
            attitude_ned: [0.0, 0.0, 1.0],
            rates_frd: [0.0; 3],
            home: [0.0, 0.0, 0.1],
            origin: [0.0, 0.0, 0.1],
            geo: GeoOrigin::default(),
            armed: true,
            mode: Mode::Guided,
            critical: false,
            landed: false,
            landed_state: LandedState::InAir,
            throttle_pct: 50,
            motor_share: [0.45; 4],
            guided: None,
            lidar_min_m: Some(1.25),
            lidar_range_m: [0.05, 12.0],
            depth_healthy: true,
            prearm_ok: true,
            mission: MissionStatus { seq: 1, count: 1, running: false, auto: false },
            fence: FenceStatus::default(),
        }
    }

    #[test]
    fn heartbeat_flags_follow_ardupilot() {
        let MavMessage::HEARTBEAT(h) = heartbeat(&snapshot()) else { panic!() };
        assert_eq!(h.custom_mode, 4);
        assert!(h.base_mode.contains(
            MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
        ));
        assert_eq!(h.system_status, MavState::MAV_STATE_ACTIVE);
        let s = Snapshot { armed: false, landed: true, mode: Mode::Stabilize, ..snapshot() };
        let MavMessage::HEARTBEAT(h) = heartbeat(&s) else { panic!() };
        assert!(!h.base_mode.intersects(
            MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
        ));
        assert_eq!(h.system_status, MavState::MAV_STATE_STANDBY);
        let MavMessage::HEARTBEAT(h) = heartbeat(&Snapshot { critical: true, ..s }) else {
            panic!()
        };
        assert_eq!(h.system_status, MavState::MAV_STATE_CRITICAL);
    }

    #[test]
    fn positions_are_ned_relative_to_home() {
        let Some(MavMessage::LOCAL_POSITION_NED(p)) =
            build(LOCAL_POSITION_NED_DATA::ID, &snapshot())
        else {
            panic!()
        };
        assert_eq!((p.x, p.y), (2.0, 1.0));
        assert!((p.z + 1.5).abs() < 1e-6 && (p.vz + 0.1).abs() < 1e-6);
        let Some(MavMessage::GLOBAL_POSITION_INT(g)) =
            build(GLOBAL_POSITION_INT_DATA::ID, &snapshot())
        else {
            panic!()
        };
        assert_eq!(g.relative_alt, 1500);
        assert_eq!(g.alt, 584_000 + 1500);
        assert_eq!(g.hdg, 5730);
        assert!(g.lat > GeoOrigin::default().origin_e7().0);
    }

    #[test]
    fn attitude_quaternion_is_attitudes_rotation() {
        let s =
            Snapshot { attitude_ned: [0.1, -0.2, 2.5], rates_frd: [0.01, 0.02, 0.3], ..snapshot() };
        let Some(MavMessage::ATTITUDE_QUATERNION(m)) = build(ATTITUDE_QUATERNION_DATA::ID, &s)
        else {
            panic!()
        };
        assert_eq!(m.time_boot_ms, 12_500);
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            m.q1, m.q2, m.q3, m.q4,
        ));
        let (roll, pitch, yaw) = q.euler_angles();
        assert!(
            (roll - 0.1).abs() < 1e-5 && (pitch + 0.2).abs() < 1e-5 && (yaw - 2.5).abs() < 1e-5,
            "{:?}",
            (roll, pitch, yaw)
        );
        // Level, facing east (NED yaw 90°): a quarter turn about down.
        let east = Snapshot { attitude_ned: [0.0, 0.0, std::f32::consts::FRAC_PI_2], ..s };
        let Some(MavMessage::ATTITUDE_QUATERNION(m)) = build(ATTITUDE_QUATERNION_DATA::ID, &east)
        else {
            panic!()
        };
        let half = std::f32::consts::FRAC_1_SQRT_2;
        assert!((m.q1 - half).abs() < 1e-6 && m.q2.abs() < 1e-6 && m.q3.abs() < 1e-6);
        assert!((m.q4 - half).abs() < 1e-6);
        assert_eq!((m.rollspeed, m.pitchspeed, m.yawspeed), (0.01, 0.02, 0.3));
        assert_eq!(m.repr_offset_q, [0.0; 4]);
    }

    #[test]
    fn attitude_conversion() {
        // Facing north, nose 0.1 rad up: ENU yaw π/2, FLU pitch −0.1 (about the left axis).
        let q = UnitQuaternion::from_euler_angles(0.2, -0.1, std::f32::consts::FRAC_PI_2);
        let (att, rates) = attitude_ned(&q, [0.1, 0.2, 0.3]);
        assert!(
            (att[0] - 0.2).abs() < 1e-5 && (att[1] - 0.1).abs() < 1e-5 && att[2].abs() < 1e-5,
            "{att:?}"
        );
        assert_eq!(rates, [0.1, -0.2, -0.3]);
    }
}
