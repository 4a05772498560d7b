//! Synthetic report data for examples, doc tests, tests and benches: a level
//! car driving a loop with two distorted sections, and a sensor turned by
//! hand. Illustrative only: the "calibration" here is the known truth plus a
//! residual, not a fit (the calib crate does real ones).

use std::f64::consts::PI;

use crate::data::{
    Check, ComparisonRow, Curve, FitParam, HeadingCheck, Meta, MetricRow, ParamRow, ReportData,
    RunData, Verdict,
};

/// Sensor scale factors and bias of the simulated sensor (gauss).
const SCALE: [f64; 3] = [1.08, 0.95, 1.02];
const BIAS_G: [f64; 3] = [0.06, -0.04, 0.11];
/// Model field at the loop's centre, NED, gauss (about Montreal).
const FIELD_NED_G: [f64; 3] = [0.178, -0.047, 0.497];
/// Fraction of a section's distortion the synthetic calibration leaves.
const RESIDUAL: f64 = 0.15;

/// A report with a route run of `route_samples` samples and a rotation run
/// of `rotation_samples` samples (a run with fewer than 2 samples is left
/// out), deterministic for given sizes.
///
/// ```
/// let data = report::sample::sample_data(500, 200);
/// assert_eq!(data.runs.len(), 2);
/// assert_eq!(data.runs[0].t_s.len(), 500);
/// ```
pub fn sample_data(route_samples: usize, rotation_samples: usize) -> ReportData {
    let mut runs = Vec::new();
    let mut comparison = Vec::new();
    if route_samples >= 2 {
        let (run, rows) = route(route_samples);
        runs.push(run);
        comparison.extend(rows);
    }
    if rotation_samples >= 2 {
        let (run, rows) = rotation(rotation_samples);
        runs.push(run);
        comparison.extend(rows);
    }
    ReportData {
        title: "magswarm calibration report (synthetic sample)".into(),
        meta: Meta {
            tool_version: format!("report {}", env!("CARGO_PKG_VERSION")),
            input: "synthetic: route loop and rotation".into(),
            method: "synthetic (truth plus residual)".into(),
            reference: "constant field with a small gradient".into(),
            unit: "G".into(),
            generated: String::new(),
            extra: vec![("samples".into(), format!("{route_samples} route, {rotation_samples} rotation"))],
        },
        runs,
        comparison,
        notes: vec!["Synthetic data made to exercise every figure; the numbers mean nothing about any method.".into()],
    }
}

/// A deterministic pseudo-random number in [-1, 1] (splitmix64 of `seed`).
fn noise(seed: u64) -> f64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Sensor reading of `field` (sensor frame) plus a disturbance and noise.
fn sense(field: [f64; 3], disturbance: [f64; 3], i: usize) -> [f64; 3] {
    std::array::from_fn(|k| {
        SCALE[k] * (field[k] + disturbance[k]) + BIAS_G[k] + 0.002 * noise((i * 3 + k) as u64)
    })
}

