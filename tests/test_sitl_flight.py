"""Flying the `sitl` binary over MAVLink as one flies ArduCopter: takeoff, GUIDED body-frame velocity and
yaw rate, the GUID_TIMEOUT stop, LAND, a mission in AUTO, a refused NaN setpoint, and a collision.

Map A: the vehicle spawns on the floor at (-5, -5) facing north-east (45°), the open middle of the room
ahead and a cylinder of radius 0.5 m at (0.5, 0.5), about 7.8 m away on that heading."""

import math
import time

from helpers.sitl import GCS_COMPONENT, GCS_SYSTEM, mavlink, wrap_pi

SPAWN_HEADING = math.radians(45.0)  # NED: clockwise from north
METRES_PER_E7 = 0.011131884502145034  # ArduPilot's LOCATION_SCALING_FACTOR


def test_takeoff_to_one_and_a_half_metres(vehicle):
    vehicle.takeoff(1.5)
    # It stays there in GUIDED.
    vehicle.recv("HEARTBEAT")
    assert abs(vehicle.altitude() - 1.5) < 0.15
    hb = vehicle.recv("HEARTBEAT")
    assert hb.system_status == mavlink.MAV_STATE_ACTIVE and hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED


def test_body_velocity_moves_along_the_heading(vehicle):
    vehicle.takeoff(1.5)
    start = vehicle.recv("LOCAL_POSITION_NED")
    vehicle.fly_body(1.2, forward=0.8)
    hud = vehicle.recv("VFR_HUD")
    assert abs(hud.groundspeed - 0.8) < 0.15, hud
    end = vehicle.recv("LOCAL_POSITION_NED")
    dx, dy = end.x - start.x, end.y - start.y
    assert math.hypot(dx, dy) > 1.5
    direction = math.atan2(dy, dx)  # NED: north = x, east = y
    assert abs(wrap_pi(direction - SPAWN_HEADING)) < math.radians(10), math.degrees(direction)
    assert abs(end.z - start.z) < 0.15, "altitude is held"


def test_body_yaw_rate_turns_the_vehicle(vehicle):
    vehicle.takeoff(1.5)
    a0 = vehicle.recv("ATTITUDE")
    vehicle.fly_body(0.4, forward=0.0, yaw_rate_cw=0.4)  # settle into the turn
    mid = vehicle.recv("ATTITUDE")
    vehicle.fly_body(0.8, forward=0.0, yaw_rate_cw=0.4)
    a1 = vehicle.recv("ATTITUDE")
    assert abs(mid.yawspeed - 0.4) < 0.08, mid
    turned = wrap_pi(a1.yaw - mid.yaw)
    sim_s = (a1.time_boot_ms - mid.time_boot_ms) / 1000.0
    assert turned > 0, "a positive BODY_NED yaw rate turns clockwise (right)"
    assert abs(turned - 0.4 * sim_s) < 0.25 * 0.4 * sim_s + 0.05, (turned, sim_s)
    assert wrap_pi(a1.yaw - a0.yaw) > 0


def test_speed_limit_parameter_caps_velocity(vehicle):
    vehicle.mav.param_set_send(1, 1, b"WPNAV_SPEED", 50.0, mavlink.MAV_PARAM_TYPE_REAL32)
    assert vehicle.recv("PARAM_VALUE", cond=lambda m: m.param_id == "WPNAV_SPEED").param_value == 50.0
    vehicle.takeoff(1.5)
    vehicle.fly_body(1.0, forward=2.0)
    hud = vehicle.recv("VFR_HUD")
    assert 0.35 < hud.groundspeed < 0.6, hud


def test_velocity_timeout_stops_the_vehicle(vehicle):
    vehicle.takeoff(1.5)
    vehicle.fly_body(0.8, forward=0.8)
    last_sent = vehicle.recv("GLOBAL_POSITION_INT").time_boot_ms
    # Still flying on the last setpoint well inside GUID_TIMEOUT (3 s)...
    m = vehicle.recv("GLOBAL_POSITION_INT", cond=lambda m: m.time_boot_ms > last_sent + 1500)
    assert math.hypot(m.vx, m.vy) > 50, m  # cm/s
    # ...and stopped, holding position, after it.
    m = vehicle.recv("GLOBAL_POSITION_INT", cond=lambda m: m.time_boot_ms > last_sent + 6000)
    assert math.hypot(m.vx, m.vy) < 10, m
    p0 = vehicle.recv("LOCAL_POSITION_NED")
    vehicle.recv("LOCAL_POSITION_NED", cond=lambda m: m.time_boot_ms > p0.time_boot_ms + 2000)
    p1 = vehicle.recv("LOCAL_POSITION_NED")
    assert math.hypot(p1.x - p0.x, p1.y - p0.y) < 0.1


