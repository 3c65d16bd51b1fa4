"""Soak benchmark: fly `sitl` + `companion` (shipped model) for a long stretch of simulated time with a
fault injected every few simulated minutes, and check that neither program leaks or panics.

    .venv/bin/python scripts/soak.py --sim-minutes 60 --speedup 8      # the benchmark (~8 wall minutes)
    .venv/bin/python scripts/soak.py --sim-minutes 2 --speedup 4       # the quick version (tests/test_soak.py)

The faults cycle through the SITL's SIM_* fault parameters (docs/sitl-mavlink.md, "Fault injection"):
depth stall, blank, frozen, 20 % frame loss, +300 ms latency, 20 % MAVLink loss on the companion link, a
companion-link cut and a ground-station-link cut, each for about --fault-sim-s simulated seconds (a cut
is in wall seconds: at least 4, so the companion's 3 s heartbeat timeout is exercised), then cleared. A
vehicle that crashed is rebooted (PREFLIGHT_REBOOT_SHUTDOWN) and takes off again, as one that landed
or disarmed does; crashes are counted.

At the start (after a warm-up flight) and at the end (after the last fault has been clear for a while)
it samples, for the companion and the SITL, resident memory (VmRSS), CPU time (utime + stime), open
file descriptors and threads from /proc, and reports decisions made (decision-log rows), holds by
reason (the companion's STATUSTEXTs), crashes and panics ("panicked" in either program's output).
Holds are counted from the companion's stderr (its state changes), which also has the ones whose
STATUSTEXT a link fault swallowed. A stretch of 30 simulated s without a decision while no fault was on
(or had been for 10 s) is printed as a WARNING (a failure with --fail-on-stuck).

Exit status 1 on a panic, a program that died, more fds or threads at the end than at the start, or
RSS growth above --max-rss-growth (20 %); 2 on a setup failure. --json writes the report.

Note the companion's frame timeout is wall clock: at --speedup 8 a depth stall is 4 simulated s of
flight on the last setpoint before the stop (0.5 s on the drone), so stalls can end in a wall here.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fly  # noqa: E402

ROOT = fly.ROOT
mavlink = fly.mavlink
STUCK_SIM_S = 30.0
TRANSITION = re.compile(r"^companion: \S+ -> (\S+): (.*)$")

# (label, params set to inject, params set to clear); SIM_LINK_CUT clears itself.
FAULTS = [  # depth and link faults alternate, so a short run sees both kinds
    ("depth stall", [("SIM_DEPTH_FAIL", 1)], [("SIM_DEPTH_FAIL", 0)]),
    ("companion link loss 20%", [("SIM_LINK_MASK", 2), ("SIM_LINK_LOSS", 0.2)], [("SIM_LINK_LOSS", 0)]),
    ("depth blank", [("SIM_DEPTH_BLANK", 1)], [("SIM_DEPTH_BLANK", 0)]),
    ("companion link cut", [("SIM_LINK_MASK", 2), ("SIM_LINK_CUT", None)], []),
    ("depth frozen", [("SIM_DEPTH_FREEZE", 1)], [("SIM_DEPTH_FREEZE", 0)]),
    ("ground-station link cut", [("SIM_LINK_MASK", 1), ("SIM_LINK_CUT", None)], []),
    ("depth loss 20%", [("SIM_DEPTH_LOSS", 0.2)], [("SIM_DEPTH_LOSS", 0)]),
    ("depth delay 300 ms", [("SIM_DEPTH_DELAY", 300)], [("SIM_DEPTH_DELAY", 0)]),
]


class SoakPilot(fly.RecordingPilot):
    """Also keeps the vehicle's last HEARTBEAT; drops the position track (a long run would grow it)."""

    def __init__(self, address: str, timeout: float = 30.0):
        super().__init__(address, timeout)
        self.heartbeat = None

    def pump(self, timeout: float = 0.1, types=None):
        m = super().pump(timeout)
        if m is None:
            return None
        if m.get_type() == "HEARTBEAT":  # RecordingPilot/Pilot return only the vehicle's (1, 1)
            self.heartbeat = m
        if len(self.track) > 1000:
            del self.track[:-100]
        return m if types is None or m.get_type() in types else None

    def armed(self) -> bool:
        return self.heartbeat is not None and bool(self.heartbeat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)


