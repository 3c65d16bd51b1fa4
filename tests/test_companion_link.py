"""The real `companion` binary against a scripted autopilot (pymavlink TCP server) and a scripted depth
camera (UDP, the contract's wire format): it commands only an armed, GUIDED, flying vehicle; sends
BODY_NED velocity + yaw-rate setpoints (type_mask 1479; 1031 with the turn's acceleration) at the
policy rate of the frames' own clock;
stops and says why when frames stop or go bad; goes silent when the heartbeat is lost; refuses bad
models with a clear message. The flights against the real SITL are in test_hil_*.py.

The model is a seeded random network with the shipped interface (companion/tests/fixtures/make_onnx.py):
these tests check the plumbing, not the policy.
"""

import os
import socket
import struct
import subprocess
import sys
import threading
import time
import zlib
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import fly  # noqa: E402

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PYTHON = sys.executable
GUIDED = 4
ACTIVE = mavutil.mavlink.MAV_STATE_ACTIVE
STANDBY = mavutil.mavlink.MAV_STATE_STANDBY
ARMED = mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
CUSTOM = mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
BODY_NED = 8
TYPE_MASK_VELOCITY_YAW_RATE = 1479
TYPE_MASK_VELOCITY_ACCEL_YAW_RATE = 1031
FORWARD_SPEEDS = {0.4, 0.8}
YAW_RATES = {-0.5, -0.25, 0.0, 0.25, 0.5}


# ---------------------------------------------------------------- helpers shared with test_hil_*.py


def make_fixture_models(out_dir: Path) -> Path:
    subprocess.run([PYTHON, str(ROOT / "companion/tests/fixtures/make_onnx.py"), str(out_dir)], check=True)
    return out_dir


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


HOST_MONOTONIC_CLOCK = 1  # wire flags bit 0: the timestamp is this computer's CLOCK_MONOTONIC


def encode_depth_frame(counter: int, timestamp_us: int, width: int, height: int, depth_m, flags: int = 0) -> bytes:
    """The contract's wire format (contract/src/wire.rs), written independently of the Rust encoder."""
    header = b"DNDF" + struct.pack("<BBHHBBIQ", 1, 1, width, height, flags, 0, counter, timestamp_us)
    if isinstance(depth_m, (int, float)):
        pixels = struct.pack(f"<{width * height}f", *([float(depth_m)] * (width * height)))
    else:
        pixels = struct.pack(f"<{width * height}f", *depth_m)
    body = header + pixels
    return body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


class DepthCamera:
    """Sends frames of a nearly constant scene to the companion over UDP (one pixel flickers by a
    millimetre, as a live camera's noise does, so the picture is never frozen), stamped on a camera
    clock that steps 1/rate per frame; or, with `host_clock`, on this computer's CLOCK_MONOTONIC
    minus `age_s` (a camera driver beside the companion, its frames `age_s` old)."""

    def __init__(self, port: int, rate_hz: float = 15.0, speedup: float = 1.0, width: int = 64, height: int = 48,
                 host_clock: bool = False):
        self.addr = ("127.0.0.1", port)
        self.rate_hz, self.speedup = rate_hz, speedup
        self.width, self.height = width, height
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.counter = 0
        self.timestamp_us = 1_000_000
        self.host_clock, self.age_s = host_clock, 0.0
        self.depth = (3.0 + (__import__("numpy").arange(width * height) % 37) * 0.1).tolist()
        self.flicker = True

    def send(self, frames: int) -> None:
        """Sends `frames` frames, 1/rate apart in camera time and 1/(rate*speedup) apart in wall time."""
        for _ in range(frames):
            depth = list(self.depth)
            if self.flicker:
                depth[0] += 0.001 * (self.counter % 7)
            flags = 0
            if self.host_clock:
                flags = HOST_MONOTONIC_CLOCK
                self.timestamp_us = int((time.monotonic() - self.age_s) * 1e6)
            self.sock.sendto(encode_depth_frame(self.counter, self.timestamp_us, self.width, self.height, depth, flags),
                             self.addr)
            self.counter += 1
            self.timestamp_us += int(round(1e6 / self.rate_hz))
            time.sleep(1.0 / (self.rate_hz * self.speedup))

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.addr)


