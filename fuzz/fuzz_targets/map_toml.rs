#![no_main]
//! Fuzz target `map_toml`: the body is depthnav_fuzz_harness::map::map_toml (docs/fuzzing.md).

libfuzzer_sys::fuzz_target!(|data: &[u8]| depthnav_fuzz_harness::map::map_toml(data));
