"""The main job: fly the shipped D3QN policy in the simulator, as a pilot would.

Starts `sitl` (the vehicle) and `companion` (the policy) as separate processes, then, over MAVLink as a
ground station: GUIDED, arm, take off, and once the takeoff is done the companion flies (it commands
only an armed, airborne vehicle in GUIDED). Shows live status while it flies the set number of steps,
lands, disarms and draws the trajectory over the map.

    scripts/fly.sh [--map maps/map_a.toml] [--model models/d3qn.onnx] [--steps 250] [--speedup 1]

MAVProxy or any pymavlink script can connect alongside while it flies: `mavproxy.py --master
tcp:127.0.0.1:5760` (or UDP 14550, which the SITL also sends to). Outputs go to runs/fly-<time>/:
the SITL's .tlog and trajectory CSV, the companion's decisions.csv and recorded depth frames, both
programs' logs, and trajectory.png.

The HIL tests (tests/test_hil_*.py) fly with the same `Pilot` and launchers.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import shutil
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
mavlink = mavutil.mavlink
GUIDED = 4
GCS_SYSTEM, GCS_COMPONENT = 255, 190
VEHICLE = (1, 1)  # the autopilot's system and component


# The packages whose binaries are built together, as scripts/build-release.sh builds them: cargo
# unifies dependency features over one invocation's packages, so one package at a time would
# compile most dependencies once per package.
BINARY_PACKAGES = ("sitl", "companion", "train")


def cargo_binary(package: str, name: str, release: bool = True) -> Path:
    """Builds the binaries of BINARY_PACKAGES and returns `package`'s `name` ($<NAME>_BIN overrides)."""
    env_override = os.environ.get(f"{name.upper().replace('-', '_')}_BIN")
    if env_override:
        return Path(env_override)
    assert package in BINARY_PACKAGES, f"{package} is not one of {BINARY_PACKAGES}"
    cmd = ["cargo", "build", "-q", "--bins", "--message-format=json"]
    cmd += [arg for p in BINARY_PACKAGES for arg in ("-p", p)]
    if release:
        cmd.append("--release")
    out = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout
    for line in out.splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg.get("executable") and msg["target"]["name"] == name:
            return Path(msg["executable"])
    raise RuntimeError(f"cargo did not report an executable for {package}/{name}")


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


_live: set = set()  # every Process started and not yet stopped (stop_all)
_live_lock = threading.Lock()


def stop_all() -> None:
    """Stops every program started through `Process.start` that is still running (exit handlers)."""
    with _live_lock:
        procs = list(_live)
    for p in procs:
        p.stop()


@dataclass(eq=False)
class Process:
    """A started program whose combined output is kept (and copied to a log file)."""

    name: str
    proc: subprocess.Popen
    log: Path
    lines: list[str] = field(default_factory=list)

    @classmethod
    def start(cls, name: str, argv: list[str], log: Path, cwd: Path = ROOT, ready: str | None = None,
              timeout: float = 30.0) -> "Process":
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=cwd)
        me = cls(name, proc, log)
        with _live_lock:
            _live.add(me)
        seen = threading.Event()

        def pump() -> None:
            with open(log, "w") as f:
                for line in proc.stdout:
                    me.lines.append(line.rstrip("\n"))
                    f.write(line)
                    f.flush()
                    if ready is None or line.startswith(ready):
                        seen.set()
            seen.set()

        threading.Thread(target=pump, daemon=True).start()
        if ready is not None and (not seen.wait(timeout) or proc.poll() is not None):
            me.stop()
            raise RuntimeError(f"{name} did not start:\n" + "\n".join(me.lines))
        return me

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, signal_first: bool = True) -> int:
        if self.proc.poll() is None:
            if signal_first:
                self.proc.terminate()
            else:
                self.proc.kill()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        with _live_lock:
            _live.discard(self)
        return self.proc.returncode

    def kill(self) -> None:
        self.stop(signal_first=False)


