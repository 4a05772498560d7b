//! The figures of a real drive: the calibrated field levelled by gravity
//! (and the mount), and heading against GPS course as the verdict scores it.
//! Dense dot layers are written as one SVG path of zero-length round-capped
//! strokes (about 12 bytes a dot instead of 90 for a `<circle>`).

use std::fmt::Write;

use plotters::prelude::*;

use crate::data::RunData;
use crate::decimate::grid;
use crate::figures::{
    chart, dot_key, equal_aspect, key, legend, legend_rows, missing, plot_dims, quantile, svg,
    titled, Area, Chart, Draw, Key, BAND, BLUE, GREY, INK, LEGEND_ROW, RED, WIDE,
};
use crate::html::num;
use crate::level::{fit_circle, heading_against_course, levelled, wrap180, CircleFit};

/// Most dots of one layer of the levelled figure.
const MAX_DOTS: usize = 3000;
/// A stretch of the unwrapped heading difference ends at a gap this long, s.
const MAX_GAP_S: f64 = 5.0;

/// A figure's SVG and its caption (the numbers it shows).
pub(crate) type Made = Result<Result<(String, String), String>, Draw>;

fn hex(c: RGBColor) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

/// One `<path>` of dots at the chart's coordinates of `pts`.
fn dots(c: &Chart, pts: &[(f64, f64)], color: RGBColor, width: u32, opacity: f64) -> String {
    let mut d = String::with_capacity(pts.len() * 12);
    for p in pts {
        let (x, y) = c.backend_coord(p);
        let _ = write!(d, "M{x} {y}h0");
    }
    format!(
        "<path d=\"{d}\" fill=\"none\" stroke=\"{}\" stroke-opacity=\"{opacity}\" stroke-width=\"{width}\" stroke-linecap=\"round\"/>\n",
        hex(color)
    )
}

/// Draws into an SVG and appends `overlay` (filled by `draw`) on top.
fn svg_with_overlay(
    width: u32,
    height: u32,
    draw: impl FnOnce(&Area, &mut String) -> Result<(), Draw>,
) -> Result<String, Draw> {
    let mut overlay = String::new();
    let mut s = svg(width, height, |root| draw(root, &mut overlay))?;
    let end = s.rfind("</svg>").unwrap_or(s.len());
    s.insert_str(end, &overlay);
    Ok(s)
}

/// Median of the finite values.
fn median(vs: impl Iterator<Item = f64>) -> f64 {
    quantile(vs, 0.5)
}

/// Levelled figure's numbers: median |r − H| / H and the fitted circle.
pub(crate) struct LevelStats {
    pub frame: String,
    pub h: f64,
    pub median_fraction: f64,
    pub circle: Option<CircleFit>,
    pub n: usize,
}

fn level_stats(run: &RunData) -> Option<(crate::level::Levelled, LevelStats)> {
    let l = levelled(run)?;
    let kept = |i: usize| !run.disturbed.get(i).copied().unwrap_or(false) && l.xy[i][0].is_finite();
    let idx: Vec<usize> = (0..l.xy.len()).filter(|&i| kept(i)).collect();
    let h = if l.h.is_empty() {
        f64::NAN
    } else {
        crate::figures::mean(idx.iter().map(|&i| l.h[i]))
    };
    let median_fraction = if l.h.is_empty() {
        f64::NAN
    } else {
        median(
            idx.iter()
                .map(|&i| (l.xy[i][0].hypot(l.xy[i][1]) - l.h[i]).abs()),
        ) / h
    };
    let circle = fit_circle(idx.iter().map(|&i| l.xy[i]));
    let stats = LevelStats {
        frame: l.frame.clone(),
        h,
        median_fraction,
        circle,
        n: idx.len(),
    };
    Some((l, stats))
}

