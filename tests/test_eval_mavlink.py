"""`scripts/eval_mavlink.py`: `train eval` through the real `sitl` and `companion` processes.

A short run (2 trials on map A, 60 policy steps, speed-up 4, both at once) must write `train eval`'s
eval.json schema with `"path": "mavlink"`, start its trials at the headings the SITL drew from their
seeds (read back from the SITL's own start-up line and trajectory log: different per trial, since map A's
yaw_deg is overridden by `--random-yaw` as `train eval` ignores it), and count a trial's steps as the
companion's decisions, one per 0.2 s of the frames' (simulated) time. And `sitl --seed` alone leaves a
map's yaw_deg alone, and draws the heading only on a map without one.
"""

import csv
import json
import math
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import fly  # noqa: E402

MODEL = ROOT / "models/d3qn.onnx"
STEPS = 60

# train eval's eval.json: the fields of MapResult and Trial (train/src/eval.rs).
MAP_FIELDS = {"name", "file", "complete", "total", "average_steps", "mean_distance_m", "collisions", "fast_share",
              "trials"}
TRIAL_FIELDS = {"heading_rad", "steps", "complete", "distance_m", "collision", "fast_share", "return_"}


@pytest.fixture(scope="module")
def binaries():
    return fly.cargo_binary("sitl", "sitl"), fly.cargo_binary("companion", "companion")


def spawn_line(sitl_bin: Path, map_name: str, *args: str) -> str:
    """The SITL's start-up line about its spawn, for these options."""
    argv = [str(sitl_bin), "--map", str(ROOT / f"maps/{map_name}.toml"), "--no-logs",
            "--mavlink", f"tcpin:127.0.0.1:{fly.free_port()}", "--depth-out",
            f"127.0.0.1:{fly.free_port(socket.SOCK_DGRAM)}", *args]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        for line in proc.stdout:
            if line.startswith("sitl: spawn at"):
                return line.strip()
            if line.startswith("sitl: ready"):
                break
    finally:
        proc.terminate()
        proc.wait(10)
    raise AssertionError(f"no spawn line from {argv}")


def test_seed_draws_the_heading_only_where_the_map_has_none(binaries):
    sitl_bin, _ = binaries
    # Map A sets yaw_deg = 45; map B has none.
    assert "yaw_deg 45.000 (the map's yaw_deg)" in spawn_line(sitl_bin, "map_a")
    assert "yaw_deg 45.000 (the map's yaw_deg)" in spawn_line(sitl_bin, "map_a", "--seed", "8")
    assert "yaw_deg 0.000 (east" in spawn_line(sitl_bin, "map_b")
    b8 = spawn_line(sitl_bin, "map_b", "--seed", "8")
    assert "(drawn from --seed 8)" in b8, b8
    assert spawn_line(sitl_bin, "map_b", "--seed", "8") == b8, "the same seed must draw the same heading"
    drawn = b8.split("yaw_deg ")[1].split()[0]
    assert f"yaw_deg {drawn} (drawn from --seed 8)" in spawn_line(sitl_bin, "map_a", "--seed", "8", "--random-yaw")
    assert spawn_line(sitl_bin, "map_b", "--seed", "9") != b8


