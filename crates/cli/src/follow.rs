//! `magswarm calibrate --follow`: live calibration of a log while it is
//! written, from stdin or from a file that grows (read as `tail -f` does).
//! Each row goes through the online estimator ([`engine::live`]) and is
//! written at once, flushed, with the estimator's state in extra columns.
//! `--save-params` writes the latest calibration at the end of the input, or
//! when SIGINT or SIGTERM stops the run.
//!
//! A reader thread passes the input on in whole lines, so that a row half
//! written when the run is stopped is not read as a bad row; the main thread
//! waits for it in short steps and checks the stop flag between them.

use std::fs::File;
use std::io::{self, Read};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use engine::live::{
    follow_config, live_columns, seed_from_params, LiveCalibrator, LiveSample, StreamKind,
};
use engine::{output_columns, ReferenceSpec};
use logio::{GpsCell, LogReader, Params, Position, RecordWriter};

use crate::calibrate::{CalibrateArgs, ReferenceKind};

/// How often the main thread looks at the stop flag while it waits, and
/// how often a followed file is checked for growth.
const POLL: Duration = Duration::from_millis(50);

/// Arguments of `calibrate --follow`.
#[derive(Debug, Clone, clap::Args)]
pub struct FollowArgs {
    /// Calibrate each row as it arrives with the online estimator, from stdin
    /// (`--input -`) or a file that is still being written (`tail -f`).
    #[arg(long)]
    pub follow: bool,
    /// Seed the online estimator from saved parameters (`--save-params` of an
    /// earlier run, or a batch fit's); without it, it starts cold and seeds
    /// itself from a fit on the first `--warmup-s` seconds.
    #[arg(long, requires = "follow")]
    pub params: Option<std::path::PathBuf>,
    /// Seconds of rows for the warm-up fit that seeds a cold start (0: none).
    #[arg(long, default_value_t = 120.0, requires = "follow")]
    pub warmup_s: f64,
    /// Stop following a file after this many seconds without new data
    /// (default: follow until interrupted; stdin ends at its end).
    #[arg(long, requires = "follow")]
    pub idle_timeout_s: Option<f64>,
}

type Chunk = io::Result<Vec<u8>>;

/// Reads `input` in whole lines into `tx`. At the end of a file it waits for
/// more (`follow_file`) until `idle` passes without data or `stop` is set.
fn pump(
    mut input: Box<dyn Read + Send>,
    follow_file: bool,
    idle: Option<Duration>,
    stop: &AtomicBool,
    tx: &SyncSender<Chunk>,
) {
    let mut buf = vec![0u8; 1 << 16];
    let mut carry: Vec<u8> = Vec::new();
    let mut last_data = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        match input.read(&mut buf) {
            Ok(0) if !follow_file => break,
            Ok(0) => {
                if idle.is_some_and(|d| last_data.elapsed() >= d) {
                    break;
                }
                std::thread::sleep(POLL);
            }
            Ok(n) => {
                last_data = Instant::now();
                carry.extend_from_slice(&buf[..n]);
                if let Some(p) = memchr::memrchr(b'\n', &carry) {
                    let rest = carry.split_off(p + 1);
                    if tx.send(Ok(std::mem::replace(&mut carry, rest))).is_err() {
                        return;
                    }
                }
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => {
                let _ = tx.send(Err(e));
                return;
            }
        }
    }
    // The end of the input: its last line even without a newline, but not
    // when stopped (the writer may be half way through it).
    if !carry.is_empty() && !stop.load(Ordering::Relaxed) {
        let _ = tx.send(Ok(carry));
    }
}

/// The lines the pump passes on, as a `Read` that ends when the pump ends or
/// the stop flag is set.
struct Lines {
    rx: Receiver<Chunk>,
    stop: Arc<AtomicBool>,
    chunk: Vec<u8>,
    at: usize,
}

impl Read for Lines {
    fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
        while self.at == self.chunk.len() {
            if self.stop.load(Ordering::Relaxed) {
                return Ok(0);
            }
            match self.rx.recv_timeout(POLL) {
                Ok(chunk) => {
                    self.chunk = chunk?;
                    self.at = 0;
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return Ok(0),
            }
        }
        let n = out.len().min(self.chunk.len() - self.at);
        out[..n].copy_from_slice(&self.chunk[self.at..self.at + n]);
        self.at += n;
        Ok(n)
    }
}