/// Error statistics of `err` over the samples `keep` selects.
fn metric(label: &str, err: &[f64], keep: impl Fn(usize) -> bool) -> MetricRow {
    let e: Vec<f64> = (0..err.len())
        .filter(|&i| keep(i))
        .map(|i| err[i])
        .collect();
    let n = e.len().max(1) as f64;
    let mean = e.iter().sum::<f64>() / n;
    let rmse = (e.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
    let std = (e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    MetricRow {
        label: label.into(),
        rmse,
        std,
        mean,
        n: e.len(),
    }
}

fn params() -> Vec<ParamRow> {
    let axes = ["x", "y", "z"];
    let bias = (0..3).map(|k| ParamRow {
        name: format!("bias {}", axes[k]),
        estimate: BIAS_G[k] + 0.001 * noise(100 + k as u64),
        truth: Some(BIAS_G[k]),
        unit: "G".into(),
    });
    let scale = (0..3).map(|k| ParamRow {
        name: format!("scale {}", axes[k]),
        estimate: SCALE[k] * (1.0 + 0.002 * noise(200 + k as u64)),
        truth: Some(SCALE[k]),
        unit: String::new(),
    });
    bias.chain(scale).collect()
}

/// The fit's spectrum as a level drive leaves it (illustrative): the bias
/// estimated without a prior, the vertical scale held by its prior, the
/// cross-axis terms fixed by a diagonal model.
fn fit_params() -> Vec<FitParam> {
    let axes = ["x", "y", "z"];
    let mut rows: Vec<FitParam> = (0..3)
        .map(|k| FitParam {
            name: format!("b{}", axes[k]),
            value: BIAS_G[k] + 0.001 * noise(100 + k as u64),
            sigma: Some(0.0004 * (k + 1) as f64),
            prior_sigma: None,
            estimated: Some(true),
            why: "no prior: the data alone".into(),
            unit: "G".into(),
        })
        .collect();
    rows.extend((0..3).map(|k| FitParam {
        name: format!("w{k}{k}", k = k + 1),
        value: 1.0 / SCALE[k],
        sigma: Some(if k < 2 { 0.002 } else { 0.24 }),
        prior_sigma: Some(0.25),
        estimated: Some(k < 2),
        why: if k < 2 {
            "σ is 0.8% of the prior's".into()
        } else {
            "the sensor's z axis barely turns through the field (as on a level drive): the data do not excite w33".into()
        },
        unit: String::new(),
    }));
    rows.extend(["w12", "w13", "w23"].map(|name| FitParam {
        name: name.into(),
        value: 0.0,
        sigma: None,
        prior_sigma: None,
        estimated: Some(false),
        why: "diag model: no cross-axis terms".into(),
        unit: String::new(),
    }));
    rows
}

fn comparison(
    test: &str,
    raw_err: &[f64],
    err: &[f64],
    keep: impl Fn(usize) -> bool,
    heading_rmse_deg: Option<f64>,
) -> Vec<ComparisonRow> {
    [
        ("uncalibrated", raw_err, None),
        ("synthetic calibration", err, heading_rmse_deg),
    ]
    .into_iter()
    .map(|(method, e, h)| {
        let m = metric(test, e, &keep);
        ComparisonRow {
            test: test.into(),
            method: method.into(),
            rmse: m.rmse,
            std: m.std,
            mean: m.mean,
            heading_rmse_deg: h,
        }
    })
    .collect()
}

fn route(n: usize) -> (RunData, Vec<ComparisonRow>) {
    let duration_s = 1200.0;
    let (lat0, lon0) = (45.50, -73.58);
    let sections = [(300.0, 360.0), (800.0, 880.0)];
    let mut run = RunData {
        name: "route test".into(),
        section_labels: vec!["Section 1".into(), "Section 2".into()],
        ..RunData::default()
    };
    let mut raw_err = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f64 * duration_s / (n - 1) as f64;
        let th = 2.0 * PI * t / duration_s;
        let lat = lat0 + 0.02 * th.sin();
        let lon = lon0 + 0.03 * th.cos() + 0.005 * (3.0 * th).sin();
        // Course from the derivative of the position, metres north and east.
        let dn = 0.02 * th.cos();
        let de = (-0.03 * th.sin() + 0.015 * (3.0 * th).cos()) * lat0.to_radians().cos();
        let course = de.atan2(dn);
        let g = (lat - lat0) / 0.02;
        let ned = [
            FIELD_NED_G[0] + 1e-4 * g,
            FIELD_NED_G[1] + 5e-5 * g,
            FIELD_NED_G[2] + 3e-4 * g,
        ];
        let (s, c) = course.sin_cos();
        let body = [ned[0] * c + ned[1] * s, -ned[0] * s + ned[1] * c, ned[2]];
        let section = sections.iter().position(|&(a, b)| t >= a && t <= b);
        let dist = section.map_or([0.0; 3], |k| {
            let (a, b) = sections[k];
            let bump = (PI * (t - a) / (b - a)).sin().powi(2) * 0.12;
            [bump * (0.3 * t).cos(), bump * (0.2 * t).sin(), 0.5 * bump]
        });
        let raw = sense(body, dist, i);
        let cal: [f64; 3] =
            std::array::from_fn(|k| (raw[k] - BIAS_G[k]) / SCALE[k] - (1.0 - RESIDUAL) * dist[k]);
        let f = norm(ned);
        let declination = ned[1].atan2(ned[0]);
        let heading = ((-cal[1]).atan2(cal[0]) + declination)
            .to_degrees()
            .rem_euclid(360.0);
        run.t_s.push(t);
        run.model_ned.push(ned);
        run.raw.push(raw);
        run.calibrated.push(cal);
        run.f_ref.push(f);
        run.err.push(norm(cal) - f);
        raw_err.push(norm(raw) - f);
        run.section.push(section.map(|k| k as u16));
        run.heading_deg.push(heading);
        run.true_heading_deg
            .push(course.to_degrees().rem_euclid(360.0));
        run.gps_course_deg.push(
            (i >= 5).then(|| (course.to_degrees() + 0.8 * noise(7 * i as u64)).rem_euclid(360.0)),
        );
        run.lat_deg.push(lat);
        run.lon_deg.push(lon);
        run.truth.push(body);
        run.gravity.push([0.0, 0.0, -9.81]);
        run.speed_mps.push(if i < 5 { 0.0 } else { 12.0 });
    }
    let limit = 0.01;
    run.disturbed = run.err.iter().map(|e| e.abs() > limit).collect();
    run.heading_check = crate::heading_against_course(&run).map(|d| HeadingCheck {
        min_speed_mps: 5.0,
        offset_deg: d.offset_deg,
        rms_deg: d.rms_deg,
        n: d.rows.len(),
    });
    run.fit_params = fit_params();
    run.checks = vec![
        Check {
            name: "magnitude RMSE, undisturbed rows".into(),
            measured: Some(0.004),
            limit: Some(0.01),
            at_most: true,
            unit: "G".into(),
            basis: format!("rows with |err| at most {limit} G"),
        },
        Check {
            name: "heading − course RMS".into(),
            measured: run.heading_check.map(|c| c.rms_deg),
            limit: Some(5.0),
            at_most: true,
            unit: "deg".into(),
            basis: format!("{} rows above 5 m/s", run.heading_check.map_or(0, |c| c.n)),
        },
        Check {
            name: "orientation coverage".into(),
            measured: Some(12.0),
            limit: None,
            at_most: false,
            unit: "%".into(),
            basis: String::new(),
        },
    ];
    let sections_of = run.section.clone();
    let in_section = |k: u16| {
        let s = &sections_of;
        move |i: usize| s[i] == Some(k)
    };
    run.metrics = vec![
        metric("all", &run.err, |_| true),
        metric("Section 1", &run.err, in_section(0)),
        metric("Section 2", &run.err, in_section(1)),
        metric("outside sections", &run.err, |i| run.section[i].is_none()),
    ];
    run.convergence = [
        (0.0, "sample in open road"),
        (330.0, "sample in Section 1"),
        (840.0, "sample in Section 2"),
    ]
    .iter()
    .enumerate()
    .map(|(k, &(_, label))| {
        let mut best = f64::INFINITY;
        let best_fitness = (0..45)
            .map(|it| {
                let f = 0.3 * 0.8f64.powi(it) * (1.0 + 0.5 * noise((k * 100 + it as usize) as u64))
                    + 1e-5 * (k + 1) as f64;
                best = best.min(f);
                best
            })
            .collect();
        Curve {
            label: label.into(),
            best_fitness,
        }
    })
    .collect();
    run.params = params();
    let heading_rmse = {
        let d: f64 = (0..n)
            .map(|i| {
                ((run.heading_deg[i] - run.true_heading_deg[i] + 180.0).rem_euclid(360.0) - 180.0)
                    .powi(2)
            })
            .sum();
        (d / n as f64).sqrt()
    };
    let all = &run.metrics[0];
    run.verdict = Some(Verdict {
        pass: all.rmse < 0.01,
        reasons: vec![
            format!(
                "magnitude RMSE {:.4} G over all samples (limit 0.01 G)",
                all.rmse
            ),
            format!("heading RMSE {heading_rmse:.2}° against the true heading"),
        ],
    });
    let mut rows = comparison("Section 1", &raw_err, &run.err, in_section(0), None);
    rows.extend(comparison(
        "Section 2",
        &raw_err,
        &run.err,
        in_section(1),
        None,
    ));
    rows.extend(comparison(
        "route, all",
        &raw_err,
        &run.err,
        |_| true,
        Some(heading_rmse),
    ));
    (run, rows)
}

/// `R^T v` for the body-to-NED rotation `R = Rz(yaw) Ry(pitch) Rx(roll)`.
fn ned_to_body(v: [f64; 3], roll: f64, pitch: f64, yaw: f64) -> [f64; 3] {
    let (sz, cz) = yaw.sin_cos();
    let (sy, cy) = pitch.sin_cos();
    let (sx, cx) = roll.sin_cos();
    let a = [cz * v[0] + sz * v[1], -sz * v[0] + cz * v[1], v[2]];
    let b = [cy * a[0] - sy * a[2], a[1], sy * a[0] + cy * a[2]];
    [b[0], cx * b[1] + sx * b[2], -sx * b[1] + cx * b[2]]
}

fn rotation(n: usize) -> (RunData, Vec<ComparisonRow>) {
    let duration_s = 60.0;
    let level = n / 3;
    let f = norm(FIELD_NED_G);
    let mut run = RunData {
        name: "rotation test".into(),
        level_span: Some([0, level.max(1)]),
        ..RunData::default()
    };
    let mut raw_err = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f64 * duration_s / (n - 1) as f64;
        let (roll, pitch, yaw) = if i < level {
            (0.0, 0.0, 2.0 * PI * i as f64 / level as f64)
        } else {
            let u = t - duration_s / 3.0;
            (0.9 * (0.7 * u).sin(), 0.6 * (0.45 * u + 1.0).sin(), 1.3 * u)
        };
        let body = ned_to_body(FIELD_NED_G, roll, pitch, yaw);
        // A few spikes in the raw signal, as the paper's Fig. 8b shows.
        let spike = if i % 97 == 50 {
            [0.25, -0.2, 0.15]
        } else {
            [0.0; 3]
        };
        let raw = sense(body, spike, i);
        let cal: [f64; 3] = std::array::from_fn(|k| (raw[k] - BIAS_G[k]) / SCALE[k] - spike[k]);
        run.t_s.push(t);
        run.model_ned.push(FIELD_NED_G);
        run.raw.push(raw);
        run.calibrated.push(cal);
        run.f_ref.push(f);
        run.err.push(norm(cal) - f);
        raw_err.push(norm(raw) - f);
        run.truth.push(body);
        run.gravity
            .push(ned_to_body([0.0, 0.0, -9.81], roll, pitch, yaw));
    }
    run.metrics = vec![
        metric("all", &run.err, |_| true),
        metric("level turn", &run.err, |i| i < level),
        metric("arbitrary rotation", &run.err, |i| i >= level),
    ];
    run.params = params();
    let all = &run.metrics[0];
    run.verdict = Some(Verdict {
        pass: all.rmse < 0.01,
        reasons: vec![format!(
            "magnitude RMSE {:.2e} G over all samples (limit 0.01 G)",
            all.rmse
        )],
    });
    let rows = comparison("360° rotation", &raw_err, &run.err, |_| true, None);
    (run, rows)
}