pub(crate) fn level_circle(run: &RunData, unit: &str) -> Made {
    if run.calibrated.is_empty() {
        return missing("needs the calibrated field").map(|r| r.map(|s| (s, String::new())));
    }
    let Some((l, st)) = level_stats(run) else {
        return Ok(Err(
            "no accelerometer (gravity) in the data: the horizontal components cannot be levelled, so only the sensor-frame view above is drawn, which assumes the sensor's Z axis vertical".into(),
        ));
    };
    let disturbed = |i: usize| run.disturbed.get(i).copied().unwrap_or(false);
    let (good, bad): (Vec<_>, Vec<_>) = (0..l.xy.len())
        .filter(|&i| l.xy[i][0].is_finite())
        .partition(|&i| !disturbed(i));
    let radius = |i: &usize| l.xy[*i][0].hypot(l.xy[*i][1]);
    let reach = quantile(good.iter().chain(&bad).map(radius), 0.995);
    let m = reach.max(if st.h.is_finite() { st.h } else { 0.0 });
    let m = if m > 0.0 && m.is_finite() {
        m * 1.1
    } else {
        1.0
    };
    let mut keys: Vec<Key> = vec![dot_key("calibrated, levelled", BLUE)];
    if !bad.is_empty() {
        keys.push(dot_key("disturbed rows (scored apart)", RED));
    }
    if st.h.is_finite() {
        keys.push(key(format!("circle of radius H = {}", num(st.h)), INK));
    }
    if st.circle.is_some() {
        keys.push(key("fitted circle's centre", GREY));
    }
    let size = 640;
    let legend_h = legend_rows(&keys, size) * LEGEND_ROW + 4;
    let svg = svg_with_overlay(size, size - 40 + legend_h, |root, overlay| {
        let body = legend(root, &keys)?;
        let dims = plot_dims(&body, true)?;
        let (x, y) = equal_aspect((-m, m), (-m, m), 1.0, dims);
        let c = chart(
            &body,
            x,
            y,
            Some(&format!("level x [{unit}]")),
            &format!("level y [{unit}]"),
            None,
        )?;
        c.plotting_area().draw(&PathElement::new(
            vec![(x.0, 0.0), (x.1, 0.0)],
            GREY.stroke_width(1),
        ))?;
        c.plotting_area().draw(&PathElement::new(
            vec![(0.0, y.0), (0.0, y.1)],
            GREY.stroke_width(1),
        ))?;
        let inside = |p: &[f64; 2]| p[0].abs() <= m && p[1].abs() <= m;
        for (rows, color, opacity) in [(&good, BLUE, 0.5), (&bad, RED, 0.6)] {
            let mut kept = grid(
                rows.iter()
                    .map(|&i| l.xy[i])
                    .filter(inside)
                    .map(|p| (p[0], p[1], 0.0)),
                x,
                y,
                dims,
                2,
            );
            let mut cell = 2;
            while kept.len() > MAX_DOTS && cell < 16 {
                cell += 1;
                kept = grid(kept.into_iter(), x, y, dims, cell);
            }
            let pts: Vec<_> = kept.into_iter().map(|p| (p.0, p.1)).collect();
            overlay.push_str(&dots(&c, &pts, color, 4, opacity));
        }
        if st.h.is_finite() && st.h > 0.0 {
            let mut d = String::new();
            for k in 0..=180 {
                let a = k as f64 * std::f64::consts::PI / 90.0;
                let (px, py) = c.backend_coord(&(st.h * a.cos(), st.h * a.sin()));
                let _ = write!(d, "{}{px} {py}", if k == 0 { "M" } else { "L" });
            }
            let _ = writeln!(
                overlay,
                "<path d=\"{d}\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\"/>",
                hex(INK)
            );
        }
        if let Some(f) = st.circle {
            let (px, py) = c.backend_coord(&(f.centre[0], f.centre[1]));
            let _ = writeln!(
                overlay,
                "<path d=\"M{} {py}h14M{px} {}v14\" stroke=\"{}\" stroke-width=\"2\"/>",
                px - 7,
                py - 7,
                hex(GREY)
            );
        }
        Ok(())
    })?;
    let fit = match (st.circle, st.h.is_finite()) {
        (Some(f), true) => format!(
            " Over the {} undisturbed rows: median |radius − H| = {:.2}% of H; the fitted circle has radius {} and its centre (grey cross) lies {:.2}% of H from the origin.",
            st.n,
            st.median_fraction * 100.0,
            num(f.radius),
            f.centre[0].hypot(f.centre[1]) / st.h * 100.0
        ),
        (Some(f), false) => format!(
            " The fitted circle has radius {} and centre ({}, {}).",
            num(f.radius),
            num(f.centre[0]),
            num(f.centre[1])
        ),
        _ => String::new(),
    };
    let caption = format!(
        "The calibrated field's horizontal components, levelled by the accelerometer's gravity ({}). Whatever the sensor's attitude, a good calibration puts them on the circle of radius H, the model's horizontal intensity, centred on 0; a wrong vertical axis or soft iron shows as an off-centre or oval cloud. In {unit}, equal scales.{fit}",
        st.frame
    );
    Ok(Ok((svg, caption)))
}

