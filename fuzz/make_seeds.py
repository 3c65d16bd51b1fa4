"""Writes the generated seed inputs of fuzz/seeds/ (the others are copies of real files: maps,
configs). Run with the repo's venv (scripts/bootstrap.sh): `.venv/bin/python fuzz/make_seeds.py`.

depth_wire/        valid frames (both clocks, invalid and beyond-range pixels, the default 64x48),
                   a stream of frames with garbage between, a truncated frame, a bad CRC; version 2
                   frames (intrinsics, u16 millimetres, camera id) from scripts/depthwire.py and the
                   fragments of one
onnx_model/        tiny Q-networks with the policy's interface (input `depth` float32 [N, 4, 24, 32],
                   output `q` float32 [N, 10]) and ones the policy must refuse
mavlink_dispatch/  MAVLink 2 byte streams a ground station or the companion sends (pymavlink)
"""

import struct
import sys
import zlib
from pathlib import Path

SEEDS = Path(__file__).resolve().parent / "seeds"
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))


def frame(w, h, pixels, counter=0, ts=0, flags=0):
    head = b"DNDF" + struct.pack("<BBHHBBIQ", 1, 1, w, h, flags, 0, counter, ts)
    body = head + struct.pack(f"<{w * h}f", *pixels)
    return body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def depth_wire():
    out = SEEDS / "depth_wire"
    out.mkdir(parents=True, exist_ok=True)
    small = frame(4, 3, [i * 0.5 for i in range(12)], counter=7, ts=1_234_567)
    (out / "frame_4x3.bin").write_bytes(small)
    host = frame(2, 2, [0.0, float("inf"), float("nan"), -1.0], counter=1, ts=99, flags=1)
    (out / "frame_host_clock_invalid_pixels.bin").write_bytes(host)
    (out / "frame_1x1.bin").write_bytes(frame(1, 1, [10.0], counter=0xFFFFFFFF, ts=2**64 - 1))
    default = frame(64, 48, [1.0 + (i % 64) / 16 for i in range(64 * 48)], counter=3, ts=200_000)
    (out / "frame_64x48.bin").write_bytes(default)
    stream = b"garbage!" + small + frame(4, 3, [1.0] * 12, counter=8) + b"DN" + small[:30]
    (out / "stream_with_garbage.bin").write_bytes(stream)
    bad = bytearray(small)
    bad[30] ^= 0x5A
    (out / "bad_crc.bin").write_bytes(bytes(bad) + small)
    huge = bytearray(small[:24])
    huge[6:10] = struct.pack("<HH", 0xFFFF, 0xFFFF)
    (out / "absurd_size_header.bin").write_bytes(bytes(huge))
    import depthwire
    import numpy as np

    metres = np.array([[1.0, 2.5, 0.0], [np.inf, 9.5, 0.25]], np.float32)
    v2 = depthwire.encode(metres, 4, 500, False, 0, (1.5, 1.5, 1.5, 1.0))
    (out / "frame_v2_f32_intrinsics.bin").write_bytes(v2)
    mm = np.array([[0, 1, 65534, 65535], [1500, 1500, 0, 12]], np.uint16)
    (out / "frame_v2_mm_camera_2.bin").write_bytes(depthwire.encode(mm, 9, 77, True, 2))
    big = depthwire.encode(np.full((48, 64), 1500, np.uint16), 1, 2, True, 0, (32.0, 32.0, 32.0, 24.0))
    parts = depthwire.datagrams(big, 1, 2_000)
    (out / "fragment_first.bin").write_bytes(parts[0])
    (out / "fragment_last.bin").write_bytes(parts[-1])


