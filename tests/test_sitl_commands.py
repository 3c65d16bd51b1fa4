"""Commands a ground station sends in flight, answered as ArduCopter answers them: DO_CHANGE_SPEED
(the speed of GUIDED's position moves), CONDITION_YAW, DO_REPOSITION (COMMAND_INT), DO_SET_HOME,
and RC input (RC_CHANNELS_OVERRIDE), which this SITL ignores but says so. Map A at 5x speed-up
(conftest.py)."""

import math
import time

from helpers.sitl import mavlink, wrap_pi

POSITION_ONLY = 3576  # type_mask: x, y, z used
METRES_PER_E7 = 0.011131884502145034  # ArduPilot's LOCATION_SCALING_FACTOR


def goto_local(vehicle, north: float, east: float, up: float) -> None:
    vehicle.mav.set_position_target_local_ned_send(
        0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, POSITION_ONLY, north, east, -up, 0, 0, 0, 0, 0, 0, 0, 0
    )


def fastest_until_there(vehicle, north: float, east: float, timeout: float = 8.0) -> float:
    """The largest horizontal speed LOCAL_POSITION_NED reports until within 0.2 m of (north, east)."""
    fastest, deadline = 0.0, time.time() + timeout
    while time.time() < deadline:
        m = vehicle.recv("LOCAL_POSITION_NED", timeout=1)
        assert m is not None
        fastest = max(fastest, math.hypot(m.vx, m.vy))
        if math.hypot(m.x - north, m.y - east) < 0.2:
            return fastest
    raise AssertionError(f"never reached ({north}, {east})")


def change_speed(vehicle, mps: float):
    return vehicle.command(mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.SPEED_TYPE_GROUNDSPEED, mps, -1)


def test_change_speed_sets_the_speed_of_guided_moves_and_refuses_nan(vehicle):
    vehicle.takeoff(1.5)
    assert change_speed(vehicle, 0.8).result == mavlink.MAV_RESULT_ACCEPTED
    goto_local(vehicle, 0.0, 4.0, 1.5)
    fastest = fastest_until_there(vehicle, 0.0, 4.0)
    assert 0.65 < fastest < 0.9, f"flew at up to {fastest:.2f} m/s, asked 0.8 (WPNAV_SPEED 2)"
    # NaN is refused (ArduCopter: DENIED) and the 0.8 m/s stays.
    ack = change_speed(vehicle, float("nan"))
    assert ack.result == mavlink.MAV_RESULT_DENIED
    assert vehicle.statustext("Change speed: nan", timeout=3) is not None
    assert change_speed(vehicle, 500).result == mavlink.MAV_RESULT_DENIED
    goto_local(vehicle, 0.0, 1.0, 1.5)
    fastest = fastest_until_there(vehicle, 0.0, 1.0)
    assert 0.6 < fastest < 0.9, fastest
    # Outside GUIDED and AUTO: FAILED, as Copter's other modes refuse set_speed_xy.
    assert vehicle.set_mode("LOITER") == mavlink.MAV_RESULT_ACCEPTED
    assert change_speed(vehicle, 1.0).result == mavlink.MAV_RESULT_FAILED


def wait_heading(vehicle, ned_rad: float, timeout: float = 6.0):
    return vehicle.recv("ATTITUDE", timeout, cond=lambda m: abs(wrap_pi(m.yaw - ned_rad)) < 0.03)


def test_condition_yaw_turns_to_the_heading_and_holds_it(vehicle):
    vehicle.takeoff(1.5)
    ack = vehicle.command(mavlink.MAV_CMD_CONDITION_YAW, 90, 0, 1, 0)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert wait_heading(vehicle, math.radians(90)) is not None, "never faced east"
    time.sleep(0.5)  # 2.5 simulated seconds: still facing east
    assert abs(wrap_pi(vehicle.recv("ATTITUDE").yaw - math.radians(90))) < 0.03
    # 30° counter-clockwise of that, relative.
    ack = vehicle.command(mavlink.MAV_CMD_CONDITION_YAW, 30, 0, -1, 1)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert wait_heading(vehicle, math.radians(60)) is not None, "never turned to 60°"
    # param4 must be 0 or 1.
    assert vehicle.command(mavlink.MAV_CMD_CONDITION_YAW, 30, 0, 1, 2).result == mavlink.MAV_RESULT_FAILED


def reposition(vehicle, lat: int, lon: int, alt: float, flags: int = 0):
    vehicle.mav.command_int_send(
        1, 1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_CMD_DO_REPOSITION, 0, 0,
        -1, flags, 0, float("nan"), lat, lon, alt,
    )
    return vehicle.recv("COMMAND_ACK", cond=lambda m: m.command == mavlink.MAV_CMD_DO_REPOSITION)