def start_sitl(binary: Path, out: Path, map_path: Path, speedup: float, seed: int | None, links: list[str],
               depth_out: str, extra: list[str] | None = None) -> Process:
    """`seed` None: no --seed (seed 0, and east on a map without yaw_deg); a seed also draws the start
    heading on such a map (docs/sitl-mavlink.md)."""
    argv = [str(binary), "--map", str(map_path), "--speedup", str(speedup), "--log-dir", str(out),
            "--depth-out", depth_out]
    if seed is not None:
        argv += ["--seed", str(seed)]
    for link in links:
        argv += ["--mavlink", link]
    argv += extra or []
    return Process.start("sitl", argv, out / "sitl.log", ready="sitl: ready")


def spawn_heading_deg(lines: list[str]) -> float | None:
    """The start heading the SITL announced in its output `lines` (`sitl: spawn at x X y Y, yaw_deg D
    (...)`): degrees, counter-clockwise from east (the map's convention); None if it did not say."""
    for line in lines:
        if line.startswith("sitl: spawn at") and "yaw_deg " in line:
            return float(line.split("yaw_deg ", 1)[1].split()[0])
    return None


def start_companion(binary: Path, out: Path, model: Path, link: str, depth_listen: str,
                    max_steps: int | None, extra: list[str] | None = None, record_depth: bool = True) -> Process:
    argv = [str(binary), "--mavlink", link, "--depth-listen", depth_listen, "--model", str(model),
            "--decision-log", str(out / "decisions.csv"), "--status-interval-s", "5"]
    if record_depth:
        argv += ["--record-depth", str(out / "depth.dndf")]
    if max_steps is not None:
        argv += ["--max-steps", str(max_steps)]
    argv += extra or []
    return Process.start("companion", argv, out / "companion.log", ready="companion: autopilot link")


def decisions(path: Path) -> list[dict]:
    """The companion's decision log so far (rows as dicts of floats)."""
    if not path.exists():
        return []
    with open(path) as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f) if row.get("q9")]


