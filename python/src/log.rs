//! `magswarm.read_log`: logio's reader, one array per column.

use std::path::PathBuf;

use logio::formats::{open_input, SourceOptions};
use logio::{infer_unit, GpsCell, LogReader, MagUnit};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{rows_to_numpy, to_numpy, unix_s_to_datetime64};
use crate::{bad, value_error};

/// `--mag-unit` text as a unit.
pub(crate) fn parse_unit(text: &str) -> PyResult<MagUnit> {
    text.parse::<MagUnit>().map_err(|e| value_error(&e))
}

/// `--start` text as Unix seconds.
pub(crate) fn parse_start(text: &str) -> PyResult<f64> {
    geomag::parse_rfc3339_unix_seconds(text).map_err(|e| bad(format!("--start {text:?}: {e}")))
}

/// Reads a log of any format logio reads (the sensor-log CSV, a PX4 ULog, an
/// ArduPilot DataFlash log, a Sensor Logger folder or zip; recognised by
/// content), as the CLI's `calibrate` does (the same checks and messages),
/// into a dict whose keys are `calibrate`'s keywords, so that
/// `magswarm.calibrate(**magswarm.read_log(path))` calibrates it:
/// `mag` (n, 3) in `unit`, `t_s`, `name` (the file), and where the log has
/// them `start_utc` (datetime64), `lat_deg`, `lon_deg`, `height_m` (NaN: no
/// fix in that row, including a receiver's 0, 0), `accel` (n, 3),
/// `speed_mps`, `course_deg` (NaN: empty) and `section` (str).
/// `mag_instance`, `mag_topic` and `raw_field` pick the magnetometer of a
/// vehicle or phone log as `convert`'s flags do; the raw field is the default,
/// as `calibrate`'s.
#[pyfunction]
#[pyo3(signature = (path, mag_unit = None, start_utc = None, mag_instance = 0, mag_topic = None, raw_field = true))]
pub(crate) fn read_log<'py>(
    py: Python<'py>,
    path: PathBuf,
    mag_unit: Option<&str>,
    start_utc: Option<&str>,
    mag_instance: u8,
    mag_topic: Option<String>,
    raw_field: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let unit = mag_unit.map(parse_unit).transpose()?;
    let start = start_utc.map(parse_start).transpose()?;
    let options = SourceOptions {
        mag_instance,
        mag_topic,
        raw_field,
    };
    let source = py
        .detach(|| open_input(&path, &options))
        .map_err(|e| value_error(&e))?
        .source;
    let mut reader = LogReader::new(&source, start).map_err(|e| value_error(&e))?;
    let (mut t_s, mut mag, mut gps, mut accel) = (vec![], vec![], vec![], vec![]);
    let (mut speed, mut course, mut section) = (vec![], vec![], vec![]);
    while let Some(row) = reader.next_row().map_err(|e| value_error(&e))? {
        t_s.push(row.t_s);
        mag.push(row.mag);
        gps.push(match row.gps {
            GpsCell::Fix {
                lat_deg,
                lon_deg,
                height_m,
            } => [lat_deg, lon_deg, height_m],
            GpsCell::Absent | GpsCell::Zero => [f64::NAN; 3],
        });
        accel.push(row.accel.unwrap_or([f64::NAN; 3]));
        speed.push(row.speed_mps);
        course.push(row.course_deg);
        section.push(row.section);
    }
    if t_s.is_empty() {
        return Err(value_error(&logio::LogError::HeaderOnly {
            file: reader.file().to_string(),
        }));
    }
    let unit = match unit.or(reader.header_unit()) {
        Some(u) => u,
        None => {
            infer_unit(&mag, reader.file())
                .map_err(|e| value_error(&e))?
                .0
        }
    };
    let n = t_s.len();
    let dict = PyDict::new(py);
    dict.set_item("mag", rows_to_numpy(py, &mag)?)?;
    dict.set_item("t_s", to_numpy(py, t_s, &[n])?)?;
    dict.set_item("unit", unit.name())?;
    dict.set_item("name", reader.file())?;
    if let Some(s0) = reader.unix_s0() {
        dict.set_item("start_utc", unix_s_to_datetime64(py, s0)?)?;
    }
    if reader.has_gps() {
        for (k, name) in ["lat_deg", "lon_deg", "height_m"].into_iter().enumerate() {
            let column = gps.iter().map(|g| g[k]).collect();
            dict.set_item(name, to_numpy(py, column, &[n])?)?;
        }
    }
    if reader.has_accel() {
        dict.set_item("accel", rows_to_numpy(py, &accel)?)?;
    }
    if reader.has_speed() {
        dict.set_item("speed_mps", to_numpy(py, speed, &[n])?)?;
    }
    if reader.has_course() {
        dict.set_item("course_deg", to_numpy(py, course, &[n])?)?;
    }
    if reader.has_section() {
        let labels = reader.section_labels();
        let names: Vec<&str> = section
            .iter()
            .map(|&i| labels[usize::from(i)].as_str())
            .collect();
        let np = py.import("numpy")?;
        dict.set_item("section", np.call_method1("array", (names, "str"))?)?;
    }
    Ok(dict)
}
