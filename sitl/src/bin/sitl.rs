//! The `sitl` binary.
fn main() {}