/// Runs `magswarm calibrate --follow`; exit code 0 once the input ends or
/// the run is stopped.
pub fn run(args: &CalibrateArgs) -> Result<u8> {
    let f = &args.follow;
    if args.settings.method != engine::Method::Auto {
        bail!("--follow runs the online estimator: drop --method (it picks a batch method for a whole log)");
    }
    if args.summary.is_some() || args.report.is_some() {
        bail!("--follow writes no --summary or --report (they score a whole log): run `magswarm calibrate` on the finished log for them");
    }
    if args.io.skip_bad_rows.is_some() {
        bail!("--follow stops at a bad row (every input row is written): drop --skip-bad-rows");
    }
    if !(f.warmup_s.is_finite() && f.warmup_s >= 0.0) {
        bail!(
            "--warmup-s {} must be 0 or a positive number of seconds",
            f.warmup_s
        );
    }
    let idle = match f.idle_timeout_s {
        Some(s) if s.is_finite() && s > 0.0 => Some(Duration::from_secs_f64(s)),
        Some(s) => bail!("--idle-timeout-s {s} must be a positive number of seconds"),
        None => None,
    };
    let params = match &f.params {
        Some(p) => Some(Params::load(p).with_context(|| format!("--params {}", p.display()))?),
        None => None,
    };
    let spec = match (args.reference, &params) {
        (ReferenceKind::Model, _) => {
            let (model, name) = args.io.field_model()?;
            ReferenceSpec::Model(model, name)
        }
        (ReferenceKind::Sphere, Some(Params { reference: logio::Reference::Sphere { radius }, .. })) => {
            ReferenceSpec::Sphere(Some(*radius))
        }
        (ReferenceKind::Sphere, _) => bail!(
            "--follow --reference sphere needs the radius: give --params from a sphere calibration of this sensor"
        ),
    };
    let read = args.io.read_options()?;

    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))
            .context("cannot watch for SIGINT/SIGTERM")?;
    }
    let input_path = args.io.input();
    let name = input_path.display().to_string();
    let (input, follow_file): (Box<dyn Read + Send>, bool) = if input_path == Path::new("-") {
        (Box::new(io::stdin()), false)
    } else {
        let file = File::open(input_path).with_context(|| format!("cannot open {name}"))?;
        (Box::new(file), true)
    };
    let (tx, rx) = sync_channel(64);
    let pump_stop = Arc::clone(&stop);
    std::thread::spawn(move || pump(input, follow_file, idle, &pump_stop, &tx));
    let lines = Lines {
        rx,
        stop: Arc::clone(&stop),
        chunk: Vec::new(),
        at: 0,
    };

    let mut reader = LogReader::from_reader(&name, Box::new(lines), read.start_unix_s)?;
    let unit = match (args.io.mag_unit, &params, reader.header_unit()) {
        (Some(u), _, _) => u,
        (None, Some(p), _) => p.unit,
        (None, None, Some(u)) => u,
        (None, None, None) => bail!(
            "{name}: --follow cannot infer the magnetometer unit before the data has arrived: \
             give --mag-unit (gauss, mG, uT or nT), a unit suffix in the header (mx_uT), or --params"
        ),
    };
    if let Some(p) = params.as_ref().filter(|p| p.unit != unit) {
        bail!("--params are in {} but the log is in {unit}: give parameters of this sensor in its unit", p.unit);
    }
    let model = match args.settings.model.unwrap_or(calib::batch::Model::Sym) {
        calib::batch::Model::Bias => live::Model::Bias,
        calib::batch::Model::Diag => live::Model::Diag,
        calib::batch::Model::Sym => live::Model::Sym,
    };
    // What the columns can teach the mounting (see engine::live::follow_config).
    let kind = StreamKind::of(
        reader.has_speed() && reader.has_course(),
        reader.has_gps(),
        matches!(spec, ReferenceSpec::Model(..)),
        read.fixed_location.is_none(),
    );
    let config = follow_config(model, kind);
    let seed = match &params {
        Some(p) => seed_from_params(p),
        None => live::Seed::COLD,
    };
    let state_columns = live_columns(&config);
    let mut columns: Vec<&str> = output_columns(false, false);
    columns.extend(state_columns.iter().map(String::as_str));
    let mut writer =
        RecordWriter::create(args.io.output(), &name, reader.header_record(), &columns)?;

    let mut cal: Option<LiveCalibrator> = None;
    let mut extra = Vec::with_capacity(columns.len());
    let mut rows = 0u64;
    while let Some(row) = reader.next_row()? {
        if cal.is_none() {
            let mut c = LiveCalibrator::new(
                &name,
                &spec,
                unit,
                reader.unix_s0(),
                read.fixed_location,
                config,
                &seed,
            )?;
            if params.is_none() && f.warmup_s > 0.0 {
                c = c.with_warmup(
                    f.warmup_s,
                    args.options(unit)?.with_method(engine::Method::Vector),
                );
            }
            cal = Some(c);
        }
        let c = cal.as_mut().expect("built above");
        let sample = LiveSample {
            t_s: row.t_s,
            mag: row.mag,
            accel: row.accel,
            speed_mps: row.speed_mps,
            course_deg: row.course_deg,
            fix: match row.gps {
                GpsCell::Fix {
                    lat_deg,
                    lon_deg,
                    height_m,
                } => Some(Position {
                    lat_deg,
                    lon_deg,
                    height_m,
                }),
                GpsCell::Absent | GpsCell::Zero => None,
            },
        };
        let warming = c.warmup_result().is_none();
        let out = c
            .push(&sample)
            .with_context(|| format!("{name}: line {}", row.line))?;
        extra.clear();
        out.row.extend_columns(&mut extra);
        c.extend_state_columns(&out, &mut extra);
        writer.write(reader.record(), &extra)?;
        writer.flush()?;
        rows += 1;
        if let Some(j) = out.jump {
            let size = j.delta_bias.iter().map(|v| v * v).sum::<f64>().sqrt();
            eprintln!(
                "magswarm: t = {:.2} s: hard-iron jump of {size:.4} {unit} ({:+.4}, {:+.4}, {:+.4}) that began at t = {:.2} s; re-converging",
                j.declared_t_s, j.delta_bias[0], j.delta_bias[1], j.delta_bias[2], j.start_t_s
            );
        }
        if warming {
            match c.warmup_result() {
                Some(Ok(method)) => eprintln!("magswarm: t = {:.2} s: seeded from a {method} fit on the first {} s", row.t_s, f.warmup_s),
                Some(Err(why)) => eprintln!("magswarm: t = {:.2} s: the warm-up fit failed ({why}); going on from the cold start", row.t_s),
                None => {}
            }
        }
    }
    writer.finish()?;
    let stopped = stop.load(Ordering::Relaxed);
    eprintln!(
        "magswarm: {rows} rows calibrated live ({})",
        if stopped {
            "stopped by a signal"
        } else {
            "end of the input"
        }
    );
    if let Some(c) = &cal {
        let core = c.core();
        let b = core.bias();
        eprintln!(
            "  hard iron ({:+.5}, {:+.5}, {:+.5}) {unit} +- ({:.5}, {:.5}, {:.5}); {} jumps",
            b[0],
            b[1],
            b[2],
            core.sigma(0),
            core.sigma(1),
            core.sigma(2),
            core.jumps()
        );
    }
    if let Some(path) = &args.save_params {
        let Some(c) = &cal else {
            bail!("--save-params: no row arrived, so there is no calibration to save");
        };
        let reference = match &spec {
            ReferenceSpec::Sphere(r) => logio::Reference::Sphere {
                radius: r.unwrap_or(f64::NAN),
            },
            ReferenceSpec::Model(_, n) if n == "igrf14" => logio::Reference::Igrf14,
            ReferenceSpec::Model(_, n) if n == "wmm2025" => logio::Reference::Wmm2025,
            ReferenceSpec::Model(_, n) => logio::Reference::ModelFile(n.into()),
        };
        c.params(unit, reference)
            .save(path)
            .with_context(|| format!("--save-params {}", path.display()))?;
    }
    Ok(0)
}
