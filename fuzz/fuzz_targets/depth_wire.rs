#![no_main]
//! Fuzz target `depth_wire`: the body is depthnav_fuzz_harness::wire::depth_wire (docs/fuzzing.md).

libfuzzer_sys::fuzz_target!(|data: &[u8]| depthnav_fuzz_harness::wire::depth_wire(data));
