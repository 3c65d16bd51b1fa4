"""The parameters users set in deployment, against a real `sitl` process (fixtures in conftest.py, 5×
speed-up): SYSID_THISMAV changes the system id of what the vehicle sends and answers to; SRn_* set the
stream rates of the n-th --mavlink endpoint; SERIALn_* are stored (or refused when a socket cannot do
it); FENCE_* make a cylinder around home that GUIDED flight breaches and the vehicle honours; and
MAVProxy's `param load deploy/ardupilot.parm` loads every line the SITL has."""

import time

import pexpect
import pytest

from helpers.mavproxy import MavProxy
from helpers.sitl import ROOT, Vehicle, mavlink

PARM = ROOT / "deploy" / "ardupilot.parm"
# Lines of deploy/ardupilot.parm that only the vehicle has (docs/sitl-mavlink.md, "Parameters").
VEHICLE_ONLY = {"WPNAV_ACCEL"}
RTL = 6


def param_set(vehicle, name: str, value: float, target_system: int = 1):
    """PARAM_SET; returns the PARAM_VALUE that answers it (whatever system sends it)."""
    vehicle.mav.param_set_send(target_system, 1, name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32)
    deadline = time.time() + 5
    while time.time() < deadline:
        m = vehicle.conn.recv_match(type=["PARAM_VALUE", "STATUSTEXT"], blocking=True, timeout=0.5)
        if m is not None and m.get_type() == "STATUSTEXT":
            vehicle.texts.append(m.text)
        elif m is not None and m.param_id == name:
            return m
    pytest.fail(f"no PARAM_VALUE for {name}")


def rate_hz(vehicle, kind: str, seconds: float = 2.0) -> float:
    """Messages of `kind` per simulated second, over `seconds` of their time_boot_ms."""
    first = vehicle.recv(kind)
    n, last = 0, first
    while last.time_boot_ms - first.time_boot_ms < seconds * 1000:
        last = vehicle.recv(kind)
        n += 1
    return n / ((last.time_boot_ms - first.time_boot_ms) / 1000)


def test_sysid_thismav_changes_who_sends_and_who_is_answered(vehicle):
    assert param_set(vehicle, "SYSID_THISMAV", 7).param_value == 7
    conn = vehicle.conn
    hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
    assert hb is not None and (hb.get_srcSystem(), hb.get_srcComponent()) == (7, 1), "heartbeats from 7"
    # Everything after the set: no more frames from system 1.
    end = time.time() + 1.0
    while time.time() < end:
        m = conn.recv_match(blocking=True, timeout=0.2)
        assert m is None or m.get_srcSystem() == 7, m
    # Addressed to system 1: ignored now; to 7: answered (from 7).
    conn.mav.param_request_read_send(1, 1, b"GUID_TIMEOUT", -1)
    assert conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=1) is None
    conn.mav.param_request_read_send(7, 1, b"GUID_TIMEOUT", -1)
    m = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=3)
    assert m is not None and m.get_srcSystem() == 7 and m.param_value == 3.0


def test_stream_rate_parameters_set_the_group_rate_of_their_endpoint(vehicle):
    # The test's tcpin link is the first --mavlink endpoint: SR0. Its default is today's 4 Hz.
    assert param_set(vehicle, "SR1_POSITION", 10).param_value == 10, "another endpoint"
    assert abs(rate_hz(vehicle, "LOCAL_POSITION_NED") - 4) < 0.6
    assert param_set(vehicle, "SR0_POSITION", 10).param_value == 10
    assert abs(rate_hz(vehicle, "GLOBAL_POSITION_INT") - 10) < 1.0
    assert abs(rate_hz(vehicle, "LOCAL_POSITION_NED") - 10) < 1.0
    assert param_set(vehicle, "SR0_EXTRA1", 0).param_value == 0
    vehicle.recv("HEARTBEAT")  # what was queued before the set has gone by
    assert vehicle.recv("ATTITUDE", timeout=1.5) is None, "EXTRA1 off"
    assert vehicle.recv("VFR_HUD", timeout=1.5) is not None, "EXTRA2 untouched"


def param_get(vehicle, name: str) -> float:
    vehicle.mav.param_request_read_send(1, 1, name.encode(), -1)
    m = vehicle.recv("PARAM_VALUE", cond=lambda m: m.param_id == name)
    assert m is not None, f"no PARAM_VALUE for {name}"
    return m.param_value