class FakeAutopilot:
    """A pymavlink TCP server standing in for ArduCopter: heartbeats at 2 Hz with a settable state,
    and a record of everything the companion sends."""

    def __init__(self, port: int, scheme: str = "tcpin"):
        self.conn = mavutil.mavlink_connection(f"{scheme}:127.0.0.1:{port}", source_system=1, source_component=1)
        self.scheme = scheme
        self.armed, self.mode, self.status = False, 0, STANDBY
        self.beating = True
        self.landed_state = None  # MAV_LANDED_STATE_* to send in EXTENDED_SYS_STATE, or None for none
        self.received = []  # (wall time, message)
        self.lock = threading.Lock()
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def set(self, armed: bool, mode: int, status: int) -> None:
        self.armed, self.mode, self.status = armed, mode, status

    def ready(self) -> None:
        self.set(True, GUIDED, ACTIVE)

    def _run(self) -> None:
        next_beat = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if self.beating and now >= next_beat and self._peer_known():
                base = CUSTOM | (ARMED | mavutil.mavlink.MAV_MODE_FLAG_GUIDED_ENABLED if self.armed else 0)
                self.conn.mav.heartbeat_send(
                    mavutil.mavlink.MAV_TYPE_QUADROTOR, mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, base, self.mode, self.status
                )
                if self.landed_state is not None:
                    self.conn.mav.extended_sys_state_send(0, self.landed_state)
                next_beat = now + 0.5
            msg = self.conn.recv_match(blocking=True, timeout=0.05)
            if msg is not None and msg.get_type() != "BAD_DATA":
                with self.lock:
                    self.received.append((time.monotonic(), msg))

    def _peer_known(self) -> bool:
        if self.scheme == "tcpin":
            return self.conn.port is not None
        if self.scheme == "udpin":
            # pymavlink's udpin answers the clients it has heard from.
            return bool(getattr(self.conn, "clients", None)) or self.conn.last_address is not None
        return True

    def messages(self, kind: str, since: float = 0.0):
        with self.lock:
            return [m for t, m in self.received if t >= since and m.get_type() == kind]

    def wait_for(self, kind: str, predicate=lambda m: True, since: float = 0.0, timeout: float = 5.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for m in self.messages(kind, since):
                if predicate(m):
                    return m
            time.sleep(0.02)
        return None

    def close(self) -> None:
        self._stop.set()
        self.thread.join(timeout=2)
        self.conn.close()


def is_stop(sp) -> bool:
    return sp.vx == 0 and sp.vy == 0 and sp.vz == 0 and sp.yaw_rate == 0


def start_companion(binary: Path, *args: str, log: Path) -> subprocess.Popen:
    return subprocess.Popen([str(binary), *args], stdout=subprocess.DEVNULL, stderr=open(log, "w"), cwd=ROOT)


def stop_process(proc: subprocess.Popen) -> int:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


# ---------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def companion_bin() -> Path:
    return fly.cargo_binary("companion", "companion", release=False)


@pytest.fixture(scope="module")
def models(tmp_path_factory) -> Path:
    return make_fixture_models(tmp_path_factory.mktemp("models"))


@pytest.fixture
def rig(companion_bin, models, tmp_path):
    """A companion connected to a fake autopilot and a camera, with its decision log and stderr."""
    ap_port, depth_port = free_port(), free_port(socket.SOCK_DGRAM)
    autopilot = FakeAutopilot(ap_port)
    camera = DepthCamera(depth_port)
    decisions = tmp_path / "decisions.csv"
    stderr = tmp_path / "companion.log"
    proc = start_companion(
        companion_bin,
        "--mavlink", f"tcpout:127.0.0.1:{ap_port}",
        "--depth-listen", f"127.0.0.1:{depth_port}",
        "--model", str(models / "good.onnx"),
        "--decision-log", str(decisions),
        "--status-interval-s", "1",
        # The fake camera's clock is not the fake autopilot's: frame age is tested on its own below.
        "--max-frame-age-s", "0",
        log=stderr,
    )
    assert autopilot.wait_for("HEARTBEAT", lambda m: m.type == mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER, timeout=10), (
        "no companion heartbeat: " + stderr.read_text()
    )
    yield autopilot, camera, proc, decisions, stderr
    stop_process(proc)
    autopilot.close()


# ---------------------------------------------------------------- tests


def test_heartbeat_is_an_onboard_controller_at_1hz(rig):
    autopilot, _, _, _, _ = rig
    t0 = time.monotonic()
    time.sleep(3.2)
    beats = [m for m in autopilot.messages("HEARTBEAT", t0) if m.type == mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER]
    assert 2 <= len(beats) <= 4, f"{len(beats)} heartbeats in 3.2 s"
    assert beats[0].get_srcComponent() == 191
    assert beats[0].autopilot == mavutil.mavlink.MAV_AUTOPILOT_INVALID


def test_silent_unless_armed_guided_and_flying(rig):
    autopilot, camera, _, _, _ = rig
    for state in [(False, GUIDED, STANDBY), (True, GUIDED, STANDBY), (True, 5, ACTIVE)]:
        autopilot.set(*state)
        t0 = time.monotonic()
        camera.send(15)
        assert autopilot.messages("SET_POSITION_TARGET_LOCAL_NED", t0) == [], f"commanded in state {state}"


def test_waits_for_the_takeoff_to_finish(rig):
    """Armed, GUIDED and ACTIVE during a takeoff too: EXTENDED_SYS_STATE says when it is done."""
    autopilot, camera, _, _, _ = rig
    request = autopilot.wait_for(
        "COMMAND_LONG", lambda m: m.command == mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL and int(m.param1) == 245
    )
    assert request is not None, "companion did not ask for EXTENDED_SYS_STATE"
    autopilot.landed_state = mavutil.mavlink.MAV_LANDED_STATE_TAKEOFF
    autopilot.ready()
    time.sleep(0.8)
    t0 = time.monotonic()
    camera.send(15)
    assert autopilot.messages("SET_POSITION_TARGET_LOCAL_NED", t0) == [], "commanded during the takeoff"
    autopilot.landed_state = mavutil.mavlink.MAV_LANDED_STATE_IN_AIR
    time.sleep(0.8)
    t1 = time.monotonic()
    camera.send(15)
    assert any(not is_stop(m) for m in autopilot.messages("SET_POSITION_TARGET_LOCAL_NED", t1))


def test_flies_body_ned_velocity_and_yaw_rate_at_the_policy_rate(rig):
    autopilot, camera, _, decisions, _ = rig
    autopilot.ready()
    camera.send(3)  # a live stream before the handover
    time.sleep(1.0)
    t0 = time.monotonic()
    camera.send(45)  # 3 s of a 15 Hz camera: 15 decisions at 5 Hz
    time.sleep(0.3)
    setpoints = [m for m in autopilot.messages("SET_POSITION_TARGET_LOCAL_NED", t0) if not is_stop(m)]
    assert 14 <= len(setpoints) <= 16, f"{len(setpoints)} decisions for 45 frames at 15 Hz"
    for sp in setpoints:
        assert sp.coordinate_frame == BODY_NED
        assert (sp.target_system, sp.target_component) == (1, 1)
        assert round(sp.vx, 3) in FORWARD_SPEEDS and sp.vy == 0 and sp.vz == 0
        assert round(sp.yaw_rate, 3) in YAW_RATES
        # A turn carries its centripetal acceleration (clockwise rate x forward speed, to the
        # right); straight on, the velocity alone.
        if sp.yaw_rate == 0:
            assert sp.type_mask == TYPE_MASK_VELOCITY_YAW_RATE
        else:
            assert sp.type_mask == TYPE_MASK_VELOCITY_ACCEL_YAW_RATE
            assert abs(sp.afy - sp.yaw_rate * sp.vx) < 1e-6 and sp.afx == 0 and sp.afz == 0
    assert autopilot.wait_for("STATUSTEXT", lambda m: "flying policy" in m.text)
    rows = decisions.read_text().splitlines()
    assert rows[0].startswith("wall_s,frame_timestamp_us,frame_counter,action")
    assert len(rows) - 1 >= len(setpoints)


def test_paced_by_frame_time_not_wall_time(rig):
    """A simulator at 4x sends the same frames four times as fast: the same decisions per frame."""
    autopilot, camera, _, _, _ = rig
    autopilot.ready()
    camera.speedup = 4.0
    camera.send(3)
    time.sleep(0.5)
    t0 = time.monotonic()
    camera.send(60)  # 4 s of camera time in 1 s of wall time: 20 decisions
    time.sleep(0.3)
    setpoints = [m for m in autopilot.messages("SET_POSITION_TARGET_LOCAL_NED", t0) if not is_stop(m)]
    assert 19 <= len(setpoints) <= 21, f"{len(setpoints)} decisions for 60 frames at 15 Hz camera time"


def test_frames_stopping_commands_a_stop_then_fresh_frames_resume(rig):
    autopilot, camera, _, _, _ = rig
    autopilot.ready()
    camera.send(15)
    t_last = time.monotonic()
    stop = autopilot.wait_for("SET_POSITION_TARGET_LOCAL_NED", is_stop, since=t_last, timeout=3)
    assert stop is not None, "no stop after the frames stopped"
    text = autopilot.wait_for("STATUSTEXT", lambda m: "no depth frame" in m.text, since=t_last)
    assert text is not None and text.severity == mavutil.mavlink.MAV_SEVERITY_WARNING
    # It keeps holding, at the policy rate, while nothing arrives.
    time.sleep(1.0)
    stops = [m for m in autopilot.messages("SET_POSITION_TARGET_LOCAL_NED", t_last) if is_stop(m)]
    assert len(stops) >= 4
    t_resume = time.monotonic()
    camera.send(15)
    assert autopilot.wait_for("STATUSTEXT", lambda m: "flying policy" in m.text, since=t_resume)
    assert any(not is_stop(m) for m in autopilot.messages("SET_POSITION_TARGET_LOCAL_NED", t_resume))


def test_bad_frames_are_dropped_and_stop_the_vehicle(rig):
    autopilot, camera, _, _, stderr = rig
    autopilot.ready()
    camera.send(10)
    good = encode_depth_frame(10_000, 99_000_000, 64, 48, 2.0)
    t0 = time.monotonic()
    damaged = bytearray(good)
    damaged[100] ^= 0xFF
    camera.send_raw(bytes(damaged))
    assert autopilot.wait_for("STATUSTEXT", lambda m: "bad depth frame (checksum)" in m.text, since=t0)
    assert autopilot.wait_for("SET_POSITION_TARGET_LOCAL_NED", is_stop, since=t0, timeout=2)
    t1 = time.monotonic()
    camera.send_raw(good[: len(good) // 2])  # a partial datagram
    assert autopilot.wait_for("STATUSTEXT", lambda m: "truncated" in m.text, since=t1)
    # A replayed old frame is not fresh: it does not resume flight.
    t2 = time.monotonic()
    camera.send_raw(encode_depth_frame(0, 1_000_000, 64, 48, 2.0))
    assert autopilot.wait_for("STATUSTEXT", lambda m: "stale" in m.text, since=t2)
    time.sleep(0.3)
    assert all(is_stop(m) for m in autopilot.messages("SET_POSITION_TARGET_LOCAL_NED", t0))


def test_heartbeat_lost_means_silence(rig):
    autopilot, camera, _, _, _ = rig
    autopilot.ready()
    camera.send(10)
    autopilot.beating = False
    t0 = time.monotonic()
    threading.Thread(target=camera.send, args=(75,), daemon=True).start()  # frames keep coming for 5 s
    assert autopilot.wait_for("STATUSTEXT", lambda m: "heartbeat lost" in m.text, since=t0, timeout=6)
    t_lost = time.monotonic()
    time.sleep(1.5)
    assert autopilot.messages("SET_POSITION_TARGET_LOCAL_NED", t_lost) == []


@pytest.mark.parametrize(
    "model, needle",
    [("wrong_input.onnx", "input"), ("wrong_output.onnx", "output"), ("missing.onnx", "not found")],
)
def test_bad_model_is_refused_before_connecting(companion_bin, models, tmp_path, model, needle):
    proc = subprocess.run(
        [str(companion_bin), "--model", str(models / model), "--mavlink", f"tcpout:127.0.0.1:{free_port()}"],
        capture_output=True, text=True, timeout=30,
    )
    assert proc.returncode == 3, proc.stderr
    assert "refusing to start" in proc.stderr and needle in proc.stderr, proc.stderr
    assert "panicked" not in proc.stderr


def test_bad_settings_are_refused(companion_bin, tmp_path):
    cfg = tmp_path / "companion.toml"
    cfg.write_text('mavlink = "serial:/dev/ttyAMA0"\n')
    proc = subprocess.run([str(companion_bin), "--config", str(cfg)], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2 and "baud" in proc.stderr, proc.stderr


@pytest.mark.parametrize("autopilot_scheme, companion_scheme", [("udpin", "udpout"), ("udpout", "udpin")])
def test_udp_links_both_ways(companion_bin, models, tmp_path, autopilot_scheme, companion_scheme):
    """udpout to an autopilot that listens, and udpin answering an autopilot that sends first."""
    port, depth_port = free_port(socket.SOCK_DGRAM), free_port(socket.SOCK_DGRAM)
    autopilot = FakeAutopilot(port, autopilot_scheme)
    proc = start_companion(
        companion_bin, "--mavlink", f"{companion_scheme}:127.0.0.1:{port}", "--depth-listen",
        f"127.0.0.1:{depth_port}", "--model", str(models / "good.onnx"), "--max-frame-age-s", "0",
        log=tmp_path / "companion.log",
    )
    try:
        assert autopilot.wait_for("HEARTBEAT", lambda m: m.type == mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                                  timeout=10), (tmp_path / "companion.log").read_text()
        autopilot.ready()
        camera = DepthCamera(depth_port)
        camera.send(3)
        time.sleep(1.0)
        t0 = time.monotonic()
        camera.send(15)
        time.sleep(0.3)
        assert any(not is_stop(m) for m in autopilot.messages("SET_POSITION_TARGET_LOCAL_NED", t0))
    finally:
        stop_process(proc)
        autopilot.close()


def test_recorded_flight_replays_to_the_same_decisions(companion_bin, models, tmp_path):
    """--record-depth keeps the input; --replay plays it back (here 4x faster): same frames, same
    decisions, same Q-values."""

    def fly(extra, send_frames: bool, name: str):
        ap_port, depth_port = free_port(), free_port(socket.SOCK_DGRAM)
        autopilot = FakeAutopilot(ap_port)
        autopilot.ready()
        log = tmp_path / f"{name}.csv"
        args = ["--mavlink", f"tcpout:127.0.0.1:{ap_port}", "--model", str(models / "good.onnx"),
                "--decision-log", str(log), "--max-frame-age-s", "0", *extra]
        if send_frames:
            args += ["--depth-listen", f"127.0.0.1:{depth_port}"]
        proc = start_companion(companion_bin, *args, log=tmp_path / f"{name}.log")
        try:
            assert autopilot.wait_for("HEARTBEAT", lambda m: m.type == mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER, timeout=10)
            time.sleep(1.0)  # the vehicle's heartbeat reaches the companion
            if send_frames:
                DepthCamera(depth_port).send(45)
            else:
                deadline = time.monotonic() + 10
                while time.monotonic() < deadline and "replay finished" not in (tmp_path / f"{name}.log").read_text():
                    time.sleep(0.1)
            time.sleep(0.3)
        finally:
            stop_process(proc)
            autopilot.close()
        rows = [line.split(",") for line in log.read_text().splitlines()[1:]]
        return [(r[1], r[3], r[6:16]) for r in rows]  # timestamp, action, Q-values

    recording = tmp_path / "depth.dndf"
    live = fly(["--record-depth", str(recording)], True, "live")
    replayed = fly(["--replay", str(recording), "--replay-speed", "4"], False, "replay")
    assert 14 <= len(live) <= 16
    assert replayed == live


class StallingAutopilot:
    """A raw TCP "autopilot" (armed, GUIDED, ACTIVE heartbeats at 2 Hz on every connection) whose first
    connection can stop reading while it keeps sending: a peer that hangs. SO_RCVBUF is set to the
    minimum on the listening socket (inherited by accepted ones; Linux makes it 2304 bytes), so the
    hung peer's kernel stops acknowledging after ~1 kB, about 3 s of the companion's traffic."""

    def __init__(self, port: int):
        self.listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1024)
        self.listener.bind(("127.0.0.1", port))
        self.listener.listen(4)
        self.listener.settimeout(0.1)
        self.accepted = []  # wall time of each accept
        self.received = []  # (wall time, connection index, message)
        self.stalled = threading.Event()  # connection 0 stops reading
        self.lock = threading.Lock()
        self._stop = threading.Event()
        self.threads = [threading.Thread(target=self._accept, daemon=True)]
        self.threads[0].start()

    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self.listener.accept()
            except socket.timeout:
                continue
            with self.lock:
                index = len(self.accepted)
                self.accepted.append(time.monotonic())
            for target in (self._beat, self._read):
                t = threading.Thread(target=target, args=(conn, index), daemon=True)
                t.start()
                self.threads.append(t)

    def _beat(self, conn: socket.socket, index: int) -> None:
        mav = mavutil.mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        base = CUSTOM | ARMED | mavutil.mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
        while not self._stop.is_set():
            beat = mav.heartbeat_encode(
                mavutil.mavlink.MAV_TYPE_QUADROTOR, mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, base, GUIDED, ACTIVE
            )
            try:
                conn.sendall(beat.pack(mav))
            except OSError:
                return  # reset by the companion
            time.sleep(0.5)

    def _read(self, conn: socket.socket, index: int) -> None:
        parser = mavutil.mavlink.MAVLink(None)
        parser.robust_parsing = True
        conn.settimeout(0.05)
        while not self._stop.is_set():
            if index == 0 and self.stalled.is_set():
                time.sleep(0.05)  # hung: reads nothing, the kernel buffers fill
                continue
            try:
                data = conn.recv(4096)
            except socket.timeout:
                continue
            except OSError:
                return
            if not data:
                return
            now = time.monotonic()
            for msg in parser.parse_buffer(data) or []:
                if msg.get_type() != "BAD_DATA":
                    with self.lock:
                        self.received.append((now, index, msg))

    def messages(self, kind: str, connection: int, since: float = 0.0):
        with self.lock:
            return [m for t, i, m in self.received if i == connection and t >= since and m.get_type() == kind]

    def wait_for(self, kind: str, connection: int, predicate=lambda m: True, timeout: float = 5.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(predicate(m) for m in self.messages(kind, connection)):
                return True
            time.sleep(0.02)
        return False

    def close(self) -> None:
        self._stop.set()
        for t in self.threads:
            t.join(timeout=2)
        self.listener.close()


def test_a_peer_that_stops_reading_blocks_nothing_and_is_reconnected(companion_bin, models, tmp_path):
    """No write blocks the control loop: a TCP autopilot that hangs (keeps sending heartbeats, stops
    reading) leaves the loop deciding at 5 Hz; the companion gives the connection up within seconds
    (not after its buffers fill, minutes at setpoint rates), reconnects, and sends again. The time to
    reconnect is the hung peer's own receive buffer filling (~3 s here: those bytes are acknowledged,
    the companion cannot tell), the 1 s stall limit and the 0.5 s reconnect delay."""
    ap_port, depth_port = free_port(), free_port(socket.SOCK_DGRAM)
    autopilot = StallingAutopilot(ap_port)
    camera = DepthCamera(depth_port)
    decisions, stderr = tmp_path / "decisions.csv", tmp_path / "companion.log"
    args = ["--mavlink", f"tcpout:127.0.0.1:{ap_port}", "--depth-listen", f"127.0.0.1:{depth_port}",
            "--model", str(models / "good.onnx"), "--decision-log", str(decisions), "--status-interval-s", "1"]
    help_text = subprocess.run([str(companion_bin), "--help"], capture_output=True, text=True, timeout=30).stdout
    if "--max-frame-age-s" in help_text:
        args += ["--max-frame-age-s", "0"]  # the scripted camera's clock is not the autopilot's
    proc = start_companion(companion_bin, *args, log=stderr)
    streaming = threading.Event()

    def stream() -> None:
        while not streaming.is_set():
            camera.depth[0] = 3.0 + (camera.counter % 7) * 0.1  # a live scene, not a frozen camera
            camera.send(1)

    camera_thread = threading.Thread(target=stream, daemon=True)
    try:
        is_onboard = lambda m: m.type == mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER  # noqa: E731
        assert autopilot.wait_for("HEARTBEAT", 0, is_onboard, timeout=10), stderr.read_text()
        camera_thread.start()
        assert autopilot.wait_for("SET_POSITION_TARGET_LOCAL_NED", 0, lambda m: not is_stop(m), timeout=5), (
            "not flying before the stall: " + stderr.read_text()
        )

        rows_before = len(decisions.read_text().splitlines()) - 1
        t_stall = time.monotonic()
        autopilot.stalled.set()
        deadline = t_stall + 8
        while len(autopilot.accepted) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert len(autopilot.accepted) >= 2, "no reconnection after the stall: " + stderr.read_text()
        reconnect_s = autopilot.accepted[1] - t_stall
        assert reconnect_s < 8, f"reconnected {reconnect_s:.1f} s after the stall"

        time.sleep(max(0.0, t_stall + 4.0 - time.monotonic()))
        rows = [line.split(",") for line in decisions.read_text().splitlines()[1:]]
        during = [float(r[0]) for r in rows[max(0, rows_before - 1):]]
        assert len(during) - 1 >= 15, f"{len(during) - 1} decisions in the 4 s after the stall"
        gaps = [b - a for a, b in zip(during, during[1:])]
        assert max(gaps) < 0.6, f"the loop stalled: {max(gaps):.2f} s between decisions"

        assert autopilot.wait_for("HEARTBEAT", 1, is_onboard, timeout=3), "no heartbeat on the new connection"
        assert autopilot.wait_for("SET_POSITION_TARGET_LOCAL_NED", 1, lambda m: not is_stop(m), timeout=3), (
            "no setpoints on the new connection: " + stderr.read_text()
        )
    finally:
        streaming.set()
        if camera_thread.is_alive():
            camera_thread.join(timeout=2)
        code = stop_process(proc)
        autopilot.close()
    log = stderr.read_text()
    assert code == 0, log
    assert "peer stopped reading" in log, log
    summary = [line for line in log.splitlines() if line.startswith("companion: link: sent")]
    assert summary and " 0 connections broken" not in summary[-1], log
    print(f"reconnected {reconnect_s:.2f} s after the stall; {summary[-1]}")


# ---------------------------------------------------------------- depth checks (issue 11)


def policy_setpoints(autopilot, since: float):
    return [m for m in autopilot.messages("SET_POSITION_TARGET_LOCAL_NED", since) if not is_stop(m)]


@pytest.mark.parametrize("blind", ["covered lens", "one side blind"])
def test_a_blinded_camera_holds_and_resumes_only_after_a_run_of_good_frames(rig, blind):
    autopilot, camera, _, _, _ = rig
    autopilot.ready()
    camera.send(15)
    assert autopilot.wait_for("STATUSTEXT", lambda m: "flying policy" in m.text)
    scene = list(camera.depth)
    if blind == "covered lens":
        camera.depth = [0.0] * len(scene)  # what a RealSense sends with a hand over it
    else:
        # The 20 left columns (31% of the frame, more than the 19-column body band) have no data.
        camera.depth = [float("nan") if i % camera.width < 20 else d for i, d in enumerate(scene)]
    t0 = time.monotonic()
    camera.send(6)
    text = autopilot.wait_for("STATUSTEXT", lambda m: "depth blind" in m.text, since=t0)
    assert text is not None and text.severity == mavutil.mavlink.MAV_SEVERITY_WARNING
    assert ("blind 100% band 100%" if blind == "covered lens" else "blind 31% band 100%") in text.text, text.text
    assert autopilot.wait_for("SET_POSITION_TARGET_LOCAL_NED", is_stop, since=t0, timeout=2)
    # Two good frames are not a run: still holding.
    camera.depth = scene
    camera.send(2)
    time.sleep(0.3)
    t_hold = time.monotonic()
    assert autopilot.wait_for("SET_POSITION_TARGET_LOCAL_NED", is_stop, since=t_hold, timeout=2)
    assert not policy_setpoints(autopilot, t0 + 0.2), "flew on between bad frames"
    t_resume = time.monotonic()
    camera.send(15)
    assert autopilot.wait_for("STATUSTEXT", lambda m: "flying policy" in m.text, since=t_resume)
    assert policy_setpoints(autopilot, t_resume)


def test_a_frozen_camera_holds_until_the_picture_changes(rig):
    autopilot, camera, _, _, _ = rig
    autopilot.ready()
    camera.send(15)
    assert autopilot.wait_for("STATUSTEXT", lambda m: "flying policy" in m.text)
    camera.flicker = False  # a hung driver: the same pixels, new counters and timestamps
    t0 = time.monotonic()
    camera.send(10)
    text = autopilot.wait_for("STATUSTEXT", lambda m: "depth frozen" in m.text, since=t0)
    assert text is not None, "a frozen picture was flown on"
    assert autopilot.wait_for("SET_POSITION_TARGET_LOCAL_NED", is_stop, since=t0, timeout=2)
    t_frozen = time.monotonic()
    camera.send(10)
    assert not policy_setpoints(autopilot, t_frozen), "resumed on the frozen picture"
    camera.flicker = True
    t_resume = time.monotonic()
    camera.send(15)
    assert autopilot.wait_for("STATUSTEXT", lambda m: "flying policy" in m.text, since=t_resume)


def start_aged_companion(companion_bin, models, tmp_path, ap_port, depth_port):
    """A companion with the default frame-age check (0.25 s), unlike the rig's."""
    return start_companion(
        companion_bin,
        "--mavlink", f"tcpout:127.0.0.1:{ap_port}", "--depth-listen", f"127.0.0.1:{depth_port}",
        "--model", str(models / "good.onnx"), "--decision-log", str(tmp_path / "decisions.csv"),
        log=tmp_path / "companion.log",
    )


def test_frames_older_than_the_limit_hold_and_latency_is_logged_from_capture(companion_bin, models, tmp_path):
    ap_port, depth_port = free_port(), free_port(socket.SOCK_DGRAM)
    autopilot = FakeAutopilot(ap_port)
    proc = start_aged_companion(companion_bin, models, tmp_path, ap_port, depth_port)
    try:
        assert autopilot.wait_for("HEARTBEAT", lambda m: m.type == mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                                  timeout=10), (tmp_path / "companion.log").read_text()
        autopilot.ready()
        camera = DepthCamera(depth_port, host_clock=True)  # a camera driver beside the companion
        camera.age_s = 0.05
        camera.send(15)
        assert autopilot.wait_for("STATUSTEXT", lambda m: "flying policy" in m.text)
        camera.age_s = 0.4  # frames that sat in a buffer
        t0 = time.monotonic()
        camera.send(12)  # the first 0.35 s of them are not newer than the last fresh one: "stale"
        text = autopilot.wait_for("STATUSTEXT", lambda m: "ms old" in m.text, since=t0)
        assert text is not None, "old frames were flown on"
        age_ms = int(text.text.split("frame ")[1].split(" ms")[0])
        assert 390 <= age_ms <= 500, text.text
        assert not policy_setpoints(autopilot, t0 + 0.2)
        camera.age_s = 0.05
        t_resume = time.monotonic()
        camera.send(15)
        assert autopilot.wait_for("STATUSTEXT", lambda m: "flying policy" in m.text, since=t_resume)
    finally:
        stop_process(proc)
        autopilot.close()
    rows = fly.decisions(tmp_path / "decisions.csv")
    latencies = [r["capture_to_setpoint_us"] for r in rows]
    assert latencies and all(50_000 <= us < 150_000 for us in latencies), latencies


def test_frames_on_the_autopilot_clock_hold_until_it_answers_timesync(companion_bin, models, tmp_path):
    ap_port, depth_port = free_port(), free_port(socket.SOCK_DGRAM)
    autopilot = FakeAutopilot(ap_port)  # never answers TIMESYNC
    proc = start_aged_companion(companion_bin, models, tmp_path, ap_port, depth_port)
    try:
        assert autopilot.wait_for("HEARTBEAT", lambda m: m.type == mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                                  timeout=10)
        autopilot.ready()
        camera = DepthCamera(depth_port)
        t0 = time.monotonic()
        camera.send(20)
        assert autopilot.wait_for("STATUSTEXT", lambda m: "time sync" in m.text, since=t0)
        assert autopilot.wait_for("TIMESYNC", lambda m: m.tc1 == 0 and m.ts1 > 0, since=t0), "no TIMESYNC request"
        assert not policy_setpoints(autopilot, t0)
    finally:
        stop_process(proc)
        autopilot.close()
