//! Every seed and regression input of every fuzz target, through the target's own function, on
//! stable: `fuzz/seeds/<target>/*` (docs/fuzzing.md). A crash the fuzzer finds is added there, so
//! this test keeps it fixed.

use std::path::{Path, PathBuf};

use depthnav_fuzz_harness::TARGETS;

fn seeds(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
        .join("../fuzz/seeds")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

fn replay(target: &str) {
    let (_, run) = TARGETS.iter().find(|(n, _)| *n == target).expect("a target of that name");
    let files = seeds(target);
    assert!(files.len() >= 3, "{target}: only {} seed files", files.len());
    for file in files {
        let bytes = std::fs::read(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let outcome = std::panic::catch_unwind(|| run(&bytes));
        assert!(outcome.is_ok(), "{target}: {} fails the target (see above)", file.display());
    }
}

#[test]
fn every_target_has_a_seed_folder_and_a_cargo_fuzz_binary() {
    let fuzz =
        Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo")).join("../fuzz");
    let manifest = std::fs::read_to_string(fuzz.join("Cargo.toml")).expect("fuzz/Cargo.toml");
    for (name, _) in TARGETS {
        assert!(fuzz.join("seeds").join(name).is_dir(), "fuzz/seeds/{name} missing");
        let source = fuzz.join("fuzz_targets").join(format!("{name}.rs"));
        let text = std::fs::read_to_string(&source).expect("fuzz_targets/<name>.rs");
        assert!(
            text.contains(&format!("::{name}(data)")),
            "{} does not call {name}",
            source.display()
        );
        assert!(manifest.contains(&format!("name = \"{name}\"")), "{name} not in fuzz/Cargo.toml");
    }
}

#[test]
fn depth_wire() {
    replay("depth_wire");
}

#[test]
fn map_toml() {
    replay("map_toml");
}

#[test]
fn companion_config() {
    replay("companion_config");
}

#[test]
fn train_config() {
    replay("train_config");
}

#[test]
fn onnx_model() {
    replay("onnx_model");
}

#[test]
fn mavlink_dispatch() {
    replay("mavlink_dispatch");
}

#[test]
fn mavlink_dispatch_signed() {
    replay("mavlink_dispatch_signed");
}
