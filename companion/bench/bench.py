"""Companion benchmarks, in one run:

1. Inference latency of one model file in tract (the companion's `QNetwork`, via `companion-bench`)
   and in onnxruntime (1 thread, and its default threading) on the same seeded inputs; the ratio.
2. The companion's in-process frame-to-action work (decode, pool, stack, infer, argmax).
3. The real `companion` process flying a scripted autopilot with a 15 Hz camera (5 Hz decisions):
   frame-to-setpoint latency from its decision log, CPU share (of one core) and resident memory.

usage: .venv/bin/python companion/bench/bench.py [--model models/d3qn.onnx] [--seconds 30]
Without --model and with no models/d3qn.onnx, it benchmarks the test fixture network (say so when
quoting the figures). Release builds; prints a Markdown table.
"""

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import onnxruntime as ort

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "scripts"))
from fly import cargo_binary  # noqa: E402
from test_companion_link import (  # noqa: E402
    DepthCamera,
    FakeAutopilot,
    free_port,
    make_fixture_models,
    stop_process,
)


def stats(us):
    us = np.sort(np.asarray(us))
    return {"median": float(np.median(us)), "p90": float(np.percentile(us, 90)), "p99": float(np.percentile(us, 99)),
            "mean": float(us.mean())}


def time_ort(model: Path, inputs: np.ndarray, iters: int, warmup: int, threads: int | None):
    opts = ort.SessionOptions()
    if threads is not None:
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
    session = ort.InferenceSession(str(model), opts, providers=["CPUExecutionProvider"])
    name = session.get_inputs()[0].name
    batch = [inputs[i : i + 1] for i in range(len(inputs))]
    times = []
    for i in range(warmup + iters):
        x = batch[i % len(batch)]
        t = time.perf_counter()
        session.run(None, {name: x})
        if i >= warmup:
            times.append((time.perf_counter() - t) * 1e6)
    q0 = session.run(None, {name: batch[0]})[0][0]
    return stats(times), q0


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def live_run(companion: Path, model: Path, seconds: float, work: Path):
    ap_port, depth_port = free_port(), free_port(socket.SOCK_DGRAM)
    autopilot = FakeAutopilot(ap_port)
    autopilot.ready()
    # Stamped on CLOCK_MONOTONIC, as a camera driver beside the companion does: frames are aged
    # (the default 0.25 s check) and latency is measured from capture.
    camera = DepthCamera(depth_port, rate_hz=15.0, host_clock=True)
    log = work / "decisions.csv"
    proc = subprocess.Popen(
        [str(companion), "--mavlink", f"tcpout:127.0.0.1:{ap_port}", "--depth-listen", f"127.0.0.1:{depth_port}",
         "--model", str(model), "--decision-log", str(log), "--status-interval-s", "0"],
        stderr=open(work / "companion.log", "w"),
    )
    try:
        deadline = time.monotonic() + 15
        while not autopilot.messages("HEARTBEAT") and time.monotonic() < deadline:
            time.sleep(0.05)
        camera.send(30)  # warm up: link up, stream live, flying
        cpu0, t0 = cpu_seconds(proc.pid), time.monotonic()
        rss = []
        frames = int(seconds * camera.rate_hz)
        for chunk in range(0, frames, 15):
            camera.send(min(15, frames - chunk))
            rss.append(rss_mib(proc.pid))
        cpu1, t1 = cpu_seconds(proc.pid), time.monotonic()
    finally:
        stop_process(proc)
        autopilot.close()
    rows = np.genfromtxt(log, delimiter=",", names=True)
    rows = rows[rows["wall_s"] > 0]
    return {
        "decisions": int(len(rows)),
        "decision_rate_hz": float(len(rows) / max(rows["wall_s"][-1] - rows["wall_s"][0], 1e-9)),
        "frame_to_setpoint_us": stats(rows["frame_to_setpoint_us"]),
        "capture_to_setpoint_us": stats(rows["capture_to_setpoint_us"]),
        "inference_us_in_flight": stats(rows["inference_us"]),
        "cpu_share_one_core": (cpu1 - cpu0) / (t1 - t0),
        "rss_mib_max": max(rss),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", type=Path)
    p.add_argument("--seconds", type=float, default=30.0)
    p.add_argument("--iters", type=int, default=2000)
    args = p.parse_args()
    work = Path(tempfile.mkdtemp(prefix="companion-bench-"))
    model = args.model or ROOT / "models/d3qn.onnx"
    label = str(model)
    if not model.exists():
        if args.model:
            sys.exit(f"{model}: not found")
        model = make_fixture_models(work) / "good.onnx"
        label = "test fixture network (companion/tests/fixtures/make_onnx.py), models/d3qn.onnx absent"

    rng = np.random.default_rng(7)
    inputs = rng.uniform(0.01, 1.0, (64, 4, 24, 32)).astype(np.float32)
    inputs_file = work / "inputs.f32"
    inputs.astype("<f4").tofile(inputs_file)

    bench = cargo_binary("companion", "companion-bench", release=True)
    companion = cargo_binary("companion", "companion", release=True)
    tract = json.loads(subprocess.run(
        [str(bench), "--model", str(model), "--inputs", str(inputs_file), "--iters", str(args.iters)],
        check=True, capture_output=True, text=True).stdout)
    ort1, q_ort = time_ort(model, inputs, args.iters, 100, threads=1)
    ort_default, _ = time_ort(model, inputs, args.iters, 100, threads=None)
    q_diff = float(np.max(np.abs(np.asarray(tract["first_q"]) - q_ort)))
    live = live_run(companion, model, args.seconds, work)

    t, o1, od = tract["tract_us"]["median"], ort1["median"], ort_default["median"]
    print(f"model: {label}")
    print(f"cpu: {os.cpu_count()} cores; {args.iters} timed runs each; tract vs onnxruntime max |dQ| = {q_diff:.2e}\n")
    print("| measurement | median | p90 | p99 |")
    print("|---|---|---|---|")
    for name, s in [("tract inference (companion)", tract["tract_us"]), ("onnxruntime, 1 thread", ort1),
                    ("onnxruntime, default threads", ort_default),
                    ("frame bytes -> action, in-process", tract["pipeline_us"]),
                    ("frame received -> setpoint sent (live)", live["frame_to_setpoint_us"]),
                    ("frame captured -> setpoint sent (live, camera on CLOCK_MONOTONIC)",
                     live["capture_to_setpoint_us"])]:
        print(f"| {name} | {s['median']:.1f} µs | {s['p90']:.1f} µs | {s['p99']:.1f} µs |")
    print(f"\ntract / onnxruntime(1 thread) median ratio: {t / o1:.2f}  (default threads: {t / od:.2f})")
    print(f"live: {live['decisions']} decisions at {live['decision_rate_hz']:.2f} Hz; "
          f"CPU {100 * live['cpu_share_one_core']:.1f}% of one core; RSS max {live['rss_mib_max']:.1f} MiB")
    (work / "results.json").write_text(json.dumps({"tract": tract, "ort_1": ort1, "ort_default": ort_default,
                                                   "live": live, "q_diff": q_diff, "model": label}, indent=2))
    print(f"\nraw results: {work / 'results.json'}")


if __name__ == "__main__":
    main()