class RowCounter:
    """Counts decision-log rows by reading only what was appended since the last call."""

    def __init__(self, path: Path):
        self.path, self.offset, self.rows, self.partial = path, 0, 0, b""

    def count(self) -> int:
        if not self.path.exists():
            return self.rows
        with open(self.path, "rb") as f:
            f.seek(self.offset)
            data = self.partial + f.read()
            self.offset = f.tell()
        *lines, self.partial = data.split(b"\n")
        self.rows += sum(1 for line in lines if line and not line.startswith(b"wall_s"))
        return self.rows


def reason_of(text: str) -> str:
    """'Companion: stop, depth frame 412 ms old' -> 'stop, depth frame N ms old' (figures folded)."""
    return re.sub(r"\d+(\.\d+)?", "N", text.removeprefix("Companion: "))


def stats(proc: fly.Process) -> dict | None:
    try:
        return fly.proc_stats(proc.proc.pid) if proc.alive() else None
    except (FileNotFoundError, ProcessLookupError):
        return None


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sim-minutes", type=float, default=60.0)
    p.add_argument("--speedup", type=float, default=8.0)
    p.add_argument("--map", type=Path, default=ROOT / "maps/map_a.toml")
    p.add_argument("--model", type=Path, default=ROOT / "models/d3qn.onnx")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--fault-every-sim-s", type=float, default=None,
                   help="simulated seconds between fault starts [180; less for short runs]")
    p.add_argument("--fault-sim-s", type=float, default=10.0, help="how long each fault lasts, simulated s")
    p.add_argument("--warmup-sim-s", type=float, default=15.0, help="flight before the first resource sample")
    p.add_argument("--settle-sim-s", type=float, default=15.0, help="fault-free flight before the last sample")
    p.add_argument("--max-rss-growth", type=float, default=0.20, help="allowed RSS growth, start to end")
    p.add_argument("--out", type=Path, help="output directory [runs/soak-<time>]")
    p.add_argument("--json", type=Path, help="write the report here too")
    p.add_argument("--depth-std", type=float, default=None,
                   help="set SIM_DEPTH_STD (m at 1 m) first: a camera whose frames are never bit-identical "
                        "[the SITL's default, 0: a hovering vehicle sees identical frames]")
    p.add_argument("--fail-on-stuck", action="store_true",
                   help=f"also fail when the companion made no decision for {STUCK_SIM_S:g} simulated s "
                        "with no fault on (reported as a warning otherwise)")
    return p.parse_args(argv)


