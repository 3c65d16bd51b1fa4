#![no_main]
//! Fuzz target `train_config`: the body is depthnav_fuzz_harness::configs::train_config (docs/fuzzing.md).

libfuzzer_sys::fuzz_target!(|data: &[u8]| depthnav_fuzz_harness::configs::train_config(data));
