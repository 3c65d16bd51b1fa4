"""A real camera's frames into the companion (issue 14, part 3): a RealSense-sized 640x480 stream in u16
millimetres with its intrinsics, sent by the documented adapter (scripts/realsense_sender.py, from a
recording since there is no camera here) as fragments over UDP, flown by the companion against a
scripted autopilot, recorded, and replayed to the same decisions.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_companion_link import (  # noqa: E402
    FakeAutopilot, free_port, make_fixture_models, mavutil, start_companion, stop_process,
)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import fly  # noqa: E402

INTRINSICS = (382.0, 382.0, 320.0, 240.0)  # about 80 degrees across 640 px
FRAMES = 45


@pytest.fixture(scope="module")
def companion_bin() -> Path:
    return fly.cargo_binary("companion", "companion")


@pytest.fixture(scope="module")
def models(tmp_path_factory) -> Path:
    return make_fixture_models(tmp_path_factory.mktemp("models"))


def recording(path: Path) -> Path:
    """Twenty 640x480 frames as a D400 writes them: a wall 3 m away, a pole 1.2 m ahead, 2 % of the
    pixels without data (0), millimetre noise so that no two frames are the same."""
    rng = np.random.default_rng(4)
    depth = np.full((20, 480, 640), 3000, np.int32)
    depth[:, :, 300:340] = 1200
    depth += rng.integers(-3, 4, depth.shape)
    depth[rng.random(depth.shape) < 0.02] = 0
    np.savez(path, depth=depth.astype(np.uint16), intrinsics=np.array(INTRINSICS, np.float32))
    return path


def fly_companion(companion_bin, models, tmp_path: Path, name: str, extra: list[str], send: Path | None):
    ap_port, depth_port = free_port(), free_port(socket.SOCK_DGRAM)
    autopilot = FakeAutopilot(ap_port)
    autopilot.ready()
    decisions, log = tmp_path / f"{name}.csv", tmp_path / f"{name}.log"
    args = ["--mavlink", f"tcpout:127.0.0.1:{ap_port}", "--model", str(models / "good.onnx"),
            "--decision-log", str(decisions), *extra]
    if send is not None:
        args += ["--depth-listen", f"127.0.0.1:{depth_port}"]
    proc = start_companion(companion_bin, *args, log=log)
    try:
        assert autopilot.wait_for("HEARTBEAT", lambda m: m.type == mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                                  timeout=10), log.read_text()
        time.sleep(1.0)  # the vehicle's heartbeat reaches the companion
        if send is not None:
            subprocess.run([sys.executable, str(ROOT / "scripts/realsense_sender.py"), "--to",
                            f"127.0.0.1:{depth_port}", "--npz", str(send), "--frames", str(FRAMES), "--fps", "15"],
                           check=True, timeout=60)
        else:
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline and "replay finished" not in log.read_text():
                time.sleep(0.1)
        time.sleep(0.3)
        sectors = [m.distances for m in autopilot.messages("OBSTACLE_DISTANCE")]
    finally:
        stop_process(proc)
        autopilot.close()
    rows = [line.split(",") for line in decisions.read_text().splitlines()[1:]]
    return [(r[1], r[3], r[6:16]) for r in rows], sectors, log.read_text()


def test_a_realsense_stream_in_millimetres_flies_is_recorded_and_replays(companion_bin, models, tmp_path):
    npz = recording(tmp_path / "flight.npz")
    recorded = tmp_path / "depth.dndf"
    live, sectors, log = fly_companion(companion_bin, models, tmp_path, "live", ["--record-depth", str(recorded)],
                                       send=npz)
    # 45 frames at 15 Hz, a decision every 0.2 s of camera time: 15 (a lost burst costs a few).
    assert 12 <= len(live) <= 16, f"{len(live)} decisions:\n{log}"
    assert "79.9° wide" in log, log
    assert "dropped depth frame" not in log, log
    # Its OBSTACLE_DISTANCE: the pole straight ahead at 1.2 m, the wall at the edges farther along
    # their rays (3 m / cos 40°), never a sector of no data.
    assert sectors, "no OBSTACLE_DISTANCE"
    last = sectors[-1]
    assert 118 <= min(last) <= 122 and 118 <= last[36] <= 122, last
    assert 380 <= last[0] <= 400 and 380 <= last[71] <= 400, last
    # A 640x480 u16 frame is 614,444 bytes: recorded whole, after its fragments were put together.
    frame_len = 40 + 2 * 640 * 480 + 4
    assert recorded.stat().st_size % frame_len == 0 and recorded.stat().st_size // frame_len >= 40
    replayed, _, replay_log = fly_companion(companion_bin, models, tmp_path, "replay",
                                            ["--replay", str(recorded), "--replay-speed", "4"], send=None)
    assert replayed == live, replay_log
    print(f"\n640x480 u16 frames: {len(live)} decisions live and replayed alike; "
          f"{recorded.stat().st_size // frame_len} frames recorded; pole sector {last[36]} cm")
