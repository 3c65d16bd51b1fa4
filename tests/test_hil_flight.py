"""Hardware-in-the-loop style flights: the real `sitl` and the real `companion` as separate processes,
the companion on a serial link made of a socat pty pair on one run and on TCP on another, flown by the
pilot script (scripts/fly.py's `Pilot`): takeoff, GUIDED, autonomous flight, LAND, disarm.

- 250 policy steps on map A with no collision and a real distance flown (needs the shipped
  models/d3qn.onnx; skipped, saying so, until the trainer has delivered it);
- fault tests (with a seeded random network of the shipped interface, since they test the plumbing):
  the depth stream stopped mid-flight → the vehicle stops within a second and holds; the companion
  killed → the vehicle stops after GUID_TIMEOUT; a wrong-shaped model → the companion refuses to start.

Times are simulated (LOCAL_POSITION_NED.time_boot_ms, depth frame timestamps), so a loaded machine
does not change the verdicts.
"""

import math
import os
import shutil
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import fly  # noqa: E402

SHIPPED_MODEL = ROOT / "models/d3qn.onnx"
MAP_A = ROOT / "maps/map_a.toml"
GUID_TIMEOUT_S = 3.0  # the SITL's default, as ArduCopter's


@pytest.fixture(scope="module")
def binaries():
    return fly.cargo_binary("sitl", "sitl"), fly.cargo_binary("companion", "companion")


@pytest.fixture(scope="module")
def fixture_models(tmp_path_factory):
    out = tmp_path_factory.mktemp("models")
    subprocess.run([sys.executable, str(ROOT / "companion/tests/fixtures/make_onnx.py"), str(out)], check=True)
    return out


crossing_time = fly.crossing_time


class DepthRelay:
    """Forwards the SITL's depth datagrams to the companion until `cut()`: a camera cable pulled."""

    def __init__(self, to_port: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.1)
        self.port = self.sock.getsockname()[1]
        self.to = ("127.0.0.1", to_port)
        self.forwarding = True
        self.last_timestamp_us = None
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self._stop.is_set():
            try:
                data, _ = self.sock.recvfrom(70_000)
            except socket.timeout:
                continue
            if self.forwarding:
                self.sock.sendto(data, self.to)
                self.last_timestamp_us = struct.unpack("<Q", data[16:24])[0]

    def cut(self) -> int:
        """Stops forwarding; returns the timestamp (µs, simulated) of the last frame forwarded."""
        self.forwarding = False
        time.sleep(0.05)
        return self.last_timestamp_us

    def close(self):
        self._stop.set()
        self.thread.join(2)
        self.sock.close()


class Flight:
    """SITL + companion + pilot on free ports; `link` is "tcp" or "serial" (socat pty pair)."""

    def __init__(self, out: Path, binaries, model: Path, link: str = "tcp", speedup: float = 2.0,
                 max_steps=None, relay: bool = False):
        sitl_bin, companion_bin = binaries
        self.out = out
        self.socat = None
        gcs = fly.free_port()
        depth = fly.free_port(socket.SOCK_DGRAM)
        self.relay = DepthRelay(depth) if relay else None
        links = [f"tcpin:127.0.0.1:{gcs}"]
        if link == "serial":
            assert shutil.which("socat"), "socat missing: bash scripts/bootstrap.sh"
            a, b = out / "tty-sitl", out / "tty-companion"
            self.socat = subprocess.Popen(["socat", f"pty,raw,echo=0,link={a}", f"pty,raw,echo=0,link={b}"])
            deadline = time.monotonic() + 5
            while not (a.exists() and b.exists()) and time.monotonic() < deadline:
                time.sleep(0.05)
            links.append(f"serial:{a}:921600")
            companion_link = f"serial:{b}:921600"
        else:
            port = fly.free_port()
            links.append(f"tcpin:127.0.0.1:{port}")
            companion_link = f"tcpout:127.0.0.1:{port}"
        depth_out = f"127.0.0.1:{self.relay.port if relay else depth}"
        self.sitl = fly.start_sitl(sitl_bin, out, MAP_A, speedup, 0, links, depth_out)
        self.companion = fly.start_companion(companion_bin, out, model, companion_link, f"127.0.0.1:{depth}",
                                             max_steps)
        self.pilot = fly.Pilot(f"tcp:127.0.0.1:{gcs}")
        # Speeds at 20 Hz, so "stopped within a second" is resolved to 50 ms, not the default 4 Hz.
        self.pilot.command(fly.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, fly.mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
                           50_000)
        self.log = out / "decisions.csv"

    def sim_time(self) -> float:
        """Latest simulated time seen, seconds."""
        return self.pilot.position.time_boot_ms / 1000 if self.pilot.position else float("nan")

    def fly_until_steps(self, steps: int, timeout: float = 60.0):
        return fly.fly_steps(self.pilot, self.log, steps, timeout)

    def speeds_for(self, sim_seconds: float):
        """(time_s, horizontal speed) samples for the next `sim_seconds` of simulated time."""
        end = self.sim_time() + sim_seconds
        samples = []
        deadline = time.monotonic() + 4 * sim_seconds + 5
        while time.monotonic() < deadline:
            m = self.pilot.wait("LOCAL_POSITION_NED", timeout=1.0)
            if m is None:
                continue
            samples.append((m.time_boot_ms / 1000, math.hypot(m.vx, m.vy)))
            if samples[-1][0] >= end:
                break
        return samples

    def close(self):
        self.pilot.close()
        self.companion.stop()
        self.sitl.stop()
        if self.relay:
            self.relay.close()
        if self.socat:
            self.socat.terminate()
            self.socat.wait()


