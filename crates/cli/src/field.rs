//! `magswarm field`: the geomagnetic model at one point (a table or JSON) or
//! for every row of a CSV, streamed row by row ([`logio::field_table`]).

use std::fmt::Write as _;
use std::fs::File;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _};
use geomag::{DecimalYear, Geodetic, MagneticField, Model};

/// Arguments of `magswarm field`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("points").required(true).args(["lat", "input"])))]
pub struct FieldArgs {
    /// Geodetic WGS84 latitude, degrees (-90 to 90).
    #[arg(long, allow_negative_numbers = true, requires_all = ["lon", "height_km", "date"], conflicts_with = "input")]
    lat: Option<f64>,
    /// Geodetic longitude, degrees east.
    #[arg(long, allow_negative_numbers = true, requires = "lat")]
    lon: Option<f64>,
    /// Height above the WGS84 ellipsoid, km.
    #[arg(long = "height-km", allow_negative_numbers = true, requires = "lat")]
    height_km: Option<f64>,
    /// Decimal year (2015.394), date (2015-05-25) or RFC 3339 UTC time (2015-05-25T13:45:00Z).
    #[arg(long, requires = "lat")]
    date: Option<String>,
    /// `igrf14`, `wmm2025`, or the path of a `.shc` or `.COF` coefficient file.
    #[arg(long, default_value = "igrf14")]
    model: String,
    /// Print the one-point result as JSON instead of a table.
    #[arg(long, conflicts_with = "input")]
    json: bool,
    /// CSV of points (`date_decimal_year` or `time_utc`, `lat_deg`, `lon_deg`, `height_km`); `-` is stdin.
    #[arg(long)]
    input: Option<PathBuf>,
    /// Where to write the batch result; `-` (the default) is stdout.
    #[arg(long, requires = "input", default_value = "-")]
    output: PathBuf,
}

/// Runs `magswarm field`; returns the exit code.
pub fn run(args: &FieldArgs) -> anyhow::Result<u8> {
    let model = load_model(&args.model)?;
    if let Some(input) = &args.input {
        run_batch(&model, input, &args.output)?;
        return Ok(0);
    }
    let (Some(lat), Some(lon), Some(height), Some(date)) =
        (args.lat, args.lon, args.height_km, &args.date)
    else {
        bail!("give --lat, --lon, --height-km and --date for one point, or --input for a CSV of points");
    };
    let position =
        Geodetic::new(lat, lon, height).context("bad position (--lat, --lon, --height-km)")?;
    let time = DecimalYear::parse(date).with_context(|| format!("bad --date {date:?}"))?;
    let b = model
        .field(&position, time)
        .with_context(|| format!("--date {date:?} with --model {}", args.model))?;
    let mut out = io::stdout().lock();
    if args.json {
        serde_json::to_writer_pretty(&mut out, &PointJson::new(&model, &position, time, &b))?;
        writeln!(out)?;
    } else {
        write!(out, "{}", table(&model, &position, time, &b))?;
    }
    Ok(0)
}

/// A built-in model by name, else a coefficient file ([`Model::load`]).
pub(crate) fn load_model(spec: &str) -> anyhow::Result<Model> {
    Ok(Model::load(spec)?)
}

/// The one-point result as JSON; keys as the batch CSV columns, plus the SV
/// of H, D and I.
#[derive(serde::Serialize)]
struct PointJson<'a> {
    model: &'a str,
    date_decimal_year: f64,
    lat_deg: f64,
    lon_deg: f64,
    height_km: f64,
    #[serde(rename = "X_nT")]
    x: f64,
    #[serde(rename = "Y_nT")]
    y: f64,
    #[serde(rename = "Z_nT")]
    z: f64,
    #[serde(rename = "F_nT")]
    f: f64,
    #[serde(rename = "H_nT")]
    h: f64,
    #[serde(rename = "D_deg")]
    d: f64,
    #[serde(rename = "I_deg")]
    i: f64,
    #[serde(rename = "dX_nT_per_yr")]
    dx: f64,
    #[serde(rename = "dY_nT_per_yr")]
    dy: f64,
    #[serde(rename = "dZ_nT_per_yr")]
    dz: f64,
    #[serde(rename = "dF_nT_per_yr")]
    df: f64,
    #[serde(rename = "dH_nT_per_yr")]
    dh: f64,
    #[serde(rename = "dD_deg_per_yr")]
    dd: f64,
    #[serde(rename = "dI_deg_per_yr")]
    di: f64,
}

