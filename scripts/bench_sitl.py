#!/usr/bin/env python3
"""How fast the SITL's whole vehicle loop runs: `sitl` binaries at SIM_SPEEDUP 1000 (far beyond what
a machine keeps up with, so the loop runs flat out), each with a pymavlink ground station reading
its default telemetry and a UDP socket taking its depth frames, for `--seconds` of wall time.

Prints one row per binary and run: simulated seconds per wall second (each is 100 vehicle steps:
mode machine, controller, physics, sensors, a depth frame at 15 Hz, telemetry, routing), counted
from the depth frames received (one per 1/15 simulated s, SIM_CAM_RATE's default; telemetry's
time_boot_ms lags, as pymavlink reads slower than the SITL streams at this rate and the link
queue drops), depth frames and telemetry messages read per wall second. Several binaries are measured in turns
(A B A B ...), so a before/after comparison shares the machine's state.

    .venv/bin/python scripts/bench_sitl.py [--seconds 10] [--rounds 3] BIN [BIN ...]
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from helpers.sitl import SitlProcess, Vehicle  # noqa: E402


CAMERA_HZ = 15.0  # SIM_CAM_RATE's default


def measure(binary: Path, seconds: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        sitl = SitlProcess.start(binary, Path(tmp), speedup=1000.0)
        depth = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        depth.bind(("127.0.0.1", sitl.depth_port))
        depth.setblocking(False)
        try:
            gcs = Vehicle(f"tcp:127.0.0.1:{sitl.tcp_port}")
            frames = messages = 0
            first = last = None
            t0 = time.monotonic()
            while (now := time.monotonic()) - t0 < seconds:
                while True:
                    try:
                        depth.recv(65536)
                        frames += 1
                    except BlockingIOError:
                        break
                m = gcs.conn.recv_match(blocking=True, timeout=0.01)
                if m is None:
                    continue
                messages += 1
                boot_ms = getattr(m, "time_boot_ms", None)  # ATTITUDE, LOCAL_POSITION_NED, ...
                if boot_ms is not None:
                    stamp = (now, boot_ms / 1000.0)
                    first = first or stamp
                    last = stamp
            gcs.close()
        finally:
            sitl.stop()
            depth.close()
    wall = time.monotonic() - t0
    if first is None or last is None or last[0] <= first[0]:
        raise RuntimeError(f"{binary}: no message with time_boot_ms heard")
    return {
        "sim_per_wall": frames / wall / CAMERA_HZ,
        "frames_per_s": frames / wall,
        "messages_per_s": messages / wall,
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("binaries", nargs="+", type=Path)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--rounds", type=int, default=3)
    args = p.parse_args()
    os.environ.setdefault("MAVLINK20", "1")
    results: dict[Path, list[dict]] = {b: [] for b in args.binaries}
    for r in range(args.rounds):
        for b in args.binaries:
            res = measure(b, args.seconds)
            results[b].append(res)
            print(
                f"round {r + 1} {b}: {res['sim_per_wall']:.1f} sim s/wall s, "
                f"{res['frames_per_s']:.0f} depth frames/s, {res['messages_per_s']:.0f} messages/s",
                flush=True,
            )
    print("\n| binary | simulated s per wall s (median) | vehicle steps/s | depth frames/s | telemetry messages/s |")
    print("|---|--:|--:|--:|--:|")
    for b, rs in results.items():
        med = {k: statistics.median(x[k] for x in rs) for k in rs[0]}
        print(
            f"| `{b}` | {med['sim_per_wall']:.1f} | {med['sim_per_wall'] * 100:.0f} | "
            f"{med['frames_per_s']:.0f} | {med['messages_per_s']:.0f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
