//! Readers for `.shc` (IGRF style, piecewise linear in time) and `.COF`
//! (WMM style, epoch value plus secular variation) coefficient files.
//!
//! The build script includes this same file to turn the pristine files in
//! `data/` into the built-in tables, so there is exactly one parser.

use alloc::string::{String, ToString};
use alloc::vec;
use alloc::vec::Vec;

use crate::table::{pair_count, pair_index, VALUES_PER_PAIR};

/// Highest degree a coefficient file may have (WMMHR is 133).
pub const MAX_FILE_DEGREE: usize = 1000;

/// Years a `.COF` model is valid after its epoch (WMM convention).
pub const COF_VALIDITY_YEARS: f64 = 5.0;

/// A coefficient file that could not be read: the line (1-based) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {kind}")]
pub struct ParseModelError {
    /// Line of the file at fault (1-based; the last line for missing data).
    pub line: usize,
    /// What is wrong there.
    pub kind: ParseErrorKind,
}

/// What is wrong in a coefficient file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParseErrorKind {
    /// No header line was found.
    #[error("no header found (expected `N_min N_max N_times order step` for .shc or `epoch name date` for .COF)")]
    NoHeader,
    /// A token is not a finite number.
    #[error("column {column}: cannot read {text:?} as a finite number")]
    BadNumber {
        /// Column (1-based, whitespace separated).
        column: usize,
        /// The token.
        text: String,
    },
    /// A row has the wrong number of columns.
    #[error("expected {expected} columns, found {found}")]
    ColumnCount {
        /// Columns the format needs.
        expected: usize,
        /// Columns found.
        found: usize,
    },
    /// Degree/order outside the header's range.
    #[error("coefficient n={n} m={m} is out of range (need {min_degree} <= n <= {max_degree} and |m| <= n)")]
    BadIndex {
        /// Degree read.
        n: i64,
        /// Order read.
        m: i64,
        /// Lowest degree allowed.
        min_degree: usize,
        /// Highest degree allowed.
        max_degree: usize,
    },
    /// The same coefficient twice.
    #[error("coefficient n={n} m={m} appears twice")]
    Duplicate {
        /// Degree.
        n: usize,
        /// Order (negative: h coefficient in .shc).
        m: i64,
    },
    /// A coefficient the header promises is absent.
    #[error("coefficient {which}(n={n}, m={m}) is missing")]
    Missing {
        /// `g` or `h`.
        which: char,
        /// Degree.
        n: usize,
        /// Order.
        m: usize,
    },
    /// Epochs not strictly increasing.
    #[error("epochs must increase: {previous} is followed by {next}")]
    EpochsNotIncreasing {
        /// Earlier epoch.
        previous: f64,
        /// The epoch after it.
        next: f64,
    },
    /// A header this reader does not support.
    #[error("unsupported .shc header: {0}")]
    Unsupported(&'static str),
    /// Degree above [`MAX_FILE_DEGREE`].
    #[error("degree {degree} is above the supported maximum {max}")]
    DegreeTooHigh {
        /// Degree in the file.
        degree: usize,
        /// [`MAX_FILE_DEGREE`].
        max: usize,
    },
}

/// A model as tables in the layout of [`crate::table`]: time segment `i`
/// starts at `seg_start[i]` and holds `pair_count(degree)` entries
/// `[g, h, g_dot, h_dot]`, evaluated as `g + (t - seg_start[i]) * g_dot`.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedModel {
    /// Model name from the file (`.COF` header) or the format.
    pub name: String,
    /// Highest degree.
    pub degree: usize,
    /// First valid decimal year.
    pub valid_from: f64,
    /// Last valid decimal year (inclusive).
    pub valid_to: f64,
    /// Start of each time segment, increasing.
    pub seg_start: Vec<f64>,
    /// Highest degree with a non-zero coefficient in each segment.
    pub seg_degree: Vec<u16>,
    /// `seg_start.len() * pair_count(degree) * 4` values.
    pub coeffs: Vec<f64>,
}

/// Guesses the format: a `.COF` header has a non-numeric model name.
pub fn looks_like_cof(text: &str) -> bool {
    data_lines(text)
        .next()
        .map(|(_, line)| {
            let mut tokens = line.split_whitespace();
            tokens.next().is_some_and(|t| t.parse::<f64>().is_ok())
                && tokens.next().is_some_and(|t| t.parse::<f64>().is_err())
        })
        .unwrap_or(false)
}

/// Non-empty, non-comment lines with their 1-based numbers.
fn data_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#') && !l.starts_with('%'))
}

/// The first data line (taken from `lines`) split into tokens; at least
/// `min_tokens` of them, else `NoHeader` at that line (or at `last_line`).
fn header<'t>(
    lines: &mut impl Iterator<Item = (usize, &'t str)>,
    last_line: usize,
    min_tokens: usize,
) -> Result<(usize, Vec<&'t str>), ParseModelError> {
    let Some((line, header)) = lines.next() else {
        return Err(ParseModelError {
            line: last_line,
            kind: ParseErrorKind::NoHeader,
        });
    };
    let tokens: Vec<&str> = header.split_whitespace().collect();
    if tokens.len() < min_tokens {
        return Err(ParseModelError {
            line,
            kind: ParseErrorKind::NoHeader,
        });
    }
    Ok((line, tokens))
}

