"""ArduPilot's own avoidance as a second safety layer: the companion sends OBSTACLE_DISTANCE (72
sectors over the camera's field of view, from the depth frame it flies on), and the SITL, with a
MAVLink proximity sensor configured (PRX1_TYPE 2) and AVOID_ENABLE's proximity bit, limits GUIDED's
velocity control so it stops AVOID_MARGIN short of what the sectors report (docs/sitl-mavlink.md,
"Avoidance").

- pymavlink alone, with sectors it makes up: the pre-arm check wants proximity data; the velocity
  toward a reported obstacle is cut to what stops at the margin; stale data (0.5 s) and avoidance
  off change nothing.
- SITL + companion with a policy that errs (always 0.8 m/s straight ahead) in a corridor room: with
  avoidance the vehicle stops short of the end wall; without it, it hits the wall.
"""

from __future__ import annotations

import math
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from helpers.sitl import SitlProcess, Vehicle, mavlink  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import fly  # noqa: E402

MARGIN_M = 1.0


def room(name: str, size: tuple[float, float], spawn_x: float) -> str:
    """An empty room's map: the vehicle at (spawn_x, 0), 1.5 m up, facing east (+x)."""
    return (f'name = "{name}"\n[arena]\nsize = [{size[0]}, {size[1]}]\nceiling = 3.0\n'
            f"[spawn]\nposition = [{spawn_x}, 0.0]\naltitude = 1.5\nyaw_deg = 0\n")


CORRIDOR = room("avoidance_corridor", (9.0, 4.0), -2.5)
END_WALL_X = 4.5  # the arena's east wall, 7 m ahead of the spawn


def set_param(vehicle, name: str, value: float) -> float:
    vehicle.mav.param_set_send(1, 1, name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32)
    m = vehicle.recv("PARAM_VALUE", cond=lambda m: m.param_id == name)
    assert m is not None, f"no PARAM_VALUE for {name}"
    return m.param_value


class SectorSender:
    """Sends OBSTACLE_DISTANCE at 10 Hz from its own connection, as a companion would: an obstacle
    `ahead_m` away in the four middle sectors, nothing in range elsewhere."""

    def __init__(self, port: int, ahead_m: float):
        self.conn = fly.mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=1,
                                                   source_component=191, autoreconnect=False)
        self.distances = [1001] * 72
        for i in range(34, 38):
            self.distances[i] = int(ahead_m * 100)
        self.sending = threading.Event()
        self.sending.set()
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self.stop.is_set():
            if self.sending.is_set():
                self.conn.mav.obstacle_distance_send(0, mavlink.MAV_DISTANCE_SENSOR_LASER, self.distances,
                                                     1, 10, 1000, 1.25, -44.375, mavlink.MAV_FRAME_BODY_FRD)
            self.conn.recv_match(blocking=False)  # keep the socket drained
            time.sleep(0.1)

    def close(self):
        self.stop.set()
        self.thread.join(2)
        self.conn.close()


def forward_speed(vehicle, wall_s: float, forward: float = 0.8) -> float:
    """Flies `forward` m/s straight ahead for `wall_s`; the mean horizontal speed over its last
    half (the vehicle's LOCAL_POSITION_NED)."""
    end = time.time() + wall_s
    speeds = []
    while time.time() < end:
        vehicle.body_velocity(forward, 0.0)
        m = vehicle.recv("LOCAL_POSITION_NED", timeout=0.1)
        if m is not None and time.time() > end - wall_s / 2:
            speeds.append(math.hypot(m.vx, m.vy))
    assert speeds, "no LOCAL_POSITION_NED"
    return sum(speeds) / len(speeds)


OPEN_ROOM = room("avoidance_open", (60.0, 60.0), -20.0)


@pytest.fixture
def open_room(sitl_bin, tmp_path):
    """A `sitl` in an empty 60 m room (5x speed): the made-up obstacles are the only ones."""
    room = tmp_path / "open.toml"
    room.write_text(OPEN_ROOM)
    proc = SitlProcess.start(sitl_bin, tmp_path, map_path=room)
    vehicle = Vehicle(f"tcp:127.0.0.1:{proc.tcp_port}")
    yield proc, vehicle
    vehicle.close()
    proc.stop()


