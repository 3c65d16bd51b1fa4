"""The exported policy is valid ONNX and computes the trainer's Q-values.

The `train` binary writes a freshly initialised network and a golden file of random inputs with the
trainer's (burn's) Q-values for them; onnx.checker must accept the model and onnxruntime must
reproduce the Q-values to 1e-4. Bad model files must get clear errors from `train eval`.

The binary is $TRAIN_BIN, else the newest `train` under $CARGO_TARGET_DIR (debug or release),
else it is built with `cargo build -p train`.
"""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest

ROOT = Path(__file__).resolve().parent.parent
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", "/root/.cache/depthnav-target"))


def train_bin() -> Path:
    if "TRAIN_BIN" in os.environ:
        return Path(os.environ["TRAIN_BIN"])
    built = [p for p in (TARGET / "debug" / "train", TARGET / "release" / "train") if p.is_file()]
    if built:
        return max(built, key=lambda p: p.stat().st_mtime)
    env = dict(os.environ, CARGO_TARGET_DIR=str(TARGET))
    subprocess.run(["cargo", "build", "-q", "-p", "train"], cwd=ROOT, env=env, check=True)
    return TARGET / "debug" / "train"


# One network, and an ensemble of three whose Q-values are the mean of theirs.
@pytest.fixture(scope="module", params=["3", "3,4,5"], ids=["one", "ensemble"])
def exported(request, tmp_path_factory):
    d = tmp_path_factory.mktemp("onnx")
    model, golden = d / "d3qn.onnx", d / "golden.json"
    subprocess.run(
        [str(train_bin()), "export", "--random-init", request.param, "-o", str(model), "--golden", str(golden)],
        cwd=ROOT,
        check=True,
        capture_output=True,
    )
    return model, json.loads(golden.read_text())


def test_checker_accepts_the_model_and_io_is_documented(exported):
    model, _ = exported
    m = onnx.load(str(model))
    onnx.checker.check_model(m, full_check=True)
    (inp,) = m.graph.input
    (out,) = m.graph.output
    assert inp.name == "depth" and out.name == "q"
    assert inp.type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    dims = [d.dim_value or d.dim_param for d in inp.type.tensor_type.shape.dim]
    assert dims == ["N", 4, 24, 32]
    assert [d.dim_value or d.dim_param for d in out.type.tensor_type.shape.dim] == ["N", 10]


def test_onnxruntime_matches_the_trainer(exported):
    model, golden = exported
    x = np.asarray(golden["input"], dtype=np.float32).reshape(golden["input_shape"])
    want = np.asarray(golden["q"], dtype=np.float32).reshape(golden["q_shape"])
    sess = ort.InferenceSession(str(model), providers=["CPUExecutionProvider"])
    (got,) = sess.run(["q"], {"depth": x})
    assert got.shape == (x.shape[0], 10)
    np.testing.assert_allclose(got, want, atol=1e-4, rtol=0)
    # One observation at a time gives the same rows (the batch dimension is free).
    (one,) = sess.run(["q"], {"depth": x[1:2]})
    np.testing.assert_allclose(one[0], want[1], atol=1e-4, rtol=0)


def run_eval(model: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(train_bin()), "eval", "--model", str(model), "--trials", "1", "--out", str(model.parent / "eval")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_missing_model_is_a_clear_error(tmp_path):
    r = run_eval(tmp_path / "absent.onnx")
    assert r.returncode != 0
    assert "cannot read model" in r.stderr and "absent.onnx" in r.stderr
    assert "panicked" not in r.stderr


def test_corrupt_model_is_a_clear_error(tmp_path, exported):
    model, _ = exported
    bad = tmp_path / "corrupt.onnx"
    bad.write_bytes(model.read_bytes()[:1000])
    r = run_eval(bad)
    assert r.returncode != 0
    assert "not a loadable ONNX model" in r.stderr
    assert "panicked" not in r.stderr


def test_wrong_shaped_model_is_a_clear_error(tmp_path, exported):
    model, _ = exported
    m = onnx.load(str(model))
    dims = m.graph.input[0].type.tensor_type.shape.dim
    dims[2].dim_value, dims[3].dim_value = 48, 64
    bad = tmp_path / "wrong_shape.onnx"
    onnx.save(m, str(bad))
    r = run_eval(bad)
    assert r.returncode != 0
    assert "expected F32 [N, 4, 24, 32]" in r.stderr
    assert "panicked" not in r.stderr