pub(crate) fn heading_course(run: &RunData, _unit: &str) -> Made {
    let Some(d) = heading_against_course(run) else {
        return Ok(Err(
            "needs the heading and a GPS course on rows moving above the verdict's speed".into(),
        ));
    };
    let t = &run.t_s;
    // Unwrapped stretches: consecutive scored rows, no gap above MAX_GAP_S.
    let mut stretches: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut prev: Option<(usize, f64, f64)> = None; // row, wrapped, unwrapped
    for (k, &row) in d.rows.iter().enumerate() {
        let w = d.diff_deg[k];
        let u = match prev {
            Some((p, pw, pu)) if row == p + 1 || t[row] - t[p] <= MAX_GAP_S => pu + wrap180(w - pw),
            _ => {
                stretches.push(Vec::new());
                d.offset_deg + wrap180(w - d.offset_deg)
            }
        };
        if let Some(s) = stretches.last_mut() {
            s.push((t[row], u));
        }
        prev = Some((row, w, u));
    }
    let resid: Vec<f64> = d
        .diff_deg
        .iter()
        .map(|v| wrap180(v - d.offset_deg))
        .collect();
    let half = (4.0 * d.rms_deg).clamp(5.0, 180.0);
    let step = if half <= 10.0 {
        0.25
    } else if half <= 40.0 {
        1.0
    } else {
        5.0
    };
    let bins = (2.0 * half / step).ceil() as usize;
    let mut counts = vec![0usize; bins];
    let mut outside = 0usize;
    for r in &resid {
        let b = ((r + half) / step).floor();
        if b >= 0.0 && (b as usize) < bins {
            counts[b as usize] += 1;
        } else {
            outside += 1;
        }
    }
    let verdict_rms = run.heading_check.map(|c| c.rms_deg);
    let keys = vec![
        key("heading − GPS course, unwrapped", BLUE),
        key(format!("removed offset {:.2}°", d.offset_deg), INK),
    ];
    let legend_h = legend_rows(&keys, WIDE) * LEGEND_ROW + 4;
    let (upper_h, lower_h) = (300, 300);
    let x = crate::decimate::padded_range(t.iter().copied(), 0.0);
    let y = crate::decimate::padded_range(
        stretches
            .iter()
            .flatten()
            .map(|p| p.1)
            .chain([d.offset_deg]),
        0.08,
    );
    let svg = svg(WIDE, legend_h + upper_h + lower_h, |root| {
        let body = legend(root, &keys)?;
        let (upper, lower) = body.split_vertically(upper_h);
        let mut c = chart(
            &upper,
            x,
            y,
            Some("time [s]"),
            "heading − course [deg]",
            None,
        )?;
        c.draw_series(
            crate::figures::bands(run)
                .iter()
                .map(|(s, e, _)| Rectangle::new([(*s, y.0), (*e, y.1)], BAND.mix(0.55).filled())),
        )?;
        c.draw_series(LineSeries::new(
            [(x.0, d.offset_deg), (x.1, d.offset_deg)],
            INK.stroke_width(1),
        ))?;
        let columns = c.plotting_area().dim_in_pixel().0 as usize;
        for s in &stretches {
            for seg in crate::decimate::envelope(s.iter().copied(), x, columns, |_, _| false) {
                c.draw_series(LineSeries::new(seg, BLUE.stroke_width(1)))?;
            }
        }
        let (hist, note) = lower.split_horizontally(WIDE * 2 / 3);
        let hist = titled(
            &hist,
            &format!(
                "heading − course − offset: RMS {:.2}°{}",
                d.rms_deg,
                verdict_rms.map_or(String::new(), |v| format!(" (verdict {v:.2}°)"))
            ),
        )?;
        let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.08;
        let mut h = chart(
            &hist,
            (-half, half),
            (0.0, top),
            Some("degrees"),
            "rows",
            None,
        )?;
        h.draw_series(
            counts
                .iter()
                .enumerate()
                .filter(|(_, &n)| n > 0)
                .map(|(b, &n)| {
                    let lo = -half + b as f64 * step;
                    Rectangle::new([(lo, 0.0), (lo + step, n as f64)], BLUE.mix(0.75).filled())
                }),
        )?;
        for (k, line) in [
            format!("{} rows scored", d.rows.len()),
            format!("offset removed {:.2}°", d.offset_deg),
            format!("RMS {:.2}°", d.rms_deg),
            format!("{outside} beyond ±{half:.0}°"),
        ]
        .into_iter()
        .enumerate()
        {
            note.draw(&Text::new(
                line,
                (24, 60 + 28 * k as i32),
                crate::figures::label_font(),
            ))?;
        }
        Ok(())
    })?;
    let source = if d.verdict_offset {
        "the verdict's own offset"
    } else {
        "their circular mean (the verdict gave none)"
    };
    let rows = if run.heading_scored.is_empty() {
        "the rows with a GPS course above the verdict's speed"
    } else {
        "the rows the verdict scored (moving above its speed, not disturbed)"
    };
    let check = match verdict_rms {
        Some(v) => format!(
            " Its RMS over the drawn rows is {:.2}°; the verdict's, over all {} rows of the log, is {v:.2}°.",
            d.rms_deg,
            run.heading_check.map_or(0, |c| c.n)
        ),
        None => String::new(),
    };
    let caption = format!(
        "Heading from the calibrated field (after the mount) minus GPS course, on {rows}: unwrapped where it is continuous (a stretch ends at a gap over {MAX_GAP_S:.0} s), with the removed mean offset ({:.2}°, {source}) as the black line. The offset holds the mount's yaw error and a declination error, which the verdict cannot see; what remains is the histogram below.{check}",
        d.offset_deg
    );
    Ok(Ok((svg, caption)))
}
