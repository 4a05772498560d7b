//! `magswarm demo`: the paper's experiments on simulated data with known
//! truth, Table III beside the paper's, the honesty check (parameter and
//! heading error of the per-sample method), the method comparison, the logs
//! and the report's data.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

use calib::heading::wrap_180;
use calib::metrics::ErrorStats;
use engine::{
    Calibrated, Choice, EngineError, Method, Options, Reference, ReferenceSpec, RowOut, Samples,
};
use logio::{ReadOptions, SensorLog, SensorLogSource};
use serde::Serialize;

use crate::report_data;

/// Why the demo could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// A simulation could not be made.
    #[error(transparent)]
    Simulate(#[from] sim::SimError),
    /// A file of the output folder could not be created or written.
    #[error("cannot write {}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// A simulated log or its truth could not be written.
    #[error("writing {}", path.display())]
    WriteSimulation {
        /// The file.
        path: PathBuf,
        /// Why.
        source: sim::SimError,
    },
    /// A simulated log could not be read back.
    #[error(transparent)]
    Read(#[from] logio::LogError),
    /// A calibration failed.
    #[error("{test} with {label}")]
    Calibration {
        /// The test.
        test: &'static str,
        /// The method and rule.
        label: String,
        /// Why.
        source: Box<EngineError>,
    },
    /// The per-sample PSO's convergence could not be replayed.
    #[error("the convergence of the per-sample PSO")]
    Convergence(#[from] swarm::SwarmError),
}

/// What the demo is doing, for a front end to show.
#[derive(Debug)]
pub enum Step<'a> {
    /// A calibration starts.
    Calibrating {
        /// The test.
        test: &'a str,
        /// The method (and rule).
        label: &'a str,
    },
    /// The automatic method chose.
    Chose(&'a Choice),
    /// Rows calibrated so far, of `total`.
    Rows {
        /// Rows done.
        done: usize,
        /// Rows of the test.
        total: usize,
    },
    /// A well-posed method failed on a test (the error names both): the
    /// demo goes on without it.
    Failed(ExperimentError),
}

/// What [`run`] made besides the logs.
#[derive(Debug, Clone)]
pub struct Demo {
    /// What the demo measured (`demo.json`).
    pub results: DemoResults,
    /// Table III, the improvement and the truth scores as Markdown (`tables.md`).
    pub tables: String,
    /// The report's data (`report.html`).
    pub report: report::ReportData,
}

/// The paper's Table III: (test, method, RMSE, STD, MEAN), gauss.
const PAPER_TABLE_III: [(&str, &str, f64, f64, f64); 6] = [
    ("Section 1", "standard PSO", 0.0998, 0.0825, 0.0561),
    ("Section 1", "improved PSO", 0.0033, 0.0033, 2.21e-5),
    ("Section 2", "standard PSO", 0.0809, 0.0777, 0.0225),
    ("Section 2", "improved PSO", 0.0037, 0.0037, 4.7e-5),
    ("360° rotation", "standard PSO", 0.0363, 0.0359, 0.0059),
    ("360° rotation", "improved PSO", 2.836e-4, 2.836e-4, 5e-7),
];

/// One line of the demo's Table III.
#[derive(Debug, Clone, Serialize)]
pub struct TableRow {
    /// Test.
    pub test: String,
    /// Method.
    pub method: String,
    /// This project's figures, gauss.
    pub rmse: f64,
    /// Standard deviation of the error, gauss.
    pub std: f64,
    /// Mean error, gauss.
    pub mean: f64,
    /// The paper's RMSE, gauss.
    pub paper_rmse: f64,
}

/// The honesty figures of one calibration, from the simulated truth.
#[derive(Debug, Clone, Serialize)]
pub struct TruthScore {
    /// Test.
    pub test: String,
    /// Method.
    pub method: String,
    /// Magnitude RMSE outside the distorted sections, gauss.
    pub magnitude_rmse: f64,
    /// Standard deviation of the magnitude error there, gauss.
    pub magnitude_std: f64,
    /// Mean of the magnitude error there, gauss.
    pub magnitude_mean: f64,
    /// Heading RMSE against the true heading outside the distorted sections, degrees.
    pub heading_rmse_deg: f64,
    /// RMS of |m_cal - m_true| (the calibrated vector against the true field), gauss.
    pub vector_rmse: f64,
    /// RMS over samples of |b - b_true|, gauss.
    pub bias_error: f64,
    /// RMS over samples of the Frobenius norm of W - W_true.
    pub soft_iron_error: f64,
}

/// What the demo measured (written as `demo.json`).
#[derive(Debug, Clone, Serialize)]
pub struct DemoResults {
    /// Seed.
    pub seed: u64,
    /// Table III.
    pub table_iii: Vec<TableRow>,
    /// Improved-over-standard RMSE ratios: Section 1, Section 2, rotation.
    pub improvement: Vec<(String, f64)>,
    /// Scores from the truth, every method.
    pub truth_scores: Vec<TruthScore>,
}

struct Test {
    name: &'static str,
    sim: sim::Simulation,
    samples: Samples,
    source: SensorLogSource,
}

/// A calibration and its rows.
struct Run {
    out: Calibrated,
    rows: Vec<RowOut>,
}

/// Writes `what` (a simulation's log or truth) to `path`.
fn save(
    path: &Path,
    what: impl FnOnce(&mut BufWriter<File>) -> Result<(), sim::SimError>,
) -> Result<(), ExperimentError> {
    let io = |source| ExperimentError::Write {
        path: path.to_path_buf(),
        source,
    };
    let mut w = BufWriter::new(File::create(path).map_err(io)?);
    what(&mut w).map_err(|source| ExperimentError::WriteSimulation {
        path: path.to_path_buf(),
        source,
    })?;
    w.flush().map_err(io)
}

/// Simulates `test`, writes its log and truth into `out`, and reads the log
/// back as a user's file.
fn simulate(test: sim::Test, seed: u64, out: &Path) -> Result<Test, ExperimentError> {
    let simulation = sim::simulate(test, seed)?;
    let name = test.name();
    let log_path = out.join(format!("{name}.csv"));
    save(&log_path, |w| simulation.write_csv(w))?;
    save(&out.join(format!("{name}_truth.json")), |w| {
        simulation.write_truth(w)
    })?;
    let options = ReadOptions {
        mag_unit: Some(logio::MagUnit::Gauss),
        ..ReadOptions::default()
    };
    let (samples, source) = Samples::from_log(SensorLog::read(&log_path, &options)?);
    Ok(Test {
        name,
        sim: simulation,
        samples,
        source,
    })
}

fn options(method: Method, rule: swarm::Rule, seed: u64) -> Options {
    let mut options = Options::new(logio::MagUnit::Gauss)
        .with_method(method)
        .with_seed(seed);
    options.per_sample.settings.rule = rule;
    options.window_s = 120.0;
    options
}

/// Scores a calibrated run against the simulation's truth, outside the
/// distorted sections of the route (the rotation has none).
fn score(test: &Test, method: &str, run: &Run) -> TruthScore {
    let (out, rows) = (&run.out, &run.rows);
    let truth = test.sim.truth.calibration();
    let distorted = |r: &sim::Row| r.disturbance_gauss.iter().any(|d| *d != 0.0);
    let mut mag = Vec::new();
    let mut head = Vec::new();
    let mut vector = Vec::new();
    for (row, sim_row) in rows.iter().zip(&test.sim.rows) {
        if distorted(sim_row) {
            continue;
        }
        mag.push(row.err);
        let d: f64 = (0..3)
            .map(|j| (row.m_cal[j] - sim_row.true_mag_gauss[j]).powi(2))
            .sum();
        vector.push(d.sqrt());
        if row.heading_true_deg.is_finite() {
            head.push(wrap_180(row.heading_true_deg - sim_row.true_heading_deg));
        }
    }
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
    let (bias_error, soft_iron_error) = parameter_error(out, &truth);
    let stats = calib::metrics::error_stats(&mag);
    TruthScore {
        test: test.name.into(),
        method: method.into(),
        magnitude_rmse: rms(&mag),
        magnitude_std: stats.map_or(f64::NAN, |s| s.std),
        magnitude_mean: stats.map_or(f64::NAN, |s| s.mean),
        vector_rmse: rms(&vector),
        heading_rmse_deg: if head.is_empty() {
            f64::NAN
        } else {
            rms(&head)
        },
        bias_error,
        soft_iron_error,
    }
}

/// RMS parameter error: per sample for the per-sample method (its drawn rows),
/// else of the one set.
fn parameter_error(out: &Calibrated, truth: &calib::Calibration) -> (f64, f64) {
    let diff = |c: &calib::Calibration| {
        let b: f64 = (0..3).map(|j| (c.bias[j] - truth.bias[j]).powi(2)).sum();
        let w: f64 = (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .map(|(i, j)| (c.soft_iron[i][j] - truth.soft_iron[i][j]).powi(2))
            .sum();
        (b, w)
    };
    let sets: Vec<calib::Calibration> = if !out.per_sample_params.is_empty() {
        out.per_sample_params
            .iter()
            .map(|p| calib::Calibration::from_bias_scale([p[0], p[1], p[2]], [p[3], p[4], p[5]]))
            .collect()
    } else if let Some(c) = out.calibration {
        vec![c]
    } else if let Some(w) = out.fit.as_ref().and_then(|f| f.window.as_ref()) {
        w.calibrations.clone()
    } else {
        return (f64::NAN, f64::NAN);
    };
    let (sb, sw) = sets
        .iter()
        .map(diff)
        .fold((0.0, 0.0), |a, d| (a.0 + d.0, a.1 + d.1));
    let k = sets.len() as f64;
    ((sb / k).sqrt(), (sw / k).sqrt())
}

fn stats_row(test: &str, method: &str, s: Option<&ErrorStats>, paper_rmse: f64) -> TableRow {
    let (rmse, std, mean) = s.map_or((f64::NAN, f64::NAN, f64::NAN), |s| (s.rmse, s.std, s.mean));
    TableRow {
        test: test.into(),
        method: method.into(),
        rmse,
        std,
        mean,
        paper_rmse,
    }
}

fn run_method(
    test: &Test,
    label: &str,
    opts: &Options,
    out_dir: &Path,
    on_step: &mut impl FnMut(Step<'_>),
) -> Result<Run, ExperimentError> {
    let path = out_dir.join(format!("{}_{}.csv", test.name, label));
    on_step(Step::Calibrating {
        test: test.name,
        label,
    });
    let mut rows = Vec::with_capacity(test.samples.len());
    let out = calibrate(test, opts, &path, &mut rows, on_step).map_err(|source| {
        ExperimentError::Calibration {
            test: test.name,
            label: label.to_string(),
            source: Box::new(source),
        }
    })?;
    Ok(Run { out, rows })
}

/// One calibration against IGRF-14, its log written to `path`, its rows kept.
fn calibrate(
    test: &Test,
    opts: &Options,
    path: &Path,
    rows: &mut Vec<RowOut>,
    on_step: &mut impl FnMut(Step<'_>),
) -> Result<Calibrated, EngineError> {
    let spec = ReferenceSpec::builtin("igrf14").expect("a built-in model");
    let reference = Reference::build(&test.samples, &spec)?;
    let (fitted, choice) = engine::fit(&test.samples, &reference, opts)?;
    if opts.method == Method::Auto {
        on_step(Step::Chose(&choice));
    }
    let total = test.samples.len();
    engine::calibrate_to_log(
        &test.samples,
        &test.source,
        reference,
        fitted,
        choice,
        path,
        |start, r| {
            rows.extend_from_slice(r);
            on_step(Step::Rows {
                done: start + r.len(),
                total,
            });
        },
    )
}

/// Runs the paper's experiments with `seed`: simulates the route and the
/// rotation test, writes their logs and truths into `out_dir` and reads them
/// back, calibrates each with the per-sample method (both PSO rules: Table
/// III) and the well-posed methods, writing every calibrated log into
/// `out_dir`, and scores each against the truth. `on_step` hears what runs;
/// `tool_version` goes into the report. The tables, the results and the
/// report's data come back for the front end to print and save.
///
/// ```no_run
/// let demo = experiments::run(std::path::Path::new("demo"), 1, "magswarm 0.1.0", |_| {})?;
/// print!("{}", demo.tables);
/// assert_eq!(demo.results.improvement.len(), 3);
/// # Ok::<(), experiments::ExperimentError>(())
/// ```
pub fn run(
    out_dir: &Path,
    seed: u64,
    tool_version: &str,
    mut on_step: impl FnMut(Step<'_>),
) -> Result<Demo, ExperimentError> {
    std::fs::create_dir_all(out_dir).map_err(|source| ExperimentError::Write {
        path: out_dir.to_path_buf(),
        source,
    })?;
    let route = simulate(sim::Test::Route, seed, out_dir)?;
    let rotation = simulate(sim::Test::Rotation, seed, out_dir)?;
    let improved = swarm::Rule::Improved { m: 0.74 };
    let standard = swarm::Rule::Standard;

    // Table III: the paper's per-sample method, both rules.
    let mut table = Vec::new();
    let mut scores = Vec::new();
    let mut improvement = Vec::new();
    let mut per_sample_runs = Vec::new();
    for test in [&route, &rotation] {
        let std_out = run_method(
            test,
            "per-sample_standard",
            &options(Method::PerSample, standard, seed),
            out_dir,
            &mut on_step,
        )?;
        let imp_out = run_method(
            test,
            "per-sample_improved",
            &options(Method::PerSample, improved, seed),
            out_dir,
            &mut on_step,
        )?;
        let pairs: Vec<(String, Option<ErrorStats>, Option<ErrorStats>)> = if test.name == "route" {
            ["1", "2"]
                .iter()
                .map(|l| {
                    (
                        format!("Section {l}"),
                        std_out.out.scores.sections.get(*l).copied(),
                        imp_out.out.scores.sections.get(*l).copied(),
                    )
                })
                .collect()
        } else {
            vec![(
                "360° rotation".into(),
                std_out.out.scores.overall,
                imp_out.out.scores.overall,
            )]
        };
        for (name, s, i) in pairs {
            let paper = |m: &str| {
                PAPER_TABLE_III
                    .iter()
                    .find(|p| p.0 == name && p.1 == m)
                    .map_or(f64::NAN, |p| p.2)
            };
            table.push(stats_row(
                &name,
                "standard PSO",
                s.as_ref(),
                paper("standard PSO"),
            ));
            table.push(stats_row(
                &name,
                "improved PSO",
                i.as_ref(),
                paper("improved PSO"),
            ));
            if let (Some(s), Some(i)) = (s, i) {
                improvement.push((name.clone(), s.rmse / i.rmse));
            }
        }
        scores.push(score(test, "per-sample standard", &std_out));
        scores.push(score(test, "per-sample improved", &imp_out));
        per_sample_runs.push((std_out, imp_out));
    }

    // The well-posed methods on both tests, scored from the truth.
    let mut best_runs = Vec::new();
    for test in [&route, &rotation] {
        let mut auto_out = None;
        for method in [
            Method::Batch,
            Method::Window,
            Method::Ellipsoid,
            Method::Vector,
            Method::Auto,
        ] {
            if method == Method::Vector && test.name == "rotation" {
                continue; // no GPS course at a fixed place
            }
            match run_method(
                test,
                method.name(),
                &options(method, improved, seed),
                out_dir,
                &mut on_step,
            ) {
                Ok(out) => {
                    scores.push(score(test, method.name(), &out));
                    if method == Method::Auto {
                        auto_out = Some(out);
                    }
                }
                Err(error) => on_step(Step::Failed(error)),
            }
        }
        best_runs.push(auto_out);
    }

    let tables = render_tables(&table, &improvement, &scores);
    let report = demo_report(
        [&route, &rotation],
        &per_sample_runs,
        &best_runs,
        &table,
        &scores,
        seed,
        tool_version,
    )?;
    let results = DemoResults {
        seed,
        table_iii: table,
        improvement,
        truth_scores: scores,
    };
    Ok(Demo {
        results,
        tables,
        report,
    })
}

fn render_tables(
    table: &[TableRow],
    improvement: &[(String, f64)],
    scores: &[TruthScore],
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nTable III: magnitude error e = |m_cal| - F (gauss), the paper's per-sample method\n"
    );
    let _ = writeln!(s, "| test | method | RMSE | STD | MEAN | paper RMSE |");
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for r in table {
        let _ = writeln!(
            s,
            "| {} | {} | {:.3e} | {:.3e} | {:+.2e} | {:.3e} |",
            r.test, r.method, r.rmse, r.std, r.mean, r.paper_rmse
        );
    }
    let _ = writeln!(
        s,
        "\nImproved over standard PSO (RMSE ratio; the paper: about 30x, 22x, 128x):"
    );
    for (name, ratio) in improvement {
        let _ = writeln!(s, "  {name}: {ratio:.1}x");
    }
    let _ = writeln!(
        s,
        "\nFrom the simulated truth, outside the distorted sections. The per-sample method solves one scalar \
         equation for six unknowns per sample: its magnitude error is tiny, its parameters and heading are not.\n"
    );
    let _ = writeln!(
        s,
        "| test | method | magnitude RMSE (G) | heading RMSE (deg) | vector RMSE (G) | bias error (G) | W error |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for r in scores {
        let _ = writeln!(
            s,
            "| {} | {} | {:.3e} | {:.2} | {:.3e} | {:.3e} | {:.3e} |",
            r.test,
            r.method,
            r.magnitude_rmse,
            r.heading_rmse_deg,
            r.vector_rmse,
            r.bias_error,
            r.soft_iron_error
        );
    }
    s
}

fn demo_report(
    tests: [&Test; 2],
    per_sample_runs: &[(Run, Run)],
    best_runs: &[Option<Run>],
    table: &[TableRow],
    scores: &[TruthScore],
    seed: u64,
    tool_version: &str,
) -> Result<report::ReportData, ExperimentError> {
    let mut runs = Vec::new();
    for (k, test) in tests.into_iter().enumerate() {
        let (std_out, imp_out) = &per_sample_runs[k];
        let shown = &best_runs[k].as_ref().unwrap_or(imp_out).out;
        let mut run = report_data::run_data(
            &format!(
                "{} test, {} ({})",
                test.name,
                shown.choice.method.name(),
                shown.choice.reason
            ),
            &test.samples,
            shown,
        );
        let drawn = &shown.series.rows;
        run.true_heading_deg = drawn
            .iter()
            .map(|&r| test.sim.rows[r].true_heading_deg)
            .collect();
        run.truth = drawn
            .iter()
            .map(|&r| test.sim.rows[r].true_mag_gauss)
            .collect();
        if let Some(c) = shown.calibration {
            run.params = report_data::param_rows(&c, Some(&test.sim.truth.calibration()), "G");
        }
        if test.name == "rotation" {
            let flat = test
                .samples
                .section_labels()
                .iter()
                .position(|l| l == "flat");
            if let (Some(flat), Some(sec)) = (flat, test.samples.section()) {
                let first = drawn.iter().position(|&r| usize::from(sec.get(r)) == flat);
                let last = drawn.iter().rposition(|&r| usize::from(sec.get(r)) == flat);
                if let (Some(a), Some(b)) = (first, last) {
                    run.level_span = Some([a, b + 1]);
                }
            }
        }
        // Convergence of the per-sample PSO on a few samples, both rules.
        let picks = [test.samples.len() / 5, test.samples.len() / 2];
        for (rule_name, opts) in [
            (
                "improved",
                options(Method::PerSample, swarm::Rule::Improved { m: 0.74 }, seed),
            ),
            (
                "standard",
                options(Method::PerSample, swarm::Rule::Standard, seed),
            ),
        ] {
            for &row in &picks {
                let f_ref = imp_out.rows[row].reference.f;
                run.convergence.push(report_data::convergence(
                    test.samples.mag().get(row),
                    f_ref,
                    row,
                    &opts.per_sample,
                    format!("{rule_name} PSO, sample {row}"),
                )?);
            }
        }
        let _ = std_out;
        runs.push(run);
    }
    let mut comparison: Vec<report::ComparisonRow> = table
        .iter()
        .map(|r| report::ComparisonRow {
            test: r.test.clone(),
            method: r.method.clone(),
            rmse: r.rmse,
            std: r.std,
            mean: r.mean,
            heading_rmse_deg: None,
        })
        .collect();
    comparison.extend(scores.iter().map(|s| report::ComparisonRow {
        test: format!("{} (truth, undistorted)", s.test),
        method: s.method.clone(),
        rmse: s.magnitude_rmse,
        std: s.magnitude_std,
        mean: s.magnitude_mean,
        heading_rmse_deg: s.heading_rmse_deg.is_finite().then_some(s.heading_rmse_deg),
    }));
    Ok(report::ReportData {
        title: "magswarm demo: the paper's experiments on simulated data".into(),
        meta: report::Meta {
            tool_version: tool_version.to_string(),
            input: "simulated route and rotation tests".into(),
            method: "per-sample PSO (standard, improved) and the well-posed fits".into(),
            reference: "IGRF-14".into(),
            unit: "G".into(),
            generated: String::new(),
            extra: vec![("seed".into(), seed.to_string())],
        },
        runs,
        comparison,
        notes: vec![
            "The per-sample method fits six parameters to one scalar equation per sample: its magnitude error is \
             near zero by construction and says nothing about direction. The heading column of the comparison, \
             scored against the simulated truth, shows it."
                .into(),
        ],
    })
}
