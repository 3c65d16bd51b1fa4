"""`train eval` through the real processes: the policy flown by `companion` against `sitl` over MAVLink.

    .venv/bin/python scripts/eval_mavlink.py --maps maps/map_a.toml,maps/map_b.toml,maps/map_c.toml \\
        --trials 20 --seed 8 [--model models/d3qn.onnx] [--max-steps 500] [--speedup 4] [--jobs 2] \\
        [--out runs/eval-mavlink] [--map-yaw] [--shard I/N]

Each trial is a fresh `sitl --seed S --random-yaw` (S = seed × 1000 + trial index, so every map gets the
same headings, as in `train eval`) and a fresh `companion --max-steps N` on free ports; a ground station
(scripts/fly.py's `Rig` and `Pilot`) sets GUIDED, arms and takes off to the map's spawn altitude, and
from the end of the takeoff the companion flies. The start heading is drawn by the SITL from its seed,
uniformly in [0°, 360°), on every map, as `train eval` draws one on every map (`--map-yaw`: a map's
`yaw_deg` wins instead, so map A's trials all start at 45°).

A step is one decision of the companion (a row of its decision log). A trial is complete when the
companion has taken `--max-steps` decisions and the vehicle has not collided before the last
decision's 0.2 s were over; a collision ends it with the decisions taken before it (their frames
captured before the collision, which the SITL's trajectory CSV times). A trial that makes no progress
(the companion holding) for longer than the steps need is incomplete ("stalled").

Writes OUT/eval.json (the schema of `train eval`'s, plus `"path": "mavlink"` and per-trial extras),
OUT/table.md, OUT/<map>.csv (every trial's trajectory, `trial,time_s,x,y,z,yaw,collided` from the SITL's
own log) and OUT/<map>.png (`sitl render-map`); each trial's logs stay in OUT/<map>/trial-NNN/.
`--shard I/N` flies only the trials whose number, map-major (map k, trial t → k × trials + t), is I
modulo N, as `train eval --shard` does; the shards' folders join with `train eval-merge OUT DIR...`
into the whole evaluation's eval.json (each trial's extras kept), so N machines can fly one sweep.
Binaries: $SITL_BIN / $COMPANION_BIN, else the release builds in $CARGO_TARGET_DIR (default
~/.cache/depthnav-target). Ctrl-C stops every child process.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import csv
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fly  # noqa: E402

ROOT = fly.ROOT
POLICY_PERIOD_S = 0.2  # contract::POLICY_PERIOD_S
FAST_MPS = 0.8  # the fast action's forward speed (contract::ACTIONS)


class Interrupted(Exception):
    """Ctrl-C (or SIGTERM) while flying."""


STOP = threading.Event()  # set on Ctrl-C: every trial's pilot gives up at its next read


class TrialPilot(fly.RecordingPilot):
    """A `RecordingPilot` that stops waiting (in a takeoff too) once Ctrl-C was pressed."""

    def pump(self, timeout: float = 0.1, types=None):
        if STOP.is_set():
            raise Interrupted()
        return super().pump(timeout, types)


def release_binary(name: str, package: str) -> Path:
    override = os.environ.get(f"{name.upper()}_BIN")
    if override:
        return Path(override)
    target = Path(os.environ.get("CARGO_TARGET_DIR", Path.home() / ".cache/depthnav-target"))
    path = target / "release" / name
    if path.exists():
        return path
    return fly.cargo_binary(package, name)


@dataclass
class TrialSpec:
    map_index: int
    map_path: Path
    map_name: str
    altitude: float
    index: int
    sitl_seed: int
    out: Path


def map_info(path: Path) -> tuple[str, float, float | None]:
    """The map's name, spawn altitude and own start heading (`yaw_deg`, as `train eval` reports it)."""
    with open(path, "rb") as f:
        m = tomllib.load(f)
    spawn = m.get("spawn", {})
    yaw = spawn.get("yaw_deg")
    return m.get("name", path.stem), float(spawn.get("altitude", 1.5)), None if yaw is None else float(yaw)


