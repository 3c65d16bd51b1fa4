"""MAVLink 2 signing end to end (docs/sitl-mavlink.md, "Signing"): the `sitl` binary with
`--signing-key` against pymavlink ground stations with and without the key, MAVProxy's
`signing setup`, and the companion signing from its key file.

- a signed ground station flies a scripted mission (arm, takeoff, GUIDED setpoints, land), and
  every frame the vehicle sends it passes pymavlink's own signature check;
- thousands of unsigned COMMAND_LONG, SET_POSITION_TARGET_LOCAL_NED and PARAM_SET are all refused:
  the vehicle stays disarmed, in its mode, on the floor, the parameter unchanged, and the refusal
  counter (STATUSTEXT, and the line at exit) counts exactly what was sent; RADIO_STATUS passes;
- a replayed signed frame (same link or another) and a frame signed with the wrong key are refused;
- SETUP_SIGNING over a link of a SITL without a key turns signing on (MAVProxy's `signing setup`);
  the key never reaches the tlog or the output;
- the companion and the SITL fly 250 policy steps signed, nothing refused; the companion refuses a
  key file that others may read.
"""

import hashlib
import math
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers.mavproxy import MavProxy
from helpers.sitl import GCS_SYSTEM, SitlProcess, Vehicle, mavlink

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import fly  # noqa: E402

PASSPHRASE = "depthnav-signing-test"
KEY = hashlib.sha256(PASSPHRASE.encode("ascii")).digest()  # what MAVProxy's `signing setup` makes of it
WRONG_KEY = hashlib.sha256(b"not-the-key").digest()
STABILIZE, GUIDED, LOITER = 0, 4, 5
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
# The SITL's count, when a link closes, of the frames its full inbound queue dropped.
DROPPED = re.compile(r"closed, (\d+) frames in dropped \(queue full\)")
REFUSALS = re.compile(r"Signing: refused (\d+) unsigned, (\d+) bad, (\d+) old")


@pytest.fixture
def key_file(tmp_path) -> Path:
    path = tmp_path / "signing.key"
    path.write_text(PASSPHRASE + "\n")
    path.chmod(0o600)
    return path


@pytest.fixture
def signed_sitl(sitl_bin, tmp_path, key_file):
    proc = SitlProcess.start(sitl_bin, tmp_path, extra_args=["--signing-key", str(key_file)])
    yield proc
    proc.stop()


def connect(port: int, key: bytes | None = KEY, system: int = GCS_SYSTEM) -> Vehicle:
    """A ground station on the SITL's port as `system`, signing with `key` (None: unsigned) once it
    has heard the vehicle (the heartbeat, signed, reads without a key)."""
    v = Vehicle(f"tcp:127.0.0.1:{port}")
    v.conn.mav.srcSystem = system
    if key is not None:
        v.conn.setup_signing(key, sign_outgoing=True)
    return v


def latest_heartbeat(v: Vehicle):
    hb = v.recv("HEARTBEAT", timeout=5)
    assert hb is not None, "the signed link heard no heartbeat"
    return hb


def refusals(v: Vehicle, unsigned: int = 0, bad: int = 0, old: int = 0, timeout: float = 15.0):
    """Waits for the vehicle's refusal report to reach these counts; returns the last one seen."""
    deadline = time.time() + timeout
    last = None
    while time.time() < deadline:
        m = v.recv("STATUSTEXT", timeout=max(0.1, deadline - time.time()),
                   cond=lambda m: REFUSALS.search(m.text) is not None)
        if m is None:
            break
        last = tuple(int(x) for x in REFUSALS.search(m.text).groups())
        if last[0] >= unsigned and last[1] >= bad and last[2] >= old:
            return last
    return last


def param(v: Vehicle, name: str) -> float:
    v.mav.param_request_read_send(1, 1, name.encode(), -1)
    m = v.recv("PARAM_VALUE", timeout=5, cond=lambda m: m.param_id == name)
    assert m is not None, f"no PARAM_VALUE for {name}"
    return m.param_value


def exit_line(proc) -> str:
    proc.stop()
    time.sleep(0.2)
    lines = [line for line in proc.output if line.startswith("sitl: signing:")]
    assert lines, "\n".join(proc.output[-20:])
    return lines[-1]


