//! `magswarm field`: the geomagnetic model at one point (a table or JSON) or
//! for every row of a CSV, streamed row by row.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _};
use geomag::{DecimalYear, Geodetic, GeomagError, MagneticField, Model};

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

/// A built-in model by name, else a coefficient file.
pub(crate) fn load_model(spec: &str) -> anyhow::Result<Model> {
    if let Some(m) = Model::builtin(spec) {
        return Ok(m);
    }
    let path = Path::new(spec);
    if !path.exists() {
        bail!("--model {spec:?} is neither igrf14, wmm2025 nor an existing .shc or .COF file");
    }
    Ok(Model::from_path(path)?)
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

/// Columns the batch input needs, with where they are.
struct Columns {
    date: usize,
    date_is_utc: bool,
    lat: usize,
    lon: usize,
    height: usize,
}

const NEEDED: &str = "date_decimal_year (or time_utc), lat_deg, lon_deg, height_km";

/// Output columns after the four echoed input columns.
const OUTPUT_COLUMNS: [&str; 11] = [
    "X_nT",
    "Y_nT",
    "Z_nT",
    "F_nT",
    "H_nT",
    "D_deg",
    "I_deg",
    "dX_nT_per_yr",
    "dY_nT_per_yr",
    "dZ_nT_per_yr",
    "dF_nT_per_yr",
];

fn display_name(path: &Path) -> String {
    if path == Path::new("-") {
        "<stdin>".to_string()
    } else {
        path.display().to_string()
    }
}

/// Describes a csv reading error with its line.
fn csv_error(file: &str, e: &csv::Error) -> anyhow::Error {
    let line = e.position().map(|p| p.line());
    let at = line.map(|l| format!(": line {l}")).unwrap_or_default();
    match e.kind() {
        csv::ErrorKind::Utf8 { .. } => {
            anyhow::anyhow!("{file}{at}: the text is not UTF-8 (is this a CSV file of points?)")
        }
        _ => anyhow::anyhow!("{file}{at}: {e}"),
    }
}

fn find_columns(file: &str, headers: &csv::StringRecord) -> anyhow::Result<Columns> {
    if headers.iter().all(|h| h.trim().is_empty()) {
        bail!("{file}: the file is empty; expected a header row with {NEEDED}");
    }
    let find = |name: &str| headers.iter().position(|h| h.trim() == name);
    let missing =
        |name: &str| anyhow::anyhow!("{file}: line 1: missing column {name} (need {NEEDED})");
    let (date, date_is_utc) = match (find("date_decimal_year"), find("time_utc")) {
        (Some(i), _) => (i, false),
        (None, Some(i)) => (i, true),
        (None, None) => return Err(missing("date_decimal_year or time_utc")),
    };
    Ok(Columns {
        date,
        date_is_utc,
        lat: find("lat_deg").ok_or_else(|| missing("lat_deg"))?,
        lon: find("lon_deg").ok_or_else(|| missing("lon_deg"))?,
        height: find("height_km").ok_or_else(|| missing("height_km"))?,
    })
}

/// A row's fault, before the file and line are added.
struct CellError {
    column: usize,
    message: String,
}

fn cell<'r>(
    record: &'r csv::StringRecord,
    headers: &csv::StringRecord,
    column: usize,
) -> Result<&'r str, CellError> {
    record.get(column).map(str::trim).ok_or_else(|| CellError {
        column,
        message: format!(
            "the row has {} fields, so column {} is missing",
            record.len(),
            headers.get(column).unwrap_or("").trim()
        ),
    })
}

fn number(
    record: &csv::StringRecord,
    headers: &csv::StringRecord,
    column: usize,
) -> Result<f64, CellError> {
    let text = cell(record, headers, column)?;
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(CellError {
            column,
            message: format!("{text:?} is not a finite number"),
        }),
        Err(_) => Err(CellError {
            column,
            message: format!("cannot read {text:?} as a number"),
        }),
    }
}

/// Reads one row and evaluates the model.
fn evaluate(
    model: &Model,
    cols: &Columns,
    headers: &csv::StringRecord,
    record: &csv::StringRecord,
) -> Result<MagneticField, CellError> {
    let at = |column: usize| {
        move |e: GeomagError| CellError {
            column,
            message: e.to_string(),
        }
    };
    let time = if cols.date_is_utc {
        DecimalYear::parse(cell(record, headers, cols.date)?).map_err(at(cols.date))?
    } else {
        DecimalYear::new(number(record, headers, cols.date)?).map_err(at(cols.date))?
    };
    let lat = number(record, headers, cols.lat)?;
    let lon = number(record, headers, cols.lon)?;
    let height = number(record, headers, cols.height)?;
    let position = Geodetic::new(lat, lon, height).map_err(|e| {
        let column = match e {
            GeomagError::HeightOutOfRange { .. } => cols.height,
            GeomagError::NotFinite { what: "longitude" } => cols.lon,
            GeomagError::NotFinite { what: "height" } => cols.height,
            _ => cols.lat,
        };
        at(column)(e)
    })?;
    model.field(&position, time).map_err(at(cols.date))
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
    let writer: Box<dyn Write> = if to_stdout {
        Box::new(io::stdout().lock())
    } else {
        Box::new(
            File::create(output)
                .with_context(|| format!("cannot create output {}", output.display()))?,
        )
    };
    let result = stream(model, &file, reader, writer);
    if result.is_err() && !to_stdout {
        // Do not leave a half-written file that looks like a result.
        let _ = std::fs::remove_file(output);
    }
    result
}