def parse_shard(text: str) -> tuple[int, int]:
    """`I/N` (0-based I < N), as `train eval --shard` takes it."""
    try:
        i, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--shard takes I/N, shard I (0-based) of N: {text!r}") from None
    if n < 1 or not 0 <= i < n:
        raise argparse.ArgumentTypeError(f"--shard {text}: needs 0 <= I < N")
    return i, n


def sitl_trajectory(trial_dir: Path) -> list[dict]:
    files = sorted(trial_dir.glob("sitl-*.csv"))
    return fly.trajectory(files[-1]) if files else []


def fly_trial(spec: TrialSpec, args, bins) -> dict:
    """One trial: start, take off, let the companion fly, stop; the outcome from the logs."""
    sitl_bin, companion_bin = bins
    spec.out.mkdir(parents=True, exist_ok=True)
    for old in list(spec.out.glob("sitl-*")) + list(spec.out.glob("decisions*.csv")):
        old.unlink()  # a rerun into the same directory must not read the last run's logs
    wall_start = time.monotonic()
    extra = [] if args.map_yaw else ["--random-yaw"]
    rig = fly.Rig(spec.out, sitl_bin, companion_bin, args.model, spec.map_path, args.speedup,
                  seed=spec.sitl_seed, max_steps=args.max_steps, position_interval_us=0, sitl_extra=extra,
                  record_depth=False, pilot_class=TrialPilot)
    heading_deg = fly.spawn_heading_deg(rig.sitl.lines)
    pilot = rig.pilot
    end_reason = "steps"
    holds: list[str] = []
    try:
        pilot.takeoff(spec.altitude)
        takeoff_sim_s = pilot.sim_time()
        # Enough simulated time for the steps plus half again for holds; then the trial has stalled.
        sim_limit_s = args.max_steps * POLICY_PERIOD_S * 1.5 + 10.0
        wall_deadline = time.monotonic() + 3 * (sim_limit_s / args.speedup) + 60
        next_read = 0.0
        rows: list[dict] = []
        last_ts_s = None
        while True:
            pilot.pump(0.1)
            if pilot.collided:
                end_reason = "collision"
                break
            now = time.monotonic()
            if now >= next_read:
                next_read = now + 0.25
                rows = rig.decisions()
                if len(rows) >= args.max_steps:
                    last_ts_s = rows[args.max_steps - 1]["frame_timestamp_us"] / 1e6
            # Done once the last decision's period is over (and a little more, for the collision text).
            if last_ts_s is not None and pilot.sim_time() >= last_ts_s + POLICY_PERIOD_S + 0.3:
                break
            if pilot.sim_time() - takeoff_sim_s > sim_limit_s:
                end_reason = "stalled"
                break
            if now > wall_deadline:
                end_reason = "wall timeout"
                break
            if not (rig.sitl.alive() and rig.companion.alive()):
                raise RuntimeError("sitl or companion exited:\n" + "\n".join(rig.sitl.lines[-5:] +
                                                                           rig.companion.lines[-5:]))
        # Holds in flight (after the companion first flew; the wait for TIMESYNC at the start is not one).
        flying = [i for i, t in enumerate(pilot.texts) if t.startswith("Companion: flying policy")]
        holds = [t for t in pilot.texts[flying[0]:] if t.startswith("Companion: stop")] if flying else []
    finally:
        rig.close()  # the SITL flushes its trajectory CSV on exit
    rows = fly.decisions(spec.out / "decisions.csv")
    track = sitl_trajectory(spec.out)
    crash = next((r for r in track if r["collided"]), None)
    collision_text = next((t for t in pilot.texts if "collision with" in t), None)
    collision = collision_text.split("collision with ", 1)[1].strip() if collision_text else None
    if crash is not None:
        flown = [r for r in rows if r["frame_timestamp_us"] / 1e6 < crash["time_s"]]
    else:
        flown = rows[: args.max_steps]
    steps = len(flown)
    end_s = None
    if flown:
        end_s = flown[-1]["frame_timestamp_us"] / 1e6 + POLICY_PERIOD_S
        if crash is not None:
            end_s = min(end_s, crash["time_s"])
    complete = steps >= args.max_steps and (crash is None or crash["time_s"] >= end_s)
    if complete:
        collision = None  # after the last step (while braking): outside the trial, as in training
    start_s = flown[0]["frame_timestamp_us"] / 1e6 if flown else None
    pts = [(r["x"], r["y"]) for r in track if start_s is not None and start_s <= r["time_s"] <= end_s]
    if crash is not None and not complete:
        pts.append((crash["x"], crash["y"]))
    distance = sum(math.dist(a, b) for a, b in zip(pts, pts[1:]))
    fast = sum(1 for r in flown if r["forward_mps"] >= FAST_MPS - 1e-3)
    yaw0 = track[0]["yaw"] if track else None
    return {
        # train eval's Trial fields
        "index": spec.index,
        "heading_rad": math.radians(heading_deg) if heading_deg is not None else None,
        "steps": steps,
        "complete": complete,
        "distance_m": distance,
        "collision": collision if not complete else None,
        "fast_share": fast / max(steps, 1),
        "return_": None,  # the reward needs the trainer's clearance; not measured here
        # this path's extras
        "sitl_seed": spec.sitl_seed,
        "heading_deg": heading_deg,
        "logged_yaw_rad": yaw0,  # the SITL's own log, first row (on the floor): the heading it spawned at
        "decisions_logged": len(rows),
        "end": "steps" if complete else "collision" if crash is not None else end_reason,
        "policy_time_s": (end_s - start_s) if flown else 0.0,
        "first_decision_s": start_s,
        "takeoff_done_s": takeoff_sim_s,
        "holds": holds,
        "wall_s": time.monotonic() - wall_start,
        "out": str(spec.out),
        "_track": track,
        "_end_s": end_s,
    }


