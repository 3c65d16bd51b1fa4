//! The health reports: SYS_STATUS, and the BATTERY_STATUS and EKF_STATUS_REPORT that ground
//! stations and scripts wait on before arming (DroneKit's `is_armable` reads the EKF
//! flags). There is no battery model and no EKF: the battery is full and steady, the estimate is
//! the simulator's truth, so both always report healthy.

use mavlink::dialects::ardupilotmega::{
    BATTERY_STATUS_DATA, EKF_STATUS_REPORT_DATA, EkfStatusFlags, FENCE_STATUS_DATA, FenceBreach,
    FenceMitigate, MavBatteryChargeState, MavBatteryFault, MavBatteryFunction, MavBatteryMode,
    MavBatteryType, MavMessage, MavSysStatusSensor, MavSysStatusSensorExtended, SYS_STATUS_DATA,
};

use super::Snapshot;

pub(super) fn sys_status(s: &Snapshot) -> MavMessage {
    use MavSysStatusSensor as S;
    let always = S::MAV_SYS_STATUS_SENSOR_3D_GYRO
        | S::MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | S::MAV_SYS_STATUS_SENSOR_3D_MAG
        | S::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        | S::MAV_SYS_STATUS_SENSOR_GPS
        | S::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
        | S::MAV_SYS_STATUS_SENSOR_YAW_POSITION
        | S::MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        | S::MAV_SYS_STATUS_AHRS
        | S::MAV_SYS_STATUS_SENSOR_BATTERY
        | S::MAV_SYS_STATUS_PREARM_CHECK;
    // The lidar is the "laser position" sensor, the depth camera the proximity sensor.
    let mut present =
        always | S::MAV_SYS_STATUS_SENSOR_LASER_POSITION | S::MAV_SYS_STATUS_SENSOR_PROXIMITY;
    let mut enabled = present;
    // The geofence as ArduPilot reports it: present when a fence type is configured (FENCE_TYPE,
    // enabled or not), enabled with FENCE_ENABLE and an action, healthy unless breached (also
    // when there is no fence: MAVProxy says "fence breach" otherwise).
    if s.fence.present {
        present |= S::MAV_SYS_STATUS_GEOFENCE;
    }
    if s.fence.enabled {
        enabled |= S::MAV_SYS_STATUS_GEOFENCE;
    }
    let mut health = always;
    if !s.fence.breached.any() {
        health |= S::MAV_SYS_STATUS_GEOFENCE;
    }
    if s.lidar_min_m.is_some() {
        health |= S::MAV_SYS_STATUS_SENSOR_LASER_POSITION;
    }
    if s.depth_healthy {
        health |= S::MAV_SYS_STATUS_SENSOR_PROXIMITY;
    }
    if !s.prearm_ok {
        health.remove(S::MAV_SYS_STATUS_PREARM_CHECK);
    }
    let battery = Battery::of(s);
    MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: present,
        onboard_control_sensors_enabled: enabled,
        onboard_control_sensors_health: health,
        load: 0,
        voltage_battery: battery.voltage_mv,
        current_battery: battery.current_ca,
        drop_rate_comm: 0,
        errors_comm: 0,
        errors_count1: 0,
        errors_count2: 0,
        errors_count3: 0,
        errors_count4: 0,
        battery_remaining: battery.remaining_pct,
        onboard_control_sensors_present_extended: MavSysStatusSensorExtended::empty(),
        onboard_control_sensors_enabled_extended: MavSysStatusSensorExtended::empty(),
        onboard_control_sensors_health_extended: MavSysStatusSensorExtended::empty(),
    })
}

/// FENCE_STATUS as ArduCopter sends it: only while FENCE_ENABLE is 1; the breach type the last of
/// MINALT, MAXALT, BOUNDARY (the circle or the polygon fence) that is breached, the time that of
/// the first breach since the fence was last clear. No avoidance limits anything: mitigation
/// unknown, as ArduPilot without AC_Avoid.
pub(super) fn fence_status(s: &Snapshot) -> Option<MavMessage> {
    let f = &s.fence;
    if !f.on {
        return None;
    }
    let b = f.breached;
    let breach_type = if b.circle || b.polygon {
        FenceBreach::FENCE_BREACH_BOUNDARY
    } else if b.alt_max {
        FenceBreach::FENCE_BREACH_MAXALT
    } else if b.alt_min {
        FenceBreach::FENCE_BREACH_MINALT
    } else {
        FenceBreach::FENCE_BREACH_NONE
    };
    Some(MavMessage::FENCE_STATUS(FENCE_STATUS_DATA {
        breach_time: (f.breach_time_s * 1000.0) as u32,
        breach_count: f.count,
        breach_status: u8::from(f.breached.any()),
        breach_type,
        breach_mitigation: FenceMitigate::FENCE_MITIGATE_UNKNOWN,
    }))
}

