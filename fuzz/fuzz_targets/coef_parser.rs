//! Arbitrary text as a coefficient file (`.shc` or `.COF`): the parser must
//! return a model or an error naming the line, never panic; a model it
//! accepts must evaluate to a value that is not NaN, or a typed error.
#![no_main]

use geomag::{DecimalYear, Geodetic, Model};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for parsed in [Model::parse(text), Model::parse_shc(text), Model::parse_cof(text)] {
        let Ok(model) = parsed else { continue };
        let (from, to) = model.validity();
        let p = Geodetic::new(45.5, -73.57, 0.05).unwrap();
        for t in [from, 0.5 * (from + to), to] {
            if let Ok(t) = DecimalYear::new(t) {
                if let Ok(b) = model.field(&p, t) {
                    assert!(!b.f_nt.is_nan(), "NaN field from an accepted model");
                }
            }
        }
    }
});
