"""The `sitl` binary speaks MAVLink as ArduCopter does: heartbeat and modes, arming, commands and their
acks, parameters, message rates, robustness to bad input, several links at once, depth frames and logs.
Each test runs against a real `sitl` process (fixtures in conftest.py)."""

import socket
import struct
import time
import zlib

from helpers.sitl import GCS_COMPONENT, GCS_SYSTEM, SitlProcess, Vehicle, free_port, mavlink, mavutil


def test_heartbeat_and_mode_mapping(sitl):
    # pymavlink picks its protocol version from the first packet: it must already be MAVLink 2.
    with socket.create_connection(("127.0.0.1", sitl.tcp_port), timeout=5) as s:
        first = s.recv(1)
    assert first == b"\xfd"

    v = Vehicle(f"tcp:127.0.0.1:{sitl.tcp_port}")
    hb = v.heartbeat
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert hb.type == mavlink.MAV_TYPE_QUADROTOR
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.system_status == mavlink.MAV_STATE_STANDBY
    assert v.conn.mavlink20()
    mapping = v.conn.mode_mapping()
    assert mapping["GUIDED"] == 4 and mapping["LAND"] == 9 and mapping["BRAKE"] == 17
    assert v.conn.flightmode == "STABILIZE"
    v.close()


def test_set_mode_guided(vehicle):
    assert vehicle.set_mode("GUIDED") == mavlink.MAV_RESULT_ACCEPTED
    hb = vehicle.recv("HEARTBEAT")
    assert hb.custom_mode == 4 and hb.base_mode & mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
    assert vehicle.conn.flightmode == "GUIDED"
    # The SET_MODE message works too, acknowledged as DO_SET_MODE like ArduPilot does.
    vehicle.mav.set_mode_send(1, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 5)
    ack = vehicle.recv("COMMAND_ACK", cond=lambda m: m.command == mavlink.MAV_CMD_DO_SET_MODE)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert vehicle.recv("HEARTBEAT", cond=lambda m: m.custom_mode == 5) is not None
    # A mode Copter does not have here is refused.
    ack = vehicle.command(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 99)
    assert ack.result == mavlink.MAV_RESULT_FAILED


def test_arm_and_auto_disarm(vehicle):
    assert vehicle.set_mode("GUIDED") == mavlink.MAV_RESULT_ACCEPTED
    assert vehicle.arm() == mavlink.MAV_RESULT_ACCEPTED
    t0 = vehicle.recv("GLOBAL_POSITION_INT").time_boot_ms
    hb = vehicle.wait_armed(True)
    # Copter reports STANDBY while landed, armed or not; ACTIVE once flying.
    assert hb is not None and hb.system_status == mavlink.MAV_STATE_STANDBY
    assert vehicle.conn.motors_armed()
    # Never took off: ArduCopter disarms after DISARM_DELAY (10 s).
    hb = vehicle.wait_armed(False, timeout=15)
    assert hb is not None, "never auto-disarmed"
    t1 = vehicle.recv("GLOBAL_POSITION_INT").time_boot_ms
    assert 9_000 <= t1 - t0 <= 12_000, (t0, t1)  # heartbeats are 1 s apart


def test_arming_refused_in_a_mode_that_does_not_allow_it(vehicle):
    assert vehicle.set_mode("LAND") == mavlink.MAV_RESULT_ACCEPTED
    assert vehicle.arm() == mavlink.MAV_RESULT_FAILED
    assert vehicle.statustext("not armable") is not None
    # Forced arming (2989) skips the checks, as in ArduPilot.
    assert vehicle.arm(force=True) == mavlink.MAV_RESULT_ACCEPTED


def test_takeoff_refused_unless_armed_in_guided(vehicle):
    ack = vehicle.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 1.5)
    assert ack.result == mavlink.MAV_RESULT_FAILED
    vehicle.set_mode("GUIDED")
    ack = vehicle.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 1.5)
    assert ack.result == mavlink.MAV_RESULT_FAILED