class Soak:
    def __init__(self, args, rig: fly.Rig):
        self.args, self.rig, self.pilot = args, rig, rig.pilot
        self.rows = RowCounter(rig.decision_log)
        self.sim_elapsed = 0.0  # simulated seconds flown in all, across reboots (time_boot_ms restarts)
        self.last_t = None
        self.crashes = self.takeoffs = 0
        self.crash_texts: list[str] = []
        self.texts_seen = 0
        self.injected: Counter = Counter()
        self.start = self.end = None
        # Liveness: simulated s since the last decision, not counting faults (and 10 s after each).
        self.last_progress = 0.0
        self.last_rows = 0
        self.stuck: list[dict] = []
        self.stuck_now = False

    def advance(self) -> None:
        t = self.pilot.sim_time()
        if math.isnan(t):
            return
        if self.last_t is not None:
            self.sim_elapsed += t - self.last_t if t >= self.last_t else t  # a reboot: time from 0
        self.last_t = t

    def pump(self) -> None:
        self.pilot.pump(0.1)
        self.advance()

    def run(self, sim_s: float, fault: bool = False) -> None:
        """Flies `sim_s` simulated seconds, taking off again whenever the vehicle is down."""
        end = self.sim_elapsed + sim_s
        deadline = time.monotonic() + 4 * sim_s / self.args.speedup + 20
        next_check = 0.0
        while self.sim_elapsed < end and time.monotonic() < deadline:
            self.pump()
            self.check_vehicle()
            if time.monotonic() >= next_check:
                self.check_progress(fault)
                next_check = time.monotonic() + 0.25

    def check_progress(self, fault: bool) -> None:
        """Notes a stretch of STUCK_SIM_S simulated s without a decision while no fault was on."""
        n = self.rows.count()
        if n > self.last_rows or fault:
            if self.stuck_now:
                key = "decisions_again_after_s" if n > self.last_rows else "fault_injected_after_s"
                self.stuck[-1][key] = round(self.sim_elapsed - self.stuck[-1]["at_s"], 1)
            self.last_rows, self.stuck_now = n, False
            self.last_progress = self.sim_elapsed + (10.0 if fault else 0.0)
            return
        if not self.stuck_now and self.sim_elapsed - self.last_progress > STUCK_SIM_S:
            last = [t for t in self.pilot.texts if t.startswith("Companion")][-1:]
            self.stuck.append({"at_s": round(self.last_progress, 1), "last_companion_text": last[0] if last else None})
            self.stuck_now = True
            print(f"soak: {self.sim_elapsed / 60:6.2f} min: WARNING no decision for {STUCK_SIM_S:g} s with no fault on "
                  f"(last companion text: {last})", flush=True)

    def takeoff(self) -> None:
        self.pilot.heartbeat = None
        self.pilot.takeoff(1.5)
        self.takeoffs += 1

    def check_vehicle(self) -> None:
        """Takes off again after a crash (rebooting first, as the SITL needs), a landing or a disarm."""
        p = self.pilot
        new = p.texts[self.texts_seen:]
        self.texts_seen = len(p.texts)
        crashed = [t for t in new if "collision" in t.lower()]  # "Crash: collision with NAME", then "Crash: Disarming"
        if crashed:
            self.crashes += 1
            self.crash_texts.extend(crashed)
        hb = p.heartbeat
        critical = hb is not None and hb.system_status == mavlink.MAV_STATE_CRITICAL
        if not (crashed or critical or (hb is not None and not p.armed())):
            return
        print(f"soak: {self.sim_elapsed / 60:6.2f} min: vehicle down ({'; '.join(crashed) or 'disarmed'}), "
              "taking off again", flush=True)
        p.wait_disarmed(30)  # a crash disarms
        if crashed or critical:
            ack = p.command(mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1)
            if ack is None or ack.result != mavlink.MAV_RESULT_ACCEPTED:
                raise RuntimeError(f"reboot after the crash refused: {ack}")
            p.wait("HEARTBEAT", lambda m: m.system_status != mavlink.MAV_STATE_CRITICAL, 10)
            p.position = None  # time restarts from 0
            self.last_t = None
        self.takeoff()

    def sample(self) -> dict:
        return {"companion": stats(self.rig.companion), "sitl": stats(self.rig.sitl),
                "decisions": self.rows.count(), "sim_s": round(self.sim_elapsed, 2),
                "wall_s": round(time.monotonic() - self.wall0, 2)}

    def inject(self, label: str, params, cut_wall: float) -> None:
        for name, value in params:
            value = cut_wall if value is None else value
            if self.pilot.set_param(name, value) is None:
                raise RuntimeError(f"PARAM_SET {name}={value}: no answer (does the SITL have it?)")
        self.injected[label] += 1

    def wait_cut_over(self, cut_wall: float) -> None:
        deadline = time.monotonic() + cut_wall + 15
        while self.pilot.params.get("SIM_LINK_CUT") != 0 and time.monotonic() < deadline:
            self.pump()
        self.check_progress(fault=True)
        if self.pilot.set_param("SIM_LINK_MASK", 2) is None:
            raise RuntimeError("no answer after a link cut")

    def fly(self) -> None:
        a = self.args
        total = a.sim_minutes * 60.0
        self.wall0 = time.monotonic()
        if a.depth_std is not None and self.pilot.set_param("SIM_DEPTH_STD", a.depth_std) is None:
            raise RuntimeError("SIM_DEPTH_STD: no answer")
        self.takeoff()
        self.last_progress = self.sim_elapsed + 10.0
        self.run(a.warmup_sim_s)
        self.start = self.sample()
        n = 0
        last_fault_start = total - a.settle_sim_s - a.fault_sim_s
        next_fault = self.sim_elapsed + max(0.0, a.every - a.fault_sim_s)
        while self.sim_elapsed < total - a.settle_sim_s:
            if next_fault <= self.sim_elapsed <= last_fault_start:
                label, inject, clear = FAULTS[n % len(FAULTS)]
                n += 1
                print(f"soak: {self.sim_elapsed / 60:6.2f} min: {label}", flush=True)
                self.pilot.params.pop("SIM_LINK_CUT", None)
                self.inject(label, inject, a.cut_wall)
                if clear:
                    self.run(a.fault_sim_s, fault=True)
                    self.inject(label + " (cleared)", clear, a.cut_wall)
                    self.injected.pop(label + " (cleared)")
                else:
                    self.wait_cut_over(a.cut_wall)
                next_fault = self.sim_elapsed + a.every - a.fault_sim_s
            self.run(min(1.0, max(0.05, total - a.settle_sim_s - self.sim_elapsed)))
            if not (self.rig.companion.alive() and self.rig.sitl.alive()):
                raise RuntimeError("a program died")
        self.run(a.settle_sim_s)
        self.end = self.sample()


