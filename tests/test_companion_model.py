"""The companion's tract runtime on the trainer's own ONNX export: `train export --random-init`
writes the real D3QN architecture (seeded weights) and burn's Q-values for golden inputs; the
companion's `QNetwork` (through `companion-bench --q-out`) must reproduce them to 1e-4 and pick the
same actions. If the shipped models/d3qn.onnx exists, the companion must accept it too.

The train binary is $TRAIN_BIN, else the newest `train` under $CARGO_TARGET_DIR, else built now
(the companion itself never links the trainer; only this test runs both).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import fly  # noqa: E402

TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))


def train_bin() -> Path:
    if os.environ.get("TRAIN_BIN"):
        return Path(os.environ["TRAIN_BIN"])
    built = [p for p in (TARGET / "debug" / "train", TARGET / "release" / "train") if p.is_file()]
    if built:
        return max(built, key=lambda p: p.stat().st_mtime)
    return fly.cargo_binary("train", "train", release=False)


@pytest.fixture(scope="module")
def bench_bin() -> Path:
    return fly.cargo_binary("companion", "companion-bench", release=False)


def tract_q(bench: Path, model: Path, inputs: np.ndarray, work: Path) -> np.ndarray:
    inputs_file, q_file = work / "inputs.f32", work / "q.f32"
    inputs.astype("<f4").tofile(inputs_file)
    subprocess.run(
        [str(bench), "--model", str(model), "--inputs", str(inputs_file), "--iters", "1", "--warmup", "0",
         "--q-out", str(q_file)],
        check=True, capture_output=True, text=True,
    )
    return np.fromfile(q_file, dtype="<f4").reshape(len(inputs), -1)


@pytest.mark.parametrize("seed", [3, 11])
def test_tract_reproduces_the_trainers_q_values(bench_bin, tmp_path, seed):
    model, golden_file = tmp_path / "d3qn.onnx", tmp_path / "golden.json"
    subprocess.run([str(train_bin()), "export", "--random-init", str(seed), "-o", str(model), "--golden",
                    str(golden_file)], cwd=ROOT, check=True, capture_output=True)
    golden = json.loads(golden_file.read_text())
    inputs = np.asarray(golden["input"], dtype=np.float32).reshape(golden["input_shape"])
    want = np.asarray(golden["q"], dtype=np.float32).reshape(golden["q_shape"])
    got = tract_q(bench_bin, model, inputs, tmp_path)
    assert got.shape == want.shape
    assert np.max(np.abs(got - want)) < 1e-4, np.max(np.abs(got - want))
    assert (got.argmax(axis=1) == want.argmax(axis=1)).all()


def test_the_shipped_model_is_accepted(bench_bin, tmp_path):
    model = ROOT / "models/d3qn.onnx"
    if not model.exists():
        pytest.skip("models/d3qn.onnx is not shipped yet")
    rng = np.random.default_rng(5)
    q = tract_q(bench_bin, model, rng.uniform(0.01, 1.0, (8, 4, 24, 32)).astype(np.float32), tmp_path)
    assert q.shape == (8, 10) and np.isfinite(q).all()
