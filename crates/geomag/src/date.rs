//! Calendar arithmetic for decimal years: proleptic Gregorian, UTC, no leap
//! seconds (a leap second `:60` is accepted and counts into the next day).

use crate::{math, DecimalYear, GeomagError};

const SECONDS_PER_DAY: f64 = 86_400.0;
/// Years accepted from calendar input.
const MIN_YEAR: i64 = 1;
const MAX_YEAR: i64 = 9999;

/// Whether `year` is a Gregorian leap year.
pub const fn is_leap_year(year: i64) -> bool {
    (year % 4 == 0 && year % 100 != 0) || year % 400 == 0
}

/// 365 or 366.
pub const fn days_in_year(year: i64) -> u32 {
    if is_leap_year(year) {
        366
    } else {
        365
    }
}

fn days_in_month(year: i64, month: u32) -> u32 {
    match month {
        2 if is_leap_year(year) => 29,
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    }
}

/// Day of the year, 1 for January 1st.
fn day_of_year(year: i64, month: u32, day: u32) -> u32 {
    (1..month).map(|m| days_in_month(year, m)).sum::<u32>() + day
}

/// Days since 1970-01-01 of a proleptic Gregorian civil date (H. Hinnant's
/// algorithm), exact for any year.
///
/// ```
/// assert_eq!(geomag::days_from_civil(2000, 3, 1), 11_017);
/// assert_eq!(geomag::civil_from_days(11_017), (2000, 3, 1));
/// ```
pub fn days_from_civil(year: i64, month: u32, day: u32) -> i64 {
    let y = if month <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (i64::from(month) + 9) % 12;
    let doy = (153 * mp + 2) / 5 + i64::from(day) - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// Civil date `(year, month, day)` of a day count since 1970-01-01 (the
/// inverse of [`days_from_civil`]).
pub fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

fn check_year(year: i64) -> Result<(), GeomagError> {
    if (MIN_YEAR..=MAX_YEAR).contains(&year) {
        Ok(())
    } else {
        Err(GeomagError::BadDate("the year is outside 1 to 9999"))
    }
}

/// `year + (day_of_year - 1 + seconds_of_day / 86400) / days_in_year`.
fn decimal_year(year: i64, month: u32, day: u32, seconds_of_day: f64) -> f64 {
    let doy = day_of_year(year, month, day);
    year as f64
        + (f64::from(doy - 1) + seconds_of_day / SECONDS_PER_DAY) / f64::from(days_in_year(year))
}

pub(crate) fn from_utc(
    year: i32,
    month: u32,
    day: u32,
    hour: u32,
    minute: u32,
    second: f64,
) -> Result<DecimalYear, GeomagError> {
    let year = i64::from(year);
    check_year(year)?;
    if !(1..=12).contains(&month) {
        return Err(GeomagError::BadDate("the month is outside 1 to 12"));
    }
    if day < 1 || day > days_in_month(year, month) {
        return Err(GeomagError::BadDate("the day is outside the month"));
    }
    if hour > 23 {
        return Err(GeomagError::BadDate("the hour is outside 0 to 23"));
    }
    if minute > 59 {
        return Err(GeomagError::BadDate("the minute is outside 0 to 59"));
    }
    if !second.is_finite() {
        return Err(GeomagError::NotFinite { what: "second" });
    }
    if !(0.0..61.0).contains(&second) {
        return Err(GeomagError::BadDate("the second is outside 0 to 60.999"));
    }
    let sod = f64::from(hour) * 3600.0 + f64::from(minute) * 60.0 + second;
    Ok(DecimalYear(decimal_year(year, month, day, sod)))
}

pub(crate) fn from_unix_seconds(unix_s: f64) -> Result<DecimalYear, GeomagError> {
    if !unix_s.is_finite() {
        return Err(GeomagError::NotFinite { what: "unix time" });
    }
    // Years 1..=9999 lie within +-3.2e11 s of 1970; larger values would
    // overflow the day count.
    if unix_s.abs() > 4.0e11 {
        return Err(GeomagError::BadDate("the year is outside 1 to 9999"));
    }
    let days = math::floor(unix_s / SECONDS_PER_DAY);
    let sod = unix_s - days * SECONDS_PER_DAY;
    let (year, month, day) = civil_from_days(days as i64);
    check_year(year)?;
    Ok(DecimalYear(decimal_year(year, month, day, sod)))
}

/// Reads exactly `len` ASCII digits at `at`.
fn digits(b: &[u8], at: usize, len: usize, what: &'static str) -> Result<u32, GeomagError> {
    let field = b.get(at..at + len).ok_or(GeomagError::BadDate(what))?;
    field.iter().try_fold(0u32, |acc, &c| {
        if c.is_ascii_digit() {
            Ok(acc * 10 + u32::from(c - b'0'))
        } else {
            Err(GeomagError::BadDate(what))
        }
    })
}

fn expect(b: &[u8], at: usize, allowed: &[u8], what: &'static str) -> Result<(), GeomagError> {
    match b.get(at) {
        Some(c) if allowed.contains(c) => Ok(()),
        _ => Err(GeomagError::BadDate(what)),
    }
}

/// `YYYY-MM-DD` at the start of `b`, validated.
fn date_part(b: &[u8]) -> Result<(i64, u32, u32), GeomagError> {
    const WHAT: &str = "expected a date YYYY-MM-DD";
    let year = i64::from(digits(b, 0, 4, WHAT)?);
    expect(b, 4, b"-", WHAT)?;
    let month = digits(b, 5, 2, WHAT)?;
    expect(b, 7, b"-", WHAT)?;
    let day = digits(b, 8, 2, WHAT)?;
    check_year(year)?;
    if !(1..=12).contains(&month) {
        return Err(GeomagError::BadDate("the month is outside 1 to 12"));
    }
    if day < 1 || day > days_in_month(year, month) {
        return Err(GeomagError::BadDate("the day is outside the month"));
    }
    Ok((year, month, day))
}

pub(crate) fn parse_rfc3339_unix_seconds(text: &str) -> Result<f64, GeomagError> {
    const TIME: &str = "expected a time HH:MM:SS after the date";
    let b = text.trim().as_bytes();
    let (year, month, day) = date_part(b)?;
    expect(b, 10, b"Tt ", "expected 'T' between the date and the time")?;
    let hour = digits(b, 11, 2, TIME)?;
    expect(b, 13, b":", TIME)?;
    let minute = digits(b, 14, 2, TIME)?;
    expect(b, 16, b":", TIME)?;
    let second = digits(b, 17, 2, TIME)?;
    if hour > 23 {
        return Err(GeomagError::BadDate("the hour is outside 0 to 23"));
    }
    if minute > 59 {
        return Err(GeomagError::BadDate("the minute is outside 0 to 59"));
    }
    if second > 60 {
        return Err(GeomagError::BadDate("the second is outside 0 to 60"));
    }
    let mut at = 19;
    let mut fraction = 0.0;
    if b.get(at) == Some(&b'.') {
        at += 1;
        let start = at;
        let (mut value, mut scale) = (0.0f64, 1.0f64);
        while let Some(c) = b.get(at).filter(|c| c.is_ascii_digit()) {
            // Digits past the 15th are below f64 resolution here.
            if at - start < 15 {
                value = value * 10.0 + f64::from(c - b'0');
                scale *= 10.0;
            }
            at += 1;
        }
        if at == start {
            return Err(GeomagError::BadDate(
                "expected digits after the decimal point of the seconds",
            ));
        }
        fraction = value / scale;
    }
    const ZONE: &str = "expected a time zone: 'Z' or an offset +HH:MM";
    let offset_s = match b.get(at) {
        Some(b'Z' | b'z') => {
            at += 1;
            0.0
        }
        Some(&sign @ (b'+' | b'-')) => {
            let oh = digits(b, at + 1, 2, ZONE)?;
            expect(b, at + 3, b":", ZONE)?;
            let om = digits(b, at + 4, 2, ZONE)?;
            if oh > 23 || om > 59 {
                return Err(GeomagError::BadDate(
                    "the time zone offset is outside -23:59 to +23:59",
                ));
            }
            at += 6;
            let s = f64::from(oh * 3600 + om * 60);
            if sign == b'+' {
                s
            } else {
                -s
            }
        }
        _ => return Err(GeomagError::BadDate(ZONE)),
    };
    if at != b.len() {
        return Err(GeomagError::BadDate("unexpected text after the time zone"));
    }
    let days = days_from_civil(year, month, day) as f64;
    let sod = f64::from(hour * 3600 + minute * 60 + second) + fraction;
    Ok(days * SECONDS_PER_DAY + sod - offset_s)
}

pub(crate) fn parse(text: &str) -> Result<DecimalYear, GeomagError> {
    let t = text.trim();
    let b = t.as_bytes();
    let date_like =
        b.len() >= 10 && b[4] == b'-' && b[7] == b'-' && b[..4].iter().all(u8::is_ascii_digit);
    if date_like {
        if b.len() == 10 {
            let (year, month, day) = date_part(b)?;
            return Ok(DecimalYear(decimal_year(year, month, day, 0.0)));
        }
        return from_unix_seconds(parse_rfc3339_unix_seconds(t)?);
    }
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(DecimalYear(v)),
        Ok(_) => Err(GeomagError::NotFinite { what: "date" }),
        Err(_) => Err(GeomagError::BadDate("not a number, a date or a time")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_round_trip_over_four_centuries() {
        let start = days_from_civil(1899, 12, 25);
        for d in start..start + 146_097 + 20 {
            let (y, m, dd) = civil_from_days(d);
            assert_eq!(days_from_civil(y, m, dd), d);
            assert!(dd >= 1 && dd <= days_in_month(y, m));
        }
        assert_eq!(days_from_civil(1970, 1, 1), 0);
        assert_eq!(days_from_civil(2000, 3, 1), 11_017);
    }
}
