#![no_main]
//! Fuzz target `onnx_model`: the body is depthnav_fuzz_harness::onnx::onnx_model (docs/fuzzing.md).
//!
//! tract-onnx panics on some malformed graphs, and `QNetwork::from_bytes` catches those panics
//! and returns an error, as the companion must. libfuzzer-sys's panic hook aborts at the panic,
//! before any `catch_unwind`, which would report every such file as a crash; so this target puts
//! the default hook back. A panic that escapes the harness still aborts (libfuzzer-sys catches
//! it around each input and aborts) and is reported.

libfuzzer_sys::fuzz_target!(
    init: {
        let _aborting_hook = std::panic::take_hook();
    },
    |data: &[u8]| depthnav_fuzz_harness::onnx::onnx_model(data)
);
