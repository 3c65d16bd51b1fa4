"""Bounded inputs under load (issue 12, docs/sitl-mavlink.md "Bounded inputs"): one TCP client
floods the SITL with 50,000 messages a second for 10 s and never reads, while a second flies
GUIDED yaw-rate setpoints and a third only reads telemetry. The flown vehicle must keep its
speed-up within 5 % and obey its setpoints, the reader must keep its telemetry rate, and the
SITL's memory must stay bounded; the flood must really have been served (its expensive requests
rate-limited, its unread replies dropped). Loopback only; about 40 s of wall time.

`pytest -s tests/test_flood.py` prints the table docs/sitl-mavlink.md quotes.
"""

from __future__ import annotations

import multiprocessing
import socket
import statistics
import threading
import time
from pathlib import Path

from helpers.sitl import SitlProcess, Vehicle, free_port, mavlink

FLOOD_HZ = 50_000
FLOOD_S = 10.0
BASELINE_S = 8.0
SPEEDUP = 2.0
CAMERA_HZ = 15.0  # depth frames per simulated second (contract CAMERA)
YAW_RATE = 0.3  # rad/s, clockwise: the flown vehicle turns on the spot, far from every wall


def flood_blob(frames: int) -> tuple[bytes, int]:
    """`frames` MAVLink 2 frames of the mix a hostile or broken client sends, and garbage between
    them: cheap ones, the two rate-limited requests, commands whose ACKs it never reads, and a
    setpoint for a system that is not there."""
    mav = mavlink.MAVLink(None, srcSystem=254, srcComponent=1)
    kinds = [
        mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3),
        mavlink.MAVLink_param_request_list_message(1, 1),
        mavlink.MAVLink_mission_request_list_message(1, 1, 0),
        mavlink.MAVLink_command_long_message(1, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0),
        mavlink.MAVLink_command_long_message(1, 1, 31999, 0, 0, 0, 0, 0, 0, 0, 0),
        mavlink.MAVLink_param_request_read_message(1, 1, b"", 0),
        mavlink.MAVLink_set_position_target_local_ned_message(
            0, 99, 1, mavlink.MAV_FRAME_BODY_OFFSET_NED, 1479, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0),
    ]
    out = bytearray()
    for i in range(frames):
        out += kinds[i % len(kinds)].pack(mav)
        if i % 50 == 49:
            out += b"\xfd\x05 not a frame \xfe"
    return bytes(out), frames


def flooder(port: int, hz: int, seconds: float, result) -> None:
    """In its own process (the GIL must not slow the measuring clients): sends `hz` frames a second
    in 10 ms batches for `seconds`, never reads; reports the frames sent and the wall time taken."""
    batch, per_batch = flood_blob(hz // 100)
    sock = socket.create_connection(("127.0.0.1", port))
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    sent, start = 0, time.monotonic()
    next_at = start
    while time.monotonic() - start < seconds:
        sock.sendall(batch)
        sent += per_batch
        next_at += 0.01
        delay = next_at - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    result.put((sent, time.monotonic() - start))
    sock.close()


def rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError("no VmRSS")


class Window:
    """What one client sees over a stretch of wall time: its ATTITUDE messages' simulated clock
    against the wall, and their yaw rate."""

    def __init__(self) -> None:
        self.samples: list[tuple[float, float]] = []  # (wall s, time_boot s)
        self.yaw_rates: list[float] = []

    def add(self, m) -> None:
        self.samples.append((time.monotonic(), m.time_boot_ms / 1000.0))
        self.yaw_rates.append(m.yawspeed)

    def speedup(self) -> float:
        """Simulated seconds per wall second: least squares over the window."""
        (w0, s0), n = self.samples[0], len(self.samples)
        xs = [w - w0 for w, _ in self.samples]
        ys = [s - s0 for _, s in self.samples]
        mx, my = sum(xs) / n, sum(ys) / n
        return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)

    def rate_hz(self) -> float:
        return (len(self.samples) - 1) / (self.samples[-1][0] - self.samples[0][0])


