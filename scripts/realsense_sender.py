"""A real depth camera into the companion: an Intel RealSense (pyrealsense2), or a recording of one, sent
in the contract's wire format (scripts/depthwire.py) to the companion's depth port.

    # on the onboard computer, beside the companion (pip install pyrealsense2 numpy):
    python3 realsense_sender.py --to 127.0.0.1:14600 --width 640 --height 480 --fps 15
    # without a camera: frames recorded as an .npz (depth: N x H x W uint16 mm, intrinsics: fx fy cx cy)
    python3 realsense_sender.py --to 127.0.0.1:14600 --npz flight.npz --fps 15

What it does with RealSense's z16 frames, per docs/companion.md ("A real camera"):
- units: z16 counts of `depth_scale` metres (1 mm on the D400 series) become millimetres, the wire's
  u16 encoding (half the bytes of f32); 0, RealSense's "no data" (too near, no texture, saturated),
  stays 0, which the companion treats as blocked, never as far;
- intrinsics: the stream's fx, fy, ppx, ppy go in the header, so the companion knows the field of view
  (a D400's depth stream is 70-90 degrees wide by model and resolution; the shipped model was trained
  behind 90, and the companion says so when a camera differs);
- clock: each frame is stamped with this computer's CLOCK_MONOTONIC when it arrives (flag bit 0), so
  the companion can age it without TIMESYNC; RealSense's own timestamps are on another clock;
- size: a 640x480 frame (614 kB) goes as about ten fragments of up to 65 kB; the companion puts them
  back together and min-pools the image to the network's 32x24.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import depthwire  # noqa: E402


def to_millimetres(z16: np.ndarray, depth_scale_m: float) -> np.ndarray:
    """RealSense z16 counts to millimetres (0 stays 0: no data); beyond 65.534 m saturates below the
    wire's beyond-range value."""
    if abs(depth_scale_m - 0.001) < 1e-9:
        return z16.astype(np.uint16, copy=False)
    mm = np.rint(z16.astype(np.float64) * depth_scale_m * 1000.0)
    return np.clip(mm, 0, depthwire.BEYOND_RANGE_MM - 1).astype(np.uint16)


def from_realsense(args, sender: depthwire.Sender) -> None:
    import pyrealsense2 as rs  # only needed with a camera

    pipeline, config = rs.pipeline(), rs.config()
    config.enable_stream(rs.stream.depth, args.width, args.height, rs.format.z16, args.fps)
    profile = pipeline.start(config)
    scale = profile.get_device().first_depth_sensor().get_depth_scale()
    i = profile.get_stream(rs.stream.depth).as_video_stream_profile().get_intrinsics()
    intrinsics = (i.fx, i.fy, i.ppx, i.ppy)
    print(f"realsense: {i.width}x{i.height} at {args.fps} Hz, {scale * 1000:.3f} mm a count, "
          f"fx {i.fx:.1f}", file=sys.stderr)
    try:
        while args.frames is None or sender.counter < args.frames:
            frames = pipeline.wait_for_frames()
            depth = frames.get_depth_frame()
            if depth:
                sender.send(to_millimetres(np.asanyarray(depth.get_data()), scale), intrinsics)
    finally:
        pipeline.stop()


def from_npz(args, sender: depthwire.Sender) -> None:
    data = np.load(args.npz)
    depth, intrinsics = data["depth"], tuple(float(x) for x in data["intrinsics"])
    if depth.dtype != np.uint16 or depth.ndim != 3:
        raise SystemExit(f"{args.npz}: depth must be N x H x W uint16 millimetres")
    period = 1.0 / args.fps
    next_at = time.monotonic()
    n = 0
    while args.frames is None or n < args.frames:
        sender.send(depth[n % len(depth)], intrinsics)
        n += 1
        next_at += period
        time.sleep(max(0.0, next_at - time.monotonic()))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--to", default="127.0.0.1:14600", help="the companion's depth_listen address")
    p.add_argument("--npz", type=Path, help="send a recording instead of a live camera")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--fps", type=float, default=15.0)
    p.add_argument("--frames", type=int, help="stop after this many frames")
    p.add_argument("--camera-id", type=int, default=0)
    p.add_argument("--max-datagram", type=int, default=depthwire.MAX_DATAGRAM,
                   help="largest datagram; 1472 keeps fragments within an Ethernet MTU off the host")
    args = p.parse_args()
    host, port = args.to.rsplit(":", 1)
    sender = depthwire.Sender((host, int(port)), args.camera_id, args.max_datagram)
    try:
        (from_npz if args.npz else from_realsense)(args, sender)
    except KeyboardInterrupt:
        pass
    finally:
        sender.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