fn number(line: usize, column: usize, token: &str) -> Result<f64, ParseModelError> {
    match token.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(ParseModelError {
            line,
            kind: ParseErrorKind::BadNumber {
                column,
                text: token.to_string(),
            },
        }),
    }
}

fn integer(line: usize, column: usize, token: &str) -> Result<i64, ParseModelError> {
    token.parse::<i64>().map_err(|_| ParseModelError {
        line,
        kind: ParseErrorKind::BadNumber {
            column,
            text: token.to_string(),
        },
    })
}

fn check_degree(line: usize, degree: usize) -> Result<(), ParseModelError> {
    if degree > MAX_FILE_DEGREE {
        return Err(ParseModelError {
            line,
            kind: ParseErrorKind::DegreeTooHigh {
                degree,
                max: MAX_FILE_DEGREE,
            },
        });
    }
    Ok(())
}

/// Highest degree with any non-zero value in one segment's pairs.
fn segment_degree(pairs: &[f64], degree: usize) -> u16 {
    let mut top = 1;
    for n in 1..=degree {
        let from = pair_index(n, 0) * VALUES_PER_PAIR;
        let to = (pair_index(n, n) + 1) * VALUES_PER_PAIR;
        if pairs[from..to].iter().any(|&v| v != 0.0) {
            top = n;
        }
    }
    top as u16
}

/// Reads a `.shc` file: comment lines (`#`), the header
/// `N_min N_max N_times spline_order N_step [start end]`, a line of epochs,
/// then rows `n m value...` (negative `m`: h coefficient). Only
/// piecewise-linear files (spline order 2) are supported; the time segment
/// `[E_i, E_i+1)` uses `c(E_i)` and the slope `(c(E_i+1) - c(E_i)) / (E_i+1 - E_i)`,
/// the last segment also covers its end epoch.
pub fn parse_shc(text: &str) -> Result<ParsedModel, ParseModelError> {
    let mut lines = data_lines(text);
    let last_line = text.lines().count().max(1);
    let (hline, tokens) = header(&mut lines, last_line, 5)?;
    let mut h = [0i64; 5];
    for (i, t) in tokens[..5].iter().enumerate() {
        h[i] = integer(hline, i + 1, t)?;
    }
    let [n_min, n_max, n_times, order, _step] = h;
    let bad = |kind| Err(ParseModelError { line: hline, kind });
    if n_min < 1 || n_max < n_min {
        return bad(ParseErrorKind::Unsupported("need 1 <= N_min <= N_max"));
    }
    if n_times < 2 || order != 2 {
        return bad(ParseErrorKind::Unsupported(
            "only piecewise-linear models (spline order 2, at least 2 epochs) are supported",
        ));
    }
    let (n_min, degree, n_times) = (n_min as usize, n_max as usize, n_times as usize);
    check_degree(hline, degree)?;

    let (eline, epoch_text) = lines.next().ok_or(ParseModelError {
        line: last_line,
        kind: ParseErrorKind::NoHeader,
    })?;
    let epoch_tokens: Vec<&str> = epoch_text.split_whitespace().collect();
    if epoch_tokens.len() != n_times {
        return Err(ParseModelError {
            line: eline,
            kind: ParseErrorKind::ColumnCount {
                expected: n_times,
                found: epoch_tokens.len(),
            },
        });
    }
    let mut epochs = Vec::with_capacity(n_times);
    for (i, t) in epoch_tokens.iter().enumerate() {
        let e = number(eline, i + 1, t)?;
        if let Some(&previous) = epochs.last() {
            if e <= previous {
                return Err(ParseModelError {
                    line: eline,
                    kind: ParseErrorKind::EpochsNotIncreasing { previous, next: e },
                });
            }
        }
        epochs.push(e);
    }

    // values[epoch][pair][0 = g, 1 = h]
    let pairs = pair_count(degree);
    let mut values = vec![0.0f64; n_times * pairs * 2];
    let mut seen = vec![false; pairs * 2];
    for (line, row) in lines {
        let tokens: Vec<&str> = row.split_whitespace().collect();
        if tokens.len() != n_times + 2 {
            return Err(ParseModelError {
                line,
                kind: ParseErrorKind::ColumnCount {
                    expected: n_times + 2,
                    found: tokens.len(),
                },
            });
        }
        let n = integer(line, 1, tokens[0])?;
        let m = integer(line, 2, tokens[1])?;
        if n < n_min as i64 || n > degree as i64 || m.abs() > n {
            return Err(ParseModelError {
                line,
                kind: ParseErrorKind::BadIndex {
                    n,
                    m,
                    min_degree: n_min,
                    max_degree: degree,
                },
            });
        }
        let slot = pair_index(n as usize, m.unsigned_abs() as usize) * 2 + usize::from(m < 0);
        if seen[slot] {
            return Err(ParseModelError {
                line,
                kind: ParseErrorKind::Duplicate { n: n as usize, m },
            });
        }
        seen[slot] = true;
        for (e, t) in tokens[2..].iter().enumerate() {
            values[(e * pairs) * 2 + slot] = number(line, e + 3, t)?;
        }
    }
    for n in n_min..=degree {
        for m in 0..=n {
            for (which, k) in [('g', 0), ('h', 1)] {
                if (k == 0 || m > 0) && !seen[pair_index(n, m) * 2 + k] {
                    return Err(ParseModelError {
                        line: last_line,
                        kind: ParseErrorKind::Missing { which, n, m },
                    });
                }
            }
        }
    }

    let segments = n_times - 1;
    let mut coeffs = vec![0.0f64; segments * pairs * VALUES_PER_PAIR];
    let mut seg_degree = Vec::with_capacity(segments);
    for s in 0..segments {
        let span = epochs[s + 1] - epochs[s];
        let out = &mut coeffs[s * pairs * VALUES_PER_PAIR..(s + 1) * pairs * VALUES_PER_PAIR];
        for p in 0..pairs {
            for k in 0..2 {
                let c0 = values[(s * pairs + p) * 2 + k];
                let c1 = values[((s + 1) * pairs + p) * 2 + k];
                out[p * VALUES_PER_PAIR + k] = c0;
                out[p * VALUES_PER_PAIR + 2 + k] = (c1 - c0) / span;
            }
        }
        seg_degree.push(segment_degree(out, degree));
    }
    Ok(ParsedModel {
        name: "shc".to_string(),
        degree,
        valid_from: epochs[0],
        valid_to: epochs[n_times - 1],
        seg_start: epochs[..segments].to_vec(),
        seg_degree,
        coeffs,
    })
}

