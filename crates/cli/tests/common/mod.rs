//! Helpers shared by the binary's integration tests.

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

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The shared PX4 test log (`MAGSWARM_SHARED`, else `../shared` beside the
/// repository), or None, said on stderr, when it is absent.
#[allow(dead_code)] // not every test binary reads it
pub fn sample_ulog() -> Option<PathBuf> {
    let root = std::env::var_os("MAGSWARM_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared"));
    let p = root.join("realdata/px4_ulog_pyulog/sample_log_small.ulg");
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipped: {} is absent", p.display());
        None
    }
}
