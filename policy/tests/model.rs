//! The policy runtime against onnxruntime on the same file and inputs (to 1e-4), and the refusals:
//! missing, corrupt, wrong-shaped, wrongly named and lying models, and wrong observations.
//!
//! The ONNX files and onnxruntime's golden Q-values are generated at test time by
//! `companion/tests/fixtures/make_onnx.py` (also the end-to-end tests' model) with the repo's
//! Python venv (`bash scripts/bootstrap.sh`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use depthnav_contract::{NUM_ACTIONS, ObservationSpec, action::argmax};
use depthnav_policy::{ModelError, QNetwork};

/// Generates the fixtures once per test binary and returns their directory.
fn fixtures() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let root =
            Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo")).join("..");
        let python = root.join(".venv/bin/python");
        assert!(python.exists(), "{} missing: run `bash scripts/bootstrap.sh`", python.display());
        let dir =
            std::env::temp_dir().join(format!("policy-model-fixtures-{}", std::process::id()));
        let status = Command::new(&python)
            .arg(root.join("companion/tests/fixtures/make_onnx.py"))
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

fn load(file: &str) -> Result<QNetwork, ModelError> {
    QNetwork::load(&fixtures().join(file), &ObservationSpec::DEFAULT)
}

#[test]
fn tract_matches_onnxruntime() {
    let mut net = load("good.onnx").unwrap();
    assert_eq!(net.io_names(), ("depth", "q"));
    assert!(net.node_count() > 0);
    let inputs = read_f32(&fixtures().join("golden_inputs.f32"));
    let golden = read_f32(&fixtures().join("golden_q.f32"));
    let n = ObservationSpec::DEFAULT.observation_len();
    assert_eq!(inputs.len() / n, golden.len() / NUM_ACTIONS);
    assert!(inputs.len() / n >= 8);
    let mut worst = 0.0f32;
    for (obs, want) in inputs.chunks_exact(n).zip(golden.chunks_exact(NUM_ACTIONS)) {
        let q = net.q_values(obs).unwrap();
        for (a, b) in q.iter().zip(want) {
            worst = worst.max((a - b).abs());
        }
        // The same greedy action as onnxruntime, too.
        assert_eq!(argmax(&q), argmax(want));
    }
    assert!(worst < 1e-4, "tract differs from onnxruntime by {worst}");
}

#[test]
fn wrong_interfaces_are_refused_with_the_difference() {
    for (file, what, needle) in [
        ("wrong_input.onnx", "input", "F32 [N, 3, 24, 32], expected F32 [N, 4, 24, 32]"),
        ("wrong_output.onnx", "output", "F32 [N, 5], expected F32 [N, 10]"),
        ("wrong_name.onnx", "input name", "\"image\", expected \"depth\""),
        // Declares [N, 10]; what tract computes at batch 1 is caught after optimisation.
        ("lying_output.onnx", "output", "expected F32 [1, 10] at batch 1"),
    ] {
        let err = load(file).expect_err("must refuse");
        match &err {
            ModelError::WrongInterface { what: w, .. } => assert_eq!(*w, what, "{err}"),
            other => panic!("{file}: expected WrongInterface, got {other}"),
        }
        let text = err.to_string();
        assert!(text.contains(file) && text.contains(needle) && text.contains("needs"), "{text}");
    }
}

#[test]
fn missing_and_corrupt_files_are_refused_naming_the_file() {
    let err = load("no_such_model.onnx").expect_err("must refuse a missing model");
    assert!(matches!(err, ModelError::Missing { .. }), "{err}");
    assert!(err.to_string().contains("no_such_model.onnx: file not found"), "{err}");

    let corrupt = fixtures().join("corrupt.onnx");
    std::fs::write(&corrupt, b"this is not a protobuf \x00\x01\x02\xff\xfe").unwrap();
    let err = load("corrupt.onnx").expect_err("must refuse garbage");
    assert!(matches!(err, ModelError::Unreadable { .. }), "{err}");
    assert!(err.to_string().contains("corrupt.onnx is not a loadable ONNX model"), "{err}");

    // A real model cut in half.
    let good = std::fs::read(fixtures().join("good.onnx")).unwrap();
    std::fs::write(fixtures().join("truncated.onnx"), &good[..good.len() / 2]).unwrap();
    let err = load("truncated.onnx").expect_err("must refuse a truncated model");
    assert!(
        matches!(err, ModelError::Unreadable { .. } | ModelError::WrongInterface { .. }),
        "{err}"
    );
    assert!(err.to_string().contains("truncated.onnx"), "{err}");

    // The input the onnx_model fuzz target found: a graph output nothing produces (tract-onnx
    // 0.23 panics on it); refused before tract sees it.
    let seed = Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
        .join("../fuzz/seeds/onnx_model/crash-graph-output-names-no-outlet.onnx");
    let err = QNetwork::load(&seed, &ObservationSpec::DEFAULT).expect_err("must refuse it");
    assert!(matches!(err, ModelError::Unreadable { .. }), "{err}");
    assert!(err.to_string().contains("is produced by no node, input or initializer"), "{err}");

    // The next one it found: a Flatten whose axis is past its input's rank (tract-onnx 0.23
    // panics while inferring shapes); the panic is caught and the file refused.
    let seed = seed.with_file_name("crash-flatten-axis-past-rank.onnx");
    let err = QNetwork::load(&seed, &ObservationSpec::DEFAULT).expect_err("must refuse it");
    assert!(matches!(err, ModelError::Unreadable { .. }), "{err}");
    assert!(err.to_string().contains("crash-flatten-axis-past-rank.onnx"), "{err}");
}

#[test]
fn wrong_observation_length_is_an_error_not_a_panic() {
    let mut net = load("good.onnx").unwrap();
    let n = ObservationSpec::DEFAULT.observation_len();
    for len in [0, n - 1, n + 1, 2 * n] {
        let err = net.q_values(&vec![0.5; len]).unwrap_err();
        assert!(
            matches!(err, ModelError::ObservationLength { got, expected } if got == len && expected == n),
            "{err}"
        );
    }
    // And the network still runs afterwards.
    assert!(net.q_values(&vec![0.5; n]).unwrap().iter().all(|q| q.is_finite()));
}