def run_with_retries(spec: TrialSpec, args, bins) -> dict:
    for attempt in range(3):
        try:
            return fly_trial(spec, args, bins)
        except Interrupted:
            raise
        except Exception as e:  # a start-up failure (a port taken in between, a slow machine)
            if STOP.is_set():
                raise Interrupted() from e
            if attempt == 2:
                return {"error": f"{type(e).__name__}: {e}", "steps": 0, "complete": False, "collision": None,
                        "distance_m": 0.0, "fast_share": 0.0, "heading_rad": None, "sitl_seed": spec.sitl_seed,
                        "end": "error", "out": str(spec.out), "_track": [], "_end_s": None}
            print(f"eval_mavlink: {spec.map_name} trial {spec.index}: {e}; retrying", file=sys.stderr, flush=True)
    raise AssertionError("unreachable")


def summarise(name: str, path: Path, yaw_deg: float | None, trials: list[dict]) -> dict:
    """`train eval`'s MapResult of these trials (mean_return: none, as no trial has a return)."""
    n = max(len(trials), 1)
    total_steps = sum(t["steps"] for t in trials)
    fast_steps = sum(t["fast_share"] * t["steps"] for t in trials)
    return {
        "name": name,
        "file": str(path),
        "complete": sum(t["complete"] for t in trials),
        "total": len(trials),
        "average_steps": total_steps / n,
        "mean_distance_m": sum(t["distance_m"] for t in trials) / n,
        "collisions": sum(1 for t in trials if t.get("collision")),
        "fast_share": fast_steps / max(total_steps, 1),
        "map_yaw_deg": yaw_deg,
        "mean_return": None,
        "trials": [{k: v for k, v in t.items() if not k.startswith("_")} for t in trials],
    }


