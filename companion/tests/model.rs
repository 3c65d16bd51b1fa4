//! The companion's tract model against onnxruntime on the same file and inputs (to 1e-4), and the
//! refusals: missing, corrupt and wrong-shaped models.
//!
//! The ONNX files and onnxruntime's golden Q-values are generated at test time by
//! `tests/fixtures/make_onnx.py` with the repo's Python venv (`bash scripts/bootstrap.sh`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use companion::model::{ModelError, QNetwork};
use depthnav_contract::{NUM_ACTIONS, ObservationSpec};

/// Generates the fixtures once per test binary and returns their directory.
fn fixtures() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
        let python = manifest.join("../.venv/bin/python");
        assert!(python.exists(), "{} missing: run `bash scripts/bootstrap.sh`", python.display());
        let dir =
            std::env::temp_dir().join(format!("companion-model-fixtures-{}", std::process::id()));
        let status = Command::new(&python)
            .arg(manifest.join("tests/fixtures/make_onnx.py"))
            .arg(&dir)
            .status()
            .expect("run python");
        assert!(status.success(), "make_onnx.py failed: {status}");
        dir
    })
}

fn read_f32(path: &Path) -> Vec<f32> {
    let bytes = std::fs::read(path).unwrap();
    bytes.chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().unwrap())).collect()
}

#[test]
fn tract_matches_onnxruntime() {
    let spec = ObservationSpec::DEFAULT;
    let mut net = QNetwork::load(&fixtures().join("good.onnx"), &spec).unwrap();
    let inputs = read_f32(&fixtures().join("golden_inputs.f32"));
    let golden = read_f32(&fixtures().join("golden_q.f32"));
    let n = spec.observation_len();
    assert_eq!(inputs.len() / n, golden.len() / NUM_ACTIONS);
    assert!(inputs.len() / n >= 8);
    let mut worst = 0.0f32;
    for (obs, want) in inputs.chunks_exact(n).zip(golden.chunks_exact(NUM_ACTIONS)) {
        let mut q = [0.0; NUM_ACTIONS];
        net.q_values(obs, &mut q).unwrap();
        for (a, b) in q.iter().zip(want) {
            worst = worst.max((a - b).abs());
        }
        // The same greedy action as onnxruntime, too.
        assert_eq!(depthnav_contract::action::argmax(&q), depthnav_contract::action::argmax(want));
    }
    assert!(worst < 1e-4, "tract differs from onnxruntime by {worst}");
}

#[test]
fn wrong_shapes_are_refused_with_the_difference() {
    let spec = ObservationSpec::DEFAULT;
    for (file, what) in [("wrong_input.onnx", "input"), ("wrong_output.onnx", "output")] {
        let err = QNetwork::load(&fixtures().join(file), &spec).err().expect("must refuse");
        match &err {
            ModelError::WrongInterface { what: w, .. } => assert_eq!(*w, what, "{err}"),
            other => panic!("{file}: expected WrongInterface, got {other}"),
        }
        let text = err.to_string();
        assert!(text.contains(file) && text.contains("needs"), "{text}");
    }
}

#[test]
fn missing_and_corrupt_files_are_refused() {
    let spec = ObservationSpec::DEFAULT;
    let missing = fixtures().join("no_such_model.onnx");
    assert!(matches!(QNetwork::load(&missing, &spec), Err(ModelError::Missing { .. })));

    let corrupt = fixtures().join("corrupt.onnx");
    std::fs::write(&corrupt, b"this is not a protobuf \x00\x01\x02\xff\xfe").unwrap();
    assert!(matches!(QNetwork::load(&corrupt, &spec), Err(ModelError::Unreadable { .. })));

    // A real model cut in half.
    let good = std::fs::read(fixtures().join("good.onnx")).unwrap();
    let truncated = fixtures().join("truncated.onnx");
    std::fs::write(&truncated, &good[..good.len() / 2]).unwrap();
    let err = QNetwork::load(&truncated, &spec).err().expect("must refuse a truncated model");
    assert!(
        matches!(err, ModelError::Unreadable { .. } | ModelError::WrongInterface { .. }),
        "{err}"
    );
}

#[test]
fn wrong_observation_length_is_an_inference_error_not_a_panic() {
    let spec = ObservationSpec::DEFAULT;
    let mut net = QNetwork::load(&fixtures().join("good.onnx"), &spec).unwrap();
    let mut q = [0.0; NUM_ACTIONS];
    let short = vec![0.5; spec.observation_len() - 1];
    assert!(matches!(net.q_values(&short, &mut q), Err(ModelError::Inference(_))));
}
