//! Integration tests of the rendered report: snapshots, figure presence,
//! self-containment, validation and size.

use report::sample::sample_data;
use report::{figures, render_html, FigureContent, ReportData, ReportError, RunData};

/// The only URL a report may contain: the SVG namespace.
const SVG_NS: &str = "http://www.w3.org/2000/svg";
/// A 100,000-sample report must stay under this many bytes (issue 6).
const MAX_BYTES_100K: usize = 5_000_000;
/// Figure ids, in page order.
const FIGURE_IDS: [&str; 12] = [
    "model-field",
    "raw-field",
    "section-magnitude",
    "section-error",
    "xy-circle",
    "level-circle",
    "cloud",
    "heading",
    "heading-course",
    "track",
    "convergence",
    "truth-error",
];

fn small() -> ReportData {
    sample_data(300, 120)
}

/// Removes what changes from build to build: the crate version.
fn filter_volatile(s: &str) -> String {
    s.replace(env!("CARGO_PKG_VERSION"), "[version]")
}

/// Compares with `tests/snapshots/<name>`; `UPDATE_SNAPSHOTS=1` rewrites it.
fn assert_snapshot(name: &str, actual: &str) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/snapshots")
        .join(name);
    let actual = filter_volatile(actual);
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(&path, &actual).expect("write snapshot");
        return;
    }
    let expected = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; run with UPDATE_SNAPSHOTS=1 to create it",
            path.display()
        )
    });
    if expected != actual {
        let line = expected
            .lines()
            .zip(actual.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(0);
        panic!(
            "snapshot {name} differs from line {}:\n expected: {:.200}\n actual:   {:.200}\nrun with UPDATE_SNAPSHOTS=1 if the change is intended",
            line + 1,
            expected.lines().nth(line).unwrap_or(""),
            actual.lines().nth(line).unwrap_or("")
        );
    }
}

