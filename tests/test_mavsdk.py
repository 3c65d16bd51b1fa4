"""MAVSDK against the real `sitl` (issue 14, part 1), scripted as a MAVSDK user coming from ArduPilot
would: MAVSDK 4.x's native Python binding (libcmavsdk in-process, no mavsdk_server), sync API, one
TCP connection to the SITL's `tcpin`. Telemetry first (health, position, home and EKF origin, heading,
attitude as angles and quaternion, flight mode, battery, GPS, landed state); then arm, takeoff,
offboard (MAVSDK's name for Copter's GUIDED) with a body-frame velocity and yaw rate, offboard stopped
(MAVSDK puts ArduCopter in BRAKE, which it reports as HOLD), land to a disarm. Map A.

Speed-up 5x: MAVSDK's timeouts and its 20 Hz offboard setpoint resend are wall-clock, so at 5x the
SITL sees a setpoint every 0.25 simulated s, well inside GUID_TIMEOUT (3 s) and fine-grained for a
15 deg/s turn. (10x passes too; at 20x the setpoints come once a simulated second and the course
lags the heading by up to 16 deg.) Rates and angles are measured on the simulated clock (ATTITUDE's
time_boot_ms, which MAVSDK passes on as EulerAngle.timestamp_us); the waits are wall-clock, generous.
"""

from __future__ import annotations

import math
import threading
import time

import pytest
from mavsdk import Autopilot, ComponentType, Configuration, ConnectionResult, Mavsdk, Vehicle
from mavsdk.plugins.action import Action
from mavsdk.plugins.offboard import Offboard, VelocityBodyYawspeed
from mavsdk.plugins.telemetry import FixType, FlightMode, LandedState, Telemetry

from helpers.sitl import SitlProcess

SPEEDUP = 5.0
# sitl's defaults: ArduPilot SITL's home (CMAC), and map A's spawn heading (yaw_deg 45 counter-clockwise
# from east is 45 deg clockwise from north, NED).
HOME_LAT, HOME_LON, HOME_ALT = -35.363261, 149.165230, 584.0
SPAWN_HEADING_DEG = 45.0
TAKEOFF_ALT = 1.5
# The offboard leg: from the spawn (-5, -5) facing the middle of the room, a 60 deg right turn on a
# 2.3 m radius, ending near (-3, -4.4), 4 m or more from the walls and every obstacle of map A.
FORWARD = 0.6  # m/s
YAW_RATE = 15.0  # deg/s, clockwise seen from above
LEG_S = 4.0  # simulated seconds
SETTLE_S = 1.0  # simulated seconds for the controller to reach the commanded speed and yaw rate


def wait_for(read, ok, timeout: float, what: str):
    """Polls `read()` until `ok(value)`; returns the value, fails after `timeout` wall seconds."""
    deadline = time.time() + timeout
    while True:
        value = read()
        if ok(value):
            return value
        if time.time() > deadline:
            pytest.fail(f"{what}: still {value} after {timeout} s")
        time.sleep(0.02)


def angle_diff_deg(a: float, b: float) -> float:
    """a - b wrapped to [-180, 180)."""
    return (a - b + 180.0) % 360.0 - 180.0


class Recorder:
    """Keeps what MAVSDK's subscriptions deliver (from its own callback thread)."""

    def __init__(self, telemetry: Telemetry):
        self.lock = threading.Lock()
        self.landed_states: list[LandedState] = []
        self.texts: list[str] = []
        telemetry.subscribe_landed_state(self._landed)
        telemetry.subscribe_status_text(lambda text, _: self.texts.append(text.text))

    def _landed(self, state, _):
        with self.lock:
            if not self.landed_states or self.landed_states[-1] != state:
                self.landed_states.append(state)


@pytest.fixture
def sitl(sitl_bin, tmp_path):
    """As conftest's fixture (map A, tcpin on a free port), at this test's speed-up."""
    proc = SitlProcess.start(sitl_bin, tmp_path, speedup=SPEEDUP)
    yield proc
    proc.stop()


@pytest.fixture
def drone(sitl):
    """A MAVSDK ground station connected to `sitl` over TCP; destroyed before the SITL stops."""
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        result = sdk.add_any_connection(f"tcpout://127.0.0.1:{sitl.tcp_port}")
        assert result == ConnectionResult.SUCCESS, result
        system = sdk.first_autopilot(10.0)
        assert system is not None, "MAVSDK found no autopilot:\n" + "\n".join(sitl.output)
        yield system
    finally:
        sdk.destroy()


