//! Where a log's bytes come from, kept so that the calibrated writer can read
//! them a second time (stdin is spooled to a temporary file for that).

use std::fs::File;
use std::io::{self, Read};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::error::LogError;

/// The input of a read, re-readable for the writer's second pass.
#[derive(Debug)]
pub struct SensorLogSource {
    name: String,
    kind: Kind,
    /// Data-record indices (0-based, header excluded) rejected by the read.
    pub(crate) rejected: Vec<u64>,
    /// Data records kept by the read.
    pub(crate) kept: u64,
}

#[derive(Debug)]
enum Kind {
    File(PathBuf),
    Spooled(tempfile::NamedTempFile),
    Memory(Arc<[u8]>),
}

/// True for neither a regular file nor a folder: a pipe, a FIFO, a socket
/// or a device, whose bytes can be read only once.
pub(crate) fn is_stream(meta: &std::fs::Metadata) -> bool {
    !meta.is_file() && !meta.is_dir()
}

/// True if `a` and `b` both exist and are the same file: writing one would
/// destroy the other.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// let a = dir.path().join("log.csv");
/// std::fs::write(&a, "t_s,mx,my,mz\n").unwrap();
/// assert!(logio::same_file(&a, &dir.path().join(".").join("log.csv")));
/// assert!(!logio::same_file(&a, &dir.path().join("out.csv")));
/// ```
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

impl SensorLogSource {
    /// A file, or `-` for stdin. Stdin, and a path that is a stream (a
    /// pipe, a FIFO, a device: `--input <(zcat log.csv.gz)`), can be read
    /// only once, so it is copied to a temporary file (deleted when the
    /// source is dropped) that can be read twice.
    ///
    /// ```
    /// let dir = tempfile::tempdir().unwrap();
    /// let path = dir.path().join("log.csv");
    /// std::fs::write(&path, "t_s,mx,my,mz\n0,1,2,3\n").unwrap();
    /// let source = logio::SensorLogSource::open(&path).unwrap();
    /// assert!(source.name().ends_with("log.csv"));
    /// ```
    pub fn open(path: &Path) -> Result<SensorLogSource, LogError> {
        if path == Path::new("-") {
            return SensorLogSource::spool("-".into(), &mut io::stdin().lock());
        }
        let name = path.display().to_string();
        // Fail early, with the file's name, if it cannot be opened; a
        // stream is copied from this one opening (a FIFO's writer stops
        // when its reader closes).
        let mut file = File::open(path).map_err(|e| LogError::io(&name, e))?;
        if file.metadata().is_ok_and(|m| is_stream(&m)) {
            return SensorLogSource::spool(name, &mut file);
        }
        Ok(SensorLogSource::new(name, Kind::File(path.to_path_buf())))
    }

    fn spool(name: String, input: &mut dyn Read) -> Result<SensorLogSource, LogError> {
        let mut spool = tempfile::NamedTempFile::new().map_err(|e| LogError::io(&name, e))?;
        io::copy(input, spool.as_file_mut()).map_err(|e| LogError::io(&name, e))?;
        Ok(SensorLogSource::new(name, Kind::Spooled(spool)))
    }

    /// Bytes already in memory (tests, fuzzing), under a display name.
    ///
    /// ```
    /// let source = logio::SensorLogSource::from_bytes("mem.csv", b"t_s,mx,my,mz\n".to_vec());
    /// assert_eq!(source.name(), "mem.csv");
    /// ```
    pub fn from_bytes(name: &str, bytes: Vec<u8>) -> SensorLogSource {
        SensorLogSource::new(name.to_string(), Kind::Memory(bytes.into()))
    }

    /// A log converted to the sensor-log CSV in a temporary file (deleted
    /// when the source is dropped).
    pub(crate) fn converted(name: String, spool: tempfile::NamedTempFile) -> SensorLogSource {
        SensorLogSource::new(name, Kind::Spooled(spool))
    }

    fn new(name: String, kind: Kind) -> SensorLogSource {
        SensorLogSource {
            name,
            kind,
            rejected: Vec::new(),
            kept: 0,
        }
    }

    /// The name used in messages: the path as given, or `-`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Data rows the read kept (the rows the writer expects).
    pub fn kept_rows(&self) -> u64 {
        self.kept
    }

    /// True if `output` is this source's file: writing it would destroy the
    /// input before its second read.
    pub fn is_same_file(&self, output: &Path) -> bool {
        let Kind::File(input) = &self.kind else {
            return false;
        };
        same_file(input, output)
    }

    /// Size in bytes, to size the column storage before reading.
    pub(crate) fn len_bytes(&self) -> Option<u64> {
        match &self.kind {
            Kind::File(p) => std::fs::metadata(p).ok().map(|m| m.len()),
            Kind::Spooled(t) => t.as_file().metadata().ok().map(|m| m.len()),
            Kind::Memory(b) => Some(b.len() as u64),
        }
    }

    /// A fresh reader from the first byte.
    /// It owns what it reads (a file opened again, or a handle on the
    /// bytes), so a thread of its own can read it ahead of the rows' use.
    pub(crate) fn reader(&self) -> Result<Box<dyn Read + Send>, LogError> {
        let open = |p: &Path| -> Result<Box<dyn Read + Send>, LogError> {
            let f = File::open(p).map_err(|e| LogError::io(&self.name, e))?;
            Ok(Box::new(f))
        };
        match &self.kind {
            Kind::File(p) => open(p),
            Kind::Spooled(t) => open(t.path()),
            Kind::Memory(b) => Ok(Box::new(io::Cursor::new(Arc::clone(b)))),
        }
    }
}
