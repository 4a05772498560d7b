//! Helpers shared by the binary's integration tests.

use std::path::Path;
use std::process::{Command, Output};

/// Runs the built `magswarm` with `args`.
pub fn magswarm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_magswarm"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Asserts a zero exit, showing stderr otherwise.
pub fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}\nstderr: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}