def watch(vehicle: Vehicle, seconds: float, setpoint=None) -> Window:
    """ATTITUDE on `vehicle`'s link for `seconds` of wall time, from what arrives after the call
    (what waited in the socket is read first and dropped); sends `setpoint()` at 10 Hz."""
    while vehicle.conn.recv_match(blocking=False) is not None:
        pass
    window, end, next_setpoint = Window(), time.monotonic() + seconds, 0.0
    while (now := time.monotonic()) < end:
        if setpoint is not None and now >= next_setpoint:
            setpoint()
            next_setpoint = now + 0.1
        m = vehicle.conn.recv_match(type="ATTITUDE", blocking=True, timeout=0.05)
        if m is not None and (m.get_srcSystem(), m.get_srcComponent()) == (1, 1):
            window.add(m)
    return window


def test_a_flood_on_one_link_leaves_the_others_flying(sitl_bin, tmp_path):
    sitl = SitlProcess.start(sitl_bin, tmp_path, speedup=SPEEDUP)
    pilot = reader = None
    depth = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        pilot = Vehicle(f"tcp:127.0.0.1:{sitl.tcp_port}")
        reader = Vehicle(f"tcp:127.0.0.1:{sitl.tcp_port}")
        pilot.takeoff(1.5)

        def spin() -> None:
            pilot.body_velocity(0.0, YAW_RATE)

        depth.bind(("127.0.0.1", sitl.depth_port))
        depth.settimeout(0.05)

        def depth_speedup(seconds: float) -> float:
            """The vehicle loop's own pace: depth frames (CAMERA_HZ simulated) per wall second,
            counting from the first one sent after the call."""
            depth.setblocking(False)
            try:
                while depth.recv(65_536):
                    pass
            except BlockingIOError:
                pass
            depth.settimeout(0.05)
            frames, end = 0, time.monotonic() + seconds
            while time.monotonic() < end:
                try:
                    depth.recv(65_536)
                    frames += 1
                except socket.timeout:
                    pass
            return frames / seconds / CAMERA_HZ

        # The reader and the depth counter watch in threads of their own while the pilot flies
        # and watches its link.
        def both(seconds: float) -> tuple[Window, Window, float]:
            seen: dict[str, object] = {}
            threads = [
                threading.Thread(target=lambda: seen.setdefault("reader", watch(reader, seconds))),
                threading.Thread(target=lambda: seen.setdefault("depth", depth_speedup(seconds))),
            ]
            for t in threads:
                t.start()
            flown = watch(pilot, seconds, spin)
            for t in threads:
                t.join()
            return flown, seen["reader"], seen["depth"]

        both(2.0)  # up to the commanded yaw rate; the reader's backlog from the take-off drained
        rss_before = rss_kib(sitl.proc.pid)
        calm_pilot, calm_reader, calm_depth = both(BASELINE_S)

        result = multiprocessing.get_context("spawn").Queue()
        flood = multiprocessing.get_context("spawn").Process(
            target=flooder, args=(sitl.tcp_port, FLOOD_HZ, FLOOD_S, result), daemon=True)
        flood.start()
        rss_peak = [rss_before]
        stop_sampling = threading.Event()

        def sample_rss() -> None:
            while not stop_sampling.wait(0.25):
                rss_peak.append(rss_kib(sitl.proc.pid))

        sampler = threading.Thread(target=sample_rss)
        sampler.start()
        time.sleep(0.5)  # the flood under way
        flood_pilot, flood_reader, flood_depth = both(FLOOD_S - 1.5)
        sent, took_s = result.get(timeout=30)
        flood.join(10)
        stop_sampling.set()
        sampler.join()
        time.sleep(1.0)
        rss_after = rss_kib(sitl.proc.pid)
        # Still answering at once after the flood.
        ack = pilot.command(mavlink.MAV_CMD_REQUEST_MESSAGE, 148, timeout=3.0)
        assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    finally:
        depth.close()
        for v in (pilot, reader):
            if v is not None:
                v.close()
        sitl.stop()
    time.sleep(0.3)  # the last lines through the pump
    output = "\n".join(sitl.output)

    rows = [
        ("speed-up from the depth frames", calm_depth, flood_depth),
        ("speed-up seen by the pilot", calm_pilot.speedup(), flood_pilot.speedup()),
        ("speed-up seen by the reader", calm_reader.speedup(), flood_reader.speedup()),
        ("ATTITUDE to the pilot, Hz", calm_pilot.rate_hz(), flood_pilot.rate_hz()),
        ("ATTITUDE to the reader, Hz", calm_reader.rate_hz(), flood_reader.rate_hz()),
        ("pilot's yaw rate, rad/s", statistics.median(calm_pilot.yaw_rates),
         statistics.median(flood_pilot.yaw_rates)),
    ]
    print(f"\nflood: {sent} frames in {took_s:.1f} s = {sent / took_s:,.0f} frames/s (asked {FLOOD_HZ:,}/s); "
          f"SITL at --speedup {SPEEDUP:g}")
    print(f"{'':32} {'calm':>8} {'flooded':>8}")
    for name, calm, flooded in rows:
        print(f"{name:32} {calm:8.3f} {flooded:8.3f}")
    print(f"SITL RSS: {rss_before} KiB before, {max(rss_peak)} KiB peak, {rss_after} KiB after")
    print("\n".join(line for line in output.splitlines() if "refused" in line or "dropped" in line))

    assert sent / took_s >= 0.9 * FLOOD_HZ, "the flood was not sent at its rate"
    for speedup in (flood_depth, flood_pilot.speedup(), flood_reader.speedup()):
        assert abs(speedup / SPEEDUP - 1.0) <= 0.05, rows
    assert flood_reader.rate_hz() >= 0.95 * calm_reader.rate_hz(), rows
    assert flood_pilot.rate_hz() >= 0.95 * calm_pilot.rate_hz(), rows
    assert abs(statistics.median(flood_pilot.yaw_rates) - YAW_RATE) < 0.05, rows
    assert max(rss_peak) - rss_before < 30 * 1024, (rss_before, max(rss_peak))
    # The flood was served, and bounded: its expensive requests were rate-limited.
    assert "per-link rate limits" in output, output[-3000:]