def test_a_signed_ground_station_flies_a_mission_and_hears_only_signed_frames(signed_sitl):
    v = connect(signed_sitl.tcp_port)
    try:
        assert v.set_mode("GUIDED") == mavlink.MAV_RESULT_ACCEPTED
        assert v.arm() == mavlink.MAV_RESULT_ACCEPTED
        ack = v.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 1.5)
        assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
        assert v.wait_altitude(1.5) is not None
        start = v.recv("LOCAL_POSITION_NED")
        v.fly_body(2.0, 0.5)
        end = v.recv("LOCAL_POSITION_NED")
        assert ((end.x - start.x) ** 2 + (end.y - start.y) ** 2) ** 0.5 > 0.3, "the setpoints did not move it"
        ack = v.command(mavlink.MAV_CMD_NAV_LAND)
        assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
        assert v.wait_armed(False, timeout=30) is not None, "never landed and disarmed"
        s = v.conn.mav.signing
        # pymavlink with a key drops anything unsigned or badly signed: there was nothing of the kind.
        assert (s.badsig_count, s.reject_count) == (0, 0), (s.badsig_count, s.reject_count)
        assert s.goodsig_count > 100, s.goodsig_count
    finally:
        v.close()
    assert exit_line(signed_sitl) == "sitl: signing: 0 refused: 0 unsigned, 0 bad signature, 0 replayed, 0 too old"


def test_thousands_of_unsigned_commands_setpoints_and_param_sets_are_all_refused(signed_sitl):
    gcs = connect(signed_sitl.tcp_port)
    attacker = connect(signed_sitl.tcp_port, key=None, system=200)
    per_kind = 1000
    try:
        wpnav = param(gcs, "WPNAV_SPEED")
        for i in range(per_kind):
            # Arm (forced), GUIDED, takeoff, in turn: each would change the vehicle at once.
            cmd, p1, p2, p7 = [(400, 1, 2989, 0), (176, 1, GUIDED, 0), (22, 0, 0, 5)][i % 3]
            attacker.mav.command_long_send(1, 1, cmd, 0, p1, p2, 0, 0, 0, 0, p7)
            attacker.mav.set_position_target_local_ned_send(0, 1, 1, 8, 1479, 0, 0, 0, 2.0, 0, -1.0, 0, 0, 0, 0, 0.5)
            attacker.mav.param_set_send(1, 1, b"WPNAV_SPEED", 123.0 + i, mavlink.MAV_PARAM_TYPE_REAL32)
            if i % 100 == 0:
                attacker.conn.recv_match(blocking=False)  # keep its socket drained
        for _ in range(5):
            attacker.mav.radio_status_send(200, 190, 0, 0, 50, 0, 0)  # ArduPilot's exception
        sent = 3 * per_kind
        counts = refusals(gcs, unsigned=sent)
        # Every frame is refused, unless the attacker outran the vehicle loop: the newest frames
        # beyond its link's inbound share (INBOUND_DEPTH) are then dropped unread, before any
        # signature check, and counted when the link closes (checked below, after it has).
        assert counts is not None and counts[1:] == (0, 0) and counts[0] > sent // 2, counts
        hb = latest_heartbeat(gcs)
        assert not hb.base_mode & ARMED and hb.custom_mode == STABILIZE, hb
        assert param(gcs, "WPNAV_SPEED") == wpnav
        assert abs(gcs.recv("GLOBAL_POSITION_INT").relative_alt) < 100, "it moved"
        # Nothing the attacker sent was answered (a COMMAND_ACK would be addressed to it).
        acks = []
        while (m := attacker.conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)) is not None:
            acks.append(m)
        assert acks == []
        # The signed link still commands.
        assert gcs.set_mode("GUIDED") == mavlink.MAV_RESULT_ACCEPTED
    finally:
        gcs.close()
        attacker.close()
    line = exit_line(signed_sitl)
    refused = int(re.match(r"sitl: signing: (\d+) refused", line).group(1))
    dropped = sum(int(m.group(1)) for out in signed_sitl.output if (m := DROPPED.search(out)))
    assert refused + dropped == sent, (refused, dropped, line)
    assert line == f"sitl: signing: {refused} refused: {refused} unsigned, 0 bad signature, 0 replayed, 0 too old"