def q_network(stack=4, actions=10, name="depth", declared_actions=None):
    """Global average pool over each frame, then one Gemm: 4 -> 10. About 400 bytes."""
    import numpy as np
    from onnx import TensorProto, helper, numpy_helper

    rng = np.random.default_rng(stack * 100 + actions)
    w = rng.normal(0, 0.5, (stack, actions)).astype(np.float32)
    b = rng.normal(0, 0.1, actions).astype(np.float32)
    nodes = [
        helper.make_node("GlobalAveragePool", [name], ["p"]),
        helper.make_node("Flatten", ["p"], ["f"], axis=1),
        helper.make_node("Gemm", ["f", "w", "b"], ["q"]),
    ]
    graph = helper.make_graph(
        nodes,
        "tiny_q",
        [helper.make_tensor_value_info(name, TensorProto.FLOAT, ["N", stack, 24, 32])],
        [helper.make_tensor_value_info("q", TensorProto.FLOAT, ["N", declared_actions or actions])],
        [numpy_helper.from_array(w, "w"), numpy_helper.from_array(b, "b")],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    return model


def onnx_model():
    import onnx

    out = SEEDS / "onnx_model"
    out.mkdir(parents=True, exist_ok=True)
    good = q_network()
    onnx.checker.check_model(good)
    (out / "tiny_good.onnx").write_bytes(good.SerializeToString())
    (out / "tiny_wrong_input.onnx").write_bytes(q_network(stack=3).SerializeToString())
    (out / "tiny_wrong_output.onnx").write_bytes(q_network(actions=5).SerializeToString())
    (out / "tiny_wrong_name.onnx").write_bytes(q_network(name="image").SerializeToString())
    lying = q_network(actions=5, declared_actions=10)
    (out / "tiny_lying_output.onnx").write_bytes(lying.SerializeToString())
    (out / "truncated.onnx").write_bytes(good.SerializeToString()[:150])


def mavlink_dispatch():
    import os

    os.environ["MAVLINK20"] = "1"
    from pymavlink.dialects.v20 import ardupilotmega as mav

    out = SEEDS / "mavlink_dispatch"
    out.mkdir(parents=True, exist_ok=True)

    class Sink:
        def __init__(self):
            self.buf = b""

        def write(self, b):
            self.buf += b

    def stream(build):
        sink = Sink()
        m = mav.MAVLink(sink, srcSystem=255, srcComponent=190)
        build(m)
        return sink.buf

    def cmd(m, command, *p):
        p = list(p) + [0] * (7 - len(p))
        m.command_long_send(1, 1, command, 0, *p)

    def takeoff_and_fly(m):
        m.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        m.set_mode_send(1, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4)  # GUIDED
        cmd(m, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        cmd(m, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 1.5)
        for _ in range(3):
            m.set_position_target_local_ned_send(
                0, 1, 1, mav.MAV_FRAME_BODY_OFFSET_NED, 1479, 0, 0, 0, 0.5, 0, 0, 0, 0, 0, 0, 0.2
            )
        m.set_position_target_local_ned_send(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0b110111111000, 2, 1, -1.5, 0, 0, 0, 0, 0, 0, 0, 0)
        cmd(m, mav.MAV_CMD_CONDITION_YAW, 90, 20, 1, 0)
        cmd(m, mav.MAV_CMD_DO_CHANGE_SPEED, 1, 2.0, -1)
        m.set_mode_send(1, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 9)  # LAND

    def params(m):
        m.param_request_list_send(1, 1)
        m.param_request_read_send(1, 1, b"GUID_TIMEOUT", -1)
        m.param_set_send(1, 1, b"GUID_TIMEOUT", 5.0, mav.MAV_PARAM_TYPE_REAL32)
        m.param_set_send(1, 1, b"SIM_SPEEDUP", 4.0, mav.MAV_PARAM_TYPE_REAL32)
        m.param_set_send(1, 1, b"FENCE_ENABLE", 1.0, mav.MAV_PARAM_TYPE_INT8)
        m.param_set_send(1, 1, b"SYSID_THISMAV", 2.0, mav.MAV_PARAM_TYPE_INT8)

    def mission(m):
        m.mission_count_send(1, 1, 3, mav.MAV_MISSION_TYPE_MISSION)
        for seq, (command, z) in enumerate(
            [(mav.MAV_CMD_NAV_TAKEOFF, 1.5), (mav.MAV_CMD_NAV_WAYPOINT, 1.5), (mav.MAV_CMD_NAV_LAND, 0)]
        ):
            m.mission_item_int_send(
                1, 1, seq, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command, 0, 1, 0, 0, 0, 0,
                -353632620 + seq * 100, 1491652370, z, mav.MAV_MISSION_TYPE_MISSION,
            )
        m.mission_request_list_send(1, 1, mav.MAV_MISSION_TYPE_MISSION)
        m.mission_request_int_send(1, 1, 1, mav.MAV_MISSION_TYPE_MISSION)
        m.mission_set_current_send(1, 1, 1)
        m.set_mode_send(1, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 3)  # AUTO
        cmd(m, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        cmd(m, mav.MAV_CMD_MISSION_START)
        m.mission_clear_all_send(1, 1, mav.MAV_MISSION_TYPE_MISSION)

    def requests(m):
        m.request_data_stream_send(1, 1, mav.MAV_DATA_STREAM_ALL, 10, 1)
        cmd(m, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 33, 100000)
        cmd(m, mav.MAV_CMD_REQUEST_MESSAGE, 24)
        m.timesync_send(0, 123456789)
        m.rc_channels_override_send(1, 1, 1500, 1500, 1000, 1500, 0, 0, 0, 0)
        m.manual_control_send(1, 0, 0, 500, 0, 0)
        m.file_transfer_protocol_send(0, 1, 1, b"\x00" * 251)
        m.command_int_send(
            1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_DO_REPOSITION, 0, 0,
            -1, 1, 0, 0, -353632620, 1491652370, 2.0,
        )
        cmd(m, mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1)

    def fence_rtl(m):
        m.param_set_send(1, 1, b"FENCE_ENABLE", 1.0, mav.MAV_PARAM_TYPE_INT8)
        m.set_mode_send(1, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4)
        cmd(m, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        cmd(m, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2.5)
        m.set_mode_send(1, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6)  # RTL
        cmd(m, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196)  # force disarm

    for name, build in [
        ("guided_flight", takeoff_and_fly),
        ("params", params),
        ("mission", mission),
        ("requests", requests),
        ("fence_rtl", fence_rtl),
    ]:
        (out / f"{name}.bin").write_bytes(stream(build))
    # MAVLink 1 framing, and signed MAVLink 2 frames (incompat flag 1, 13-byte signature).
    from pymavlink.dialects.v10 import ardupilotmega as mav1

    sink = Sink()
    mav1.MAVLink(sink, srcSystem=255, srcComponent=190).heartbeat_send(6, 8, 0, 0, 0)

    def signed(m):
        m.signing.secret_key = bytes(range(32))
        m.signing.link_id = 1
        m.signing.timestamp = 1_000_000
        m.signing.sign_outgoing = True
        m.heartbeat_send(6, 8, 0, 0, 0)
        cmd(m, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)

    (out / "v1_and_signed.bin").write_bytes(sink.buf + stream(signed))

if __name__ == "__main__":
    depth_wire()
    onnx_model()
    mavlink_dispatch()
    for d in sorted(SEEDS.iterdir()):
        files = list(d.iterdir())
        print(f"{d.name}: {len(files)} files, {sum(f.stat().st_size for f in files)} bytes")
