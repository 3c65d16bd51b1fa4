"""The depth-frame wire format (contract/src/wire.rs, contract/src/fragment.rs) in Python, for camera
drivers on the onboard computer: encode a frame, split it into UDP datagrams, send it.

    import depthwire
    sender = depthwire.Sender(("127.0.0.1", 14600))
    sender.send_mm(depth_u16, fx=..., fy=..., cx=..., cy=...)   # millimetres, 0 = no data

Written from the format's description, not from the Rust code, so the companion's tests check the
two against each other. numpy is the only dependency.
"""

from __future__ import annotations

import socket
import struct
import time
import zlib

import numpy as np

MAGIC = b"DNDF"
VERSION = 2
ENCODING_F32_METRES = 1
ENCODING_U16_MILLIMETRES = 2
FLAG_HOST_MONOTONIC_CLOCK = 1
HEADER_LEN = 40
FRAGMENT_MAGIC = b"DNFG"
FRAGMENT_VERSION = 1
FRAGMENT_HEADER_LEN = 20
MAX_DATAGRAM = 65_507  # the largest UDP payload over IPv4
BEYOND_RANGE_MM = 65_535  # u16 encoding: nothing seen within range (0 is no data)


def encode(pixels: np.ndarray, counter: int, timestamp_us: int, host_clock: bool = True, camera_id: int = 0,
           intrinsics: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)) -> bytes:
    """One frame: `pixels` a 2-D array, uint16 millimetres (0 no data, 65535 beyond range) or float32
    metres (0/NaN no data, +inf beyond range); `intrinsics` (fx, fy, cx, cy) in pixels, zeros for
    unknown; `host_clock`: `timestamp_us` is this computer's CLOCK_MONOTONIC (time.monotonic())."""
    height, width = pixels.shape
    if pixels.dtype == np.uint16:
        encoding, body = ENCODING_U16_MILLIMETRES, pixels.astype("<u2").tobytes()
    elif pixels.dtype == np.float32:
        encoding, body = ENCODING_F32_METRES, pixels.astype("<f4").tobytes()
    else:
        raise TypeError(f"pixels must be uint16 millimetres or float32 metres, not {pixels.dtype}")
    flags = FLAG_HOST_MONOTONIC_CLOCK if host_clock else 0
    header = MAGIC + struct.pack("<BBHHBBIQ4f", VERSION, encoding, width, height, flags, camera_id, counter,
                                 timestamp_us, *intrinsics)
    assert len(header) == HEADER_LEN
    frame = header + body
    return frame + struct.pack("<I", zlib.crc32(frame) & 0xFFFFFFFF)


def datagrams(frame: bytes, counter: int, max_datagram: int = MAX_DATAGRAM) -> list[bytes]:
    """The frame itself if it fits in one datagram, else its fragments."""
    if len(frame) <= max_datagram:
        return [frame]
    share = max_datagram - FRAGMENT_HEADER_LEN
    count = -(-len(frame) // share)
    return [FRAGMENT_MAGIC + struct.pack("<BBHHHII", FRAGMENT_VERSION, 0, i, count, share, counter, len(frame))
            + frame[i * share:(i + 1) * share] for i in range(count)]


class Sender:
    """Sends frames to the companion's depth port, one counter per frame, stamped on arrival."""

    def __init__(self, address: tuple[str, int], camera_id: int = 0, max_datagram: int = MAX_DATAGRAM,
                 fragment_gap_s: float = 0.001):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        # A 640x480 frame is ~600 kB of fragments: a larger send buffer keeps bursts whole.
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4 << 20)
        self.address, self.camera_id, self.max_datagram = address, camera_id, max_datagram
        # Fragments a little apart: a receiver's buffer (net.core.rmem_max, 208 kB by default) holds
        # only three of 65 kB, and 1 ms apart a 640x480 frame still takes 10 ms of its 67.
        self.fragment_gap_s = fragment_gap_s
        self.counter = 0

    def send(self, pixels: np.ndarray, intrinsics=(0.0, 0.0, 0.0, 0.0), timestamp_us: int | None = None) -> int:
        """Sends one frame; returns the datagrams it took."""
        stamp = int(time.monotonic() * 1e6) if timestamp_us is None else timestamp_us
        frame = encode(pixels, self.counter, stamp, True, self.camera_id, intrinsics)
        parts = datagrams(frame, self.counter, self.max_datagram)
        for i, p in enumerate(parts):
            if i and self.fragment_gap_s:
                time.sleep(self.fragment_gap_s)
            self.sock.sendto(p, self.address)
        self.counter = (self.counter + 1) & 0xFFFFFFFF
        return len(parts)

    def close(self) -> None:
        self.sock.close()