def test_land_lands_and_disarms(vehicle):
    vehicle.takeoff(1.5)
    assert vehicle.set_mode("LAND") == mavlink.MAV_RESULT_ACCEPTED
    hb = vehicle.wait_armed(False, timeout=20)
    assert hb is not None, "LAND must disarm on the floor"
    assert hb.custom_mode == 9
    assert vehicle.altitude() < 0.05
    vehicle.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 200_000)
    assert vehicle.recv("EXTENDED_SYS_STATE").landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND


def test_nan_setpoint_is_refused_and_the_vehicle_stops(sitl, vehicle):
    vehicle.takeoff(1.5)
    vehicle.fly_body(0.5, forward=0.8)
    vehicle.body_velocity(float("nan"), 0.0)
    text = vehicle.statustext("refused")
    assert text is not None and "nan" in text.lower(), vehicle.texts
    now = vehicle.recv("GLOBAL_POSITION_INT").time_boot_ms
    m = vehicle.recv("GLOBAL_POSITION_INT", cond=lambda m: m.time_boot_ms > now + 2000)
    assert math.hypot(m.vx, m.vy) < 10, m
    assert abs(m.relative_alt / 1000 - 1.5) < 0.2
    assert sitl.alive()
    assert vehicle.command(31337).result == mavlink.MAV_RESULT_UNSUPPORTED
    hb = vehicle.recv("HEARTBEAT")
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED and hb.system_status == mavlink.MAV_STATE_ACTIVE


def upload(vehicle, items) -> None:
    """The mission upload protocol: COUNT, then one ITEM_INT per REQUEST_INT, then ACK."""
    vehicle.mav.mission_count_send(1, 1, len(items), mavlink.MAV_MISSION_TYPE_MISSION)
    sent = set()
    while True:
        m = vehicle.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], timeout=10)
        assert m is not None, "upload stalled"
        if m.get_type() == "MISSION_ACK":
            assert m.type == mavlink.MAV_MISSION_ACCEPTED, m
            assert sent == set(range(len(items)))
            return
        seq = m.seq
        command, frame, p1, lat, lon, alt = items[seq]
        vehicle.mav.mission_item_int_send(
            1, 1, seq, frame, command, 0, 1, p1, 0, 0, 0, lat, lon, alt, mavlink.MAV_MISSION_TYPE_MISSION
        )
        sent.add(seq)


def download(vehicle):
    vehicle.mav.mission_request_list_send(1, 1, mavlink.MAV_MISSION_TYPE_MISSION)
    count = vehicle.recv("MISSION_COUNT").count
    items = []
    for seq in range(count):
        vehicle.mav.mission_request_int_send(1, 1, seq, mavlink.MAV_MISSION_TYPE_MISSION)
        items.append(vehicle.recv("MISSION_ITEM_INT", cond=lambda m, s=seq: m.seq == s))
    vehicle.mav.mission_ack_send(1, 1, mavlink.MAV_MISSION_ACCEPTED, mavlink.MAV_MISSION_TYPE_MISSION)
    return items


