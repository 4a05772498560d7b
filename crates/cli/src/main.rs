//! The `magswarm` binary (SKELETON, being written).
fn main() {}
