#![no_main]
//! Fuzz target `mavlink_dispatch_signed`: the body is depthnav_fuzz_harness::mavlink::mavlink_dispatch_signed (docs/fuzzing.md).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    depthnav_fuzz_harness::mavlink::mavlink_dispatch_signed(data)
});