/// The battery SYS_STATUS and BATTERY_STATUS both report: a full 3S pack at ArduPilot SITL's
/// `SIM_BATT_VOLTAGE` (12.6 V) that never drains, drawing 10 A while armed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Battery {
    voltage_mv: u16,
    /// cA (10 mA), as both messages carry it.
    current_ca: i16,
    remaining_pct: i8,
}

impl Battery {
    fn of(s: &Snapshot) -> Self {
        Self { voltage_mv: 12_600, current_ca: if s.armed { 1000 } else { 0 }, remaining_pct: 100 }
    }
}

/// BATTERY_STATUS as ArduPilot sends it for a monitor without cell voltages: the total voltage
/// in the first cell, the other cells `u16::MAX` (not present); function and type unknown;
/// consumption, temperature and time remaining not known (−1, `i16::MAX`, 0).
pub(super) fn battery_status(s: &Snapshot) -> MavMessage {
    let battery = Battery::of(s);
    let mut voltages = [u16::MAX; 10];
    voltages[0] = battery.voltage_mv;
    MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
        current_consumed: -1,
        energy_consumed: -1,
        temperature: i16::MAX,
        voltages,
        current_battery: battery.current_ca,
        id: 0,
        battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_UNKNOWN,
        mavtype: MavBatteryType::MAV_BATTERY_TYPE_UNKNOWN,
        battery_remaining: battery.remaining_pct,
        time_remaining: 0,
        charge_state: MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_OK,
        voltages_ext: [0; 4],
        mode: MavBatteryMode::MAV_BATTERY_MODE_UNKNOWN,
        fault_bitmask: MavBatteryFault::empty(),
    })
}

/// The flags of a healthy EKF3 using GPS, aligned and flying (831):
/// attitude, horizontal and vertical velocity, relative and absolute horizontal position,
/// absolute vertical position, and the predicted horizontal positions. No height above ground
/// (there is no terrain estimate), no constant-position mode, no GPS glitch.
pub const EKF_HEALTHY: EkfStatusFlags = EkfStatusFlags::EKF_ATTITUDE
    .union(EkfStatusFlags::EKF_VELOCITY_HORIZ)
    .union(EkfStatusFlags::EKF_VELOCITY_VERT)
    .union(EkfStatusFlags::EKF_POS_HORIZ_REL)
    .union(EkfStatusFlags::EKF_POS_HORIZ_ABS)
    .union(EkfStatusFlags::EKF_POS_VERT_ABS)
    .union(EkfStatusFlags::EKF_PRED_POS_HORIZ_REL)
    .union(EkfStatusFlags::EKF_PRED_POS_HORIZ_ABS);

/// The innovation test ratios reported (ArduPilot's "variances": 1 is the rejection limit, ground
/// stations warn from 0.5): small and constant, the estimate being the truth.
const EKF_TEST_RATIO: f32 = 0.01;

