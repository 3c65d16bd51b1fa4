//! depthnav's simulator core.
#![warn(missing_docs)]

pub mod map;