def test_the_sitl_limits_guided_velocity_by_obstacle_distance(open_room):
    sitl, vehicle = open_room
    assert set_param(vehicle, "PRX1_TYPE", 1) == 0, "only the MAVLink sensor (2) is simulated"
    assert set_param(vehicle, "PRX1_TYPE", 2) == 2
    assert set_param(vehicle, "AVOID_MARGIN", MARGIN_M) == MARGIN_M
    assert set_param(vehicle, "AVOID_BEHAVE", 1) == 1
    assert vehicle.set_mode("GUIDED") == mavlink.MAV_RESULT_ACCEPTED
    assert vehicle.arm() == mavlink.MAV_RESULT_FAILED, "a configured sensor without data must not arm"
    assert vehicle.statustext("PRX1: No Data") is not None, vehicle.texts
    sender = SectorSender(sitl.tcp_port, ahead_m=1.5)
    try:
        time.sleep(0.5)
        vehicle.takeoff(1.5)
        # 0.5 m beyond the margin: ArduCopter's square-root controller allows 0.5 m/s toward it.
        limited = forward_speed(vehicle, 2.0)
        assert 0.4 < limited < 0.6, f"limited to {limited:.2f} m/s, expected 0.5"
        sender.sending.clear()
        stale = forward_speed(vehicle, 2.0)
        assert stale > 0.7, f"stale data must change nothing: {stale:.2f} m/s"
        sender.sending.set()
        assert set_param(vehicle, "AVOID_ENABLE", 0) == 0
        off = forward_speed(vehicle, 2.0)
        assert off > 0.7, f"avoidance off must change nothing: {off:.2f} m/s"
        print(f"\nforward speed asked 0.8 m/s: with an obstacle 1.5 m ahead {limited:.3f}, "
              f"data stale {stale:.3f}, AVOID_ENABLE 0 {off:.3f}")
    finally:
        sender.close()


@pytest.fixture(scope="module")
def binaries():
    return fly.cargo_binary("sitl", "sitl"), fly.cargo_binary("companion", "companion")


@pytest.fixture(scope="module")
def always_forward(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("models")
    subprocess.run([sys.executable, str(ROOT / "companion/tests/fixtures/make_onnx.py"), str(out)], check=True)
    return out / "always_forward.onnx"


def fly_at_the_wall(tmp_path: Path, binaries, model: Path, avoidance: bool) -> dict:
    """A policy that errs flies at the corridor's end wall for 14 simulated s (7 m at 0.8 m/s is
    under 9 s); what became of it."""
    room = tmp_path / "corridor.toml"
    room.write_text(CORRIDOR)
    rig = fly.Rig(tmp_path / ("on" if avoidance else "off"), *binaries, model, room, speedup=4.0)
    try:
        p = rig.pilot
        if avoidance:
            for name, value in [("PRX1_TYPE", 2), ("AVOID_MARGIN", MARGIN_M), ("AVOID_BEHAVE", 1)]:
                assert p.set_param(name, value) == value
        p.takeoff(1.5)
        start = p.sim_time()
        p.run_for(14.0, until=lambda: p.collided)
        track = [(t, x, y, vx, vy) for t, x, y, vx, vy in p.track if t >= start]
        # LOCAL_POSITION_NED: x north, y east; the vehicle starts at the origin facing east.
        farthest_east = max(y for _, _, y, _, _ in track)
        final_speed = math.hypot(track[-1][3], track[-1][4])
        return {"collided": p.collided, "farthest_east_m": farthest_east, "final_speed": final_speed,
                "decisions": len(rig.decisions()), "texts": list(p.texts), "panics": rig.panics()}
    finally:
        rig.close()


def test_a_policy_that_errs_is_stopped_short_of_the_wall_by_the_autopilot(tmp_path, binaries, always_forward):
    on = fly_at_the_wall(tmp_path, binaries, always_forward, avoidance=True)
    off = fly_at_the_wall(tmp_path, binaries, always_forward, avoidance=False)
    wall_m = END_WALL_X - (-2.5)
    print(f"\nalways-forward policy, wall {wall_m:.1f} m ahead, AVOID_MARGIN {MARGIN_M} m:"
          f"\n  avoidance on:  farthest {on['farthest_east_m']:.2f} m, {wall_m - on['farthest_east_m']:.2f} m "
          f"short of the wall, final speed {on['final_speed']:.3f} m/s, collided {on['collided']}"
          f"\n  avoidance off: farthest {off['farthest_east_m']:.2f} m, collided {off['collided']}")
    assert not on["panics"] and not off["panics"], (on["panics"], off["panics"])
    assert on["decisions"] > 30 and off["decisions"] > 10, "the companion flew"
    assert off["collided"], f"without avoidance the policy must hit the wall: {off}"
    assert not on["collided"], f"avoidance let it hit the wall: {on['texts']}"
    # The body reaches to about 0.25 m from its centre; the margin is kept to within the
    # controller's lag.
    short = wall_m - on["farthest_east_m"]
    assert MARGIN_M * 0.6 < short < MARGIN_M + 0.6, f"stopped {short:.2f} m short of the wall"
    assert on["final_speed"] < 0.1, f"still moving at {on['final_speed']:.2f} m/s"
