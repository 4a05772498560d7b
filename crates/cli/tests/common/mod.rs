//! Helpers shared by the binary's integration tests.

// Each test binary compiles this module and uses only some of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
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

/// Asserts an answer: exit 0, or 1 for a poor verdict, never 2 (a refusal),
/// showing stderr otherwise.
pub fn answered(out: &Output) {
    assert!(
        matches!(out.status.code(), Some(0 | 1)),
        "exit {:?}\nstderr: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `magswarm simulate KIND --seed SEED --output LOG`, then `extra` (e.g.
/// `--truth`); it must succeed.
pub fn simulate(kind: &str, seed: u64, log: &Path, extra: &[&str]) {
    let seed = seed.to_string();
    let mut args = vec!["simulate", kind, "--seed", &seed, "--output", s(log)];
    args.extend_from_slice(extra);
    ok(&magswarm(&args));
}

/// `magswarm calibrate --input LOG --output CAL`, then `extra`; it must
/// answer ([`answered`]). Its output, for stderr.
pub fn calibrate(log: &Path, cal: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["calibrate", "--input", s(log), "--output", s(cal)];
    args.extend_from_slice(extra);
    let out = magswarm(&args);
    answered(&out);
    out
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[path = "../../../logio/tests/it/shared.rs"]
pub mod shared;

/// The shared PX4 test log, or None, said on stderr, when it is absent.
pub fn sample_ulog() -> Option<PathBuf> {
    shared::path(shared::PX4_ULOG)
}