def table(results: list[dict]) -> str:
    """`train eval`'s table (train/src/eval.rs `table`), same rows and layout."""
    rows = [
        ("Environment", [r["name"] for r in results]),
        ("Complete/Total", [f"{r['complete']}/{r['total']}" for r in results]),
        ("Average steps", [f"{r['average_steps']:.0f}" for r in results]),
        ("Mean distance (m)", [f"{r['mean_distance_m']:.1f}" for r in results]),
        ("Collisions", [str(r["collisions"]) for r in results]),
        ("Steps at 0.8 m/s", [f"{100 * r['fast_share']:.0f}%" for r in results]),
    ]
    label_w = max(len(label) for label, _ in rows)
    col_w = [max(len(cells[c]) for _, cells in rows) for c in range(len(results))]
    out = ""
    for i, (label, cells) in enumerate(rows):
        out += f"| {label:<{label_w}} |" + "".join(f" {c:>{w}} |" for c, w in zip(cells, col_w)) + "\n"
        if i == 0:
            out += f"|{'-' * (label_w + 2)}|" + "".join(f"{'-' * (w + 1)}:|" for w in col_w) + "\n"
    return out


def write_trajectories(path: Path, trials: list[dict]) -> None:
    """Every trial's SITL trajectory (map frame, ENU) until the trial's end, numbered by trial."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["trial", "time_s", "x", "y", "z", "yaw", "collided"])
        for i, t in enumerate(trials):
            end = t["_end_s"]
            for r in t["_track"]:
                if r["collided"] and t["complete"]:
                    continue  # a touch while braking after the last step: not the trial's
                if end is not None and r["time_s"] > end + 0.5 and not r["collided"]:
                    continue
                w.writerow([i, f"{r['time_s']:.3f}", f"{r['x']:.3f}", f"{r['y']:.3f}", f"{r['z']:.3f}",
                            f"{r['yaw']:.4f}", int(r["collided"])])


def describe(spec: TrialSpec, t: dict, total: int) -> str:
    head = f"{spec.map_name} trial {spec.index + 1:>2}/{total} (sitl --seed {spec.sitl_seed}"
    head += f", heading {t['heading_deg']:5.1f}°)" if t.get("heading_deg") is not None else ")"
    if t.get("error"):
        return f"{head}: ERROR {t['error']}"
    if t["complete"]:
        what = f"complete, {t['steps']} steps"
    elif t["end"] == "collision":
        what = f"collision with {t['collision']} at step {t['steps']}"
    else:
        what = f"{t['end']} after {t['steps']} steps"
    holds = f", {len(t['holds'])} holds" if t.get("holds") else ""
    return f"{head}: {what}, {t['distance_m']:.1f} m{holds}, {t['wall_s']:.0f} s wall"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--maps", default="maps/map_a.toml,maps/map_b.toml,maps/map_c.toml",
                   help="maps, comma-separated")
    p.add_argument("--model", type=Path, default=ROOT / "models/d3qn.onnx")
    p.add_argument("--trials", type=int, default=20, help="trials per map")
    p.add_argument("--seed", type=int, default=7, help="trial i flies `sitl --seed SEED*1000+i`")
    p.add_argument("--max-steps", type=int, default=500, help="decisions of a complete trial (5 per simulated s)")
    p.add_argument("--speedup", type=float, default=4.0, help="simulated seconds per wall second")
    p.add_argument("--jobs", type=int, default=2, help="trials flown at once")
    p.add_argument("--out", type=Path, default=ROOT / "runs/eval-mavlink")
    p.add_argument("--map-yaw", action="store_true",
                   help="start at a map's yaw_deg where it has one (default: a drawn heading on every map, "
                        "as train eval)")
    p.add_argument("--shard", type=parse_shard, metavar="I/N",
                   help="fly only shard I of N (0-based) of the trials, as train eval --shard; join the "
                        "shards with train eval-merge")
    args = p.parse_args()
    maps = [Path(m) for m in args.maps.split(",") if m]
    if not args.model.exists():
        print(f"eval_mavlink: {args.model} not found", file=sys.stderr)
        return 2
    bins = (release_binary("sitl", "sitl"), release_binary("companion", "companion"))
    args.out.mkdir(parents=True, exist_ok=True)

    infos = [map_info(m) for m in maps]
    specs: list[TrialSpec] = []
    for mi, m in enumerate(maps):
        name, altitude, _ = infos[mi]
        for i in range(args.trials):
            if args.shard and (mi * args.trials + i) % args.shard[1] != args.shard[0]:
                continue
            specs.append(TrialSpec(mi, m, name, altitude, i, args.seed * 1000 + i,
                                   args.out / name / f"trial-{i:03d}"))

    def on_term(signum, frame):
        raise KeyboardInterrupt()

    signal.signal(signal.SIGTERM, on_term)
    started = time.monotonic()
    of = f" (shard {args.shard[0]}/{args.shard[1]})" if args.shard else ""
    print(f"eval_mavlink: {len(specs)} trials{of} ({args.trials} per map on {len(maps)} maps), {args.max_steps} steps, "
          f"speed-up {args.speedup:g}, {args.jobs} at once; {bins[0]}, {bins[1]}", flush=True)
    results: dict[int, dict] = {}
    futures: dict = {}
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs))
    try:
        futures = {pool.submit(run_with_retries, s, args, bins): k for k, s in enumerate(specs)}
        pending = set(futures)
        while pending:
            done, pending = concurrent.futures.wait(pending, timeout=0.5,
                                                    return_when=concurrent.futures.FIRST_COMPLETED)
            for f in done:
                k = futures[f]
                results[k] = f.result()
                print(f"[{len(results):>3}/{len(specs)}] {describe(specs[k], results[k], args.trials)}", flush=True)
    except KeyboardInterrupt:
        print("\neval_mavlink: interrupted; stopping every sitl and companion", file=sys.stderr, flush=True)
        STOP.set()
        for f in futures:
            f.cancel()
        pool.shutdown(wait=False, cancel_futures=True)
        deadline = time.monotonic() + 15
        while any(t.is_alive() for t in getattr(pool, "_threads", ())) and time.monotonic() < deadline:
            time.sleep(0.1)
        fly.stop_all()
        return 130
    finally:
        if not STOP.is_set():
            pool.shutdown(wait=True)
        fly.stop_all()

    wall_s = time.monotonic() - started
    map_results = []
    for mi, m in enumerate(maps):
        trials = [results[k] for k, s in enumerate(specs) if s.map_index == mi]
        name, _, yaw_deg = infos[mi]
        r = summarise(name, m, yaw_deg, trials)
        csv_path = args.out / f"{r['name']}.csv"
        write_trajectories(csv_path, trials)
        png = args.out / f"{r['name']}.png"
        subprocess.run([str(bins[0]), "render-map", str(m), "--out", str(png), "--trajectory", str(csv_path)],
                       check=True, stdout=subprocess.DEVNULL)
        print(f"{r['name']}: {r['complete']}/{r['total']} complete, {r['average_steps']:.0f} average steps -> {png}")
        map_results.append(r)
    text = table(map_results)
    print("\n" + text)
    doc = {
        "model": str(args.model),
        "trials": args.trials,
        "seed": args.seed,
        "max_steps": args.max_steps,
        "invalid_pixels": "none (the SITL's camera, SIM_DEPTH_* faults off)",
        # What train eval emulates with --timing and --guided-velocity, here the real thing.
        "timing": "the processes' own (sitl + companion over MAVLink)",
        "guided_velocity": "the SITL's GUIDED",
        "wall_s": wall_s,
        "path": "mavlink",
        "speedup": args.speedup,
        "jobs": args.jobs,
        "heading": "map yaw_deg" if args.map_yaw else "drawn from the sitl seed on every map",
        "maps": map_results,
    }
    if args.shard:
        doc["shard"] = {"index": args.shard[0], "count": args.shard[1]}
    (args.out / "eval.json").write_text(json.dumps(doc, indent=2))
    (args.out / "table.md").write_text(text)
    errors = sum(1 for r in results.values() if r.get("error"))
    print(f"wrote {args.out / 'eval.json'} in {wall_s:.1f} s" + (f"; {errors} trials failed to run" if errors else ""))
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
