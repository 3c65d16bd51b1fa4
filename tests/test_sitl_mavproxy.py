"""MAVProxy (the PyPI package) connects to the `sitl` binary's ground-station TCP port, shows the flight
mode in its prompt, changes it, arms, and fetches the parameters (MAVFTP is refused, so it falls back to
the parameter protocol)."""

import sys
from pathlib import Path

import pexpect
import pytest

MAVPROXY = Path(sys.executable).parent / "mavproxy.py"


@pytest.mark.skipif(not MAVPROXY.exists(), reason="MAVProxy is not installed in this venv (scripts/bootstrap.sh)")
def test_mavproxy_shows_mode_and_armed_state(sitl, tmp_path):
    state = tmp_path / "mavproxy"
    state.mkdir()
    child = pexpect.spawn(
        sys.executable,
        [str(MAVPROXY), "--master", f"tcp:127.0.0.1:{sitl.tcp_port}", "--nowait", "--state-basedir", str(state)],
        cwd=str(tmp_path),
        encoding="utf-8",
        timeout=30,
    )
    log = []
    child.logfile_read = type("Log", (), {"write": lambda self, s: log.append(s), "flush": lambda self: None})()
    try:
        child.expect("Detected vehicle 1:1")
        child.expect("STABILIZE>")
        child.sendline("mode guided")
        child.expect("DO_SET_MODE: ACCEPTED")
        child.expect("GUIDED>")
        child.sendline("arm throttle")
        child.expect("COMPONENT_ARM_DISARM: ACCEPTED")
        child.expect("ARMED")
        child.expect(r"Received (\d+) parameters")
        assert int(child.match.group(1)) >= 10
        child.sendline("param show GUID_TIMEOUT")
        child.expect(r"GUID_TIMEOUT\s+3\.0")
        child.sendline("disarm")
        child.expect("DISARMED")
    except pexpect.TIMEOUT:
        pytest.fail("MAVProxy never showed it; its output:\n" + "".join(log))
    finally:
        child.terminate(force=True)
    assert "fence breach" not in "".join(log)