def fly_250_steps(tmp_path: Path, binaries, link: str, speedup: float, timeout: float):
    """The HIL flight: the shipped model flies 250 policy steps on map A with no collision and a
    real distance; returns the decisions and the metres flown."""
    if not SHIPPED_MODEL.exists():
        pytest.skip("models/d3qn.onnx is not shipped yet (the trainer's model)")
    f = Flight(tmp_path, binaries, SHIPPED_MODEL, link=link, speedup=speedup, max_steps=250)
    try:
        f.pilot.takeoff(1.5)
        rows = f.fly_until_steps(250, timeout=timeout)
        assert not f.pilot.collided, [t for t in f.pilot.texts if "collision" in t.lower()]
        assert len(rows) >= 250, f"only {len(rows)} decisions:\n" + "\n".join(f.companion.lines[-10:])
        f.pilot.land()
    finally:
        f.close()
    flown = fly.path_length(sorted(tmp_path.glob("sitl-*.csv"))[-1])
    assert flown > 10.0, f"flew only {flown:.1f} m in 250 steps"
    return rows, flown


@pytest.mark.parametrize("link", ["tcp", "serial"])
def test_flies_250_policy_steps_on_map_a(binaries, tmp_path, link):
    fly_250_steps(tmp_path, binaries, link, speedup=4.0, timeout=120)


@pytest.fixture(scope="module")
def aarch64_companion(tmp_path_factory) -> tuple[Path, Path]:
    """The companion cross-built for aarch64 ($COMPANION_AARCH64_BIN, else scripts/cross-aarch64.sh),
    and a wrapper that runs it under qemu-user, as the onboard computer would run it natively."""
    binary = os.environ.get("COMPANION_AARCH64_BIN")
    if not binary:
        run = subprocess.run(["bash", str(ROOT / "scripts/cross-aarch64.sh")], capture_output=True, text=True)
        if run.returncode == 3:
            pytest.skip("no aarch64 Rust target on this machine: " + run.stderr.strip().splitlines()[-1])
        assert run.returncode == 0, run.stderr
        binary = run.stdout.strip().splitlines()[-1]
    binary = Path(binary)
    header = binary.read_bytes()[:20]
    # ELF, 64-bit, little-endian, e_machine 183 (EM_AARCH64): really the onboard computer's binary.
    assert header[:4] == b"\x7fELF" and header[4] == 2 and header[5] == 1, header
    assert struct.unpack_from("<H", header, 18)[0] == 183, "not an aarch64 binary"
    qemu = shutil.which("qemu-aarch64")
    assert qemu, "qemu-aarch64 missing: scripts/cross-aarch64.sh installs qemu-user"
    wrapper = tmp_path_factory.mktemp("aarch64") / "companion"
    wrapper.write_text(f'#!/bin/sh\nexec {qemu} -L /usr/aarch64-linux-gnu {binary} "$@"\n')
    wrapper.chmod(0o755)
    return binary, wrapper


