//! What a device runs per row: the online calibrator ([`live::Live`]) in
//! `F` (`f64`, or `f32` for the Cortex-M4F's single-precision FPU), and the
//! field model (`geomag`, `f64` only) at each GPS fix, held until the next.
//!
//! The rows, the fixes and the configuration come through
//! [`core::hint::black_box`], as from a sensor driver: the compiler can
//! assume nothing about them, so every path of the estimator and of the
//! model stays in the image (every [`live::Model`], the mounting, jumps) and
//! the sizes are an upper bound for one configuration. Not a runnable
//! firmware: a real reset handler also enables the FPU (CPACR), copies
//! `.data` and zeroes `.bss` (`cortex-m-rt` does), and drivers fill the rows.

#![no_std]

use core::hint::black_box;

use geomag::{DecimalYear, Geodetic};
use live::{Config, Input, Live, Model, Real, Reference};

/// A GPS fix as a receiver's driver hands it over.
#[derive(Debug, Clone, Copy)]
pub struct Fix {
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Height above the WGS84 ellipsoid, km.
    pub height_km: f64,
    /// The date, decimal year.
    pub year: f64,
}

/// The field model linked: WMM2025 by default, IGRF-14 with the feature
/// `igrf14` (none without `field-model`: the rows bring their reference).
fn model() -> geomag::Model {
    if cfg!(feature = "igrf14") {
        geomag::Model::igrf14()
    } else {
        geomag::Model::wmm2025()
    }
}

/// The main loop: a row in, a calibrated row out, for ever.
pub fn run<F: Real>() -> ! {
    let model = model();
    let config: Config<F> = black_box(Config::new(Model::Sym)).cast();
    let mut cal = Live::new(config);
    let mut reference = Reference::None;
    loop {
        // The sensor driver's row (magnetometer in uT, accelerometer, GPS
        // speed and course on fix rows) and the receiver's fix, if any.
        let row: Input<F> = black_box(Input::new(F::ZERO, [F::ZERO; 3], Reference::None));
        if !cfg!(feature = "field-model") {
            black_box(cal.push(&row));
            continue;
        }
        if let Some(fix) = black_box(None::<Fix>) {
            let at = Geodetic::new(fix.lat_deg, fix.lon_deg, fix.height_km);
            let when = DecimalYear::new(fix.year);
            if let (Ok(at), Ok(when)) = (at, when) {
                if let Ok(b) = model.field_ned(&at, when) {
                    // nT to the rows' uT.
                    reference = Reference::Vector(b.b_ned_nt.map(|v| F::of(v * 1e-3)));
                }
            }
        }
        black_box(cal.push(&Input { reference, ..row }));
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}
