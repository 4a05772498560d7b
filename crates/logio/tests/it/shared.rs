//! Where the shared recordings are, one way for every crate's real-data
//! tests (logio's, calib's and the binary's include this file): the folder
//! `MAGSWARM_SHARED`, else `shared` beside the repository. CI has it; a
//! user's clone does not, and the test says on stderr that it is skipped.

use std::path::PathBuf;

/// The x-io IMU turned by hand (CSV, uT, no location).
pub const ROT_XIO: &str = "realdata/rot_xio_fusion/data.csv";
/// PX4's small test log from pyulog's repository.
#[allow(dead_code)] // calib's tests read only the rotation
pub const PX4_ULOG: &str = "realdata/px4_ulog_pyulog/sample_log_small.ulg";

/// `rel` in the shared folder, or None, said on stderr, when it is absent.
pub fn path(rel: &str) -> Option<PathBuf> {
    let root = std::env::var_os("MAGSWARM_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared"));
    let p = root.join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipped: {} is absent", p.display());
        None
    }
}
