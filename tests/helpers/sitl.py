"""Start a real `sitl` binary on free ports and drive it with pymavlink, as a ground station would.

Times given to the helpers are wall-clock seconds (generous: the simulator runs `speedup` times faster
than the wall); assertions about the vehicle use simulated time (`time_boot_ms`) where rates matter.
"""

from __future__ import annotations

import math
import os
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import fly  # noqa: E402  (the one cargo_binary and free_port)

MAP_A = ROOT / "maps" / "map_a.toml"
mavlink = mavutil.mavlink

GCS_SYSTEM, GCS_COMPONENT = fly.GCS_SYSTEM, fly.GCS_COMPONENT  # 190: MAV_COMP_ID_MISSIONPLANNER
free_port = fly.free_port


def sitl_binary() -> Path:
    """The `sitl` binary: $SITL_BIN, or built now with cargo (debug profile, dependencies optimised)."""
    return fly.cargo_binary("sitl", "sitl", release=False)


@dataclass
class SitlProcess:
    """A running `sitl`: its ports, its output so far, its log directory."""

    proc: subprocess.Popen
    tcp_port: int
    depth_port: int
    log_dir: Path
    extra_links: list[str]
    output: list[str] = field(default_factory=list)

    @classmethod
    def start(
        cls,
        binary: Path,
        log_dir: Path,
        speedup: float = 5.0,
        map_path: Path = MAP_A,
        extra_links: list[str] | None = None,
        extra_args: list[str] | None = None,
    ) -> "SitlProcess":
        tcp_port = free_port()
        depth_port = free_port(socket.SOCK_DGRAM)
        extra_links = extra_links or []
        args = [str(binary), "--map", str(map_path), "--speedup", str(speedup), "--log-dir", str(log_dir)]
        args += ["--mavlink", f"tcpin:127.0.0.1:{tcp_port}", "--depth-out", f"127.0.0.1:{depth_port}"]
        for link in extra_links:
            args += ["--mavlink", link]
        args += extra_args or []
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=log_dir)
        me = cls(proc, tcp_port, depth_port, log_dir, extra_links)
        ready = threading.Event()

        def pump() -> None:
            assert proc.stdout is not None
            for line in proc.stdout:
                me.output.append(line.rstrip("\n"))
                if line.startswith("sitl: ready"):
                    ready.set()
            ready.set()

        threading.Thread(target=pump, daemon=True).start()
        if not ready.wait(30) or proc.poll() is not None:
            proc.kill()
            raise RuntimeError("sitl did not start:\n" + "\n".join(me.output))
        return me

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)

    def tlogs(self) -> list[Path]:
        return sorted(self.log_dir.glob("*.tlog"))


