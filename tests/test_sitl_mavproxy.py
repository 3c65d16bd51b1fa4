"""MAVProxy (the PyPI package) connects to the `sitl` binary's ground-station TCP port, shows the flight
mode in its prompt, changes it, arms, and fetches the parameters (MAVFTP is refused, so it falls back to
the parameter protocol)."""

from helpers.mavproxy import MavProxy


def test_mavproxy_shows_mode_and_armed_state(sitl, tmp_path):
    with MavProxy(sitl.tcp_port, tmp_path) as child:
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