def test_parameters_list_and_set(vehicle):
    vehicle.mav.param_request_list_send(1, 1)
    seen = {}
    count = None
    deadline = time.time() + 10
    while time.time() < deadline and (count is None or len(seen) < count):
        m = vehicle.recv("PARAM_VALUE", timeout=2)
        if m is None:
            break
        assert m.get_srcComponent() == 1
        count = m.param_count
        seen[m.param_index] = (m.param_id, m.param_value)
    assert count is not None and count >= 10
    assert sorted(seen) == list(range(count)), "indices must be 0-based and complete"
    names = {name for name, _ in seen.values()}
    assert {"GUID_TIMEOUT", "WPNAV_SPEED", "SIM_DEPTH_STD", "DISARM_DELAY"} <= names
    assert dict(seen.values())["GUID_TIMEOUT"] == 3.0

    vehicle.mav.param_set_send(1, 1, b"GUID_TIMEOUT", 1.5, mavlink.MAV_PARAM_TYPE_REAL32)
    m = vehicle.recv("PARAM_VALUE", cond=lambda m: m.param_id == "GUID_TIMEOUT")
    assert m.param_value == 1.5 and m.param_count == count
    vehicle.mav.param_request_read_send(1, 1, b"GUID_TIMEOUT", -1)
    m = vehicle.recv("PARAM_VALUE", cond=lambda m: m.param_id == "GUID_TIMEOUT")
    assert m.param_value == 1.5
    index = m.param_index
    vehicle.mav.param_request_read_send(1, 1, b"", index)
    assert vehicle.recv("PARAM_VALUE", cond=lambda m: m.param_index == index).param_id == "GUID_TIMEOUT"
    # Integer parameters are rounded and every value is kept in range.
    vehicle.mav.param_set_send(1, 1, b"DISARM_DELAY", 4.4, mavlink.MAV_PARAM_TYPE_INT8)
    assert vehicle.recv("PARAM_VALUE", cond=lambda m: m.param_id == "DISARM_DELAY").param_value == 4.0
    # pymavlink's own helper agrees.
    assert vehicle.conn.param_set_send("WPNAV_SPEED", 150.0) is None
    assert vehicle.recv("PARAM_VALUE", cond=lambda m: m.param_id == "WPNAV_SPEED").param_value == 150.0


def count_in_sim_window(vehicle, msg_type: str, sim_seconds: float) -> int:
    """Counts `msg_type` messages whose time_boot_ms fall in a window of `sim_seconds`."""
    first = vehicle.recv(msg_type, timeout=5)
    assert first is not None
    n = 1
    end = first.time_boot_ms + sim_seconds * 1000
    while True:
        m = vehicle.recv(msg_type, timeout=5)
        if m is None or m.time_boot_ms >= end:
            return n
        n += 1


def test_set_message_interval_changes_the_rate(vehicle):
    assert count_in_sim_window(vehicle, "ATTITUDE", 2.0) in range(7, 10)  # default 4 Hz
    ack = vehicle.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE, 50_000)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    vehicle.recv("ATTITUDE")
    assert count_in_sim_window(vehicle, "ATTITUDE", 2.0) in range(38, 42)  # 20 Hz
    ack = vehicle.command(mavlink.MAV_CMD_GET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert vehicle.recv("MESSAGE_INTERVAL").interval_us == 50_000
    # A message that is off by default can be turned on.
    assert vehicle.recv("SYSTEM_TIME", timeout=2) is None
    ack = vehicle.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_SYSTEM_TIME, 200_000)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    st = vehicle.recv("SYSTEM_TIME")
    assert st is not None and st.time_unix_usec > 1_600_000_000 * 10**6
    # −1 stops it.
    vehicle.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE, -1)
    vehicle.recv("HEARTBEAT")
    assert vehicle.recv("ATTITUDE", timeout=2) is None
    # A message that cannot be streamed is denied.
    ack = vehicle.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 100_000)
    assert ack.result == mavlink.MAV_RESULT_DENIED


def test_request_data_stream_sets_group_rates(vehicle):
    vehicle.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_EXTRA3, 5, 1)
    assert vehicle.recv("DISTANCE_SENSOR") is not None
    d = vehicle.recv("DISTANCE_SENSOR")
    assert 0 < d.current_distance <= d.max_distance


def test_request_message(vehicle):
    ack = vehicle.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    av = vehicle.recv("AUTOPILOT_VERSION")
    assert av.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert av.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert av.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    assert not av.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_FTP
    ack = vehicle.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_HOME_POSITION)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    home = vehicle.recv("HOME_POSITION")
    assert abs(home.latitude / 1e7 - -35.363261) < 1e-6 and abs(home.longitude / 1e7 - 149.165230) < 1e-6
    ack = vehicle.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert vehicle.recv("EXTENDED_SYS_STATE").landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND


def test_unknown_command_gets_unsupported(vehicle):
    for use_int in (False, True):
        ack = vehicle.command(31337, 1, 2, 3, use_int=use_int)
        assert ack is not None, "an unknown command must still be acknowledged"
        assert ack.result == mavlink.MAV_RESULT_UNSUPPORTED
        assert ack.command == 31337
        assert (ack.target_system, ack.target_component) == (GCS_SYSTEM, GCS_COMPONENT)
    # A command addressed to another system is not ours to answer.
    vehicle.mav.command_long_send(42, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    assert vehicle.recv("COMMAND_ACK", timeout=2) is None


def test_garbage_and_truncated_frames_leave_it_answering(sitl, vehicle):
    raw = socket.create_connection(("127.0.0.1", sitl.tcp_port), timeout=5)
    raw.sendall(bytes(range(256)) * 4)
    # A valid COMMAND_LONG cut short, then garbage, then a whole one on the same stream.
    mav = mavlink.MAVLink(None, srcSystem=GCS_SYSTEM, srcComponent=GCS_COMPONENT)
    frame = mav.command_long_encode(1, 1, 31337, 0, 0, 0, 0, 0, 0, 0, 0).pack(mav)
    raw.sendall(frame[: len(frame) // 2] + b"\xfd\x09garbage\xfe\xfe")
    raw.sendall(frame)
    # A stray start byte with a large length makes any MAVLink parser (ArduPilot's too) wait for that
    # many bytes: a ground station's steady heartbeats supply them.
    heartbeat = mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(mav)
    got = None
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    raw.settimeout(0.2)
    deadline = time.time() + 10
    while got is None and time.time() < deadline:
        raw.sendall(heartbeat)
        try:
            buf = raw.recv(65536)
        except socket.timeout:
            continue
        for m in parser.parse_buffer(buf) or []:
            if m.get_type() == "COMMAND_ACK" and m.command == 31337:
                got = m
    assert got is not None and got.result == mavlink.MAV_RESULT_UNSUPPORTED
    raw.close()
    assert sitl.alive()
    assert vehicle.recv("HEARTBEAT") is not None
    assert vehicle.command(31337).result == mavlink.MAV_RESULT_UNSUPPORTED


def test_several_clients_at_once(sitl_bin, tmp_path):
    udp_port = free_port(socket.SOCK_DGRAM)
    proc = SitlProcess.start(sitl_bin, tmp_path, extra_links=[f"udpin:127.0.0.1:{udp_port}"])
    try:
        a = Vehicle(f"tcp:127.0.0.1:{proc.tcp_port}")
        b = Vehicle(f"tcp:127.0.0.1:{proc.tcp_port}")
        u = mavutil.mavlink_connection(f"udpout:127.0.0.1:{udp_port}", source_system=254)
        u.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        assert u.wait_heartbeat(timeout=10) is not None
        # A command from one client is answered to that client only; mode changes are seen by all.
        assert a.set_mode("GUIDED") == mavlink.MAV_RESULT_ACCEPTED
        assert b.recv("HEARTBEAT", cond=lambda m: m.custom_mode == 4) is not None
        assert u.recv_match(type="HEARTBEAT", blocking=True, timeout=10, condition="HEARTBEAT.custom_mode==4")
        u.mav.command_long_send(1, 1, 31337, 0, 0, 0, 0, 0, 0, 0, 0)
        ack = u.recv_match(type="COMMAND_ACK", blocking=True, timeout=10)
        assert ack is not None and ack.target_system == 254
        assert b.recv("COMMAND_ACK", timeout=1) is None
        # As ArduPilot routes: one client's broadcast reaches the others that have spoken (a has).
        u.mav.statustext_send(mavlink.MAV_SEVERITY_INFO, b"hello from 254")
        assert a.recv("STATUSTEXT", cond=lambda m: m.text == "hello from 254" and m.get_srcSystem() == 254)
        for v in (a, b):
            v.close()
    finally:
        proc.stop()


def test_timesync_carries_simulated_time(vehicle):
    vehicle.mav.timesync_send(0, 123456789)
    m = vehicle.recv("TIMESYNC", cond=lambda m: m.ts1 == 123456789)
    boot = vehicle.recv("ATTITUDE").time_boot_ms
    assert abs(m.tc1 / 1e6 - boot) < 2000  # ns vs ms, same simulated clock


def test_depth_frames_arrive_in_the_wire_format(sitl):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", sitl.depth_port))
    sock.settimeout(5)
    frames = []
    while len(frames) < 5:
        data, _ = sock.recvfrom(65536)
        frames.append(data)
    sock.close()
    counters = []
    for data in frames:
        # Version 2, f32 metres, the camera's intrinsics: a 64x48 frame 90 degrees wide, fx 32 px.
        assert data[:4] == b"DNDF" and data[4] == 2 and data[5] == 1
        w, h = struct.unpack_from("<HH", data, 6)
        counter, stamp = struct.unpack_from("<IQ", data, 12)
        fx, fy, cx, cy = struct.unpack_from("<4f", data, 24)
        assert (w, h) == (64, 48) and abs(fx - 32.0) < 1e-3 and fy == fx and (cx, cy) == (32.0, 24.0)
        assert len(data) == 40 + 4 * w * h + 4
        assert struct.unpack_from("<I", data, len(data) - 4)[0] == zlib.crc32(data[:-4])
        depths = struct.unpack_from(f"<{w * h}f", data, 40)
        assert all(0.0 < d <= 20.0 for d in depths)
        counters.append((counter, stamp))
    # Consecutive counters; timestamps 1/15 s of simulated time apart.
    for (c0, t0), (c1, t1) in zip(counters, counters[1:]):
        assert c1 == c0 + 1
        assert abs((t1 - t0) - 1e6 / 15) < 15_000


def test_tlog_is_readable_by_pymavlink(sitl, vehicle):
    vehicle.set_mode("GUIDED")
    vehicle.recv("ATTITUDE")
    sitl.stop()
    logs = sitl.tlogs()
    assert len(logs) == 1
    log = mavutil.mavlink_connection(str(logs[0]))
    types = set()
    while True:
        m = log.recv_match()
        if m is None:
            break
        types.add(m.get_type())
    assert {"HEARTBEAT", "ATTITUDE", "COMMAND_LONG", "COMMAND_ACK"} <= types
    csvs = sorted(sitl.log_dir.glob("*.csv"))
    assert len(csvs) == 1 and csvs[0].read_text().startswith("trial,time_s,x,y,z,yaw,collided")


def test_mavftp_is_refused_quickly(vehicle):
    payload = bytearray(251)
    struct.pack_into("<HBBBBBBI", payload, 0, 7, 0, 4, 12, 0, 0, 0, 0)  # seq 7, OpenFileRO
    payload[12:24] = b"@PARAM/param"
    vehicle.mav.file_transfer_protocol_send(0, 1, 1, payload)
    m = vehicle.recv("FILE_TRANSFER_PROTOCOL")
    p = bytes(m.payload)
    seq, session, opcode, size, req_opcode = struct.unpack_from("<HBBBB", p, 0)
    assert (seq, opcode, size, req_opcode) == (8, 129, 1, 4)


def test_serial_link(sitl_bin, tmp_path):
    """A serial link (a socat pseudo-terminal pair stands in for the UART) carries MAVLink both ways."""
    import shutil
    import subprocess

    import pytest

    if shutil.which("socat") is None:
        pytest.skip("socat is not installed (scripts/bootstrap.sh installs it)")
    a, b = tmp_path / "ttyA", tmp_path / "ttyB"
    socat = subprocess.Popen(
        ["socat", f"pty,raw,echo=0,link={a}", f"pty,raw,echo=0,link={b}"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.time() + 5
        while not (a.exists() and b.exists()) and time.time() < deadline:
            time.sleep(0.05)
        proc = SitlProcess.start(sitl_bin, tmp_path, extra_links=[f"serial:{a}:921600"])
        try:
            v = Vehicle(f"{b}")
            assert v.heartbeat.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
            assert v.command(31337).result == mavlink.MAV_RESULT_UNSUPPORTED
            v.close()
        finally:
            proc.stop()
    finally:
        socat.terminate()
        socat.wait(5)
