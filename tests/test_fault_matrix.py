"""The fault matrix: the real `sitl` and the real `companion`, flying the SHIPPED policy
(models/d3qn.onnx) on map A at `--speedup 2`, with one fault injected per flight while the policy flies,
cleared a few simulated seconds later, and the reaction measured:

| fault | expected |
|---|---|
| depth stream stall (SIM_DEPTH_FAIL 1) | hold within 0.5 s wall + braking; resumes when cleared |
| blank frames (SIM_DEPTH_BLANK 1) | hold ("depth blind"); resumes when cleared |
| frozen frames (SIM_DEPTH_FREEZE 1) | hold ("depth frozen"); resumes when cleared |
| 20 % frame loss (SIM_DEPTH_LOSS 0.2) | keeps flying, decisions continue |
| +300 ms latency (SIM_DEPTH_DELAY 300) | hold ("too old" / "ms old"); resumes when cleared |
| 20 % MAVLink loss on the companion link (SIM_LINK_LOSS 0.2, mask 2) | keeps flying (or holds briefly) |
| companion SIGKILL | GUID_TIMEOUT stops the vehicle; no resume |
| companion link cut 5 s (SIM_LINK_CUT 5, mask 2) | GUID_TIMEOUT stop during the cut; flies again after |
| ground-station link cut 5 s (mask 1) | no effect: the companion keeps flying |

Every flight must end with no collision. The nine flights run at once (one thread each, each with its
own processes on free ports) in a module fixture; one test per fault then asserts on its result, so a
failure names the fault. Times are simulated (LOCAL_POSITION_NED.time_boot_ms at 20 Hz, the injection
time from a TIMESYNC answer just before the PARAM_SET, decision times from the frames' capture
timestamps), so a loaded machine changes the figures little. The measured matrix is written as
fault_matrix.md and fault_matrix.json to the module's tmp dir and to $FAULT_MATRIX_OUT when set.

    SITL_BIN=... COMPANION_BIN=... .venv/bin/python -m pytest -q tests/test_fault_matrix.py
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import fly  # noqa: E402

SHIPPED_MODEL = ROOT / "models/d3qn.onnx"
MAP_A = ROOT / "maps/map_a.toml"
SPEEDUP = 2.0
GUID_TIMEOUT_S = 3.0  # the SITL's default, as ArduCopter's
POLICY_HZ = 5.0
STEPS_BEFORE_FAULT = 25
FAULT_SIM_S = 4.0  # how long a depth fault lasts (simulated s) before it is cleared
FLY_FAULT_SIM_S = 8.0  # ... a fault the vehicle should fly through
CUT_WALL_S = 5.0
STOPPED_MPS, MOVING_MPS = 0.1, 0.3
AFTER_RESUME_SIM_S = 5.0  # flight watched (for collisions) once it flies again
WALL_LIMIT_S = 420.0  # the whole matrix, start to end


@dataclass(frozen=True)
class Fault:
    name: str
    label: str
    expect: str  # "hold": companion holds, then resumes; "fly": flies through; "guid": GUID_TIMEOUT stop
    inject: tuple = ()  # (param, value) set in order, the last one is the fault
    clear: tuple = ()  # (param, value) that end it
    stop_within_s: float | None = None
    reasons: tuple = ()  # any of these in a companion STATUSTEXT after the injection
    resume: bool = True
    cut: bool = False  # SIM_LINK_CUT: ends by itself after CUT_WALL_S wall seconds
    kill: bool = False


FAULTS = [
    Fault("stall", "depth stream stall (SIM_DEPTH_FAIL=1)", "hold", (("SIM_DEPTH_FAIL", 1),),
          (("SIM_DEPTH_FAIL", 0),), 2.5, ("no depth frame",)),
    Fault("blank", "blank frames (SIM_DEPTH_BLANK=1)", "hold", (("SIM_DEPTH_BLANK", 1),),
          (("SIM_DEPTH_BLANK", 0),), 2.0, ("depth blind",)),
    Fault("frozen", "frozen frames (SIM_DEPTH_FREEZE=1)", "hold", (("SIM_DEPTH_FREEZE", 1),),
          (("SIM_DEPTH_FREEZE", 0),), 2.0, ("depth frozen",)),
    Fault("loss20", "20% frame loss (SIM_DEPTH_LOSS=0.2)", "fly", (("SIM_DEPTH_LOSS", 0.2),),
          (("SIM_DEPTH_LOSS", 0),)),
    Fault("delay300", "+300 ms latency (SIM_DEPTH_DELAY=300)", "hold", (("SIM_DEPTH_DELAY", 300),),
          (("SIM_DEPTH_DELAY", 0),), 2.0, ("too old", "ms old")),
    # Not in the brief's list: SITL frames have no latency of their own, so +300 ms makes them exactly
    # max_frame_age_s (0.3 s) old; this row shows the age check with a margin.
    Fault("delay400", "+400 ms latency (SIM_DEPTH_DELAY=400)", "hold", (("SIM_DEPTH_DELAY", 400),),
          (("SIM_DEPTH_DELAY", 0),), 2.0, ("too old", "ms old")),
    Fault("linkloss20", "20% MAVLink loss, companion link (SIM_LINK_LOSS=0.2, mask 2)", "fly",
          (("SIM_LINK_MASK", 2), ("SIM_LINK_LOSS", 0.2)), (("SIM_LINK_LOSS", 0),)),
    Fault("kill", "companion SIGKILL", "guid", stop_within_s=GUID_TIMEOUT_S + 2.0, resume=False, kill=True),
    Fault("compcut", "companion link cut 5 s (SIM_LINK_CUT=5, mask 2)", "guid",
          (("SIM_LINK_MASK", 2), ("SIM_LINK_CUT", CUT_WALL_S)), stop_within_s=GUID_TIMEOUT_S + 2.0, cut=True),
    Fault("gcscut", "ground-station link cut 5 s (SIM_LINK_CUT=5, mask 1)", "fly",
          (("SIM_LINK_MASK", 1), ("SIM_LINK_CUT", CUT_WALL_S)), cut=True),
]


@dataclass
class Result:
    fault: str
    label: str
    expect: str
    error: str | None = None
    t_inject: float | None = None  # simulated s
    t_clear: float | None = None
    speed_at_injection: float | None = None
    stop_s: float | None = None  # from injection to speed < 0.1 m/s
    stop_distance_m: float | None = None
    hold_max_speed: float | None = None  # from stop + 0.5 s to the clear
    decisions_before: int = 0
    decisions_during: int = 0  # frame capture time between injection and clear
    decisions_expected: float = 0.0  # at 5 Hz over that window
    max_decision_gap_s: float | None = None  # during the fault
    mean_speed_during: float | None = None  # path length / time, injection to clear
    resumed: bool = False
    resume_decision_s: float | None = None  # clear → first decision on a frame captured after it
    resume_speed_s: float | None = None  # clear → speed > 0.3 m/s
    moved_after_stop: float | None = None  # max speed after the stop (no-resume cases)
    gcs_gap_wall_s: float | None = None  # longest silence on the ground-station link
    texts: list = field(default_factory=list)  # STATUSTEXTs from the injection on, (t - t_inject, text)
    reasons: list = field(default_factory=list)  # the companion's, deduplicated
    collisions: int = 0
    collision_texts: list = field(default_factory=list)
    panics: list = field(default_factory=list)
    sim_end: float | None = None
    wall_s: float | None = None


crossing_time = fly.crossing_time


def position_at(track, t: float):
    """(x, y) at simulated time `t`, interpolated along `track` rows (t, x, y, vx, vy)."""
    for a, b in zip(track, track[1:]):
        if a[0] <= t <= b[0]:
            f = 0.0 if b[0] == a[0] else (t - a[0]) / (b[0] - a[0])
            return a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2])
    return None


def path_between(points, t0: float, t1: float) -> float | None:
    """Horizontal metres along `points` rows (t, x, y, ...) from `t0` to `t1` (interpolated ends)."""
    start, end = position_at(points, t0), position_at(points, t1)
    if start is None or end is None:
        return None
    pts = [start] + [(p[1], p[2]) for p in points if t0 < p[0] < t1] + [end]
    return sum(math.dist(a, b) for a, b in zip(pts, pts[1:]))


def run_scenario(fault: Fault, out: Path, binaries, start_gate: threading.Semaphore) -> Result:
    res = Result(fault.name, fault.label, fault.expect)
    wall0 = time.monotonic()
    rig = None
    try:
        with start_gate:  # start-ups (model load, takeoff) a few at a time on a small machine
            rig = fly.Rig(out, *binaries, SHIPPED_MODEL, MAP_A, SPEEDUP)
            p = rig.pilot
            for name, _ in fault.inject + fault.clear:
                if p.get_param(name) is None:
                    raise RuntimeError(f"the sitl binary has no parameter {name} (PARAM_REQUEST_READ unanswered)")
            p.takeoff(1.5)
        # The policy flies; inject once it has flown its first steps and is moving.
        deadline = time.monotonic() + 90
        n = 0
        while time.monotonic() < deadline:
            p.run_for(0.5, wall_limit=2.0)
            n = len(rig.decisions())
            if n >= STEPS_BEFORE_FAULT and p.horizontal_speed() > MOVING_MPS:
                break
        else:
            raise RuntimeError(f"not flying before the fault: {n} decisions, {p.horizontal_speed():.2f} m/s; "
                               f"companion: {rig.companion.lines[-5:]}")
        res.decisions_before = n
        for name, value in fault.inject[:-1]:
            if p.set_param(name, value) is None:
                raise RuntimeError(f"PARAM_SET {name} unanswered")
        t0 = p.sim_now()
        if t0 is None:
            raise RuntimeError("no TIMESYNC answer before the injection")
        res.t_inject = t0
        res.speed_at_injection = p.horizontal_speed()
        if fault.kill:
            rig.companion.kill()
        else:
            name, value = fault.inject[-1]
            stored = p.set_param(name, value)
            if stored is None or abs(stored - value) > 1e-3:
                raise RuntimeError(f"PARAM_SET {name}={value}: vehicle stored {stored}")

        # The fault lasts...
        if fault.cut:
            # ...until the SITL clears SIM_LINK_CUT by itself (a PARAM_VALUE of 0 on every link), or,
            # should that be lost, until positions arrive again after the cut's time.
            cut_start = time.monotonic()
            rx = {"n": len(p.track), "last": time.monotonic(), "gap": 0.0}

            def cut_over():
                now = time.monotonic()
                # The first thing heard after the cut may be the PARAM_VALUE that ends it, before
                # any position: that too ends the silence.
                ended = p.params.get("SIM_LINK_CUT") == 0
                if len(p.track) != rx["n"] or ended:
                    rx["gap"] = max(rx["gap"], now - rx["last"])
                    rx["n"], rx["last"] = len(p.track), now
                heard_again = now - cut_start > CUT_WALL_S + 1.0 and now - rx["last"] < 0.2
                return ended or heard_again

            p.run_for(1e9, wall_limit=CUT_WALL_S + 15, until=cut_over)
            res.gcs_gap_wall_s = round(rx["gap"], 2)
            res.t_clear = p.sim_now() or p.sim_time()
        else:
            p.run_for({"fly": FLY_FAULT_SIM_S, "guid": GUID_TIMEOUT_S + 3.0}.get(fault.expect, FAULT_SIM_S))
            for name, value in fault.clear:
                if p.set_param(name, value) is None:
                    raise RuntimeError(f"PARAM_SET {name}={value} (clear) unanswered")
            res.t_clear = p.sim_now() or p.sim_time()

        # After: until it flies again (or long enough to see it does not).
        def resumed():
            after = [r for r in rig.decisions() if r["frame_timestamp_us"] / 1e6 > res.t_clear]
            moving = [t for t, _, _, vx, vy in p.track if t > res.t_clear and math.hypot(vx, vy) > MOVING_MPS]
            return bool(after) and bool(moving) and p.sim_time() > moving[0] + AFTER_RESUME_SIM_S

        p.run_for(10.0 + AFTER_RESUME_SIM_S if fault.resume else 3.0, until=resumed if fault.resume else None)
        res.sim_end = p.sim_time()
        analyse(res, fault, rig)
    except Exception as e:  # noqa: BLE001 - recorded, asserted per fault
        res.error = f"{type(e).__name__}: {e}"
        traceback.print_exc()
    finally:
        if rig is not None:
            rig.close()
            res.panics = rig.panics()
            traj = rig.trajectory()
            hit = [r for r in traj if r["collided"]]
            texts = [t for t in (rig.pilot.texts if rig.pilot else []) if "collision" in t.lower()]
            res.collisions = max(len({r["trial"] for r in hit}), len(texts))
            res.collision_texts = texts
            if fault.name == "gcscut" and res.error is None:
                analyse_gcs_cut(res, traj)
        res.wall_s = round(time.monotonic() - wall0, 1)
    return res


def analyse(res: Result, fault: Fault, rig: fly.Rig) -> None:
    p = rig.pilot
    t0, t1 = res.t_inject, res.t_clear
    track = p.track
    speeds = [(t, math.hypot(vx, vy)) for t, _, _, vx, vy in track]
    fault_speeds = [(t, v) for t, v in speeds if t0 <= t <= t1]
    stop = crossing_time(fault_speeds, t0, STOPPED_MPS)
    if stop is not None:
        res.stop_s = round(stop - t0, 3)
        d = path_between(track, t0, stop)
        res.stop_distance_m = None if d is None else round(d, 3)
        hold = [v for t, v in speeds if stop + 0.5 <= t <= t1]
        res.hold_max_speed = round(max(hold), 3) if hold else None
        later = [v for t, v in speeds if t >= stop + 0.5]
        res.moved_after_stop = round(max(later), 3) if later else None
    rows = rig.decisions()
    during = sorted(r["frame_timestamp_us"] / 1e6 for r in rows if t0 < r["frame_timestamp_us"] / 1e6 <= t1)
    res.decisions_during = len(during)
    res.decisions_expected = round(POLICY_HZ * (t1 - t0), 1)
    edges = [t0] + during + [t1]
    res.max_decision_gap_s = round(max(b - a for a, b in zip(edges, edges[1:])), 3)
    d = path_between(track, t0, t1)
    res.mean_speed_during = None if d is None or t1 <= t0 else round(d / (t1 - t0), 3)
    after = sorted(r["frame_timestamp_us"] / 1e6 for r in rows if r["frame_timestamp_us"] / 1e6 > t1)
    moving = [t for t, v in speeds if t > t1 and v > MOVING_MPS]
    res.resume_decision_s = round(after[0] - t1, 3) if after else None
    res.resume_speed_s = round(moving[0] - t1, 3) if moving else None
    res.resumed = bool(after) and bool(moving)
    res.texts = [(round(t - t0, 2), text) for t, text in p.timed_texts if t >= t0 - 0.05]
    seen = []
    for _, text in res.texts:
        if text.startswith("Companion") and text not in seen:
            seen.append(text)
    res.reasons = seen


def analyse_gcs_cut(res: Result, traj: list[dict]) -> None:
    """The ground station heard nothing during its own cut: speeds there come from the SITL's
    trajectory CSV (10 Hz, simulated time_s), written whatever the links do."""
    pts = [(r["time_s"], r["x"], r["y"]) for r in traj]
    d = path_between(pts, res.t_inject, res.t_clear)
    if d is not None and res.t_clear > res.t_inject:
        res.mean_speed_during = round(d / (res.t_clear - res.t_inject), 3)


def markdown(results: list[Result]) -> str:
    def f(v, digits=2):
        return "—" if v is None else f"{v:.{digits}f}"

    lines = [
        f"Fault matrix: shipped model, map A, `--speedup {SPEEDUP:g}`, fault after ≥{STEPS_BEFORE_FAULT} policy "
        f"steps, cleared after {FAULT_SIM_S:g} s (holds) / {FLY_FAULT_SIM_S:g} s (fly-through) simulated or "
        f"at the end of a {CUT_WALL_S:g} s wall cut. Times simulated, from the injection.",
        "",
        "| fault | expected | speed at injection m/s | stop s | stop distance m | held max m/s | decisions "
        "during / 5 Hz | mean speed during m/s | resumed (first decision / >0.3 m/s after clear, s) | "
        "companion STATUSTEXT | collisions |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        if r.error:
            lines.append(f"| {r.label} | {r.expect} | ERROR: {r.error} | | | | | | | | {r.collisions} |")
            continue
        resumed = (f"yes ({f(r.resume_decision_s)} / {f(r.resume_speed_s)})" if r.resumed
                   else f"no ({f(r.resume_decision_s)} / {f(r.resume_speed_s)})")
        reasons = "; ".join(x.replace("|", "/") for x in r.reasons) or "—"
        lines.append(
            f"| {r.label} | {r.expect} | {f(r.speed_at_injection)} | {f(r.stop_s)} | {f(r.stop_distance_m)} | "
            f"{f(r.hold_max_speed)} | {r.decisions_during} / {r.decisions_expected:g} | {f(r.mean_speed_during)} | "
            f"{resumed} | {reasons} | {r.collisions} |")
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def matrix(tmp_path_factory):
    if not SHIPPED_MODEL.exists():
        pytest.skip("models/d3qn.onnx is not shipped")
    binaries = (fly.cargo_binary("sitl", "sitl"), fly.cargo_binary("companion", "companion"))
    base = tmp_path_factory.mktemp("fault_matrix")
    gate = threading.Semaphore(3)
    results: dict[str, Result] = {}

    def work(fault):
        results[fault.name] = run_scenario(fault, base / fault.name, binaries, gate)

    threads = [threading.Thread(target=work, args=(f,), daemon=True, name=f.name) for f in FAULTS]
    for t in threads:
        t.start()
    deadline = time.monotonic() + WALL_LIMIT_S
    for t in threads:
        t.join(max(0.0, deadline - time.monotonic()))
    for f in FAULTS:
        results.setdefault(f.name, Result(f.name, f.label, f.expect, error=f"not finished in {WALL_LIMIT_S:g} s"))
    ordered = [results[f.name] for f in FAULTS]
    table = markdown(ordered)
    dirs = [base] + ([Path(os.environ["FAULT_MATRIX_OUT"])] if os.environ.get("FAULT_MATRIX_OUT") else [])
    for d in dirs:
        d.mkdir(parents=True, exist_ok=True)
        (d / "fault_matrix.md").write_text(table)
        (d / "fault_matrix.json").write_text(json.dumps([asdict(r) for r in ordered], indent=1))
    print("\n" + table + f"\n(written to {', '.join(map(str, dirs))})")
    return results


def describe(r: Result) -> str:
    return json.dumps({k: v for k, v in asdict(r).items() if k != "texts"}, indent=1) + "\ntexts: " + str(r.texts)


@pytest.mark.parametrize("fault", FAULTS, ids=[f.name for f in FAULTS])
def test_fault_reaction(matrix, fault):
    r = matrix[fault.name]
    info = describe(r)
    assert r.error is None, info
    assert not r.panics, info
    assert r.collisions == 0, f"collision: {r.collision_texts}\n{info}"
    assert r.speed_at_injection > MOVING_MPS, f"not flying at the injection\n{info}"

    if fault.expect == "hold":
        assert r.stop_s is not None, f"never below {STOPPED_MPS} m/s during the fault\n{info}"
        assert r.stop_s <= fault.stop_within_s, f"stopped {r.stop_s:.2f} s after (limit {fault.stop_within_s})\n{info}"
        assert r.hold_max_speed is not None and r.hold_max_speed < 0.15, f"did not hold\n{info}"
        assert any(s in text for text in r.reasons for s in fault.reasons), \
            f"no STATUSTEXT with {fault.reasons}: {r.reasons}\n{info}"
        # No decision on frames captured once the hold is established.
        assert r.decisions_during <= POLICY_HZ * (fault.stop_within_s - 0.5), f"decisions during the hold\n{info}"
        assert r.resumed, f"did not fly again after the fault was cleared\n{info}"
    elif fault.expect == "fly":
        assert r.decisions_during >= 0.6 * r.decisions_expected, f"decisions stopped during the fault\n{info}"
        assert r.mean_speed_during is not None and r.mean_speed_during > MOVING_MPS, f"slowed down\n{info}"
        if fault.name == "gcscut":
            assert r.gcs_gap_wall_s is not None and r.gcs_gap_wall_s >= CUT_WALL_S - 1.5, \
                f"the ground-station link was not cut (longest silence {r.gcs_gap_wall_s} s)\n{info}"
        else:
            assert r.stop_s is None or r.max_decision_gap_s < 1.5, f"held for long during the fault\n{info}"
    elif fault.expect == "guid":
        assert r.stop_s is not None, f"never stopped\n{info}"
        # It kept going on its last setpoint (all the policy's actions fly >= 0.4 m/s) until the timeout.
        assert GUID_TIMEOUT_S - 1.0 <= r.stop_s <= fault.stop_within_s, \
            f"stopped {r.stop_s:.2f} s after, not by GUID_TIMEOUT ({GUID_TIMEOUT_S} s)\n{info}"
        # The autopilot holds position after the timeout: it brakes, then comes back to where the brake
        # began, at up to ~0.15 m/s from 0.8 m/s; flying (any action) is >= 0.4 m/s.
        if fault.resume:
            assert r.hold_max_speed is not None and r.hold_max_speed < 0.25, f"did not hold during the cut\n{info}"
            assert r.resumed, f"the companion did not fly again after the link came back\n{info}"
        else:
            assert r.moved_after_stop is not None and r.moved_after_stop < 0.25, f"moved after the stop\n{info}"
            assert r.resume_decision_s is None, f"decisions after the kill?\n{info}"