class Vehicle:
    """A pymavlink connection to the SITL with the few waits the tests need."""

    def __init__(self, address: str):
        self.conn = mavutil.mavlink_connection(
            address, source_system=GCS_SYSTEM, source_component=GCS_COMPONENT, autoreconnect=False
        )
        self.heartbeat = self.conn.wait_heartbeat(timeout=10)
        assert self.heartbeat is not None, f"no heartbeat from {address}"
        self.texts: list[str] = []

    @property
    def mav(self):
        return self.conn.mav

    def close(self) -> None:
        self.conn.close()

    def recv(self, types, timeout: float = 10.0, cond=None):
        """The next message of `types` (a name or list) satisfying `cond`, or None after `timeout` s."""
        types = [types] if isinstance(types, str) else list(types)
        deadline = time.time() + timeout
        while time.time() < deadline:
            m = self.conn.recv_match(blocking=True, timeout=max(0.01, min(0.5, deadline - time.time())))
            if m is None:
                continue
            if m.get_type() == "STATUSTEXT":
                self.texts.append(m.text)
            # The vehicle routes other senders' messages (MAVProxy's heartbeat) here too; only
            # their STATUSTEXT counts, as a ground station shows it.
            from_vehicle = (m.get_srcSystem(), m.get_srcComponent()) == (1, 1)
            wanted = from_vehicle or m.get_type() == "STATUSTEXT"
            if m.get_type() in types and wanted and (cond is None or cond(m)):
                return m
        return None

    def command(self, command: int, *params: float, timeout: float = 10.0, use_int: bool = False):
        """Sends COMMAND_LONG (or COMMAND_INT) and returns its COMMAND_ACK."""
        p = list(params) + [0.0] * (7 - len(params))
        if use_int:
            self.mav.command_int_send(1, 1, 0, command, 0, 0, p[0], p[1], p[2], p[3], int(p[4]), int(p[5]), p[6])
        else:
            self.mav.command_long_send(1, 1, command, 0, *p)
        return self.recv("COMMAND_ACK", timeout, cond=lambda m: m.command == command)

    def set_mode(self, name: str) -> int:
        mode = self.conn.mode_mapping()[name]
        ack = self.command(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)
        assert ack is not None, f"no ack for mode {name}"
        if ack.result == mavlink.MAV_RESULT_ACCEPTED:
            hb = self.recv("HEARTBEAT", cond=lambda m: m.custom_mode == mode)
            assert hb is not None, f"heartbeat never showed {name}"
        return ack.result

    def arm(self, force: bool = False) -> int:
        ack = self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, 2989 if force else 0)
        assert ack is not None
        return ack.result

    def wait_armed(self, armed: bool, timeout: float = 10.0):
        flag = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        return self.recv("HEARTBEAT", timeout, cond=lambda m: bool(m.base_mode & flag) == armed)

    def altitude(self, timeout: float = 5.0) -> float:
        m = self.recv("GLOBAL_POSITION_INT", timeout)
        assert m is not None
        return m.relative_alt / 1000.0

    def wait_altitude(self, target: float, tolerance: float = 0.15, timeout: float = 20.0):
        return self.recv(
            "GLOBAL_POSITION_INT", timeout, cond=lambda m: abs(m.relative_alt / 1000.0 - target) < tolerance
        )

    def takeoff(self, altitude: float = 1.5) -> None:
        """GUIDED, arm, NAV_TAKEOFF to `altitude` m, wait until there."""
        assert self.set_mode("GUIDED") == mavlink.MAV_RESULT_ACCEPTED
        assert self.arm() == mavlink.MAV_RESULT_ACCEPTED
        ack = self.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, altitude)
        assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
        assert self.wait_altitude(altitude) is not None, "never reached takeoff altitude"

    def body_velocity(self, forward: float, yaw_rate_cw: float = 0.0, right: float = 0.0, down: float = 0.0,
                      frame: int = mavlink.MAV_FRAME_BODY_OFFSET_NED, type_mask: int = 1479) -> None:
        """One SET_POSITION_TARGET_LOCAL_NED velocity (+ yaw rate) setpoint, as the companion sends them."""
        self.mav.set_position_target_local_ned_send(
            0, 1, 1, frame, type_mask, 0, 0, 0, forward, right, down, 0, 0, 0, 0, yaw_rate_cw
        )

    def fly_body(self, seconds: float, forward: float, yaw_rate_cw: float = 0.0, hz: float = 10.0) -> None:
        """Streams a body velocity setpoint for `seconds` of wall time."""
        end = time.time() + seconds
        while time.time() < end:
            self.body_velocity(forward, yaw_rate_cw)
            self.recv("HEARTBEAT", timeout=1.0 / hz)  # drains the link while waiting

    def fly_until(self, send, wanted: dict, stop_sending: str, timeout: float = 15.0) -> dict:
        """Reads until one message has been seen for each entry of `wanted` (name: (message type,
        condition)), calling `send()` (a setpoint) before each read until the one named
        `stop_sending` has been seen; returns the messages by name (fails after `timeout` s)."""
        seen = {}
        types = sorted({kind for kind, _ in wanted.values()})
        end = time.time() + timeout
        while len(seen) < len(wanted):
            assert time.time() < end, f"saw only {sorted(seen)}; texts {self.texts}"
            if stop_sending not in seen:
                send()
            m = self.recv(types, timeout=0.1)
            for name, (kind, cond) in wanted.items():
                if m is not None and name not in seen and m.get_type() == kind and cond(m):
                    seen[name] = m
        return seen

    def statustext(self, contains: str, timeout: float = 10.0):
        for t in self.texts:
            if contains.lower() in t.lower():
                return t
        m = self.recv("STATUSTEXT", timeout, cond=lambda m: contains.lower() in m.text.lower())
        return m.text if m is not None else None


def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi
