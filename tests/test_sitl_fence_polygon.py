"""The uploaded fence and the minimum altitude fence, against a real `sitl` process (fixtures in
conftest.py, 5× speed-up): fence items (MAV_MISSION_TYPE_FENCE) go up and come back over the
mission protocol as ArduPilot answers it, malformed ones are refused with ArduPilot's results and
words, and GUIDED flight out of an inclusion polygon or into an exclusion circle, or below
FENCE_ALT_MIN, is reported (STATUSTEXT, FENCE_STATUS) and acted on (FENCE_ACTION); MAVProxy's
`fence` module loads a fence file."""

import math
import time

from helpers.mavproxy import MavProxy
from helpers.sitl import mavlink
from test_sitl_params import param_set

FENCE = mavlink.MAV_MISSION_TYPE_FENCE
INCLUSION_VERTEX = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
EXCLUSION_CIRCLE = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
RETURN_POINT = mavlink.MAV_CMD_NAV_FENCE_RETURN_POINT
MODES = {"RTL": 6, "LAND": 9, "BRAKE": 17}
# ArduPilot's Location scaling: metres per 1e-7 degree of latitude.
METRES_PER_E7 = 0.011131884502145034


class Home:
    """Latitude and longitude of the spot the vehicle rests on (home), and offsets from it."""

    def __init__(self, vehicle):
        m = vehicle.recv("GLOBAL_POSITION_INT")
        self.lat, self.lon = m.lat, m.lon

    def at(self, east: float, north: float) -> tuple[int, int]:
        """Latitude and longitude ×1e7 `east`, `north` metres from home."""
        scale = math.cos(math.radians(self.lat * 1e-7))
        return (round(self.lat + north / METRES_PER_E7), round(self.lon + east / (METRES_PER_E7 * scale)))


def square(home: Home, half: float, vertex_count: int = 4, east: float = 0.0) -> list[tuple]:
    """An inclusion square `half` metres each way from a point `east` metres east of home, as
    (command, param1, lat, lon) items."""
    corners = [(-half, -half), (half, -half), (half, half), (-half, half)]
    return [(INCLUSION_VERTEX, vertex_count, *home.at(east + e, n)) for e, n in corners]


def upload_fence(vehicle, items, frame: int = mavlink.MAV_FRAME_GLOBAL):
    """MISSION_COUNT for a fence, then each MISSION_ITEM_INT the vehicle asks for; the MISSION_ACK."""
    vehicle.mav.mission_count_send(1, 1, len(items), FENCE)
    deadline = time.time() + 10
    while time.time() < deadline:
        m = vehicle.recv(["MISSION_REQUEST_INT", "MISSION_ACK"], timeout=5)
        assert m is not None, "neither a request nor an ack"
        assert m.mission_type == FENCE, m
        if m.get_type() == "MISSION_ACK":
            return m
        command, param1, lat, lon = items[m.seq]
        vehicle.mav.mission_item_int_send(1, 1, m.seq, frame, command, 0, 0, param1, 0, 0, 0, lat, lon, 0, FENCE)
    raise AssertionError("the upload never ended")


def download_fence(vehicle) -> list:
    """MISSION_REQUEST_LIST and MISSION_REQUEST_INT for the fence: its MISSION_ITEM_INTs."""
    vehicle.mav.mission_request_list_send(1, 1, FENCE)
    count = vehicle.recv("MISSION_COUNT", cond=lambda m: m.mission_type == FENCE)
    assert count is not None, "no MISSION_COUNT for the fence"
    items = []
    for seq in range(count.count):
        vehicle.mav.mission_request_int_send(1, 1, seq, FENCE)
        item = vehicle.recv("MISSION_ITEM_INT", cond=lambda m, seq=seq: m.seq == seq and m.mission_type == FENCE)
        assert item is not None, f"no fence item {seq}"
        items.append(item)
    return items


def enable_fence(vehicle, **params) -> None:
    for name, value in list(params.items()) + [("FENCE_ENABLE", 1)]:
        stored = param_set(vehicle, name, value).param_value
        assert math.isclose(stored, value, rel_tol=1e-6), (name, stored)