def percentile(values, q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def test_the_aarch64_companion_flies_250_steps_on_map_a_under_qemu(binaries, aarch64_companion, tmp_path):
    """The onboard build, proven: the aarch64 binary, under qemu-user, flies the HIL flight over the
    pty serial link against the x86 SITL. Prints the binary's size and its decision latency."""
    binary, wrapper = aarch64_companion
    rows, flown = fly_250_steps(tmp_path, (binaries[0], wrapper), "serial", speedup=2.0, timeout=240)
    stripped = tmp_path / "companion-stripped"
    subprocess.run(["aarch64-linux-gnu-strip", "-o", str(stripped), str(binary)], check=True)
    inference = [r["inference_us"] for r in rows]
    decision = [r["frame_to_setpoint_us"] for r in rows]
    print(f"\naarch64 companion {binary.stat().st_size / 1e6:.1f} MB ({stripped.stat().st_size / 1e6:.1f} MB "
          f"stripped), under qemu-user: {len(rows)} decisions, "
          f"{flown:.1f} m; inference median {percentile(inference, 0.5):.0f} us, p99 "
          f"{percentile(inference, 0.99):.0f} us; frame -> setpoint median {percentile(decision, 0.5):.0f} us, "
          f"p99 {percentile(decision, 0.99):.0f} us")


@pytest.mark.parametrize("link", ["tcp", "serial"])
def test_companion_flies_over_the_link(binaries, fixture_models, tmp_path, link):
    """The plumbing, with the fixture network: setpoints over TCP or serial move the vehicle."""
    f = Flight(tmp_path, binaries, fixture_models / "good.onnx", link=link, speedup=2.0, max_steps=25)
    try:
        f.pilot.takeoff(1.5)
        rows = f.fly_until_steps(25, timeout=60)
        assert len(rows) >= 25
        assert not f.pilot.collided
        # The autopilot routes the companion's HEARTBEAT and STATUSTEXT to the ground station.
        assert (1, 191) in f.pilot.heard, f.pilot.heard
        assert "Companion: flying policy" in f.pilot.texts, f.pilot.texts
        f.pilot.land()
    finally:
        f.close()
    assert fly.path_length(sorted(tmp_path.glob("sitl-*.csv"))[-1]) > 2.0


def test_depth_stream_stopped_stops_the_vehicle_within_a_second(binaries, fixture_models, tmp_path):
    # Real time: the companion's frame timeout (0.5 s) is on its own, wall, clock, as on the drone.
    f = Flight(tmp_path, binaries, fixture_models / "good.onnx", speedup=1.0, relay=True)
    try:
        f.pilot.takeoff(1.5)
        f.fly_until_steps(10, timeout=30)
        moving = f.speeds_for(0.3)
        assert max(s for _, s in moving) > 0.3, f"not flying before the fault: {moving}"
        last_frame_s = f.relay.cut() / 1e6
        samples = f.speeds_for(3.0)
        stopped_at = crossing_time(samples, last_frame_s, 0.1)
        assert stopped_at is not None, f"never stopped: {samples}"
        profile = [(round(t - last_frame_s, 2), round(v, 2)) for t, v in samples if t - last_frame_s < 1.5]
        print("speed after the last frame (s, m/s):", profile)
        # 0.5 s frame timeout, then the vehicle's own braking (about 0.45 s from 0.8 m/s in the SITL).
        assert stopped_at - last_frame_s <= 1.0, f"below 0.1 m/s {stopped_at - last_frame_s:.2f} s after: {profile}"
        # And it holds.
        after = [s for t, s in samples if t > stopped_at + 0.5]
        assert after and max(after) < 0.15, after
        assert any("no depth frame" in line for line in f.companion.lines), f.companion.lines[-10:]
        f.pilot.land()
    finally:
        f.close()


def test_companion_killed_vehicle_stops_after_guid_timeout(binaries, fixture_models, tmp_path):
    f = Flight(tmp_path, binaries, fixture_models / "good.onnx", speedup=2.0)
    try:
        f.pilot.takeoff(1.5)
        f.fly_until_steps(10, timeout=30)
        f.speeds_for(0.2)
        killed_s = f.sim_time()
        f.companion.kill()
        samples = f.speeds_for(GUID_TIMEOUT_S + 2.0)
        still_moving = [s for t, s in samples if t < killed_s + GUID_TIMEOUT_S - 0.5]
        assert still_moving and min(still_moving) > 0.2, "stopped before GUID_TIMEOUT: it was not the timeout"
        stopped = [t for t, s in samples if s < 0.1 and t > killed_s]
        assert stopped, f"never stopped after the companion died: {samples[-5:]}"
        assert stopped[0] - killed_s <= GUID_TIMEOUT_S + 1.5
        f.pilot.land()
    finally:
        f.close()


def test_wrong_shaped_model_is_refused_at_start(binaries, fixture_models, tmp_path):
    sitl_bin, companion_bin = binaries
    gcs, comp = fly.free_port(), fly.free_port()
    sitl = fly.start_sitl(sitl_bin, tmp_path, MAP_A, 1.0, 0, [f"tcpin:127.0.0.1:{gcs}", f"tcpin:127.0.0.1:{comp}"],
                          f"127.0.0.1:{fly.free_port(socket.SOCK_DGRAM)}")
    try:
        proc = subprocess.run(
            [str(companion_bin), "--mavlink", f"tcpout:127.0.0.1:{comp}", "--model",
             str(fixture_models / "wrong_input.onnx")],
            capture_output=True, text=True, timeout=30,
        )
        assert proc.returncode == 3, proc.stderr
        assert "refusing to start" in proc.stderr and "input" in proc.stderr and "needs" in proc.stderr, proc.stderr
        assert sitl.alive()
    finally:
        sitl.stop()
