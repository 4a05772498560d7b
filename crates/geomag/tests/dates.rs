//! Decimal-year conversions: leap years, RFC 3339 with fractional seconds
//! and offsets, and the errors for malformed dates.

use geomag::{parse_rfc3339_unix_seconds, DecimalYear, GeomagError};
use proptest::prelude::*;

fn dy(text: &str) -> f64 {
    DecimalYear::parse(text).unwrap().value()
}

#[test]
fn decimal_year_follows_the_interface_definition() {
    // year + (day_of_year - 1 + UT_hours/24) / days_in_year
    assert_eq!(dy("2015-01-01"), 2015.0);
    assert_eq!(dy("2015-05-25"), 2015.0 + 144.0 / 365.0);
    assert_eq!(dy("2016-12-31T12:00:00Z"), 2016.0 + 365.5 / 366.0); // leap year
    assert_eq!(dy("2015-12-31T12:00:00Z"), 2015.0 + 364.5 / 365.0);
    assert_eq!(dy("2000-03-01"), 2000.0 + 60.0 / 366.0); // 2000 is a leap year
    assert_eq!(dy("1900-03-01"), 1900.0 + 59.0 / 365.0); // 1900 is not
    assert_eq!(dy("2024-02-29T06:00:00Z"), 2024.0 + (59.0 + 0.25) / 366.0);
    assert_eq!(dy("2015.394"), 2015.394);
    assert_eq!(dy(" 2020 "), 2020.0);
}

#[test]
fn rfc3339_fractions_offsets_and_case() {
    let base = parse_rfc3339_unix_seconds("2015-05-25T13:45:00Z").unwrap();
    assert_eq!(base, 1_432_561_500.0);
    assert_eq!(
        parse_rfc3339_unix_seconds("2015-05-25t13:45:00z").unwrap(),
        base
    );
    assert_eq!(
        parse_rfc3339_unix_seconds("2015-05-25 13:45:00+00:00").unwrap(),
        base
    );
    assert_eq!(
        parse_rfc3339_unix_seconds("2015-05-25T15:45:00+02:00").unwrap(),
        base
    );
    assert_eq!(
        parse_rfc3339_unix_seconds("2015-05-25T08:15:00-05:30").unwrap(),
        base
    );
    assert_eq!(
        parse_rfc3339_unix_seconds("2015-05-25T13:45:00.25Z").unwrap(),
        base + 0.25
    );
    let nanos = parse_rfc3339_unix_seconds("2015-05-25T13:45:00.123456789Z").unwrap();
    assert!((nanos - base - 0.123_456_789).abs() < 1e-6);
    // An offset that crosses midnight and the year.
    assert_eq!(
        dy("2015-12-31T23:30:00-01:00"),
        2016.0 + (0.5 / 24.0) / 366.0
    );
    assert_eq!(dy("1970-01-01T00:00:00Z"), 1970.0);
}

#[test]
fn unix_seconds_and_utc_agree() {
    let s = parse_rfc3339_unix_seconds("2024-07-04T18:30:15.5Z").unwrap();
    let a = DecimalYear::from_unix_seconds(s).unwrap();
    let b = DecimalYear::from_utc(2024, 7, 4, 18, 30, 15.5).unwrap();
    assert!((a.value() - b.value()).abs() < 1e-13);
    assert_eq!(
        DecimalYear::from_unix_seconds(-86_400.0).unwrap().value(),
        1969.0 + 364.0 / 365.0
    );
}

#[test]
fn malformed_dates_are_errors_not_panics() {
    for bad in [
        "",
        "2015-13-01",
        "2015-02-29",
        "2015-00-10",
        "2015-05-32",
        "2015-05-25T24:00:00Z",
        "2015-05-25T13:60:00Z",
        "2015-05-25T13:45:00",
        "2015-05-25T13:45Z",
        "2015-05-25T13:45:00.Z",
        "2015-05-25T13:45:00+5:00",
        "2015-05-25T13:45:00Zjunk",
        "yesterday",
        "2015/05/25",
        "\u{fffd}\u{0}",
    ] {
        assert!(
            matches!(DecimalYear::parse(bad), Err(GeomagError::BadDate(_))),
            "{bad:?}"
        );
    }
    assert_eq!(
        DecimalYear::parse("NaN"),
        Err(GeomagError::NotFinite { what: "date" })
    );
    assert!(DecimalYear::from_utc(2015, 2, 29, 0, 0, 0.0).is_err());
    assert!(DecimalYear::from_utc(2015, 1, 1, 0, 0, f64::NAN).is_err());
    assert!(DecimalYear::from_utc(2015, 1, 1, 0, 0, 61.0).is_err());
    assert!(DecimalYear::from_unix_seconds(f64::INFINITY).is_err());
    assert!(DecimalYear::from_unix_seconds(1e300).is_err());
}

proptest! {
    #[test]
    fn any_text_gives_a_value_or_an_error(text in "\\PC{0,40}") {
        let _ = DecimalYear::parse(&text);
    }

    #[test]
    fn calendar_dates_round_trip_through_unix_seconds(
        year in 1900i32..2100, month in 1u32..=12, day in 1u32..=28, hour in 0u32..24,
        minute in 0u32..60, second in 0.0f64..60.0,
    ) {
        let a = DecimalYear::from_utc(year, month, day, hour, minute, second).unwrap();
        let text = format!("{year:04}-{month:02}-{day:02}T{hour:02}:{minute:02}:{:02}Z", second.floor());
        let b = DecimalYear::parse(&text).unwrap();
        let within_a_second = 1.0 / (365.0 * 86_400.0);
        prop_assert!((a.value() - b.value()).abs() < within_a_second + 1e-12);
        prop_assert!(a.value() >= f64::from(year) && a.value() < f64::from(year) + 1.0);
    }
}