impl<'a> PointJson<'a> {
    fn new(model: &'a Model, p: &Geodetic, t: DecimalYear, b: &MagneticField) -> Self {
        PointJson {
            model: model.name(),
            date_decimal_year: t.value(),
            lat_deg: p.lat_deg(),
            lon_deg: p.lon_deg(),
            height_km: p.height_km(),
            x: b.x_nt,
            y: b.y_nt,
            z: b.z_nt,
            f: b.f_nt,
            h: b.h_nt,
            d: b.d_deg,
            i: b.i_deg,
            dx: b.dx_nt_per_yr,
            dy: b.dy_nt_per_yr,
            dz: b.dz_nt_per_yr,
            df: b.df_nt_per_yr,
            dh: b.dh_nt_per_yr,
            dd: b.dd_deg_per_yr,
            di: b.di_deg_per_yr,
        }
    }
}

/// The readable one-point table.
fn table(model: &Model, p: &Geodetic, t: DecimalYear, b: &MagneticField) -> String {
    let (from, to) = model.validity();
    let ns = if p.lat_deg() >= 0.0 { 'N' } else { 'S' };
    let ew = if p.lon_deg() >= 0.0 { 'E' } else { 'W' };
    let mut s = String::new();
    let _ = writeln!(s, "model     {} (valid {from:.1} to {to:.1})", model.name());
    let _ = writeln!(
        s,
        "position  {:.6} {ns}, {:.6} {ew}, {:.3} km above the WGS84 ellipsoid",
        p.lat_deg().abs(),
        p.lon_deg().abs(),
        p.height_km()
    );
    let _ = writeln!(s, "date      {:.6} (decimal year)\n", t.value());
    let _ = writeln!(s, "                      field    secular variation");
    let rows = [
        ("X north", b.x_nt, b.dx_nt_per_yr, "nT"),
        ("Y east", b.y_nt, b.dy_nt_per_yr, "nT"),
        ("Z down", b.z_nt, b.dz_nt_per_yr, "nT"),
        ("H", b.h_nt, b.dh_nt_per_yr, "nT"),
        ("F", b.f_nt, b.df_nt_per_yr, "nT"),
    ];
    for (name, v, sv, unit) in rows {
        let _ = writeln!(s, "{name:<11}{v:>14.3} {unit:<4}{sv:>12.3} {unit}/yr");
    }
    for (name, v, sv) in [
        ("D decl.", b.d_deg, b.dd_deg_per_yr),
        ("I incl.", b.i_deg, b.di_deg_per_yr),
    ] {
        let _ = writeln!(s, "{name:<11}{v:>14.4} deg {sv:>12.4} deg/yr");
    }
    s
}

fn display_name(path: &Path) -> String {
    if path == Path::new("-") {
        "<stdin>".to_string()
    } else {
        path.display().to_string()
    }
}

/// Streams `input` to `output`: one output row per input row, in order,
/// with memory independent of the file's length.
fn run_batch(model: &Model, input: &Path, output: &Path) -> anyhow::Result<()> {
    let file = display_name(input);
    let reader: Box<dyn Read> = if input == Path::new("-") {
        Box::new(io::stdin().lock())
    } else {
        Box::new(File::open(input).with_context(|| format!("cannot open input {file}"))?)
    };
    let to_stdout = output == Path::new("-");
    let writer: Box<dyn Write + Send> = if to_stdout {
        Box::new(io::stdout())
    } else {
        if logio::same_file(input, output) {
            anyhow::bail!(
                "{file}: the output is the input file; write the field table to another file"
            );
        }
        // Emptied on the writing thread's first write: the kernel's freeing
        // of a previous output overlaps the first rows' computing.
        Box::new(
            logio::create_output(output)
                .with_context(|| format!("cannot create output {}", output.display()))?,
        )
    };
    let result = logio::field_table::stream(model, &file, reader, writer);
    if result.is_err() && !to_stdout {
        // Do not leave a half-written file that looks like a result.
        let _ = std::fs::remove_file(output);
    }
    result?;
    Ok(())
}