def fly_until_breached(vehicle, send, mode: int) -> dict:
    """Streams `send()` until the heartbeat shows `mode` (the fence's action), and reads until a
    FENCE_STATUS has shown the breach: those two messages, as "mode" and "fence_status"."""
    wanted = {
        "mode": ("HEARTBEAT", lambda m: m.custom_mode == mode),
        "fence_status": ("FENCE_STATUS", lambda m: m.breach_status == 1),
    }
    return vehicle.fly_until(send, wanted, stop_sending="mode")


def test_a_polygon_fence_goes_up_comes_back_and_rtl_brings_the_vehicle_inside(vehicle):
    home = Home(vehicle)
    items = square(home, 2.0)
    items.append((EXCLUSION_CIRCLE, 1.5, *home.at(-6.0, 0.0)))  # beside home, off the flight path
    items.append((RETURN_POINT, 0, *home.at(0.5, 0.5)))
    ack = upload_fence(vehicle, items)
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED, ack
    back = download_fence(vehicle)
    assert [(m.command, m.param1, m.x, m.y) for m in back] == [(c, p, la, lo) for c, p, la, lo in items]
    assert {m.frame for m in back} == {mavlink.MAV_FRAME_GLOBAL}, "rebuilt as ArduPilot stores it"
    # The mission is another store: still only home.
    vehicle.mav.mission_request_list_send(1, 1, mavlink.MAV_MISSION_TYPE_MISSION)
    assert vehicle.recv("MISSION_COUNT", cond=lambda m: m.mission_type == 0).count == 1

    enable_fence(vehicle, FENCE_TYPE=4, FENCE_ACTION=1)
    s = vehicle.recv("SYS_STATUS")
    geofence = mavlink.MAV_SYS_STATUS_GEOFENCE
    assert s.onboard_control_sensors_present & s.onboard_control_sensors_enabled & geofence
    assert s.onboard_control_sensors_health & geofence, "home is inside"
    vehicle.takeoff(1.0)
    # Forward (north-east, map A's spawn heading) at 1 m/s: out of the square after about 2.8 m.
    seen = fly_until_breached(vehicle, lambda: vehicle.body_velocity(1.0), MODES["RTL"])
    assert vehicle.statustext("Polygon fence breached") is not None
    status = seen["fence_status"]
    assert status.breach_type == mavlink.FENCE_BREACH_BOUNDARY and status.breach_count == 1
    assert vehicle.statustext("Fence breach cleared", timeout=15) is not None
    assert vehicle.wait_armed(False, timeout=20) is not None, "RTL landed at home and disarmed"


def test_an_exclusion_circle_ahead_brakes_the_vehicle(vehicle):
    home = Home(vehicle)
    # North-east of home, on the spawn heading: its edge 1.5 m out.
    ack = upload_fence(vehicle, [(EXCLUSION_CIRCLE, 1.0, *home.at(1.77, 1.77))])
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED, ack
    enable_fence(vehicle, FENCE_TYPE=4, FENCE_ACTION=4)
    vehicle.takeoff(1.0)
    seen = fly_until_breached(vehicle, lambda: vehicle.body_velocity(0.8), MODES["BRAKE"])
    assert vehicle.statustext("Polygon fence breached") is not None
    assert seen["fence_status"].breach_type == mavlink.FENCE_BREACH_BOUNDARY


def test_the_min_altitude_fence_enables_on_the_climb_and_a_descent_below_it_brakes(vehicle):
    enable_fence(vehicle, FENCE_TYPE=8, FENCE_ALT_MIN=0.8, FENCE_MARGIN=0.3, FENCE_ACTION=4)
    vehicle.takeoff(1.5)
    assert vehicle.statustext("Min Alt fence enabled (auto enable)") is not None
    # Down at 0.4 m/s, heading held: below 0.8 m the fence breaches and BRAKE holds there.
    def descend():
        vehicle.body_velocity(0.0, down=0.4, type_mask=3527)

    seen = fly_until_breached(vehicle, descend, MODES["BRAKE"])
    assert vehicle.statustext("Min Alt fence breached") is not None
    status = seen["fence_status"]
    assert status.breach_type == mavlink.FENCE_BREACH_MINALT and status.breach_count == 1
    assert 0.5 < vehicle.altitude() < 0.85, "held where it breached"
    # Landing turns the floor off, which clears the breach, as ArduCopter does.
    assert vehicle.set_mode("LAND") == mavlink.MAV_RESULT_ACCEPTED
    assert vehicle.statustext("Min Alt fence auto-disabled") is not None
    assert vehicle.statustext("Fence breach cleared") is not None
    assert vehicle.wait_armed(False, timeout=20) is not None