/// The page with each inline SVG body replaced by its size (the SVGs have
/// their own snapshots), so the page snapshot stays small and reviewable.
fn page_skeleton(html: &str) -> String {
    let mut out = String::new();
    let mut rest = html;
    while let Some(start) = rest.find("<svg ") {
        let end = rest[start..].find("</svg>").expect("unclosed svg") + start + "</svg>".len();
        let open_end = rest[start..].find('>').unwrap() + start + 1;
        out.push_str(&rest[..open_end]);
        out.push_str(&format!("[{} bytes of plotters SVG]</svg>", end - open_end));
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

#[test]
fn html_snapshot() {
    assert_snapshot(
        "small.html",
        &page_skeleton(&render_html(&small()).unwrap()),
    );
}

fn svg_of(run: &RunData, id: &str) -> String {
    let figs = figures(run, "G").unwrap();
    let fig = figs.iter().find(|f| f.id == id).unwrap();
    let FigureContent::Svg(svg) = &fig.content else {
        panic!("{id} not drawn: {:?}", fig.content)
    };
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    svg.clone()
}

#[test]
fn svg_snapshots() {
    let data = small();
    assert_snapshot(
        "rotation_xy_circle.svg",
        &svg_of(&data.runs[1], "xy-circle"),
    );
    assert_snapshot(
        "route_section_error.svg",
        &svg_of(&data.runs[0], "section-error"),
    );
}

#[test]
fn every_figure_appears_for_a_full_route() {
    let html = render_html(&small()).unwrap();
    for id in FIGURE_IDS {
        assert!(
            html.contains(&format!("id=\"fig-route-test-{id}\" data-figure=\"{id}\"")),
            "route figure {id} missing"
        );
    }
    assert!(
        html.matches("<svg ").count() >= 9 + 6,
        "expected at least 15 SVG figures"
    );
}

#[test]
fn absent_data_is_explained_not_drawn() {
    let html = render_html(&small()).unwrap();
    // The rotation run has no heading and no GPS track.
    for id in ["heading", "track", "convergence"] {
        let tag = format!("id=\"fig-rotation-test-{id}\" data-skipped=\"{id}\"");
        assert!(
            html.contains(&tag),
            "rotation figure {id} should be skipped with a reason"
        );
    }
    assert!(html.contains("needs GPS latitude and longitude"));
}

#[test]
fn axes_carry_units() {
    let html = render_html(&small()).unwrap();
    for label in [
        "time [s]",
        "X [G]",
        "latitude [deg]",
        "heading [deg]",
        "error [G]",
        "best fitness [G]",
    ] {
        assert!(html.contains(label), "axis label {label:?} missing");
    }
}

#[test]
fn self_contained_no_external_reference() {
    let html = render_html(&small()).unwrap();
    let lower = html.to_ascii_lowercase();
    for scheme in ["http://", "https://"] {
        for (at, _) in lower.match_indices(scheme) {
            assert!(
                html[at..].starts_with(SVG_NS),
                "external reference at byte {at}: {:.80}",
                &html[at..]
            );
        }
    }
    // One inline script (the turnable 3-D view), nothing it could fetch.
    assert_eq!(lower.matches("<script").count(), 1);
    let script = &lower[lower.find("<script").unwrap()..];
    let script = &script[..script.find("</script>").unwrap()];
    for banned in ["src", "fetch(", "xmlhttprequest", "import", "//cdn"] {
        assert!(!script.contains(banned), "the script contains {banned}");
    }
    let outside = lower.replace(script, "");
    for banned in ["<link", "@import", "url(", "src=\"", "@font-face"] {
        assert!(!outside.contains(banned), "report contains {banned}");
    }
}

#[test]
fn data_round_trips_through_json() {
    let data = small();
    let json = serde_json::to_string(&data).unwrap();
    let back: ReportData = serde_json::from_str(&json).unwrap();
    assert!(back == data, "data changed on a JSON round trip");
}

fn tiny_run() -> RunData {
    RunData {
        name: "tiny".into(),
        t_s: vec![0.0, 1.0, 2.0, 3.0],
        raw: vec![
            [0.2, 0.0, 0.5],
            [0.0, 0.2, 0.5],
            [-0.2, 0.0, 0.5],
            [0.0, -0.2, 0.5],
        ],
        ..RunData::default()
    }
}

fn with_run(run: RunData) -> ReportData {
    ReportData {
        title: "t".into(),
        runs: vec![run],
        ..ReportData::default()
    }
}

#[test]
fn mismatched_lengths_are_refused_with_the_series_named() {
    let mut run = tiny_run();
    run.f_ref = vec![0.5; 3];
    let err = render_html(&with_run(run)).unwrap_err();
    assert_eq!(
        err,
        ReportError::LengthMismatch {
            run: "tiny".into(),
            series: "f_ref",
            expected: 4,
            found: 3
        }
    );
    assert!(err.to_string().contains("'f_ref' has 3 values, expected 4"));
}

#[test]
fn bad_section_index_and_level_span_are_refused() {
    let mut run = tiny_run();
    run.section = vec![None, Some(1), None, None];
    run.section_labels = vec!["only".into()];
    assert!(matches!(
        render_html(&with_run(run)),
        Err(ReportError::SectionOutOfRange {
            index: 1,
            labels: 1,
            ..
        })
    ));
    let mut run = tiny_run();
    run.level_span = Some([2, 9]);
    assert!(matches!(
        render_html(&with_run(run)),
        Err(ReportError::LevelSpanOutOfRange { end: 9, .. })
    ));
}

#[test]
fn non_finite_values_become_gaps_and_are_counted() {
    let mut run = tiny_run();
    run.raw[1][0] = f64::NAN;
    let html = render_html(&with_run(run)).unwrap();
    assert!(html.contains("1 non-finite values in the series are not drawn"));
    assert!(html.contains("data-figure=\"raw-field\""));
}

#[test]
fn empty_run_renders_with_reasons() {
    let html = render_html(&with_run(RunData {
        name: "empty".into(),
        ..RunData::default()
    }))
    .unwrap();
    assert_eq!(
        html.matches("the run has no samples").count(),
        FIGURE_IDS.len()
    );
}

#[test]
fn user_text_is_escaped() {
    let mut data = with_run(tiny_run());
    data.title = "<script>alert(1)</script>".into();
    let html = render_html(&data).unwrap();
    assert!(html.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
    assert!(!html.contains("<script>"));
}

#[test]
fn size_is_bounded_for_100k_samples() {
    let data = sample_data(100_000, 100_000);
    let html = render_html(&data).unwrap();
    eprintln!("100k route + 100k rotation report: {} bytes", html.len());
    assert!(html.len() < MAX_BYTES_100K, "{} bytes", html.len());
}

#[test]
fn many_sections_draw_at_most_eight_windows() {
    let mut run = tiny_run();
    let n = 400;
    run.t_s = (0..n).map(f64::from).collect();
    run.raw = (0..n)
        .map(|i| [f64::from(i).sin(), f64::from(i).cos(), 0.5])
        .collect();
    run.err = vec![0.001; n as usize];
    run.section_labels = (0..20).map(|k| format!("S{k}")).collect();
    run.section = (0..n).map(|i| Some((i / 20) as u16)).collect();
    let figs = figures(&run, "G").unwrap();
    let err = figs.iter().find(|f| f.id == "section-error").unwrap();
    let FigureContent::Svg(svg) = &err.content else {
        panic!("section-error not drawn")
    };
    let titles = (0..20)
        .filter(|k| {
            svg.contains(&format!(">\nS{k}\n</text>")) || svg.contains(&format!(">S{k}</text>"))
        })
        .count();
    assert!(titles <= 8 * 2, "{titles} section titles drawn");
    assert!(!svg.contains("S19"), "window of section 19 drawn");
}

#[test]
fn levelled_figure_names_its_frame_and_puts_a_good_fit_on_the_h_circle() {
    let data = small();
    for run in &data.runs {
        let l = report::levelled(run).expect("the sample runs carry gravity");
        let n = l.xy.len();
        let mut dr: Vec<f64> = (0..n)
            .filter(|&i| !run.disturbed.get(i).copied().unwrap_or(false))
            .map(|i| (l.xy[i][0].hypot(l.xy[i][1]) - l.h[i]).abs() / l.h[i])
            .collect();
        dr.sort_by(f64::total_cmp);
        assert!(
            dr[dr.len() / 2] < 0.02,
            "{}: median {}",
            run.name,
            dr[dr.len() / 2]
        );
        let figs = figures(run, "G").unwrap();
        let f = figs.iter().find(|f| f.id == "level-circle").unwrap();
        assert!(matches!(f.content, FigureContent::Svg(_)));
        assert!(f.caption.contains("level frame"), "{}", f.caption);
        assert!(f.caption.contains("median |radius − H|"), "{}", f.caption);
    }
    // Without gravity the sensor-frame view stays and the page says why.
    let mut run = data.runs[0].clone();
    run.gravity.clear();
    let figs = figures(&run, "G").unwrap();
    let f = figs.iter().find(|f| f.id == "level-circle").unwrap();
    assert!(matches!(&f.content, FigureContent::Skipped(why) if why.contains("no accelerometer")));
    assert!(figs
        .iter()
        .any(|f| f.id == "xy-circle" && matches!(f.content, FigureContent::Svg(_))));
}

#[test]
fn heading_panel_shows_the_removed_offset_and_the_verdicts_rms() {
    let data = small();
    let run = &data.runs[0];
    let check = run.heading_check.unwrap();
    let d = report::heading_against_course(run).unwrap();
    assert!(d.verdict_offset);
    assert!((d.rms_deg - check.rms_deg).abs() < 1e-9);
    let svg = svg_of(run, "heading-course");
    assert!(svg.contains(&format!("removed offset {:.2}°", check.offset_deg)));
    assert!(svg.contains(&format!(
        "RMS {:.2}° (verdict {:.2}°)",
        d.rms_deg, check.rms_deg
    )));
    // Slow rows are not scored.
    let mut slow = run.clone();
    slow.speed_mps.iter_mut().for_each(|v| *v = 1.0);
    assert!(report::heading_against_course(&slow).is_none());
}

#[test]
fn the_turnable_cloud_is_hidden_until_its_script_runs_and_its_size_is_bounded() {
    let turn = |n: usize| {
        let html = render_html(&sample_data(n, 0)).unwrap();
        let at = html
            .find("<figure class=\"turn\"")
            .expect("turnable figure");
        let end = html[at..].find("</figure>").unwrap() + at;
        html[at..end].to_string()
    };
    let small = turn(20_000);
    assert!(small.contains(" hidden>"));
    assert!(small.contains("data-raw=\"") && small.contains("data-cal=\""));
    // Thinned: the payload does not grow with the log.
    let large = turn(60_000);
    assert!(large.len() < 40_000, "{} bytes", large.len());
    assert!(large.len() < small.len() + 1_000);
}

#[test]
fn checks_fit_params_and_disturbed_rows_are_shown() {
    let html = render_html(&small()).unwrap();
    assert!(html.contains("<h3>Verdict checks</h3>"));
    assert!(html.contains("not checked"));
    assert!(html.contains("What the data pinned"));
    assert!(html.contains("Red rings: rows the fit flagged as disturbed"));
}
