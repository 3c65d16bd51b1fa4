"""A QGroundControl-like session against the real `sitl` (issue 14, part 1), on one connection, in the
order QGC's start-up and "go here" take: its own GCS heartbeat at 1 Hz; AUTOPILOT_VERSION through
MAV_CMD_REQUEST_MESSAGE (QGC picks the firmware plugin and the mission protocol from it); the whole
parameter list, missing indices asked again one by one as QGC does; the mission, fence and rally
lists; a mission uploaded and downloaded back; then a flight: GUIDED, arm, takeoff, DO_REPOSITION
(QGC's "Go to location", COMMAND_INT with the change-mode flag), and LAND to a disarm. Map A at 5x
speed-up (conftest.py).
"""

from __future__ import annotations

import threading
import time

from helpers.sitl import mavlink
from test_sitl_commands import METRES_PER_E7, reposition
from test_sitl_flight import download, upload


class GcsHeartbeat:
    """QGC's heartbeat: MAV_TYPE_GCS, autopilot INVALID, once a second, from its own thread."""

    def __init__(self, vehicle):
        self.vehicle, self.stop = vehicle, threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self.stop.wait(1.0):
            self.vehicle.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def close(self):
        self.stop.set()
        self.thread.join(2)


def parameter_download(vehicle) -> dict[str, float]:
    """PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for whatever did not come within a quiet
    second, as QGC's ParameterManager does; every index 0..count-1 once."""
    vehicle.mav.param_request_list_send(1, 1)
    by_index, count = {}, None
    for attempt in range(3):
        while True:
            m = vehicle.recv("PARAM_VALUE", timeout=1.0)
            if m is None:
                break
            count = m.param_count
            by_index[m.param_index] = (m.param_id, m.param_value)
        assert count is not None, "no PARAM_VALUE at all"
        missing = [i for i in range(count) if i not in by_index]
        if not missing:
            break
        for i in missing:
            vehicle.mav.param_request_read_send(1, 1, b"", i)
    assert sorted(by_index) == list(range(count)), f"indices missing: {set(range(count)) - set(by_index)}"
    names = [name for name, _ in by_index.values()]
    assert len(set(names)) == count, "a parameter name twice"
    return {name: value for name, value in by_index.values()}


def test_a_qgroundcontrol_like_session(vehicle):
    beat = GcsHeartbeat(vehicle)
    try:
        ack = vehicle.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
        version = vehicle.recv("AUTOPILOT_VERSION")
        assert version is not None
        for needed in (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT, mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
                       mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2, mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT):
            assert version.capabilities & needed, f"capability {needed} missing: QGC would fall back"

        params = parameter_download(vehicle)
        assert params["SYSID_THISMAV"] == 1 and "FENCE_ENABLE" in params and "PRX1_TYPE" in params
        assert all(f"SR{n}_POSITION" in params and f"SERIAL{n}_BAUD" in params for n in range(7)), "SR0-SR6"

        # QGC downloads the three plans on connect. The mission holds home at 0, as ArduPilot's;
        # the fence and rally lists are each answered (an empty count, or an ACK saying no).
        plan = download(vehicle)
        assert len(plan) == 1 and plan[0].seq == 0, plan
        for kind in (mavlink.MAV_MISSION_TYPE_FENCE, mavlink.MAV_MISSION_TYPE_RALLY):
            vehicle.mav.mission_request_list_send(1, 1, kind)
            answer = vehicle.recv(["MISSION_COUNT", "MISSION_ACK"], timeout=5)
            assert answer is not None, f"mission type {kind} not answered"
            if answer.get_type() == "MISSION_COUNT":
                assert answer.count == 0 and answer.mission_type == kind, answer
                vehicle.mav.mission_ack_send(1, 1, mavlink.MAV_MISSION_ACCEPTED, kind)

        home = vehicle.recv("GLOBAL_POSITION_INT")
        east = 200  # 1e-5 degrees: a couple of metres
        items = [
            (mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0, home.lat, home.lon, 0.0),
            (mavlink.MAV_CMD_NAV_TAKEOFF, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0, 0, 0, 1.5),
            (mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0, home.lat, home.lon + east, 1.5),
        ]
        upload(vehicle, items)
        back = download(vehicle)
        assert [(m.command, m.x, m.y) for m in back[1:]] == [(c, lat, lon) for c, _, _, lat, lon, _ in items[1:]]

        vehicle.takeoff(1.5)
        start = vehicle.recv("LOCAL_POSITION_NED")
        here = vehicle.recv("GLOBAL_POSITION_INT")
        north = round(2.0 / METRES_PER_E7)
        assert vehicle.set_mode("LOITER") == mavlink.MAV_RESULT_ACCEPTED
        ack = reposition(vehicle, here.lat + north, here.lon, 1.5, mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE)
        assert ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
        guided = vehicle.conn.mode_mapping()["GUIDED"]
        assert vehicle.recv("HEARTBEAT", cond=lambda m: m.custom_mode == guided) is not None
        there = vehicle.recv("LOCAL_POSITION_NED", timeout=10,
                             cond=lambda m: abs(m.x - start.x - 2.0) < 0.3 and abs(m.z + 1.5) < 0.2)
        assert there is not None, "never reached the reposition target"

        land = vehicle.command(mavlink.MAV_CMD_NAV_LAND)
        assert land.result == mavlink.MAV_RESULT_ACCEPTED
        assert vehicle.wait_armed(False, timeout=30) is not None, "never landed and disarmed"
        # The session never made the vehicle say something went wrong.
        assert not [t for t in vehicle.texts if "refused" in t.lower() or "unsupported" in t.lower()], vehicle.texts
    finally:
        beat.close()
    time.sleep(0.1)
