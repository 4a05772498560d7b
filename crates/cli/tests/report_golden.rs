//! Issue 13's real-data fixtures: the report of `simulate phone` (seed 3)
//! and of the hand rotation in `../shared/realdata/rot_xio_fusion`, each
//! calibrated by `calibrate --report` as a user would, kept as a readable
//! digest in `tests/golden/`: the page's text (title, meta, verdict, every
//! table row: metrics, parameters, the fit's spectrum with prior sigma and
//! status, the mount, every verdict check beside its limit) and, per
//! figure, its caption (with its summary numbers) and its SVG's labels and
//! element counts. A figure or a table that changes changes the digest.
//!
//! Re-record after an intended change, and review the diff:
//!
//! ```text
//! UPDATE_GOLDEN=1 cargo test --release -p magswarm --test report_golden
//! ```
//!
//! The rotation is read from the shared folder (`MAGSWARM_SHARED`, else
//! `shared` beside the repository; CI has it) and never copied into the
//! repository; without it the test says so on stderr and passes.

mod common;

use std::path::Path;
use std::process::Command;

use common::{answered, shared};

/// Runs `magswarm args` in `dir`, so the report names its input by the
/// relative path given (not this machine's absolute one); it must answer.
fn magswarm_in(dir: &Path, args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_magswarm"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("the binary runs");
    answered(&out);
}

/// The text between `open` and the next `close` at or after `at`, and the
/// position after `close`.
fn between<'a>(s: &'a str, at: usize, open: &str, close: &str) -> Option<(usize, &'a str, usize)> {
    let start = at + s[at..].find(open)?;
    let body = start + open.len();
    let end = body + s[body..].find(close)?;
    Some((start, &s[body..end], end + close.len()))
}

/// One line for an SVG's body: its element counts and its text labels.
fn svg_line(body: &str) -> String {
    let count = |tag: &str| body.matches(&format!("<{tag}")).count();
    let counts = ["polyline", "path", "polygon", "circle", "rect", "line"]
        .iter()
        .map(|t| (t, count(&format!("{t} "))))
        .filter(|(_, n)| *n > 0)
        .map(|(t, n)| format!("{n} {t}"))
        .collect::<Vec<_>>()
        .join(", ");
    let mut labels = Vec::new();
    let mut at = 0;
    while let Some((start, _, _)) = between(body, at, "<text", ">") {
        let open_end = start + body[start..].find('>').unwrap() + 1;
        let close = open_end + body[open_end..].find("</text>").unwrap();
        labels.push(body[open_end..close].trim().to_string());
        at = close;
    }
    format!("[svg: {counts}; labels: {}]\n", labels.join(" · "))
}

/// The readable digest of a report page (see the module doc).
fn digest(html: &str) -> String {
    // Drop the style sheet and the script; the SVGs become one line each.
    let mut page = String::new();
    let mut at = 0;
    loop {
        let next = ["<style>", "<script>", "<svg "]
            .iter()
            .filter_map(|t| html[at..].find(t).map(|k| (at + k, *t)))
            .min();
        let Some((start, tag)) = next else {
            page.push_str(&html[at..]);
            break;
        };
        page.push_str(&html[at..start]);
        let close = match tag {
            "<style>" => "</style>",
            "<script>" => "</script>",
            _ => "</svg>",
        };
        let end = start + html[start..].find(close).expect("closed") + close.len();
        if tag == "<svg " {
            let body_at = start + html[start..].find('>').unwrap() + 1;
            page.push_str(&svg_line(&html[body_at..end - close.len()]));
        }
        at = end;
    }
    // Tags to text: blocks end lines, cells are separated by " | ", a
    // figure announces its id, the 3-D view's point data are counted.
    let mut text = String::new();
    let mut rest = page.as_str();
    while let Some(lt) = rest.find('<') {
        text.push_str(&rest[..lt]);
        let gt = lt + rest[lt..].find('>').expect("tag closed");
        let tag = &rest[lt + 1..gt];
        let name: String = tag
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '/')
            .collect();
        let attr = |key: &str| between(tag, 0, &format!("{key}=\""), "\"").map(|(_, v, _)| v);
        match name.as_str() {
            "figure" => {
                if let Some(id) = attr("data-figure").or(attr("data-skipped")) {
                    text.push_str(&format!("\n== figure {id}\n"));
                }
            }
            "canvas" => {
                let len = |k: &str| attr(k).map_or(0, str::len);
                text.push_str(&format!(
                    "[canvas: raw {} base64 chars, scale {}; calibrated {} chars, scale {}; F {}]\n",
                    len("data-raw"),
                    attr("data-raw-scale").unwrap_or(""),
                    len("data-cal"),
                    attr("data-cal-scale").unwrap_or(""),
                    attr("data-f").unwrap_or("")
                ));
            }
            "td" | "th" => text.push_str(" | "),
            "/tr" | "/h1" | "/h2" | "/h3" | "/p" | "/li" | "/figcaption" | "/dd" | "/div"
            | "/figure" | "br" => text.push('\n'),
            "/dt" => text.push_str(": "),
            _ => {}
        }
        rest = &rest[gt + 1..];
    }
    text.push_str(rest);
    let text = text
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&#39;", "'")
        .replace("&apos;", "'")
        .replace("&amp;", "&");
    text.lines()
        .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
        .map(|l| l.trim_start_matches("| ").to_string())
        .filter(|l| !l.is_empty())
        .map(|l| l + "\n")
        .collect()
}

