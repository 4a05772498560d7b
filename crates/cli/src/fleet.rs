//! `magswarm calibrate a.ulg b.bin ... --output-dir out/`: a fleet's logs,
//! one calibration per file, in parallel (rayon); each file's calibrated
//! log, summary, parameters, report and messages in the folder, and a table
//! of them (`summary.csv`, and on stdout). The exit code is the worst of the
//! files' (0 pass, 1 a quality check failed, 2 bad input).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{bail, Context, Result};
use rayon::prelude::*;

use crate::calibrate::{run_one, CalibrateArgs, Outcome};

/// The name of the table in the output folder.
pub const TABLE_FILE: &str = "summary.csv";

/// One file's line of the table.
struct Line {
    file: PathBuf,
    stem: String,
    code: u8,
    outcome: Option<Outcome>,
    error: Option<String>,
}

/// The file names each input's outputs take: its name without the
/// extension (a Sensor Logger folder's own name).
fn stems(files: &[PathBuf]) -> Result<Vec<String>> {
    let mut seen: BTreeMap<String, &Path> = BTreeMap::new();
    let mut out = Vec::new();
    for f in files {
        let stem = f
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .filter(|s| !s.is_empty() && s != "." && s != "..")
            .with_context(|| format!("{}: no file name to name its outputs after", f.display()))?;
        if let Some(other) = seen.insert(stem.clone(), f) {
            bail!(
                "{} and {} would both write {stem}.csv in the output folder: give the logs distinct names (copy or link one under another name), or calibrate them in two runs",
                other.display(),
                f.display()
            );
        }
        out.push(stem);
    }
    Ok(out)
}

/// Runs the fleet; the worst exit code.
pub fn run(args: &CalibrateArgs, dir: &Path) -> Result<u8> {
    let files: Vec<PathBuf> = args.io.input.iter().chain(&args.files).cloned().collect();
    let stems = stems(&files)?;
    std::fs::create_dir_all(dir).with_context(|| format!("--output-dir {}", dir.display()))?;
    let stderr = Mutex::new(());
    let lines: Vec<Line> = files
        .par_iter()
        .zip(&stems)
        .map(|(file, stem)| {
            let one = file_args(args, file, dir, stem);
            let (result, said) = crate::say::captured(|| run_one(&one));
            let (code, outcome, error) = match result {
                Ok(o) => (o.code, Some(o), None),
                Err(e) => {
                    let msg = format!("{e:#}");
                    (crate::EXIT_BAD_INPUT, None, Some(msg))
                }
            };
            let mut text: Vec<String> = said;
            if let Some(e) = &error {
                text.push(format!("magswarm: error: {e}"));
            }
            let log = dir.join(format!("{stem}.log"));
            let written = std::fs::write(&log, text.join("\n") + "\n");
            {
                let _one_at_a_time = stderr.lock().unwrap_or_else(|p| p.into_inner());
                eprintln!("magswarm: == {} (exit {code}) ==", file.display());
                for l in &text {
                    eprintln!("{l}");
                }
                if let Err(e) = written {
                    eprintln!("magswarm: warning: {}: {e}", log.display());
                }
            }
            Line {
                file: file.to_path_buf(),
                stem: stem.to_string(),
                code,
                outcome,
                error,
            }
        })
        .collect();
    let table = dir.join(TABLE_FILE);
    write_table(&lines, &table).with_context(|| table.display().to_string())?;
    print_table(&lines);
    eprintln!(
        "magswarm: {} files; the table is in {}",
        lines.len(),
        table.display()
    );
    Ok(lines.iter().map(|l| l.code).max().unwrap_or(0))
}

/// `args` for one file of the fleet: its outputs named after it in `dir`.
fn file_args(args: &CalibrateArgs, file: &Path, dir: &Path, stem: &str) -> CalibrateArgs {
    let mut one = args.clone();
    let out = |ext: &str| Some(dir.join(format!("{stem}.{ext}")));
    one.io.input = Some(file.to_path_buf());
    one.io.output = out("csv");
    one.files.clear();
    one.output_dir = None;
    one.summary = out("summary.json");
    one.report = out("html");
    one.save_params = match args.params_format {
        Some(_) => out("param"),
        None => out("params.json"),
    };
    if args.settings.method == engine::Method::PerSample {
        one.save_params = None;
    }
    one
}

const COLUMNS: [&str; 16] = [
    "file",
    "format",
    "magnetometer",
    "rows",
    "method",
    "verdict",
    "unit",
    "rmse",
    "std",
    "mean",
    "bias_x",
    "bias_y",
    "bias_z",
    "exit",
    "outputs",
    "note",
];

fn cells(l: &Line) -> Vec<String> {
    let f = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:.6}"));
    let o = l.outcome.as_ref();
    let stats = o.and_then(|o| o.overall);
    let bias = o.and_then(|o| o.bias);
    let verdict = match (o, &l.error) {
        (Some(o), _) if o.pass => "pass",
        (Some(_), _) => "fail",
        (None, _) => "error",
    };
    let note = match (o, &l.error) {
        (_, Some(e)) => e.clone(),
        (Some(o), None) => o.reasons.join("; "),
        (None, None) => String::new(),
    };
    vec![
        l.file.display().to_string(),
        o.map_or(String::new(), |o| o.format.clone()),
        o.map_or(String::new(), |o| o.magnetometer.clone()),
        o.map_or(String::new(), |o| o.rows.to_string()),
        o.map_or(String::new(), |o| o.method.clone()),
        verdict.to_string(),
        o.map_or(String::new(), |o| o.unit.name().to_string()),
        f(stats.map(|s| s.rmse)),
        f(stats.map(|s| s.std)),
        f(stats.map(|s| s.mean)),
        f(bias.map(|b| b[0])),
        f(bias.map(|b| b[1])),
        f(bias.map(|b| b[2])),
        l.code.to_string(),
        format!("{}.*", l.stem),
        note,
    ]
}

fn write_table(lines: &[Line], path: &Path) -> Result<()> {
    let mut w = csv::Writer::from_path(path)?;
    w.write_record(COLUMNS)?;
    for l in lines {
        w.write_record(cells(l))?;
    }
    w.flush()?;
    Ok(())
}

/// The table on stdout: file, method, verdict, RMSE and exit code, aligned.
fn print_table(lines: &[Line]) {
    let rows: Vec<[String; 5]> = lines
        .iter()
        .map(|l| {
            let c = cells(l);
            let rmse = if c[7].is_empty() {
                "-".to_string()
            } else {
                format!("{} {}", c[7], c[6])
            };
            [
                c[0].clone(),
                c[4].clone(),
                c[5].clone(),
                rmse,
                c[13].clone(),
            ]
        })
        .collect();
    let head = ["file", "method", "verdict", "RMSE", "exit"].map(String::from);
    let widths: Vec<usize> = (0..5)
        .map(|k| {
            rows.iter()
                .chain([&head])
                .map(|r| r[k].chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = std::io::stdout().lock();
    for r in [&head].into_iter().chain(&rows) {
        let line: Vec<String> = r
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{c:<w$}"))
            .collect();
        let _ = writeln!(out, "{}", line.join("  ").trim_end());
    }
}