fn stream(
    model: &Model,
    file: &str,
    reader: Box<dyn Read>,
    writer: Box<dyn Write>,
) -> anyhow::Result<()> {
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .from_reader(BufReader::with_capacity(1 << 16, reader));
    let headers = rdr.headers().map_err(|e| csv_error(file, &e))?.clone();
    let cols = find_columns(file, &headers)?;
    let mut out = BufWriter::with_capacity(1 << 16, writer);
    let echoed = [cols.date, cols.lat, cols.lon, cols.height];

    let mut record = csv::StringRecord::new();
    let mut line_buf: Vec<u8> = Vec::with_capacity(256);
    let mut rows = 0u64;
    while rdr
        .read_record(&mut record)
        .map_err(|e| csv_error(file, &e))?
    {
        let line = record.position().map_or(0, |p| p.line());
        if record.iter().all(|f| f.trim().is_empty()) {
            continue; // a blank line
        }
        let b = evaluate(model, &cols, &headers, &record).map_err(|e| {
            anyhow::anyhow!(
                "{file}: line {line}, column {} ({}): {}",
                e.column + 1,
                headers.get(e.column).unwrap_or("").trim(),
                e.message
            )
        })?;
        line_buf.clear();
        if rows == 0 {
            // The header goes out with the first good row, so bad input
            // leaves no output that looks like a start.
            for &c in &echoed {
                line_buf.extend_from_slice(headers[c].trim().as_bytes());
                line_buf.push(b',');
            }
            line_buf.extend_from_slice(OUTPUT_COLUMNS.join(",").as_bytes());
            line_buf.push(b'\n');
        }
        // The echoed cells parsed as numbers or RFC 3339 times, so they
        // hold no comma, quote or line break and need no quoting.
        for &c in &echoed {
            line_buf.extend_from_slice(record[c].trim().as_bytes());
            line_buf.push(b',');
        }
        let values = [
            (b.x_nt, 6),
            (b.y_nt, 6),
            (b.z_nt, 6),
            (b.f_nt, 6),
            (b.h_nt, 6),
            (b.d_deg, 9),
            (b.i_deg, 9),
            (b.dx_nt_per_yr, 6),
            (b.dy_nt_per_yr, 6),
            (b.dz_nt_per_yr, 6),
            (b.df_nt_per_yr, 6),
        ];
        for (i, (v, decimals)) in values.into_iter().enumerate() {
            if i > 0 {
                line_buf.push(b',');
            }
            push_fixed(&mut line_buf, v, decimals);
        }
        line_buf.push(b'\n');
        out.write_all(&line_buf)
            .context("cannot write the output")?;
        rows += 1;
    }
    if rows == 0 {
        bail!("{file}: no data rows after the header (need {NEEDED})");
    }
    out.flush().context("cannot write the output")?;
    Ok(())
}

/// Appends `v` with exactly `decimals` decimals, like `{v:.decimals$}` but
/// through integers: rounding `|v| 10^decimals` to the nearest integer, which
/// can differ from exact decimal rounding only by one unit in the last place
/// at near-ties. A value that rounds to zero prints without a minus sign.
fn push_fixed(buf: &mut Vec<u8>, v: f64, decimals: u32) {
    let scale = 10f64.powi(decimals as i32);
    let scaled = (v.abs() * scale).round();
    // Exact integers only below 2^53; beyond that (never for field values)
    // fall back to the standard formatter.
    if scaled.is_nan() || scaled >= 9.0e15 {
        let _ = write!(buf, "{v:.prec$}", prec = decimals as usize);
        return;
    }
    let mut n = scaled as u64;
    if v < 0.0 && n != 0 {
        buf.push(b'-');
    }
    let mut digits = [0u8; 20];
    let mut len = 0;
    while n > 0 || len <= decimals as usize {
        digits[len] = b'0' + (n % 10) as u8;
        n /= 10;
        len += 1;
    }
    for i in (0..len).rev() {
        buf.push(digits[i]);
        if i == decimals as usize && decimals > 0 {
            buf.push(b'.');
        }
    }
}

#[cfg(test)]
mod tests {
    use super::push_fixed;

    #[test]
    fn fixed_decimals_match_the_standard_formatter() {
        let cases = [
            0.0,
            1.0,
            -1.0,
            0.7e-6,
            1.25e-7,
            -4.4e-7,
            17691.03347,
            -4604.780301,
            88.161284396,
            123456789.123456,
            -0.000001,
            9.9999996,
        ];
        for v in cases {
            for d in [0u32, 1, 6, 9] {
                let mut b = Vec::new();
                push_fixed(&mut b, v, d);
                let std = format!("{v:.prec$}", prec = d as usize);
                let std = if std
                    .trim_start_matches('-')
                    .bytes()
                    .all(|c| c == b'0' || c == b'.')
                {
                    std.trim_start_matches('-').to_string()
                } else {
                    std
                };
                assert_eq!(String::from_utf8(b).unwrap(), std, "{v} with {d}");
            }
        }
        let mut b = Vec::new();
        push_fixed(&mut b, 1e300, 6);
        assert!(String::from_utf8(b).unwrap().starts_with("1000000000"));
    }
}