/// Compares `digest` with `tests/golden/NAME.txt`; `UPDATE_GOLDEN=1`
/// rewrites it.
fn assert_golden(name: &str, digest: &str) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/golden/{name}.txt"));
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, digest).unwrap();
        eprintln!("recorded {}", path.display());
        return;
    }
    let want = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; record it with UPDATE_GOLDEN=1 cargo test --release -p magswarm --test report_golden",
            path.display()
        )
    });
    if want == digest {
        return;
    }
    let (w, g): (Vec<_>, Vec<_>) = (want.lines().collect(), digest.lines().collect());
    let first = (0..w.len().max(g.len()))
        .find(|&i| w.get(i) != g.get(i))
        .unwrap_or(0);
    let show = |v: &[&str]| {
        v.iter()
            .skip(first)
            .take(6)
            .map(|l| format!("    {l}\n"))
            .collect::<String>()
    };
    panic!(
        "the report of {name} differs from {} at line {} ({} lines recorded, {} now):\n  recorded:\n{}  now:\n{}\
         if the change is intended, re-record with UPDATE_GOLDEN=1 cargo test --release -p magswarm --test report_golden and review the diff",
        path.display(),
        first + 1,
        w.len(),
        g.len(),
        show(&w),
        show(&g)
    );
}

/// `calibrate --input INPUT --mag-unit uT EXTRA --report` run in `cwd`,
/// its page's digest showing each of `shown` and matching `golden/NAME.txt`.
fn report_matches(cwd: &Path, input: &str, extra: &[&str], name: &str, shown: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let (cal, html) = (dir.path().join("cal.csv"), dir.path().join("report.html"));
    let mut args = vec!["calibrate", "--input", input, "--mag-unit", "uT"];
    args.extend_from_slice(extra);
    args.extend(["--output", common::s(&cal), "--report", common::s(&html)]);
    magswarm_in(cwd, &args);
    let d = digest(&std::fs::read_to_string(&html).unwrap());
    for shown in shown {
        assert!(d.contains(shown), "{shown:?} not in the digest:\n{d}");
    }
    assert_golden(name, &d);
}

#[test]
fn the_phone_drive_report_matches_its_golden_digest() {
    let dir = tempfile::tempdir().unwrap();
    magswarm_in(
        dir.path(),
        &["simulate", "phone", "--seed", "3", "--output", "phone.csv"],
    );
    // The digest shows what issue 13 asks of the page: the fit's spectrum
    // with its prior, the mount and the verdict's checks.
    report_matches(
        dir.path(),
        "phone.csv",
        &[],
        "phone_seed3",
        &[
            "== figure level-circle",
            "== figure heading-course",
            "== figure cloud-3d",
            "w33 |",
            "prior σ",
            "Mount (sensor in the vehicle)",
            "Verdict checks",
        ],
    );
}

#[test]
fn the_hand_rotation_report_matches_its_golden_digest() {
    let Some(data) = shared::path(shared::ROT_XIO) else {
        return;
    };
    // Run from the shared folder, so the page names the input as
    // `realdata/rot_xio_fusion/data.csv` wherever that folder is.
    report_matches(
        data.ancestors().nth(3).unwrap(),
        shared::ROT_XIO,
        &["--reference", "sphere"],
        "rot_xio_fusion",
        &[
            "== figure level-circle",
            "== figure cloud",
            "w12 | 0 | — | — | fixed | diag model: no cross-axis terms",
            "orientation coverage |",
        ],
    );
}

#[test]
fn the_digest_keeps_text_tables_and_figure_labels_and_drops_the_bulk() {
    let html = "<style>x{}</style><h2>Run <span>A</span></h2>\n<table><tr><th>k</th><th>v</th></tr>\
                <tr><td>w33</td><td class=\"num\">1.0</td></tr></table>\
                <figure id=\"f\" data-figure=\"cloud\"><div><svg width=\"2\"><circle cx=\"1\"/><circle cx=\"2\"/>\
                <text x=\"0\">\nX [uT]\n</text></svg></div><figcaption><b>Fig.</b> a &amp; b</figcaption></figure>\
                <script>var a;</script>";
    assert_eq!(
        digest(html),
        "Run A\nk | v\nw33 | 1.0\n== figure cloud\n[svg: 2 circle; labels: X [uT]]\nFig. a & b\n"
    );
}