def main(argv=None) -> int:
    args = parse_args(argv)
    total = args.sim_minutes * 60.0
    args.every = args.fault_every_sim_s or min(180.0, max(25.0, total / (len(FAULTS) + 1)))
    args.cut_wall = max(4.0, args.fault_sim_s / args.speedup)
    out = args.out or ROOT / "runs" / time.strftime("soak-%Y%m%d-%H%M%S")
    out.mkdir(parents=True, exist_ok=True)
    if not args.model.exists():
        print(f"soak: {args.model} not found", file=sys.stderr)
        return 2
    sitl_bin, companion_bin = fly.cargo_binary("sitl", "sitl"), fly.cargo_binary("companion", "companion")
    try:
        rig = fly.Rig(out, sitl_bin, companion_bin, args.model, args.map, args.speedup, args.seed,
                      position_interval_us=0, pilot_class=SoakPilot)
    except Exception as e:  # noqa: BLE001
        print(f"soak: could not start: {e}", file=sys.stderr)
        return 2
    print(f"soak: {args.sim_minutes:g} simulated min at {args.speedup:g}x on {args.map.name}; a fault every "
          f"{args.every:g} s for {args.fault_sim_s:g} s (cuts {args.cut_wall:g} wall s); out {out}", flush=True)
    soak = Soak(args, rig)
    report: dict = {"sim_minutes": args.sim_minutes, "speedup": args.speedup, "map": str(args.map),
                    "fault_every_sim_s": args.every, "fault_sim_s": args.fault_sim_s, "cut_wall_s": args.cut_wall}
    try:
        soak.fly()
    except Exception as e:  # noqa: BLE001
        print(f"soak: aborted: {type(e).__name__}: {e}", file=sys.stderr)
        report["error"] = f"{type(e).__name__}: {e}"
        soak.end = soak.sample()
    finally:
        alive = {"companion": rig.companion.alive(), "sitl": rig.sitl.alive()}
        rig.close()
    companion_texts = [t for t in rig.pilot.texts if t.startswith("Companion")]
    # State changes from the companion's stderr ("companion: Flying -> Holding(Frozen): Companion: stop, ..."):
    # complete, where the STATUSTEXTs that reach the ground station miss those sent during link faults.
    changes = [m.groups() for m in (TRANSITION.match(line) for line in rig.companion.lines) if m]
    report.update({
        "start": soak.start, "end": soak.end, "sim_s_flown": round(soak.sim_elapsed, 1),
        "faults": dict(soak.injected), "crashes": soak.crashes, "crash_texts": soak.crash_texts,
        "takeoffs": soak.takeoffs,
        "holds": dict(Counter(reason_of(text) for to, text in changes if to.startswith("Holding"))),
        "state_changes": dict(Counter(reason_of(text) for _, text in changes)),
        "companion_texts_at_gcs": dict(Counter(reason_of(t) for t in companion_texts)),
        "panics": rig.panics(), "alive_at_end": alive,
        "exit_codes": {"companion": rig.companion.proc.returncode, "sitl": rig.sitl.proc.returncode},
        "decisions_total": len(fly.decisions(rig.decision_log)),
        "stuck": soak.stuck,
    })
    report["failures"] = verdict(report, args.max_rss_growth)
    if args.fail_on_stuck and soak.stuck:
        report["failures"].append(f"no decisions for > {STUCK_SIM_S:g} s with no fault on: {soak.stuck}")
    print_report(report)
    text = json.dumps(report, indent=1, default=str)
    (out / "soak.json").write_text(text)
    if args.json:
        args.json.write_text(text)
    return 1 if report["failures"] else 0