def test_two_trials_through_mavlink(binaries, tmp_path):
    sitl_bin, companion_bin = binaries
    out = tmp_path / "eval"
    env = dict(os.environ, SITL_BIN=str(sitl_bin), COMPANION_BIN=str(companion_bin))
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts/eval_mavlink.py"), "--maps", str(ROOT / "maps/map_a.toml"),
         "--trials", "2", "--max-steps", str(STEPS), "--speedup", "4", "--jobs", "2", "--seed", "3",
         "--model", str(MODEL), "--out", str(out)],
        capture_output=True, text=True, timeout=150, env=env,
    )
    print(proc.stdout[-3000:], proc.stderr[-3000:])
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    # One progress line per trial, then train eval's table.
    assert sum(1 for line in proc.stdout.splitlines() if " trial " in line and "/2 (sitl --seed" in line) == 2
    for row in ("| Environment", "| Complete/Total", "| Average steps", "| Mean distance (m)", "| Collisions",
                "| Steps at 0.8 m/s"):
        assert row in proc.stdout, row

    doc = json.loads((out / "eval.json").read_text())
    assert doc["path"] == "mavlink" and doc["max_steps"] == STEPS and doc["trials"] == 2
    assert {"model", "trials", "seed", "max_steps", "invalid_pixels", "wall_s", "maps"} <= set(doc)
    (result,) = doc["maps"]
    assert MAP_FIELDS <= set(result) and result["name"] == "map_a" and result["total"] == 2
    trials = result["trials"]
    assert len(trials) == 2 and all(TRIAL_FIELDS <= set(t) for t in trials)
    assert result["complete"] == sum(t["complete"] for t in trials)
    assert result["average_steps"] == pytest.approx(sum(t["steps"] for t in trials) / 2)
    assert [t["sitl_seed"] for t in trials] == [3000, 3001]

    # The headings: what each SITL announced and logged, different between the trials.
    headings = []
    for t in trials:
        d = Path(t["out"])
        log = (d / "sitl.log").read_text()
        announced = fly.spawn_heading_deg(log.splitlines())
        assert announced == pytest.approx(t["heading_deg"]) and "drawn from --seed" in log
        assert t["heading_rad"] == pytest.approx(math.radians(announced))
        track = fly.trajectory(sorted(d.glob("sitl-*.csv"))[-1])
        # The SITL's own log, first row (armed on the floor): it spawned facing the drawn heading.
        assert math.cos(track[0]["yaw"] - t["heading_rad"]) > math.cos(math.radians(1.0)), (track[0], t)
        headings.append(announced)
    assert abs(headings[0] - headings[1]) > 1.0, headings

    # Steps are the companion's decisions, one per 0.2 s of frame time.
    for t in trials:
        rows = fly.decisions(Path(t["out"]) / "decisions.csv")
        assert t["decisions_logged"] == len(rows)
        stamps = [r["frame_timestamp_us"] / 1e6 for r in rows]
        if t["complete"]:
            assert t["steps"] == STEPS and len(rows) >= STEPS
        else:
            assert t["collision"] and t["steps"] < STEPS
            assert t["steps"] == sum(1 for s in stamps if s < t["first_decision_s"] + t["policy_time_s"] + 1e-6)
        flown = stamps[: t["steps"]]
        if not t["holds"]:
            gaps = [b - a for a, b in zip(flown, flown[1:])]
            assert all(abs(g - 0.2) < 0.04 for g in gaps), gaps
        if t["complete"]:
            assert t["policy_time_s"] == pytest.approx(flown[-1] - flown[0] + 0.2)
            if not t["holds"]:
                assert t["policy_time_s"] == pytest.approx(STEPS * 0.2, abs=0.05)
        assert 0.0 <= t["fast_share"] <= 1.0 and t["distance_m"] >= 0.0

    # The trajectories of both trials in render-map's format, and the picture.
    with open(out / "map_a.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["trial", "time_s", "x", "y", "z", "yaw", "collided"]
    assert {r["trial"] for r in rows} == {"0", "1"}
    assert (out / "map_a.png").stat().st_size > 10_000
    assert (out / "table.md").read_text().startswith("| Environment")


def test_two_shards_merge_with_train_eval_merge(binaries, tmp_path):
    """`--shard 0/2` and `--shard 1/2` of a 2-trial run fly one trial each (at once), and `train
    eval-merge` joins them into the whole run's eval.json, the per-trial extras kept; one shard
    alone is refused."""
    sitl_bin, companion_bin = binaries
    train_bin = fly.cargo_binary("train", "train")
    env = dict(os.environ, SITL_BIN=str(sitl_bin), COMPANION_BIN=str(companion_bin))
    steps = "30"

    def shard(i: int) -> subprocess.Popen:
        return subprocess.Popen(
            [sys.executable, str(ROOT / "scripts/eval_mavlink.py"), "--maps", str(ROOT / "maps/map_a.toml"),
             "--trials", "2", "--max-steps", steps, "--speedup", "4", "--jobs", "1", "--seed", "3",
             "--model", str(MODEL), "--out", str(tmp_path / f"shard-{i}"), "--shard", f"{i}/2"],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
        )

    procs = [shard(0), shard(1)]
    for i, p in enumerate(procs):
        out, _ = p.communicate(timeout=150)
        assert p.returncode == 0, out[-2000:]
        doc = json.loads((tmp_path / f"shard-{i}" / "eval.json").read_text())
        assert doc["shard"] == {"index": i, "count": 2}
        assert [t["index"] for t in doc["maps"][0]["trials"]] == [i]

    merged = tmp_path / "merged"
    shards = [str(tmp_path / "shard-1"), str(tmp_path / "shard-0")]
    done = subprocess.run([str(train_bin), "eval-merge", "--out", str(merged), *shards],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    doc = json.loads((merged / "eval.json").read_text())
    assert "shard" not in doc and doc["path"] == "mavlink" and doc["trials"] == 2
    (result,) = doc["maps"]
    assert result["total"] == 2 and result["complete"] == sum(t["complete"] for t in result["trials"])
    assert [t["index"] for t in result["trials"]] == [0, 1]
    assert [t["sitl_seed"] for t in result["trials"]] == [3000, 3001], "the SITL's seeds, kept"
    assert result["mean_return"] is None and result["map_yaw_deg"] == 45.0
    lonely = subprocess.run([str(train_bin), "eval-merge", "--out", str(tmp_path / "lonely"), shards[0]],
                            capture_output=True, text=True, timeout=60)
    assert lonely.returncode != 0 and "missing" in lonely.stderr, lonely.stderr