class Pilot:
    """A ground station that does what the pilot of the drone would, over pymavlink."""

    def __init__(self, address: str, timeout: float = 30.0):
        self.conn = mavutil.mavlink_connection(address, source_system=GCS_SYSTEM, source_component=GCS_COMPONENT,
                                               autoreconnect=False)
        if self.conn.wait_heartbeat(timeout=timeout) is None:
            raise RuntimeError(f"no heartbeat on {address}")
        self.texts: list[str] = []
        self.heard: set[tuple[int, int]] = set()  # (system, component) of every sender seen
        self.position = None  # last LOCAL_POSITION_NED
        self.collided = False

    def close(self) -> None:
        self.conn.close()

    def pump(self, timeout: float = 0.1, types=None):
        """Reads one message (keeping STATUSTEXT and position), or None after `timeout`."""
        m = self.conn.recv_match(blocking=True, timeout=timeout)
        if m is None:
            return None
        kind = m.get_type()
        source = (m.get_srcSystem(), m.get_srcComponent())
        self.heard.add(source)
        if kind == "STATUSTEXT":
            # The autopilot routes other components' texts (the companion's) here too.
            self.texts.append(m.text)
            if source == VEHICLE and "collision" in m.text.lower():
                self.collided = True
            return m if types is None or kind in types else None
        if source != VEHICLE:
            return None  # e.g. the companion's HEARTBEAT, routed by the autopilot
        if kind == "LOCAL_POSITION_NED":
            self.position = m
        return m if types is None or kind in types else None

    def wait(self, types, cond=lambda m: True, timeout: float = 10.0):
        types = [types] if isinstance(types, str) else types
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = self.pump(min(0.2, max(0.01, deadline - time.monotonic())), types)
            if m is not None and cond(m):
                return m
        return None

    def command(self, command: int, *params: float, timeout: float = 10.0):
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(1, 1, command, 0, *p)
        return self.wait("COMMAND_ACK", lambda m: m.command == command, timeout)

    def set_mode(self, mode: int) -> None:
        ack = self.command(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)
        if ack is None or ack.result != mavlink.MAV_RESULT_ACCEPTED:
            raise RuntimeError(f"mode {mode} refused: {ack}")
        if self.wait("HEARTBEAT", lambda m: m.custom_mode == mode) is None:
            raise RuntimeError(f"heartbeat never showed mode {mode}")

    def arm(self, timeout: float = 30.0) -> None:
        """Arms, retrying while pre-arm checks fail (as a pilot waits for a GPS fix)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            ack = self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            if ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED:
                return
            time.sleep(1.0)
        raise RuntimeError("could not arm: " + "; ".join(t for t in self.texts if "PreArm" in t))

    def altitude(self) -> float:
        return -self.position.z if self.position is not None else float("nan")

    def takeoff(self, altitude: float, timeout: float = 60.0) -> None:
        """GUIDED, arm, NAV_TAKEOFF and wait until the autopilot says the takeoff is over (IN_AIR)."""
        # Copter streams EXTENDED_SYS_STATE only when asked; its landed state says when a takeoff is over.
        self.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 500_000)
        self.set_mode(GUIDED)
        self.arm()
        ack = self.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, altitude)
        if ack is None or ack.result != mavlink.MAV_RESULT_ACCEPTED:
            raise RuntimeError(f"takeoff refused: {ack}")
        done = self.wait("EXTENDED_SYS_STATE", lambda m: m.landed_state == mavlink.MAV_LANDED_STATE_IN_AIR, timeout)
        if done is None:
            raise RuntimeError(f"takeoff did not finish; altitude {self.altitude():.2f} m")

    def land(self, timeout: float = 120.0) -> None:
        """LAND and wait for the autopilot to disarm on the ground."""
        ack = self.command(mavlink.MAV_CMD_NAV_LAND)
        if ack is None or ack.result != mavlink.MAV_RESULT_ACCEPTED:
            raise RuntimeError(f"land refused: {ack}")
        self.wait_disarmed(timeout)

    def wait_disarmed(self, timeout: float) -> None:
        armed = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if self.wait("HEARTBEAT", lambda m: not m.base_mode & armed, timeout) is None:
            raise RuntimeError("still armed")

    def horizontal_speed(self) -> float:
        return math.hypot(self.position.vx, self.position.vy) if self.position is not None else float("nan")


def fly_steps(pilot: Pilot, log: Path, steps: int, timeout: float, status=None) -> list[dict]:
    """Waits while the companion takes `steps` decisions (from its decision log), with live status."""
    deadline = time.monotonic() + timeout
    next_status = 0.0
    rows: list[dict] = []
    while time.monotonic() < deadline and not pilot.collided:
        pilot.pump(0.1)
        if time.monotonic() >= next_status:
            rows = decisions(log)
            if status is not None:
                status(pilot, rows)
            if len(rows) >= steps:
                break
            next_status = time.monotonic() + 0.5
    return decisions(log)


def path_length(trajectory_csv: Path) -> float:
    """Metres flown (horizontal) along the SITL's trajectory CSV."""
    with open(trajectory_csv) as f:
        pts = [(float(r["x"]), float(r["y"])) for r in csv.DictReader(f)]
    return sum(math.dist(a, b) for a, b in zip(pts, pts[1:]))