def test_mission_uploads_and_auto_flies_it(vehicle):
    vehicle.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_HOME_POSITION)
    home = vehicle.recv("HOME_POSITION")
    # A waypoint 2.5 m ahead of the spawn (north-east), at 1.5 m.
    north = east = 2.5 * math.cos(math.radians(45))
    wp_lat = home.latitude + round(north / METRES_PER_E7)
    wp_lon = home.longitude + round(east / (METRES_PER_E7 * math.cos(math.radians(home.latitude / 1e7))))
    rel = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    items = [
        (mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_FRAME_GLOBAL, 0, home.latitude, home.longitude, 0),
        (mavlink.MAV_CMD_NAV_TAKEOFF, rel, 0, 0, 0, 1.5),
        (mavlink.MAV_CMD_NAV_WAYPOINT, rel, 1.0, wp_lat, wp_lon, 1.5),
        (mavlink.MAV_CMD_NAV_LAND, rel, 0, 0, 0, 0),
    ]
    upload(vehicle, items)
    got = download(vehicle)
    assert [m.command for m in got] == [i[0] for i in items]
    assert (got[2].x, got[2].y, got[2].z) == (wp_lat, wp_lon, 1.5)
    assert got[0].x == home.latitude  # seq 0 is home
    assert all(m.get_srcComponent() == 1 and m.target_component == GCS_COMPONENT for m in got)
    assert all(m.target_system == GCS_SYSTEM for m in got)

    assert vehicle.set_mode("GUIDED") == mavlink.MAV_RESULT_ACCEPTED
    assert vehicle.arm() == mavlink.MAV_RESULT_ACCEPTED
    assert vehicle.set_mode("AUTO") == mavlink.MAV_RESULT_ACCEPTED
    reached = []
    current = set()
    deadline = time.time() + 30
    while len(reached) < 3 and time.time() < deadline:
        m = vehicle.recv(["MISSION_ITEM_REACHED", "MISSION_CURRENT"], timeout=5)
        if m is None:
            continue
        if m.get_type() == "MISSION_CURRENT":
            current.add(m.seq)
        elif m.seq not in reached:
            reached.append(m.seq)
    assert reached == [1, 2, 3], reached
    assert {2, 3} <= current
    assert vehicle.wait_armed(False, timeout=10) is not None, "the LAND item disarms"
    end = vehicle.recv("GLOBAL_POSITION_INT")
    d_north = (end.lat - home.latitude) * METRES_PER_E7
    d_east = (end.lon - home.longitude) * METRES_PER_E7 * math.cos(math.radians(home.latitude / 1e7))
    assert math.hypot(d_north - north, d_east - east) < 0.6, (d_north, d_east)
    assert end.relative_alt < 50