def test_malformed_fences_are_refused_and_arming_outside_the_fence_too(vehicle):
    home = Home(vehicle)
    # Two vertices: refused once complete, with ArduPilot's words.
    ack = upload_fence(vehicle, square(home, 2.0, vertex_count=2)[:2])
    assert ack.type == mavlink.MAV_MISSION_ERROR, ack
    assert vehicle.statustext("Invalid vertex count (2)") is not None
    assert vehicle.statustext("Fence validation failed") is not None
    # A local frame: refused at the first item.
    ack = upload_fence(vehicle, square(home, 2.0), frame=mavlink.MAV_FRAME_LOCAL_NED)
    assert ack.type == mavlink.MAV_MISSION_UNSUPPORTED_FRAME, ack
    assert download_fence(vehicle) == [], "nothing stored"
    # A square 10 m east of home: home is outside it, so arming is refused.
    assert upload_fence(vehicle, square(home, 2.0, east=10.0)).type == mavlink.MAV_MISSION_ACCEPTED
    enable_fence(vehicle, FENCE_TYPE=4)
    assert vehicle.set_mode("GUIDED") == mavlink.MAV_RESULT_ACCEPTED
    assert vehicle.arm() == mavlink.MAV_RESULT_FAILED
    assert vehicle.statustext("PreArm: Vehicle breaching Polygon fence") is not None
    # A reboot keeps the fence, as ArduPilot's storage does.
    assert vehicle.command(mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1).result == mavlink.MAV_RESULT_ACCEPTED
    assert vehicle.recv("HEARTBEAT", cond=lambda m: m.custom_mode == 0) is not None, "STABILIZE after it"
    assert len(download_fence(vehicle)) == 4
    vehicle.texts.clear()
    assert vehicle.set_mode("GUIDED") == mavlink.MAV_RESULT_ACCEPTED
    assert vehicle.arm() == mavlink.MAV_RESULT_FAILED
    assert vehicle.statustext("PreArm: Vehicle breaching Polygon fence") is not None
    # MISSION_CLEAR_ALL for the fence removes it: nothing is breached, nothing is present.
    vehicle.mav.mission_clear_all_send(1, 1, FENCE)
    assert vehicle.recv("MISSION_ACK", cond=lambda m: m.mission_type == FENCE).type == mavlink.MAV_MISSION_ACCEPTED
    assert download_fence(vehicle) == []
    assert vehicle.arm() == mavlink.MAV_RESULT_FAILED
    assert vehicle.statustext("PreArm: Fences enabled, but none selected") is not None


def test_mavproxy_fence_module_loads_and_lists_a_fence(sitl, vehicle, tmp_path):
    home = Home(vehicle)
    lines = ["QGC WPL 110"]
    for seq, (command, param1, lat, lon) in enumerate(square(home, 3.0)):
        lines.append(f"{seq}\t0\t0\t{command}\t{param1}\t0\t0\t0\t{lat * 1e-7:.7f}\t{lon * 1e-7:.7f}\t0\t1")
    fence_file = tmp_path / "fence.txt"
    fence_file.write_text("\n".join(lines) + "\n")
    with MavProxy(sitl.tcp_port, tmp_path) as child:
        child.expect("Detected vehicle")
        child.sendline(f"fence load {fence_file}")
        child.expect("Sent all 4 fence items")
        child.sendline("fence list")
        # One line per item: command, frame, latitude, longitude, altitude, params.
        child.expect(r"5001 0 -35\.\d+ 149\.\d+ 0\.000000 p1=4\.0")
    stored = download_fence(vehicle)
    assert [(m.command, m.param1) for m in stored] == [(INCLUSION_VERTEX, 4)] * 4