def test_request_data_stream_writes_the_endpoints_stream_rates_as_ardupilot(sitl, vehicle):
    # A second client of the same endpoint (SR0): it hears the rate the first one asked for.
    other = Vehicle(f"tcp:127.0.0.1:{sitl.tcp_port}")
    try:
        vehicle.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_POSITION, 10, 1)
        assert param_get(vehicle, "SR0_POSITION") == 10
        assert param_get(vehicle, "SR1_POSITION") == 4, "another endpoint's rate is not touched"
        assert abs(rate_hz(other, "LOCAL_POSITION_NED") - 10) < 1.0
        vehicle.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_ALL, 3, 1)
        assert param_get(vehicle, "SR0_EXTRA1") == 3 and param_get(vehicle, "SR0_POSITION") == 3
        assert param_get(vehicle, "SR0_PARAMS") == 0, "ALL leaves the parameter stream alone"
        vehicle.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_EXTRA1, 0, 0)
        assert param_get(vehicle, "SR0_EXTRA1") == 0
    finally:
        other.close()


def test_serial_parameters_are_stored_and_what_a_socket_cannot_do_is_refused(vehicle):
    assert param_set(vehicle, "SERIAL2_BAUD", 921).param_value == 921
    assert param_set(vehicle, "SERIAL2_PROTOCOL", 2).param_value == 2
    vehicle.mav.param_request_read_send(1, 1, b"SERIAL2_BAUD", -1)
    assert vehicle.recv("PARAM_VALUE", cond=lambda m: m.param_id == "SERIAL2_BAUD").param_value == 921
    # MAVLink 1 on that port is not what the SITL does: refused, the kept value sent back.
    assert param_set(vehicle, "SERIAL2_PROTOCOL", 1).param_value == 2
    assert vehicle.statustext("SERIAL2_PROTOCOL 1 refused") is not None


def test_a_fence_breach_in_guided_triggers_rtl_and_is_reported(vehicle):
    for name, value in [("FENCE_TYPE", 2), ("FENCE_RADIUS", 2.5), ("FENCE_MARGIN", 1), ("FENCE_ENABLE", 1)]:
        assert param_set(vehicle, name, value).param_value == value
    fence = mavlink.MAV_SYS_STATUS_GEOFENCE
    s = vehicle.recv("SYS_STATUS")
    assert s.onboard_control_sensors_present & s.onboard_control_sensors_enabled & fence
    assert s.onboard_control_sensors_health & fence, "not breached"
    assert vehicle.recv("FENCE_STATUS").breach_status == 0
    vehicle.takeoff(1.0)
    # Pushed out at 1 m/s towards the middle of the room (map A faces it), as a companion would,
    # until RTL; meanwhile FENCE_STATUS and SYS_STATUS report the breach.
    seen = vehicle.fly_until(
        lambda: vehicle.body_velocity(1.0),
        {
            "rtl": ("HEARTBEAT", lambda m: m.custom_mode == RTL),
            "fence_status": ("FENCE_STATUS", lambda m: m.breach_status == 1),
            "sys_status": ("SYS_STATUS", lambda m: not m.onboard_control_sensors_health & fence),
        },
        stop_sending="rtl",
    )
    assert vehicle.statustext("Circle fence breached") is not None
    status = seen["fence_status"]
    assert status.breach_type == mavlink.FENCE_BREACH_BOUNDARY and status.breach_count == 1
    assert status.breach_time > 0
    # RTL flies back inside: the breach clears, and the vehicle lands and disarms at home.
    assert vehicle.statustext("Fence breach cleared", timeout=15) is not None
    assert vehicle.wait_armed(False, timeout=20) is not None


def test_mavproxy_param_load_loads_the_deploy_file(sitl, tmp_path):
    lines = [ln.split("#")[0].split() for ln in PARM.read_text().splitlines()]
    params = {a[0]: float(a[1]) for a in lines if len(a) == 2}
    proxy = MavProxy(sitl.tcp_port, tmp_path)
    child = proxy.child
    try:
        child.expect(r"Received (\d+) parameters")
        child.sendline(f"param load {PARM}")
        child.expect(r"Loaded (\d+) parameters from")
        loaded = int(child.match.group(1))
        for name, value in params.items():
            if name in VEHICLE_ONLY:
                continue
            child.sendline(f"param show {name}")
            child.expect(rf"{name}\s+(-?[\d.]+)")
            assert float(child.match.group(1)) == value, name
    except pexpect.TIMEOUT:
        pytest.fail("MAVProxy never showed it; its output:\n" + proxy.output())
    finally:
        proxy.close()
    out = proxy.output()
    assert loaded == len(params) - len(VEHICLE_ONLY), out
    unknown = {ln.split()[-1] for ln in out.splitlines() if "Unknown parameter" in ln}
    assert unknown == VEHICLE_ONLY, out
    assert "timeout setting" not in out and "refused" not in out, out