def print_status(pilot: Pilot, rows: list[dict]) -> None:
    p = pilot.position
    if rows:
        last = rows[-1]
        act = f"action {int(last['action'])} (v {last['forward_mps']:.1f} m/s, yaw {last['yaw_rate_rps']:+.2f} rad/s)"
    else:
        act = "waiting for the companion"
    where = f"N {p.x:6.2f} E {p.y:6.2f} alt {-p.z:4.2f} m, {math.hypot(p.vx, p.vy):.2f} m/s" if p else "no position"
    print(f"\rstep {len(rows):4d}  {where}  {act}   ", end="", flush=True)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--map", type=Path, default=ROOT / "maps/map_a.toml")
    p.add_argument("--model", type=Path, default=ROOT / "models/d3qn.onnx")
    p.add_argument("--steps", type=int, default=250, help="policy decisions to fly (5 per simulated second)")
    p.add_argument("--speedup", type=float, default=1.0, help="simulated seconds per wall second")
    p.add_argument("--seed", type=int, default=None,
                   help="the SITL's seed (noise; and the start heading on a map without yaw_deg) [none: east]")
    p.add_argument("--altitude", type=float, default=1.5, help="takeoff altitude, m")
    p.add_argument("--out", type=Path, help="output directory [runs/fly-<time>]")
    p.add_argument("--link", choices=["tcp", "serial"], default="tcp",
                   help="companion to autopilot: the SITL's TCP port, or a serial pty pair made with socat")
    p.add_argument("--free-ports", action="store_true",
                   help="use free ports instead of 5760/5762/14550/14600 (for a busy machine)")
    args = p.parse_args()

    if not args.model.exists():
        print(f"fly: {args.model} not found (train one, or pass --model)", file=sys.stderr)
        return 2
    out = args.out or ROOT / "runs" / time.strftime("fly-%Y%m%d-%H%M%S")
    out.mkdir(parents=True, exist_ok=True)
    print("fly: building sitl and companion (release)...", flush=True)
    sitl_bin, companion_bin = cargo_binary("sitl", "sitl"), cargo_binary("companion", "companion")

    gcs_port, comp_port, udp_port, depth_port = (5760, 5762, 14550, 14600)
    if args.free_ports:
        gcs_port, comp_port, udp_port, depth_port = (free_port(), free_port(), free_port(socket.SOCK_DGRAM),
                                                     free_port(socket.SOCK_DGRAM))
    links = [f"tcpin:127.0.0.1:{gcs_port}", f"udpout:127.0.0.1:{udp_port}"]
    socat = None
    if args.link == "serial":
        if shutil.which("socat") is None:
            print("fly: --link serial needs socat (bash scripts/bootstrap.sh)", file=sys.stderr)
            return 2
        a, b = out / "tty-sitl", out / "tty-companion"
        socat = subprocess.Popen(["socat", f"pty,raw,echo=0,link={a}", f"pty,raw,echo=0,link={b}"])
        for _ in range(50):
            if a.exists() and b.exists():
                break
            time.sleep(0.1)
        links.append(f"serial:{a}:921600")
        companion_link = f"serial:{b}:921600"
    else:
        links.append(f"tcpin:127.0.0.1:{comp_port}")
        companion_link = f"tcpout:127.0.0.1:{comp_port}"

    procs: list[Process] = []
    try:
        sitl = start_sitl(sitl_bin, out, args.map, args.speedup, args.seed, links, f"127.0.0.1:{depth_port}")
        procs.append(sitl)
        companion = start_companion(companion_bin, out, args.model, companion_link, f"127.0.0.1:{depth_port}",
                                    args.steps)
        procs.append(companion)
        print(f"fly: sitl on tcp:127.0.0.1:{gcs_port} and udp 127.0.0.1:{udp_port}; companion on {companion_link}")
        pilot = Pilot(f"tcp:127.0.0.1:{gcs_port}")
        print(f"fly: GUIDED, arm, takeoff to {args.altitude} m")
        pilot.takeoff(args.altitude)
        print("fly: takeoff done; the companion has the vehicle")
        # A 5 Hz policy flies `steps` decisions in steps/5 simulated seconds; allow slack for start-up.
        rows = fly_steps(pilot, out / "decisions.csv", args.steps, timeout=30 + 2 * args.steps / 5 / args.speedup,
                         status=print_status)
        print()
        if pilot.collided:
            print("fly: COLLISION: " + next(t for t in pilot.texts if "collision" in t.lower()))
        else:
            print(f"fly: {len(rows)} steps flown; landing")
            pilot.land()
            print("fly: landed and disarmed")
    finally:
        for proc in reversed(procs):
            proc.stop()
        if socat is not None:
            socat.terminate()
            socat.wait()

    trajectories = sorted(out.glob("sitl-*.csv"))
    png = out / "trajectory.png"
    if trajectories:
        argv = [str(sitl_bin), "render-map", str(args.map), "--out", str(png)]
        for t in trajectories:
            argv += ["--trajectory", str(t)]
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
        print(f"fly: flew {path_length(trajectories[-1]):.1f} m; trajectory {png}")
    rows = decisions(out / "decisions.csv")
    if rows:
        lat = sorted(r["frame_to_setpoint_us"] for r in rows)
        print(f"fly: {len(rows)} decisions; frame-to-setpoint median {lat[len(lat) // 2]:.0f} µs; log {out}")
    return 1 if pilot.collided else 0


