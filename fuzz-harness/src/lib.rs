//! The fuzz targets' bodies: one function per target, bytes in, a panic when a parser misbehaves.
//!
//! Each function feeds the bytes to a parser through the public API, exactly as the program that
//! owns the parser does, and then checks what a parser must guarantee beyond "no panic": what it
//! accepts is valid, re-encodes to what it read, and reads back the same. The cargo-fuzz targets
//! in `fuzz/fuzz_targets/` are one-line wrappers around these functions, and
//! `tests/corpus_replay.rs` runs every file of `fuzz/seeds/<target>/` through them on stable, so
//! the corpora (and every crash ever found, kept there as a regression input) are checked by
//! `cargo test --workspace`. docs/fuzzing.md has the targets and how to run them.

pub mod configs;
pub mod map;
pub mod mavlink;
pub mod onnx;
pub mod wire;

/// A fuzz target's body.
pub type Target = fn(&[u8]);

/// Every target, by the name of its cargo-fuzz binary and its seed folder `fuzz/seeds/<name>/`.
pub const TARGETS: &[(&str, Target)] = &[
    ("depth_wire", wire::depth_wire),
    ("map_toml", map::map_toml),
    ("companion_config", configs::companion_config),
    ("train_config", configs::train_config),
    ("onnx_model", onnx::onnx_model),
    ("mavlink_dispatch", mavlink::mavlink_dispatch),
    ("mavlink_dispatch_signed", mavlink::mavlink_dispatch_signed),
];

/// The target called `name`.
pub fn target(name: &str) -> Option<Target> {
    TARGETS.iter().find(|(n, _)| *n == name).map(|(_, f)| *f)
}