def test_mavsdk_telemetry_and_offboard_flight(drone, sitl):
    started = time.time()
    assert drone.is_connected()
    assert drone.autopilot_type() == Autopilot.ARDUPILOT, "heartbeat's autopilot must be ARDUPILOTMEGA"
    assert drone.vehicle_type() == Vehicle.MULTICOPTER
    telemetry, action, offboard = Telemetry(drone), Action(drone), Offboard(drone)
    log = Recorder(telemetry)

    # --- Telemetry on the floor.
    health = wait_for(telemetry.health, lambda h: h.is_armable and h.is_home_position_ok, 10, "health")
    assert health.is_global_position_ok and health.is_local_position_ok, health
    assert health.is_gyrometer_calibration_ok and health.is_accelerometer_calibration_ok, health
    assert health.is_magnetometer_calibration_ok and telemetry.health_all_ok(), health
    position = wait_for(telemetry.position, lambda p: not math.isnan(p.latitude_deg), 5, "position")
    assert abs(position.latitude_deg - HOME_LAT) < 1e-6 and abs(position.longitude_deg - HOME_LON) < 1e-6, position
    assert abs(position.absolute_altitude_m - HOME_ALT) < 0.2 and abs(position.relative_altitude_m) < 0.1, position
    home = telemetry.home()
    assert abs(home.latitude_deg - HOME_LAT) < 1e-6 and abs(home.absolute_altitude_m - HOME_ALT) < 0.2, home
    origin = telemetry.get_gps_global_origin()  # REQUEST_MESSAGE GPS_GLOBAL_ORIGIN: the EKF origin, home
    assert abs(origin.latitude_deg - HOME_LAT) < 1e-6 and abs(origin.longitude_deg - HOME_LON) < 1e-6, origin
    heading = wait_for(telemetry.heading, lambda h: not math.isnan(h.heading_deg), 5, "heading").heading_deg
    assert abs(angle_diff_deg(heading, SPAWN_HEADING_DEG)) < 1.0, heading
    attitude = telemetry.attitude_euler()
    assert abs(angle_diff_deg(attitude.yaw_deg, SPAWN_HEADING_DEG)) < 1.0, attitude
    assert abs(attitude.roll_deg) < 1.0 and abs(attitude.pitch_deg) < 1.0, attitude
    # MAVSDK's quaternion comes only from ATTITUDE_QUATERNION, which ArduCopter sends once asked.
    telemetry.set_rate_attitude_quaternion(10.0)
    q = wait_for(telemetry.attitude_quaternion, lambda q: q.timestamp_us > 0, 5, "attitude quaternion")
    quaternion_yaw = math.degrees(math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y**2 + q.z**2)))
    assert abs(angle_diff_deg(quaternion_yaw, SPAWN_HEADING_DEG)) < 1.0, q
    assert telemetry.flight_mode() == FlightMode.STABILIZED, "ArduCopter boots in STABILIZE"
    battery = wait_for(telemetry.battery, lambda b: not math.isnan(b.voltage_v), 5, "battery")
    assert abs(battery.voltage_v - 12.6) < 0.1 and battery.remaining_percent > 99.0, battery
    gps = wait_for(telemetry.gps_info, lambda g: g.num_satellites > 0, 5, "GPS")
    assert gps.fix_type >= FixType.FIX_3D and gps.num_satellites >= 6, gps
    wait_for(telemetry.landed_state, lambda s: s == LandedState.ON_GROUND, 5, "landed state ON_GROUND")
    assert not telemetry.in_air() and not telemetry.armed()

    # Landed states at 10 Hz instead of the 1 Hz the Action plugin asks for when it starts, so the
    # short takeoff and landing phases are seen (SET_MESSAGE_INTERVAL for EXTENDED_SYS_STATE; asked
    # now, well after the plugin's own request, so that this one is the last).
    telemetry.set_rate_landed_state(10.0)

    # --- Arm (in STABILIZE, as MAVSDK does on ArduPilot) and take off (MAVSDK switches to GUIDED first).
    action.set_takeoff_altitude(TAKEOFF_ALT)
    action.arm()
    wait_for(telemetry.armed, bool, 5, "armed")
    action.takeoff()
    wait_for(telemetry.in_air, bool, 10, "in air")
    wait_for(lambda: telemetry.position().relative_altitude_m, lambda alt: abs(alt - TAKEOFF_ALT) < 0.1, 15,
             "takeoff altitude")
    wait_for(telemetry.landed_state, lambda s: s == LandedState.IN_AIR, 10, "landed state IN_AIR")
    assert telemetry.flight_mode() == FlightMode.OFFBOARD, "takeoff flies in GUIDED (MAVSDK: OFFBOARD)"

    # --- Offboard: a setpoint first (MAVSDK refuses to start without one), then start (GUIDED).
    offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
    offboard.start()
    assert offboard.is_active()
    start_attitude = telemetry.attitude_euler()
    start_ned = telemetry.position_velocity_ned().position
    offboard.set_velocity_body(VelocityBodyYawspeed(FORWARD, 0.0, 0.0, YAW_RATE))

    # Sample the steady part of the leg: speed, its direction against the heading (body frame), and
    # the altitude (down 0 holds it).
    steady = []
    leg_end_us = start_attitude.timestamp_us + LEG_S * 1e6
    settled_us = start_attitude.timestamp_us + SETTLE_S * 1e6
    deadline = time.time() + 10 * LEG_S
    while True:
        attitude = telemetry.attitude_euler()
        if attitude.timestamp_us >= leg_end_us:
            break
        assert time.time() < deadline, f"simulated time stalled at {attitude.timestamp_us} us"
        if attitude.timestamp_us >= settled_us:
            velocity = telemetry.velocity_ned()
            steady.append((attitude.yaw_deg, velocity, telemetry.position().relative_altitude_m))
        time.sleep(0.02)
    end_attitude = attitude
    end_ned = telemetry.position_velocity_ned().position
    assert len(steady) >= 5, f"only {len(steady)} samples in the steady part of the leg"

    elapsed_s = (end_attitude.timestamp_us - start_attitude.timestamp_us) / 1e6
    turned = angle_diff_deg(end_attitude.yaw_deg, start_attitude.yaw_deg)
    # The yaw rate needs a fraction of a second to build up, so allow 15 % less (and 5 % more).
    assert YAW_RATE * elapsed_s * 0.85 < turned < YAW_RATE * elapsed_s * 1.05, (turned, elapsed_s)
    lags, speeds = [], []
    for yaw, velocity, altitude in steady:
        speed = math.hypot(velocity.north_m_s, velocity.east_m_s)
        speeds.append(speed)
        assert abs(speed - FORWARD) < 0.08, f"speed {speed:.3f} m/s, commanded {FORWARD}"
        assert abs(velocity.down_m_s) < 0.1 and abs(altitude - TAKEOFF_ALT) < 0.15, (velocity, altitude)
        lags.append(angle_diff_deg(math.degrees(math.atan2(velocity.east_m_s, velocity.north_m_s)), yaw))
    # The course follows the heading (a body-frame velocity). ArduPilot rotates it by the heading
    # when a setpoint arrives, so it lags the turn by ~5 deg; a setpoint MAVSDK's wall-clock thread
    # sends late (a loaded machine, times 5 in simulated time) adds some to a sample now and then.
    lags.sort()
    assert abs(lags[len(lags) // 2]) < 8.0 and max(map(abs, lags)) < 20.0, f"course - heading, deg: {lags}"
    # Moved along the arc: the chord of a turn of `turned` degrees at FORWARD m/s, pointing half-way
    # through the turn (a world-frame reading of "forward" would have gone north instead).
    north, east = end_ned.north_m - start_ned.north_m, end_ned.east_m - start_ned.east_m
    radius = FORWARD / math.radians(YAW_RATE)
    chord = 2 * radius * math.sin(math.radians(turned) / 2)
    moved = math.hypot(north, east)
    direction = math.degrees(math.atan2(east, north))
    assert 0.75 * chord < moved < 1.1 * chord, f"moved {moved:.2f} m, the arc's chord is {chord:.2f} m"
    assert abs(angle_diff_deg(direction, start_attitude.yaw_deg + turned / 2)) < 10.0, (direction, turned)

    # --- Stop offboard: MAVSDK sets BRAKE on ArduCopter (reported as HOLD); the vehicle stops and holds.
    offboard.stop()
    assert not offboard.is_active()
    wait_for(telemetry.flight_mode, lambda m: m == FlightMode.HOLD, 5, "HOLD after offboard stop")
    wait_for(telemetry.velocity_ned, lambda v: math.hypot(v.north_m_s, v.east_m_s) < 0.05, 5, "stopped")
    held = telemetry.position_velocity_ned().position
    assert abs(held.down_m + TAKEOFF_ALT) < 0.15, held

    # --- Land: LAND mode, down, disarmed by the landing.
    action.land()
    wait_for(telemetry.flight_mode, lambda m: m == FlightMode.LAND, 5, "LAND")
    wait_for(telemetry.armed, lambda armed: not armed, 30, "disarmed after landing")
    landed = telemetry.position_velocity_ned().position
    assert abs(landed.down_m) < 0.1, landed
    assert math.hypot(landed.north_m - held.north_m, landed.east_m - held.east_m) < 0.3, "landed where it held"
    wait_for(telemetry.landed_state, lambda s: s == LandedState.ON_GROUND, 5, "landed state ON_GROUND")

    with log.lock:
        states = list(log.landed_states)
    assert states == [LandedState.ON_GROUND, LandedState.TAKING_OFF, LandedState.IN_AIR, LandedState.LANDING,
                      LandedState.ON_GROUND], states
    assert not [t for t in log.texts if "crash" in t.lower() or "refused" in t.lower()], log.texts
    assert sitl.alive() and drone.is_connected()
    print(f"MAVSDK session: {time.time() - started:.1f} s wall; turned {turned:.1f} deg in {elapsed_s:.2f} s, "
          f"moved {moved:.2f} m (chord {chord:.2f} m); speed {min(speeds):.3f}-{max(speeds):.3f} m/s, course lag "
          f"median {lags[len(lags) // 2]:.1f} deg (worst {max(lags, key=abs):.1f}) over {len(lags)} samples")