def verdict(r: dict, max_growth: float) -> list[str]:
    bad = []
    if r.get("error"):
        bad.append(f"aborted: {r['error']}")
    if r["panics"]:
        bad.append(f"panic: {r['panics'][:3]}")
    for name, alive in r["alive_at_end"].items():
        if not alive:
            bad.append(f"{name} died (exit {r['exit_codes'].get(name)})")
    for name in ("companion", "sitl"):
        s, e = (r["start"] or {}).get(name), (r["end"] or {}).get(name)
        if not s or not e:
            bad.append(f"{name}: no resource sample at {'start' if not s else 'end'}")
            continue
        if e["fds"] > s["fds"]:
            bad.append(f"{name}: open fds grew {s['fds']} -> {e['fds']}")
        if e["threads"] > s["threads"]:
            bad.append(f"{name}: threads grew {s['threads']} -> {e['threads']}")
        if e["rss_kib"] > s["rss_kib"] * (1 + max_growth):
            bad.append(f"{name}: RSS grew {s['rss_kib']} -> {e['rss_kib']} KiB (> {max_growth:.0%})")
    return bad


def print_report(r: dict) -> None:
    s, e = r["start"] or {}, r["end"] or {}
    sim = (e.get("sim_s") or 0) - (s.get("sim_s") or 0)
    wall = (e.get("wall_s") or 0) - (s.get("wall_s") or 0)
    print(f"\nsoak: sampled over {sim / 60:.2f} simulated min ({wall:.0f} wall s) of {r['sim_minutes']:g} flown")
    print("| process | RSS start MiB | RSS end MiB | growth | CPU s (start → end) | CPU % of a core | fds | threads |")
    print("|---|---|---|---|---|---|---|---|")
    for name in ("companion", "sitl"):
        a, b = s.get(name), e.get(name)
        if not a or not b:
            print(f"| {name} | {'—' if not a else a['rss_kib'] / 1024:} | — | — | — | — | — | — |")
            continue
        growth = (b["rss_kib"] - a["rss_kib"]) / a["rss_kib"]
        cpu = b["cpu_s"] - a["cpu_s"]
        print(f"| {name} | {a['rss_kib'] / 1024:.1f} | {b['rss_kib'] / 1024:.1f} | {growth:+.1%} | "
              f"{a['cpu_s']:.1f} → {b['cpu_s']:.1f} | {100 * cpu / wall if wall > 0 else float('nan'):.1f} | "
              f"{a['fds']} → {b['fds']} | {a['threads']} → {b['threads']} |")
    print(f"decisions: {r['decisions_total']} in all ({(e.get('decisions') or 0) - (s.get('decisions') or 0)} "
          f"between the samples); takeoffs {r['takeoffs']}; crashes {r['crashes']} {r['crash_texts'][:5]}")
    print(f"faults injected: {r['faults']}")
    print(f"holds (companion stderr): {r['holds']}")
    print(f"companion state changes (stderr): {r['state_changes']}")
    print(f"companion STATUSTEXT seen at the ground station: {r['companion_texts_at_gcs']}")
    print(f"panics: {len(r['panics'])}")
    for s_ in r.get("stuck", []):
        print(f"WARNING: no decisions for > {STUCK_SIM_S:g} simulated s from {s_['at_s']} s with no fault on: {s_}")
    print("soak: " + ("FAIL: " + "; ".join(r["failures"]) if r["failures"] else "OK"))


if __name__ == "__main__":
    sys.exit(main())