/// Reads a `.COF` file (NOAA WMM style): the header `epoch name [date]`, rows
/// `n m g h g_dot h_dot`, optionally ended by a line of `9`s. Valid from the
/// epoch to 5 years after it (inclusive); `c(t) = g + (t - epoch) g_dot`.
pub fn parse_cof(text: &str) -> Result<ParsedModel, ParseModelError> {
    let mut lines = data_lines(text);
    let last_line = text.lines().count().max(1);
    let (hline, tokens) = header(&mut lines, last_line, 2)?;
    let epoch = number(hline, 1, tokens[0])?;
    let name = tokens[1].to_string();

    let mut rows: Vec<(usize, usize, usize, [f64; 4])> = Vec::new();
    let mut degree = 0usize;
    for (line, row) in lines {
        if row.starts_with("9999") {
            break;
        }
        let tokens: Vec<&str> = row.split_whitespace().collect();
        if tokens.len() != 6 {
            return Err(ParseModelError {
                line,
                kind: ParseErrorKind::ColumnCount {
                    expected: 6,
                    found: tokens.len(),
                },
            });
        }
        let n = integer(line, 1, tokens[0])?;
        let m = integer(line, 2, tokens[1])?;
        if n < 1 || n > MAX_FILE_DEGREE as i64 || m < 0 || m > n {
            return Err(ParseModelError {
                line,
                kind: ParseErrorKind::BadIndex {
                    n,
                    m,
                    min_degree: 1,
                    max_degree: MAX_FILE_DEGREE,
                },
            });
        }
        let mut v = [0.0; 4];
        for (i, t) in tokens[2..].iter().enumerate() {
            v[i] = number(line, i + 3, t)?;
        }
        degree = degree.max(n as usize);
        rows.push((line, n as usize, m as usize, v));
    }
    if rows.is_empty() {
        return Err(ParseModelError {
            line: last_line,
            kind: ParseErrorKind::Missing {
                which: 'g',
                n: 1,
                m: 0,
            },
        });
    }
    let pairs = pair_count(degree);
    let mut coeffs = vec![0.0f64; pairs * VALUES_PER_PAIR];
    let mut seen = vec![false; pairs];
    for (line, n, m, v) in rows {
        let p = pair_index(n, m);
        if seen[p] {
            return Err(ParseModelError {
                line,
                kind: ParseErrorKind::Duplicate { n, m: m as i64 },
            });
        }
        seen[p] = true;
        // Stored [g, h, g_dot, h_dot], as in the file.
        coeffs[p * VALUES_PER_PAIR..(p + 1) * VALUES_PER_PAIR].copy_from_slice(&v);
    }
    for n in 1..=degree {
        for m in 0..=n {
            if !seen[pair_index(n, m)] {
                return Err(ParseModelError {
                    line: last_line,
                    kind: ParseErrorKind::Missing { which: 'g', n, m },
                });
            }
        }
    }
    let seg_degree = vec![segment_degree(&coeffs, degree)];
    Ok(ParsedModel {
        name,
        degree,
        valid_from: epoch,
        valid_to: epoch + COF_VALIDITY_YEARS,
        seg_start: vec![epoch],
        seg_degree,
        coeffs,
    })
}
