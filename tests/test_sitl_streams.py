"""What a bare ground station gets from the `sitl` binary without asking, as tools that fly ArduCopter
SITL expect (MAVSDK waits on GPS_RAW_INT, DroneKit's `is_armable` on EKF_STATUS_REPORT): GPS,
battery, EKF, RC and servo outputs streamed by default; GUIDED's target as POSITION_TARGET_LOCAL_NED;
GPS_GLOBAL_ORIGIN on request; ATTITUDE_QUATERNION when asked. Fixtures in conftest.py (5× speed-up: one
wall second is five simulated)."""

import math

from helpers.sitl import mavlink

UNREQUESTED = {"GPS_RAW_INT", "BATTERY_STATUS", "EKF_STATUS_REPORT", "RC_CHANNELS", "SERVO_OUTPUT_RAW"}
# A healthy EKF, as ArduCopter SITL reports it: attitude, velocity horiz/vert, pos horiz rel/abs,
# pos vert abs, pred pos horiz rel/abs.
EKF_HEALTHY = (
    mavlink.EKF_ATTITUDE
    | mavlink.EKF_VELOCITY_HORIZ
    | mavlink.EKF_VELOCITY_VERT
    | mavlink.EKF_POS_HORIZ_REL
    | mavlink.EKF_POS_HORIZ_ABS
    | mavlink.EKF_POS_VERT_ABS
    | mavlink.EKF_PRED_POS_HORIZ_REL
    | mavlink.EKF_PRED_POS_HORIZ_ABS
)
VELOCITY_ONLY = 3527  # type_mask: vx, vy, vz used; heading held


def test_bare_connection_gets_the_default_streams(vehicle):
    start = vehicle.recv("ATTITUDE").time_boot_ms
    seen = {}
    while set(seen) != UNREQUESTED:
        m = vehicle.recv(sorted(UNREQUESTED - set(seen)), timeout=3)
        assert m is not None, f"never got {sorted(UNREQUESTED - set(seen))} without asking"
        seen[m.get_type()] = m
    # Within 2 s of simulated time (the slowest, BATTERY_STATUS and EKF_STATUS_REPORT, are 1 Hz).
    assert vehicle.recv("ATTITUDE").time_boot_ms - start < 2500
    gps, battery, ekf = seen["GPS_RAW_INT"], seen["BATTERY_STATUS"], seen["EKF_STATUS_REPORT"]
    assert gps.fix_type == mavlink.GPS_FIX_TYPE_3D_FIX and gps.satellites_visible == 10
    sys_status = vehicle.recv("SYS_STATUS")
    assert battery.voltages[0] == sys_status.voltage_battery == 12_600
    assert battery.battery_remaining == sys_status.battery_remaining == 100
    assert battery.current_battery == sys_status.current_battery == 0  # disarmed
    assert ekf.flags == EKF_HEALTHY
    rc, servo = seen["RC_CHANNELS"], seen["SERVO_OUTPUT_RAW"]
    assert (rc.chan1_raw, rc.chan2_raw, rc.chan3_raw, rc.chan4_raw) == (1500, 1500, 1000, 1500)
    assert (servo.servo1_raw, servo.servo2_raw, servo.servo3_raw, servo.servo4_raw) == (1000,) * 4
    # POSITION_TARGET_LOCAL_NED is GUIDED's only.
    assert vehicle.recv("POSITION_TARGET_LOCAL_NED", timeout=1) is None


def test_position_target_reports_the_guided_setpoint(vehicle):
    vehicle.takeoff(1.0)
    # After the takeoff GUIDED holds the takeoff's target: a position, 1 m above home.
    hold = vehicle.recv("POSITION_TARGET_LOCAL_NED")
    assert hold.type_mask & mavlink.POSITION_TARGET_TYPEMASK_VX_IGNORE
    assert not hold.type_mask & mavlink.POSITION_TARGET_TYPEMASK_X_IGNORE
    assert abs(hold.z + 1.0) < 1e-3 and hold.coordinate_frame == mavlink.MAV_FRAME_LOCAL_NED
    # The motors carry the hover.
    servo = vehicle.recv("SERVO_OUTPUT_RAW")
    motors = (servo.servo1_raw, servo.servo2_raw, servo.servo3_raw, servo.servo4_raw)
    assert all(1300 < pwm < 1700 for pwm in motors), motors
    vehicle.mav.set_position_target_local_ned_send(
        0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, VELOCITY_ONLY, 0, 0, 0, 0.4, -0.2, 0, 0, 0, 0, 0, 0
    )
    t = vehicle.recv("POSITION_TARGET_LOCAL_NED", timeout=3, cond=lambda m: m.type_mask == VELOCITY_ONLY)
    assert t is not None, "the velocity setpoint was never reported"
    assert (round(t.vx, 3), round(t.vy, 3), t.vz) == (0.4, -0.2, 0.0)
    # Velocity and yaw rate (as the companion sends them, in the body frame).
    vehicle.body_velocity(0.3, yaw_rate_cw=0.25)
    t = vehicle.recv("POSITION_TARGET_LOCAL_NED", timeout=3, cond=lambda m: m.type_mask == 1479)
    assert t is not None and abs(t.yaw_rate - 0.25) < 1e-6
    assert abs((t.vx**2 + t.vy**2) ** 0.5 - 0.3) < 1e-3, "the body velocity, rotated into NED"


def test_gps_global_origin_on_request(vehicle):
    ack = vehicle.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    origin = vehicle.recv("GPS_GLOBAL_ORIGIN", timeout=3)
    assert origin is not None
    assert abs(origin.latitude / 1e7 - -35.363261) < 1e-6 and abs(origin.longitude / 1e7 - 149.165230) < 1e-6
    assert origin.altitude == 584_000  # mm AMSL: home (the spawn, on the floor)


def test_attitude_quaternion_when_asked(vehicle):
    """ATTITUDE_QUATERNION, in no stream group on ArduCopter, comes only when SET_MESSAGE_INTERVAL asks
    for it (MAVSDK's set_rate_attitude_quaternion), as ATTITUDE's angles and rates."""
    assert vehicle.recv("ATTITUDE_QUATERNION", timeout=1) is None, "off until asked"
    ack = vehicle.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, 100_000)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    stream = [vehicle.recv("ATTITUDE_QUATERNION", timeout=3) for _ in range(21)]
    assert None not in stream, "the stream stopped"
    first, last = stream[0], stream[-1]
    mean_interval_ms = (last.time_boot_ms - first.time_boot_ms) / 20
    assert abs(mean_interval_ms - 100) < 2, f"{mean_interval_ms} ms apart, asked 100"
    # Level, facing map A's 45 deg (NED yaw 45 deg): a rotation of 45 deg about down.
    q = (last.q1, last.q2, last.q3, last.q4)
    attitude = vehicle.recv("ATTITUDE")
    yaw = math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
    assert abs(sum(c * c for c in q) - 1) < 1e-5 and abs(q[1]) < 1e-3 and abs(q[2]) < 1e-3, q
    assert abs(yaw - attitude.yaw) < 1e-3 and abs(math.degrees(yaw) - 45) < 0.5, (yaw, attitude.yaw)
    assert list(last.repr_offset_q) == [0.0] * 4
    ack = vehicle.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, -1)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    vehicle.recv("ATTITUDE", timeout=1)  # whatever was on its way
    assert vehicle.recv("ATTITUDE_QUATERNION", timeout=1) is None, "stopped by interval -1"