# --- Helpers for fault injection and long runs (tests/test_fault_matrix.py, scripts/soak.py) ---------


def trajectory(csv_path: Path) -> list[dict]:
    """The SITL's trajectory CSV (`trial,time_s,x,y,z,yaw,collided`, 10 Hz while armed) as dicts of floats."""
    if not csv_path.exists():
        return []
    with open(csv_path) as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f) if row.get("collided")]


class RecordingPilot(Pilot):
    """A `Pilot` that keeps a timeline of what it reads, whichever wait reads it: every vehicle
    LOCAL_POSITION_NED as `track` rows (simulated s, x, y, vx, vy), every STATUSTEXT as `timed_texts`
    (simulated s of the last position seen, text), and the last PARAM_VALUE of each name in `params`
    (with `param_log`: (simulated s, name, value) for each one)."""

    def __init__(self, address: str, timeout: float = 30.0):
        super().__init__(address, timeout)
        self.track: list[tuple[float, float, float, float, float]] = []
        self.timed_texts: list[tuple[float, str]] = []
        self.params: dict[str, float] = {}
        self.param_log: list[tuple[float, str, float]] = []

    def sim_time(self) -> float:
        """Latest simulated time seen in LOCAL_POSITION_NED, s (nan before the first)."""
        return self.position.time_boot_ms / 1000 if self.position is not None else float("nan")

    def pump(self, timeout: float = 0.1, types=None):
        m = super().pump(timeout)
        if m is None:
            return None
        kind = m.get_type()
        if kind == "LOCAL_POSITION_NED":
            self.track.append((m.time_boot_ms / 1000, m.x, m.y, m.vx, m.vy))
        elif kind == "STATUSTEXT":
            self.timed_texts.append((self.sim_time(), m.text))
        elif kind == "PARAM_VALUE":
            self.params[m.param_id] = m.param_value
            self.param_log.append((self.sim_time(), m.param_id, m.param_value))
        return m if types is None or kind in types else None

    def set_param(self, name: str, value: float, timeout: float = 5.0) -> float | None:
        """PARAM_SET to the autopilot (1, 1); the value it stored, or None if it never answered
        (an unknown name: ArduPilot ignores those too). Retries once, as MAVProxy does."""
        for _ in range(2):
            self.conn.mav.param_set_send(1, 1, name.encode(), float(value), mavlink.MAV_PARAM_TYPE_REAL32)
            m = self.wait("PARAM_VALUE", lambda m: m.param_id == name, timeout / 2)
            if m is not None:
                return m.param_value
        return None

    def get_param(self, name: str, timeout: float = 3.0) -> float | None:
        """PARAM_REQUEST_READ by name; None if the autopilot does not have it."""
        self.conn.mav.param_request_read_send(1, 1, name.encode(), -1)
        m = self.wait("PARAM_VALUE", lambda m: m.param_id == name, timeout)
        return m.param_value if m is not None else None

    def sim_now(self, timeout: float = 3.0) -> float | None:
        """The autopilot's simulated clock now, s: the tc1 of its answer to a TIMESYNC request, which
        it handles in order with what is sent after it (so a PARAM_SET sent next acts at about this
        time). None without an answer."""
        ts1 = time.monotonic_ns()
        self.conn.mav.timesync_send(0, ts1)
        m = self.wait("TIMESYNC", lambda m: m.ts1 == ts1 and m.tc1 != 0, timeout)
        return m.tc1 / 1e9 if m is not None else None

    def run_for(self, sim_seconds: float, wall_limit: float | None = None, until=None) -> None:
        """Reads (and records) for `sim_seconds` of simulated time, or until `until()` is true, or for
        at most `wall_limit` wall seconds (default: generous for a loaded machine)."""
        start = self.sim_time()
        deadline = time.monotonic() + (wall_limit if wall_limit is not None else 4 * sim_seconds + 10)
        while time.monotonic() < deadline:
            self.pump(0.1)
            now = self.sim_time()
            if not math.isnan(start) and now - start >= sim_seconds:
                return
            if math.isnan(start):
                start = now
            if until is not None and until():
                return