def test_collision_is_reported(sitl, vehicle):
    vehicle.takeoff(1.5)
    text = None
    deadline = time.time() + 10
    while text is None and time.time() < deadline:
        vehicle.body_velocity(2.0, 0.0)
        m = vehicle.recv("STATUSTEXT", timeout=0.1, cond=lambda m: "collision" in m.text.lower())
        if m is not None:
            assert m.severity == mavlink.MAV_SEVERITY_CRITICAL
            text = m.text
    assert text is not None, f"no collision reported; texts: {vehicle.texts}"
    assert "cylinder" in text.lower() or "collision with " in text.lower(), text
    hb = vehicle.recv("HEARTBEAT", cond=lambda m: m.system_status == mavlink.MAV_STATE_CRITICAL)
    assert hb is not None and not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    # It stays down: pre-arm checks refuse until a reboot.
    assert vehicle.arm() == mavlink.MAV_RESULT_FAILED
    assert vehicle.statustext("PreArm") is not None
    ack = vehicle.command(mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert vehicle.recv("HEARTBEAT", cond=lambda m: m.system_status == mavlink.MAV_STATE_STANDBY) is not None
    vehicle.set_mode("GUIDED")
    assert vehicle.arm() == mavlink.MAV_RESULT_ACCEPTED
    sitl.stop()
    rows = next(sitl.log_dir.glob("*.csv")).read_text().splitlines()
    assert any(r.endswith(",1") for r in rows[1:]), "the trajectory CSV marks the collision"


def test_condition_yaw_turns_to_a_heading(vehicle):
    vehicle.takeoff(1.5)
    ack = vehicle.command(mavlink.MAV_CMD_CONDITION_YAW, 180, 30, 0, 0)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    m = vehicle.recv("ATTITUDE", timeout=15, cond=lambda m: abs(wrap_pi(m.yaw - math.pi)) < 0.05)
    assert m is not None, "never faced south"


def test_global_position_target_and_guided_goto(vehicle):
    vehicle.takeoff(1.5)
    vehicle.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_HOME_POSITION)
    home = vehicle.recv("HOME_POSITION")
    lon_scale = METRES_PER_E7 * math.cos(math.radians(home.latitude / 1e7))
    # 1.5 m north-east of home at 2 m, by SET_POSITION_TARGET_GLOBAL_INT (position only).
    lat = home.latitude + round(1.06 / METRES_PER_E7)
    lon = home.longitude + round(1.06 / lon_scale)
    vehicle.mav.set_position_target_global_int_send(
        0, 1, 1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 3576, lat, lon, 2.0, 0, 0, 0, 0, 0, 0, 0, 0
    )
    m = vehicle.recv(
        "GLOBAL_POSITION_INT",
        timeout=15,
        cond=lambda m: abs(m.lat - lat) < 20 and abs(m.lon - lon) < 25 and abs(m.relative_alt - 2000) < 100,
    )
    assert m is not None, "never reached the global target"
    # Back to 0.5 m north of home at 1.5 m by a guided-mode mission item (current = 2).
    lat2 = home.latitude + round(0.5 / METRES_PER_E7)
    vehicle.mav.mission_item_int_send(
        1, 1, 0, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_CMD_NAV_WAYPOINT, 2, 0, 0, 0, 0, 0,
        lat2, home.longitude, 1.5, mavlink.MAV_MISSION_TYPE_MISSION,
    )
    assert vehicle.recv("MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED
    m = vehicle.recv(
        "GLOBAL_POSITION_INT",
        timeout=15,
        cond=lambda m: abs(m.lat - lat2) < 20 and abs(m.lon - home.longitude) < 25 and abs(m.relative_alt - 1500) < 100,
    )
    assert m is not None, "never reached the guided waypoint"


def test_the_turns_acceleration_keeps_the_course_on_the_heading(vehicle):
    """GUIDED turns a body-frame velocity into a north/east one when it arrives and holds it, so in
    a turn the course lags the heading (a chord). With the turn's centripetal acceleration as well
    (type_mask 1031, what the companion sends), it moves the held velocity on by it and feeds it
    forward, as ArduCopter's velocity-and-acceleration target does: the course keeps to the heading
    (an arc), as in the trainer's simulator."""
    vehicle.takeoff(1.5)

    def course_minus_heading(type_mask: int) -> float:
        """1 s straight at 0.8 m/s, then 1.4 s turning clockwise at 0.5 rad/s, setpoints at the
        policy's 5 Hz of simulated time; the course minus the heading at the end, rad."""
        latest, next_ms, sent, start_ms = {}, None, 0, None
        while sent < 12 or "LOCAL_POSITION_NED" not in latest or "ATTITUDE" not in latest:
            m = vehicle.recv(["LOCAL_POSITION_NED", "ATTITUDE"], timeout=2)
            assert m is not None, "telemetry stopped"
            if start_ms is None:
                start_ms = next_ms = m.time_boot_ms
            if sent >= 12 and m.time_boot_ms > start_ms + 2400:
                latest[m.get_type()] = m
            if sent < 12 and m.time_boot_ms >= next_ms:
                turning = sent >= 5
                rate = 0.5 if turning else 0.0
                mask = type_mask if turning else 1479
                accel = rate * 0.8 if mask == 1031 else 0.0
                vehicle.mav.set_position_target_local_ned_send(
                    0, 1, 1, mavlink.MAV_FRAME_BODY_NED, mask, 0, 0, 0, 0.8, 0, 0, 0, accel, 0, 0, rate
                )
                sent += 1
                next_ms += 200
        pos, att = latest["LOCAL_POSITION_NED"], latest["ATTITUDE"]
        # The heading when the position was stamped (the streams are not sent together).
        yaw = att.yaw + att.yawspeed * (pos.time_boot_ms - att.time_boot_ms) / 1000
        return wrap_pi(math.atan2(pos.vy, pos.vx) - yaw)

    chord = course_minus_heading(1479)
    vehicle.fly_body(1.0, forward=0.0)
    arc = course_minus_heading(1031)
    assert chord < -0.1, f"velocity alone: the course lags the right turn by {chord:.3f} rad"
    assert abs(arc) < 0.05, f"with the acceleration: the course is {arc:.3f} rad off the heading"
