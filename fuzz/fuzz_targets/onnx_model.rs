#![no_main]
//! Fuzz target `onnx_model`: the body is depthnav_fuzz_harness::onnx::onnx_model (docs/fuzzing.md).

libfuzzer_sys::fuzz_target!(|data: &[u8]| depthnav_fuzz_harness::onnx::onnx_model(data));