def proc_stats(pid: int) -> dict:
    """A process's resources from /proc: resident memory (KiB), CPU time (s), open fds, threads."""
    status = {}
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            key, _, value = line.partition(":")
            status[key] = value.strip()
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    ticks = os.sysconf("SC_CLK_TCK")
    return {
        "rss_kib": int(status["VmRSS"].split()[0]),
        "cpu_s": (int(fields[11]) + int(fields[12])) / ticks,  # utime, stime (fields 14, 15 of stat)
        "fds": len(os.listdir(f"/proc/{pid}/fd")),
        "threads": int(status["Threads"]),
    }


_ports_given: set[int] = set()
_ports_lock = threading.Lock()


def unique_free_port(kind: int = socket.SOCK_STREAM) -> int:
    """`free_port`, never the same number twice in this process (rigs started from several threads)."""
    with _ports_lock:
        while True:
            port = free_port(kind)
            if port not in _ports_given:
                _ports_given.add(port)
                return port


class Rig:
    """`sitl` + `companion` + a `RecordingPilot`, on free ports: endpoint 0 of the SITL is the ground
    station's tcpin (the pilot), endpoint 1 the companion's tcpin (SIM_LINK_MASK bits 1 and 2)."""

    def __init__(self, out: Path, sitl_bin: Path, companion_bin: Path, model: Path, map_path: Path,
                 speedup: float, seed: int = 0, max_steps: int | None = None, position_interval_us: int = 50_000,
                 companion_extra: list[str] | None = None, pilot_class: type = RecordingPilot,
                 sitl_extra: list[str] | None = None, record_depth: bool = True):
        out.mkdir(parents=True, exist_ok=True)
        self.out = out
        self.gcs_port, comp_port = unique_free_port(), unique_free_port()
        depth_port = unique_free_port(socket.SOCK_DGRAM)
        links = [f"tcpin:127.0.0.1:{self.gcs_port}", f"tcpin:127.0.0.1:{comp_port}"]
        self.sitl = start_sitl(sitl_bin, out, map_path, speedup, seed, links, f"127.0.0.1:{depth_port}",
                               sitl_extra)
        self.companion = None
        self.pilot = None
        try:
            self.companion = start_companion(companion_bin, out, model, f"tcpout:127.0.0.1:{comp_port}",
                                             f"127.0.0.1:{depth_port}", max_steps, companion_extra,
                                             record_depth)
            self.pilot = pilot_class(f"tcp:127.0.0.1:{self.gcs_port}")
            if position_interval_us:
                self.pilot.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
                                   position_interval_us)
        except BaseException:
            self.close()
            raise
        self.decision_log = out / "decisions.csv"

    def decisions(self) -> list[dict]:
        return decisions(self.decision_log)

    def trajectory(self) -> list[dict]:
        """The SITL's trajectory CSV rows so far (it flushes once a wall second; all of it after close)."""
        files = sorted(self.out.glob("sitl-*.csv"))
        return trajectory(files[-1]) if files else []

    def panics(self) -> list[str]:
        return [f"{p.name}: {line}" for p in (self.sitl, self.companion) if p is not None
                for line in p.lines if "panicked" in line]

    def close(self) -> None:
        if self.pilot is not None:
            self.pilot.close()
        if self.companion is not None:
            self.companion.stop()
        self.sitl.stop()


if __name__ == "__main__":
    sys.exit(main())


def crossing_time(samples, after: float, speed: float):
    """When the speed first falls below `speed` after time `after`, interpolated between the
    (time, speed) samples; None if it never does."""
    prev = None
    for t, v in samples:
        if t > after and v < speed:
            if prev is None or prev[1] <= v:
                return t
            (t0, v0) = prev
            return max(after, t0 + (t - t0) * (v0 - speed) / (v0 - v))
        prev = (t, v)
    return None