def test_do_reposition_flies_there_and_changes_mode_only_when_asked(vehicle):
    vehicle.takeoff(1.5)
    here = vehicle.recv("GLOBAL_POSITION_INT")
    # 3 m north, 2 m up.
    lat = here.lat + round(3.0 / METRES_PER_E7)
    assert reposition(vehicle, lat, here.lon, 2.0).result == mavlink.MAV_RESULT_ACCEPTED
    there = vehicle.recv("LOCAL_POSITION_NED", timeout=10, cond=lambda m: abs(m.x - 3.0) < 0.2 and abs(m.z + 2.0) < 0.15)
    assert there is not None, "never arrived"
    # Outside GUIDED without MAV_DO_REPOSITION_FLAGS_CHANGE_MODE: DENIED; with it: GUIDED, and there.
    assert vehicle.set_mode("LOITER") == mavlink.MAV_RESULT_ACCEPTED
    assert reposition(vehicle, here.lat, here.lon, 1.5).result == mavlink.MAV_RESULT_DENIED
    change = mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
    assert reposition(vehicle, here.lat, here.lon, 1.5, change).result == mavlink.MAV_RESULT_ACCEPTED
    guided = vehicle.conn.mode_mapping()["GUIDED"]
    assert vehicle.recv("HEARTBEAT", cond=lambda m: m.custom_mode == guided) is not None
    back = vehicle.recv("LOCAL_POSITION_NED", timeout=10, cond=lambda m: abs(m.x) < 0.2 and abs(m.z + 1.5) < 0.15)
    assert back is not None, "never came back"
    # Latitude/longitude 0/0 is refused (ArduCopter's Location::sanitize), and changes nothing.
    assert reposition(vehicle, 0, 0, 1.5).result == mavlink.MAV_RESULT_DENIED


def set_home_int(vehicle, lat: int, lon: int, alt: float, frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT):
    vehicle.mav.command_int_send(1, 1, frame, mavlink.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 0, 0, lat, lon, alt)
    return vehicle.recv("COMMAND_ACK", cond=lambda m: m.command == mavlink.MAV_CMD_DO_SET_HOME)


def test_do_set_home_moves_where_rtl_lands_and_keeps_the_local_frame(vehicle):
    origin = vehicle.recv("GLOBAL_POSITION_INT")
    # On the floor, before arming: home 3 m north and 1 m east of the origin, at the floor's
    # height (0 above the current home).
    lat = origin.lat + round(3.0 / METRES_PER_E7)
    lon = origin.lon + round(1.0 / (METRES_PER_E7 * math.cos(math.radians(origin.lat * 1e-7))))
    assert set_home_int(vehicle, lat, lon, 0.0).result == mavlink.MAV_RESULT_ACCEPTED
    # HOME_POSITION comes unasked (ArduPilot sends it when home moves), in both forms.
    home = vehicle.recv("HOME_POSITION", timeout=3)
    assert home is not None, "no HOME_POSITION after DO_SET_HOME"
    assert abs(home.latitude - lat) <= 2 and abs(home.longitude - lon) <= 2, home
    assert abs(home.x - 3.0) < 0.05 and abs(home.y - 1.0) < 0.05 and abs(home.z) < 0.01, home
    # The origin stays: GPS_GLOBAL_ORIGIN and the LOCAL_NED frame do not move with home.
    ack = vehicle.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    ekf_origin = vehicle.recv("GPS_GLOBAL_ORIGIN", timeout=3)
    assert (ekf_origin.latitude, ekf_origin.longitude) == (origin.lat, origin.lon), ekf_origin
    here = vehicle.recv("LOCAL_POSITION_NED")
    assert math.hypot(here.x, here.y) < 0.1, "the vehicle has not moved, nor has the local frame"
    # Locked: arming at the origin leaves home where it was set; RTL flies there and lands.
    vehicle.takeoff(1.5)
    assert vehicle.set_mode("RTL") == mavlink.MAV_RESULT_ACCEPTED
    assert vehicle.wait_armed(False, timeout=40) is not None, "RTL never landed and disarmed"
    landed = vehicle.recv("LOCAL_POSITION_NED")
    assert abs(landed.x - 3.0) < 0.3 and abs(landed.y - 1.0) < 0.3, f"landed at {landed.x:.2f}, {landed.y:.2f}"
    # param1 1 puts home where the vehicle is (COMMAND_LONG); a frame without latitude and
    # longitude is refused.
    ack = vehicle.command(mavlink.MAV_CMD_DO_SET_HOME, 1)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    home = vehicle.recv("HOME_POSITION", timeout=3)
    assert abs(home.x - landed.x) < 0.05 and abs(home.y - landed.y) < 0.05, home
    assert set_home_int(vehicle, lat, lon, 0.0, mavlink.MAV_FRAME_BODY_NED).result == mavlink.MAV_RESULT_DENIED


def test_rc_override_is_ignored_but_answered(vehicle):
    vehicle.mav.rc_channels_override_send(1, 1, 1500, 1500, 1600, 1500, 0, 0, 0, 0)
    text = vehicle.statustext("RC override ignored", timeout=3)
    assert text == "RC override ignored: no RC input in this SITL"
    # Rate-limited: not again within a few seconds.
    vehicle.texts.clear()
    vehicle.mav.rc_channels_override_send(1, 1, 1500, 1500, 1600, 1500, 0, 0, 0, 0)
    assert vehicle.statustext("RC override ignored", timeout=1) is None
    vehicle.mav.manual_control_send(1, 0, 0, 500, 0, 0)
    assert vehicle.statustext("MANUAL_CONTROL ignored", timeout=3) is not None