def test_a_udpin_endpoint_serves_max_clients_peers_and_a_stray_datagram_takes_no_place(sitl_bin, tmp_path):
    port = free_port(socket.SOCK_DGRAM)
    sitl = SitlProcess.start(sitl_bin, tmp_path, extra_links=[f"udpin:127.0.0.1:{port}"],
                             extra_args=["--max-clients", "2"])
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    heartbeat = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)
    peers = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(4)]
    try:
        def served(peer: socket.socket, payload: bytes) -> bool:
            """Whether `peer` hears the vehicle within 3 s of sending `payload` (once a second)."""
            end, next_send = time.monotonic() + 3.0, 0.0
            peer.settimeout(0.1)
            while (now := time.monotonic()) < end:
                if now >= next_send:
                    peer.sendto(payload, ("127.0.0.1", port))
                    next_send = now + 1.0
                try:
                    if peer.recv(65_536):
                        return True
                except socket.timeout:
                    pass
            return False

        stray, first, second, third = peers
        assert not served(stray, b"\xfd\x09 not MAVLink at all"), "a stray datagram is answered"
        assert served(first, heartbeat.pack(mav)), "the first peer is not served"
        assert served(second, heartbeat.pack(mav)), "the second peer (the stray took its place?)"
        assert not served(third, heartbeat.pack(mav)), "a third peer is served beyond --max-clients 2"
    finally:
        for p in peers:
            p.close()
        sitl.stop()
    time.sleep(0.3)
    output = "\n".join(sitl.output)
    assert "refused" in output and "--max-clients" in output, output[-2000:]
