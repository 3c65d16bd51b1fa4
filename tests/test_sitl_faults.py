"""Fault injection in the `sitl` binary (ArduPilot-style SIM_* parameters, docs/sitl-mavlink.md "Fault
injection"): a blank, frozen, lossy or late depth camera and a cut MAVLink link, each set by PARAM_SET
while the SITL runs. Each test runs against a real `sitl` process (fixtures in conftest.py)."""

import socket
import struct
import time
import zlib

from helpers.sitl import SitlProcess, Vehicle, free_port, mavlink

HEADER = 40  # the wire format version 2 (contract/src/wire.rs)
CAM_HZ = 15.0
FAULT_PARAMS = {
    "SIM_DEPTH_BLANK": 0.0,
    "SIM_DEPTH_FREEZE": 0.0,
    "SIM_DEPTH_LOSS": 0.0,
    "SIM_DEPTH_DELAY": 0.0,
    "SIM_LINK_LOSS": 0.0,
    "SIM_LINK_CUT": 0.0,
    "SIM_LINK_MASK": 2.0,
}


class DepthReceiver:
    """The companion's end of the depth stream: (counter, timestamp µs, pixel bytes) per frame."""

    def __init__(self, port: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.sock.bind(("127.0.0.1", port))

    def close(self) -> None:
        self.sock.close()

    def drain(self) -> None:
        """Drops every frame already waiting (sent before the last change took effect)."""
        self.sock.setblocking(False)
        try:
            while True:
                self.sock.recv(65536)
        except BlockingIOError:
            pass
        finally:
            self.sock.setblocking(True)

    def frame(self, timeout: float = 5.0):
        self.sock.settimeout(timeout)
        data = self.sock.recv(65536)
        assert data[:4] == b"DNDF", data[:4]
        w, h = struct.unpack_from("<HH", data, 6)
        assert len(data) == HEADER + 4 * w * h + 4
        assert struct.unpack_from("<I", data, len(data) - 4)[0] == zlib.crc32(data[:-4])
        counter, stamp = struct.unpack_from("<IQ", data, 12)
        return counter, stamp, data[HEADER:-4]

    def frames(self, n: int, timeout: float = 5.0):
        return [self.frame(timeout) for _ in range(n)]


def pixels(raw: bytes):
    return struct.unpack(f"<{len(raw) // 4}f", raw)


def set_param(v: Vehicle, name: str, value: float) -> float:
    """PARAM_SET as pymavlink's helper sends it; returns the value the vehicle stored (read after
    dropping what was already waiting, which may hold older PARAM_VALUEs of the same name)."""
    while v.conn.recv_match(blocking=False) is not None:
        pass
    v.conn.param_set_send(name, value)
    m = v.recv("PARAM_VALUE", cond=lambda m: m.param_id == name)
    assert m is not None, f"no PARAM_VALUE for {name}"
    return m.param_value


def sim_now_s(v: Vehicle) -> float:
    """The vehicle's simulated clock now, s (a TIMESYNC answer's tc1, ns)."""
    ts1 = time.monotonic_ns()
    v.mav.timesync_send(0, ts1)
    m = v.recv("TIMESYNC", cond=lambda m: m.ts1 == ts1 and m.tc1 != 0)
    assert m is not None, "no TIMESYNC answer"
    return m.tc1 / 1e9


def test_fault_parameters_are_listed_with_their_defaults(vehicle):
    vehicle.mav.param_request_list_send(1, 1)
    seen = {}
    deadline = time.time() + 10
    while time.time() < deadline and not FAULT_PARAMS.keys() <= seen.keys():
        m = vehicle.recv("PARAM_VALUE", timeout=2)
        if m is None:
            break
        seen[m.param_id] = m.param_value
    assert {k: seen.get(k) for k in FAULT_PARAMS} == FAULT_PARAMS
    # Ranges are checked as for the others.
    assert set_param(vehicle, "SIM_DEPTH_LOSS", 3.0) == 1.0
    assert set_param(vehicle, "SIM_DEPTH_DELAY", 9999) == 2000.0
    assert set_param(vehicle, "SIM_DEPTH_BLANK", 0.6) == 1.0


def test_depth_blank_sends_all_zero_frames_until_cleared(sitl, vehicle):
    rx = DepthReceiver(sitl.depth_port)
    try:
        assert all(d > 0.0 for _, _, raw in rx.frames(3) for d in pixels(raw))
        assert set_param(vehicle, "SIM_DEPTH_BLANK", 1) == 1.0
        rx.drain()
        frames = rx.frames(10)
        assert all(d == 0.0 for _, _, raw in frames for d in pixels(raw))
        # Counters and timestamps advance as normal.
        for (c0, t0, _), (c1, t1, _) in zip(frames, frames[1:]):
            assert c1 == c0 + 1 and abs((t1 - t0) - 1e6 / CAM_HZ) < 15_000
        assert set_param(vehicle, "SIM_DEPTH_BLANK", 0) == 0.0
        rx.drain()
        assert all(d > 0.0 for _, _, raw in rx.frames(5) for d in pixels(raw))
    finally:
        rx.close()


def test_depth_freeze_repeats_the_pixels_with_new_counters(sitl, vehicle):
    rx = DepthReceiver(sitl.depth_port)
    try:
        # Range noise makes every live frame differ from the one before.
        set_param(vehicle, "SIM_DEPTH_STD", 0.05)
        rx.drain()
        live = rx.frames(3)
        assert live[0][2] != live[1][2] != live[2][2]
        assert set_param(vehicle, "SIM_DEPTH_FREEZE", 1) == 1.0
        rx.drain()
        frozen = rx.frames(15)
        assert len({raw for _, _, raw in frozen}) == 1, "frozen frames must repeat one image"
        for (c0, t0, _), (c1, t1, _) in zip(frozen, frozen[1:]):
            assert c1 == c0 + 1 and t1 > t0
        assert set_param(vehicle, "SIM_DEPTH_FREEZE", 0) == 0.0
        rx.drain()
        after = rx.frames(3)
        assert all(raw != frozen[0][2] for _, _, raw in after)
        assert after[0][2] != after[1][2]
    finally:
        rx.close()


def test_depth_loss_drops_about_its_share_of_counters(sitl, vehicle):
    rx = DepthReceiver(sitl.depth_port)
    try:
        assert set_param(vehicle, "SIM_DEPTH_LOSS", 0.5) == 0.5
        rx.drain()
        counters = [rx.frame()[0]]
        while counters[-1] - counters[0] < 120:
            counters.append(rx.frame()[0])
        span = counters[-1] - counters[0] + 1
        lost = 1.0 - len(counters) / span
        assert 0.3 <= lost <= 0.7, (lost, span)
        assert counters == sorted(set(counters))
        set_param(vehicle, "SIM_DEPTH_LOSS", 0)
        rx.drain()
        counters = [c for c, _, _ in rx.frames(20)]
        assert counters == list(range(counters[0], counters[0] + 20))
    finally:
        rx.close()


def frame_age_s(v: Vehicle, rx: DepthReceiver, samples: int = 5) -> float:
    """Smallest (vehicle clock just after a frame arrived − its timestamp), s of simulated time."""
    ages = []
    for _ in range(samples):
        rx.drain()
        _, stamp, _ = rx.frame()
        ages.append(sim_now_s(v) - stamp / 1e6)
    return min(ages)


def test_depth_delay_delivers_frames_late_with_their_capture_time(sitl, vehicle):
    rx = DepthReceiver(sitl.depth_port)
    try:
        fresh = frame_age_s(vehicle, rx)
        assert -0.05 < fresh < 0.2, fresh
        assert set_param(vehicle, "SIM_DEPTH_DELAY", 300) == 300.0
        time.sleep(0.5)  # the frames already in the queue come out
        late = frame_age_s(vehicle, rx)
        assert late >= 0.25 and late - fresh >= 0.25, (fresh, late)
        assert late < fresh + 0.6, (fresh, late)
        # Nothing lost, still one capture time per camera period.
        rx.drain()
        frames = rx.frames(10)
        for (c0, t0, _), (c1, t1, _) in zip(frames, frames[1:]):
            assert c1 == c0 + 1 and abs((t1 - t0) - 1e6 / CAM_HZ) < 15_000
        assert set_param(vehicle, "SIM_DEPTH_DELAY", 0) == 0.0
        time.sleep(0.3)
        assert frame_age_s(vehicle, rx) < 0.2
    finally:
        rx.close()


def heartbeat_gap(v: Vehicle, start: float, limit: float = 15.0) -> float:
    """Wall seconds from `start` to the next vehicle HEARTBEAT on `v`."""
    hb = v.recv("HEARTBEAT", timeout=limit)
    assert hb is not None, f"no heartbeat within {limit} s"
    return time.time() - start


def test_link_cut_silences_the_masked_link_for_its_wall_seconds(sitl_bin, tmp_path):
    other_port = free_port()
    proc = SitlProcess.start(sitl_bin, tmp_path, extra_links=[f"tcpin:127.0.0.1:{other_port}"])
    gcs = other = None
    try:
        gcs = Vehicle(f"tcp:127.0.0.1:{proc.tcp_port}")  # endpoint 0
        other = Vehicle(f"tcp:127.0.0.1:{other_port}")  # endpoint 1
        assert set_param(gcs, "SIM_LINK_MASK", 1) == 1.0
        # Accepted on the link it cuts, then nothing either way for 3 wall-clock seconds.
        assert set_param(gcs, "SIM_LINK_CUT", 3) == 3.0
        start = time.time()
        while time.time() - start < 2.0:
            m = gcs.recv(["HEARTBEAT", "ATTITUDE", "GLOBAL_POSITION_INT"], timeout=0.2)
            assert m is None or time.time() - start < 0.15, f"{m.get_type()} during the cut"
            # The other endpoint is not in the mask: its heartbeats keep coming.
        assert other.recv("HEARTBEAT", timeout=2) is not None
        # Commands sent into the cut are lost, not queued.
        gcs.mav.param_set_send(1, 1, b"GUID_TIMEOUT", 1.5, mavlink.MAV_PARAM_TYPE_REAL32)
        gap = heartbeat_gap(gcs, start)
        assert 2.6 <= gap <= 4.5, gap
        # The parameter went back to 0 by itself, and said so on every link.
        assert other.recv("PARAM_VALUE", cond=lambda m: m.param_id == "SIM_LINK_CUT" and m.param_value == 0)
        other.mav.param_request_read_send(1, 1, b"GUID_TIMEOUT", -1)
        m = other.recv("PARAM_VALUE", cond=lambda m: m.param_id == "GUID_TIMEOUT")
        assert m is not None and m.param_value == 3.0
        # A long cut ended early by setting 0 from another link.
        assert set_param(gcs, "SIM_LINK_CUT", 60) == 60.0
        time.sleep(1.0)
        assert set_param(other, "SIM_LINK_CUT", 0) == 0.0
        start = time.time()
        assert heartbeat_gap(gcs, start, limit=5.0) < 2.0
        assert proc.alive()
    finally:
        for v in (gcs, other):
            if v is not None:
                v.close()
        proc.stop()