def test_a_replayed_signed_frame_is_refused_on_its_link_and_on_another(signed_sitl):
    gcs = connect(signed_sitl.tcp_port)
    other = connect(signed_sitl.tcp_port, key=None, system=200)
    try:
        guided = gcs.mav.command_long_encode(1, 1, mavlink.MAV_CMD_DO_SET_MODE, 0,
                                            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED, 0, 0, 0, 0, 0)
        frame = guided.pack(gcs.mav)  # signed: the bytes an eavesdropper records
        assert frame[2] & 1, "pymavlink signed it"
        gcs.conn.write(frame)
        ack = gcs.recv("COMMAND_ACK", cond=lambda m: m.command == mavlink.MAV_CMD_DO_SET_MODE)
        assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
        assert gcs.set_mode("LOITER") == mavlink.MAV_RESULT_ACCEPTED
        gcs.conn.write(frame)  # replayed on its own link
        other.conn.write(frame)  # and on another
        assert refusals(gcs, old=2) == (0, 0, 2)
        assert latest_heartbeat(gcs).custom_mode == LOITER, "a replay changed the mode"
    finally:
        gcs.close()
        other.close()
    assert exit_line(signed_sitl) == "sitl: signing: 2 refused: 0 unsigned, 0 bad signature, 2 replayed, 0 too old"


def test_a_frame_signed_with_the_wrong_key_is_refused(signed_sitl):
    gcs = connect(signed_sitl.tcp_port)
    intruder = connect(signed_sitl.tcp_port, key=WRONG_KEY, system=200)
    try:
        for _ in range(20):
            intruder.mav.command_long_send(1, 1, 400, 0, 1, 2989, 0, 0, 0, 0, 0)
        assert refusals(gcs, bad=20) == (0, 20, 0)
        assert not latest_heartbeat(gcs).base_mode & ARMED
        # Its pymavlink drops everything the vehicle sends it: signed with another key.
        assert intruder.recv("HEARTBEAT", timeout=2) is None
        assert intruder.conn.mav.signing.badsig_count > 0
    finally:
        gcs.close()
        intruder.close()


def test_setup_signing_turns_signing_on_and_the_key_is_never_logged(sitl_bin, tmp_path):
    proc = SitlProcess.start(sitl_bin, tmp_path)  # no key: as today, until SETUP_SIGNING
    try:
        v = connect(proc.tcp_port, key=None)
        v.mav.setup_signing_send(1, 1, list(KEY), int((time.time() - 1420070400) * 1e5))
        v.conn.setup_signing(KEY, sign_outgoing=True)
        assert v.statustext("Signing: key set by link") is not None, v.texts
        assert v.set_mode("GUIDED") == mavlink.MAV_RESULT_ACCEPTED
        unsigned = connect(proc.tcp_port, key=None, system=200)
        unsigned.mav.command_long_send(1, 1, 400, 0, 1, 2989, 0, 0, 0, 0, 0)
        assert refusals(v, unsigned=1) == (1, 0, 0)
        # The all-zero key (MAVProxy's `signing remove`) turns it off again.
        v.mav.setup_signing_send(1, 1, [0] * 32, 0)
        v.conn.disable_signing()  # what the vehicle says next is unsigned
        assert v.statustext("Signing: off") is not None, v.texts
        v.close()
        unsigned.close()
    finally:
        proc.stop()
    time.sleep(0.2)
    logged = b"".join(p.read_bytes() for p in proc.tlogs())
    assert logged and KEY not in logged
    assert KEY.hex() not in "\n".join(proc.output) and PASSPHRASE not in "\n".join(proc.output)


def test_mavproxy_signing_setup_connects_and_commands(sitl_bin, tmp_path):
    proc = SitlProcess.start(sitl_bin, tmp_path)
    try:
        with MavProxy(proc.tcp_port, tmp_path) as child:
            child.expect("Detected vehicle 1:1")
            child.expect("STABILIZE>")
            child.sendline(f"signing setup {PASSPHRASE}")
            child.expect("Sent secret_key")
            child.expect("Signing: key set by link")
            child.sendline("mode guided")
            child.expect("DO_SET_MODE: ACCEPTED")
            child.expect("GUIDED>")
            child.sendline("arm throttle")
            child.expect("COMPONENT_ARM_DISARM: ACCEPTED")
            child.expect("ARMED")  # from the (signed) heartbeat
            child.sendline("disarm")
            child.expect("DISARMED")
    finally:
        proc.stop()
    time.sleep(0.2)
    assert any(line.startswith("sitl: signing: ") for line in proc.output), proc.output[-10:]


class SignedPilot(fly.RecordingPilot):
    """The rig's pilot, signing from its first command on."""

    def __init__(self, address: str, timeout: float = 30.0):
        super().__init__(address, timeout)
        self.conn.setup_signing(KEY, sign_outgoing=True)


@pytest.fixture(scope="module")
def companion_bin() -> Path:
    return fly.cargo_binary("companion", "companion")


def test_the_companion_and_the_sitl_fly_250_policy_steps_signed(sitl_bin, companion_bin, tmp_path, key_file):
    model = ROOT / "models/d3qn.onnx"
    if not model.exists():
        pytest.skip("models/d3qn.onnx is not shipped")
    rig = fly.Rig(tmp_path, sitl_bin, companion_bin, model, ROOT / "maps/map_a.toml", speedup=4.0, max_steps=250, pilot_class=SignedPilot,
                  sitl_extra=["--signing-key", str(key_file)], companion_extra=["--signing-key-file", str(key_file)])
    try:
        rig.pilot.takeoff(1.5)
        rows = fly.fly_steps(rig.pilot, rig.decision_log, 250, timeout=150)
        assert len(rows) >= 250, "\n".join(rig.companion.lines[-10:])
        assert not rig.pilot.collided
        assert (1, 191) in rig.pilot.heard, "the companion's signed heartbeat was routed to the pilot"
        assert any("signed" in line for line in rig.companion.lines if "autopilot link" in line)
        s = rig.pilot.conn.mav.signing
        assert (s.badsig_count, s.reject_count) == (0, 0)
    finally:
        rig.close()
    time.sleep(0.2)
    line = [line for line in rig.sitl.lines if line.startswith("sitl: signing:")][-1]
    assert line.startswith("sitl: signing: 0 refused"), line
    assert PASSPHRASE not in "\n".join(rig.companion.lines)


def test_the_companion_with_a_key_refuses_an_autopilot_that_does_not_sign(sitl_bin, companion_bin, tmp_path,
                                                                          key_file):
    """A spoofed or unconfigured autopilot link: the SITL has no key, so nothing it sends is signed.
    The companion drops every frame, so it never hears a heartbeat or GUIDED, and never flies."""
    model = ROOT / "models/d3qn.onnx"
    if not model.exists():
        pytest.skip("models/d3qn.onnx is not shipped")
    rig = fly.Rig(tmp_path, sitl_bin, companion_bin, model, ROOT / "maps/map_a.toml", speedup=4.0, max_steps=250,
                  companion_extra=["--signing-key-file", str(key_file)])
    try:
        rig.pilot.takeoff(1.5)
        rig.pilot.run_for(1.0)
        start = rig.pilot.position
        rig.pilot.run_for(24.0)  # the companion would have flown ~100 steps
        end = rig.pilot.position
        moved = math.hypot(end.x - start.x, end.y - start.y)
        decided = rig.decisions()
    finally:
        rig.close()
    time.sleep(0.2)
    said = "\n".join(rig.companion.lines)
    assert "frames from the link refused" in said, said[-2000:]
    assert moved < 0.3, f"the vehicle moved {moved:.2f} m on the companion's unsigned link"
    assert not decided, decided[:3]


def test_the_companion_refuses_a_key_file_others_may_read(companion_bin, tmp_path, key_file):
    key_file.chmod(0o644)
    out = subprocess.run([str(companion_bin), "--signing-key-file", str(key_file)], capture_output=True,
                             text=True, timeout=30)
    assert out.returncode != 0
    said = out.stdout + out.stderr
    assert "too open" in said and "0644" in said, said
    assert PASSPHRASE not in said
