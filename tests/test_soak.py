"""The quick soak: scripts/soak.py for 2 simulated minutes at 4x (well under a wall minute of flight),
a 5 s fault every 12 s (depth and link faults alternating); it must exit 0 (no panic, no program died, fds and threads not grown, RSS
within 20 %), and the report must show the flight really happened."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import fly  # noqa: E402


def test_two_minute_soak_is_flat(tmp_path):
    if not (ROOT / "models/d3qn.onnx").exists():
        pytest.skip("models/d3qn.onnx is not shipped")
    env = dict(os.environ)
    env.setdefault("SITL_BIN", str(fly.cargo_binary("sitl", "sitl")))
    env.setdefault("COMPANION_BIN", str(fly.cargo_binary("companion", "companion")))
    report_path = tmp_path / "soak.json"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts/soak.py"), "--sim-minutes", "2", "--speedup", "4",
         "--fault-sim-s", "5", "--fault-every-sim-s", "12", "--out", str(tmp_path / "run"), "--json", str(report_path)],
        capture_output=True, text=True, timeout=240, env=env, cwd=ROOT)
    print(proc.stdout[-4000:], proc.stderr[-2000:])
    assert report_path.exists(), proc.stdout + proc.stderr
    report = json.loads(report_path.read_text())
    assert proc.returncode == 0, f"soak failed: {report.get('failures')}\n{proc.stdout[-3000:]}"
    assert not report["panics"]
    for name in ("companion", "sitl"):
        s, e = report["start"][name], report["end"][name]
        assert e["fds"] <= s["fds"] and e["threads"] <= s["threads"], (name, s, e)
        assert e["rss_kib"] <= 1.2 * s["rss_kib"], (name, s, e)
    assert report["sim_s_flown"] >= 110, report["sim_s_flown"]
    assert sum(report["faults"].values()) >= 3, report["faults"]
    # It flew (5 decisions per simulated second while flying; the warm-up alone is 15 s). Not more: a
    # crash (the depth stall at 4x is 2 s of blind flight) can leave the companion holding for good.
    assert report["decisions_total"] >= 50, report["decisions_total"]
    if report["stuck"]:
        print("soak warnings:", report["stuck"])