/// EKF_STATUS_REPORT of a healthy EKF (always: there is no estimator to go wrong).
pub(super) fn ekf_status_report() -> MavMessage {
    MavMessage::EKF_STATUS_REPORT(EKF_STATUS_REPORT_DATA {
        velocity_variance: EKF_TEST_RATIO,
        pos_horiz_variance: EKF_TEST_RATIO,
        pos_vert_variance: EKF_TEST_RATIO,
        compass_variance: EKF_TEST_RATIO,
        terrain_alt_variance: 0.0,
        flags: EKF_HEALTHY,
        airspeed_variance: 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::super::tests::snapshot;
    use super::*;

    #[test]
    fn battery_status_agrees_with_sys_status() {
        for armed in [false, true] {
            let s = Snapshot { armed, ..snapshot() };
            let (MavMessage::SYS_STATUS(sys), MavMessage::BATTERY_STATUS(b)) =
                (sys_status(&s), battery_status(&s))
            else {
                panic!()
            };
            assert_eq!(b.voltages[0], sys.voltage_battery);
            assert_eq!(b.voltages[0], 12_600);
            assert!(b.voltages[1..].iter().all(|&v| v == u16::MAX));
            assert_eq!(b.current_battery, sys.current_battery);
            assert_eq!(b.current_battery, if armed { 1000 } else { 0 });
            assert_eq!((b.battery_remaining, sys.battery_remaining), (100, 100));
            assert_eq!(b.charge_state, MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_OK);
            assert!(b.fault_bitmask.is_empty());
        }
    }

    #[test]
    fn ekf_reports_healthy() {
        let MavMessage::EKF_STATUS_REPORT(e) = ekf_status_report() else { panic!() };
        assert_eq!(e.flags.bits(), 831);
        assert!(
            e.flags.contains(
                EkfStatusFlags::EKF_POS_HORIZ_ABS | EkfStatusFlags::EKF_PRED_POS_HORIZ_ABS
            )
        );
        assert!(!e.flags.intersects(
            EkfStatusFlags::EKF_CONST_POS_MODE
                | EkfStatusFlags::EKF_GPS_GLITCHING
                | EkfStatusFlags::EKF_UNINITIALIZED
        ));
        assert!(e.velocity_variance < 0.5 && e.pos_horiz_variance < 0.5);
    }

    #[test]
    fn the_geofence_is_reported_as_ardupilot_does() {
        use crate::mavlink::autopilot::{Breaches, FenceStatus};
        use MavSysStatusSensor as S;
        let bits = |s: &Snapshot| {
            let MavMessage::SYS_STATUS(m) = sys_status(s) else { panic!() };
            let g = |b: MavSysStatusSensor| b.contains(S::MAV_SYS_STATUS_GEOFENCE);
            (
                g(m.onboard_control_sensors_present),
                g(m.onboard_control_sensors_enabled),
                g(m.onboard_control_sensors_health),
            )
        };
        assert_eq!(bits(&snapshot()), (false, false, true), "no fence: healthy");
        assert!(fence_status(&snapshot()).is_none(), "FENCE_STATUS only with FENCE_ENABLE");
        let on = FenceStatus { present: true, enabled: true, on: true, ..FenceStatus::default() };
        assert_eq!(bits(&Snapshot { fence: on, ..snapshot() }), (true, true, true));
        let breached = FenceStatus {
            breached: Breaches { alt_max: true, circle: true, ..Breaches::NONE },
            count: 3,
            breach_time_s: 2.5,
            ..on
        };
        let s = Snapshot { fence: breached, ..snapshot() };
        assert_eq!(bits(&s), (true, true, false));
        let Some(MavMessage::FENCE_STATUS(f)) = fence_status(&s) else { panic!() };
        assert_eq!((f.breach_status, f.breach_count, f.breach_time), (1, 3, 2500));
        assert_eq!(f.breach_type, FenceBreach::FENCE_BREACH_BOUNDARY);
        // ArduPilot's order: BOUNDARY (circle or polygon) over MAXALT over MINALT.
        let type_of = |breached: Breaches| {
            let s = Snapshot { fence: FenceStatus { breached, ..on }, ..snapshot() };
            let Some(MavMessage::FENCE_STATUS(f)) = fence_status(&s) else { panic!() };
            f.breach_type
        };
        let polygon = Breaches { polygon: true, alt_min: true, ..Breaches::NONE };
        assert_eq!(type_of(polygon), FenceBreach::FENCE_BREACH_BOUNDARY);
        let both_altitudes = Breaches { alt_max: true, alt_min: true, ..Breaches::NONE };
        assert_eq!(type_of(both_altitudes), FenceBreach::FENCE_BREACH_MAXALT);
        let floor = Breaches { alt_min: true, ..Breaches::NONE };
        assert_eq!(type_of(floor), FenceBreach::FENCE_BREACH_MINALT);
        assert_eq!(type_of(Breaches::NONE), FenceBreach::FENCE_BREACH_NONE);
    }
}
