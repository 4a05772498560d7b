//! The page around the figures: one self-contained HTML document (inline
//! CSS, inline SVG, one small inline script for the turnable 3-D view, no
//! fonts, no external references).

use std::fmt::Write;

use crate::data::{Check, FitParam, MetricRow, Mount, ParamRow, ReportData, RunData};
use crate::figures::{figures, Figure, FigureContent};
use crate::ReportError;

const CSS: &str = r#"
:root { --ink:#222; --muted:#666; --rule:#e3e3e3; --bg:#fafaf8; --card:#fff; --pass:#1b7f3b; --fail:#b3261e; }
* { box-sizing: border-box; }
body { margin:0; background:var(--bg); color:var(--ink);
  font: 16px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", Arial, "Noto Sans", sans-serif; }
main { max-width: 1240px; margin: 0 auto; padding: 24px 28px 48px; }
h1 { font-size: 1.9rem; margin: .2em 0 .1em; letter-spacing: -.01em; }
h2 { font-size: 1.45rem; margin: 2.2em 0 .4em; padding-bottom: .2em; border-bottom: 2px solid var(--rule); }
h3 { font-size: 1.1rem; margin: 1.4em 0 .4em; }
.sub { color: var(--muted); margin: 0 0 1em; }
dl.meta { display: grid; grid-template-columns: max-content 1fr; gap: .15em 1.2em; margin: 0 0 1.2em; font-size: .95rem; }
dl.meta dt { color: var(--muted); }
dl.meta dd { margin: 0; font-family: ui-monospace, "SF Mono", Menlo, Consolas, monospace; font-size: .9rem; word-break: break-all; }
nav { background: var(--card); border: 1px solid var(--rule); border-radius: 8px; padding: .6em 1.2em; font-size: .95rem; }
nav ol { margin: .3em 0; padding-left: 1.4em; } nav a { color: #1f5fa8; text-decoration: none; }
nav a:hover { text-decoration: underline; }
table { border-collapse: collapse; margin: .5em 0 1em; font-size: .95rem; background: var(--card); }
th, td { padding: .3em .9em; border-bottom: 1px solid var(--rule); text-align: right; }
th { background: #f1f1ee; font-weight: 600; }
th:first-child, td:first-child { text-align: left; }
td.num { font-variant-numeric: tabular-nums; font-family: ui-monospace, "SF Mono", Menlo, Consolas, monospace; font-size: .88rem; }
.badge { display: inline-block; padding: .05em .6em; border-radius: 1em; font-size: .85rem; font-weight: 700; color: #fff; vertical-align: middle; margin-left: .4em; }
.badge.pass { background: var(--pass); } .badge.fail { background: var(--fail); }
.verdict { border-left: 4px solid var(--rule); padding: .2em 1em; margin: .6em 0; background: var(--card); }
.verdict.pass { border-color: var(--pass); } .verdict.fail { border-color: var(--fail); }
.verdict ul { margin: .3em 0; padding-left: 1.2em; }
.tables { display: flex; flex-wrap: wrap; gap: 0 2.5em; align-items: flex-start; }
figure { margin: 1.4em 0; background: var(--card); border: 1px solid var(--rule); border-radius: 8px; padding: 14px 16px; }
figure .plot svg { display: block; width: 100%; height: auto; }
figure .plot svg text { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", Arial, sans-serif; }
figcaption { font-size: .95rem; color: #333; margin-top: .5em; max-width: 78ch; }
figcaption b { color: var(--ink); }
figure.skipped { background: transparent; border-style: dashed; color: var(--muted); }
figure.turn canvas { display: block; width: 100%; max-width: 1200px; height: auto; cursor: grab; }
th.text, td.text { text-align: left; } td.text { font-size: .88rem; color: var(--muted); max-width: 42ch; }
td.pass { color: var(--pass); font-weight: 600; } td.fail { color: var(--fail); font-weight: 600; }
.note { color: var(--muted); font-size: .92rem; }
footer { color: var(--muted); font-size: .85rem; margin-top: 3em; border-top: 1px solid var(--rule); padding-top: .8em; }
@media print { body { background: #fff; } figure { break-inside: avoid; } }
"#;

/// HTML-escapes text for element content and attribute values.
pub(crate) fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Four significant digits, switching to scientific notation outside
/// [1e-3, 1e5); non-finite values are spelled out, not hidden.
pub(crate) fn num(v: f64) -> String {
    if v.is_nan() {
        return "NaN".into();
    }
    if v.is_infinite() {
        return if v > 0.0 {
            "+inf".into()
        } else {
            "−inf".into()
        };
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

/// A page anchor from a run name and figure id.
fn slug(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    out.trim_matches('-').to_string()
}

pub(crate) fn render(data: &ReportData) -> Result<String, ReportError> {
    let runs: Vec<(&RunData, Vec<Figure>)> = data
        .runs
        .iter()
        .map(|r| figures(r, &data.meta.unit).map(|f| (r, f)))
        .collect::<Result<_, _>>()?;
    let mut h = String::with_capacity(1 << 20);
    let title = escape(&data.title);
    let _ = write!(
        h,
        "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{title}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<main>\n<h1>{title}</h1>\n"
    );
    let m = &data.meta;
    let _ = writeln!(
        h,
        "<p class=\"sub\">{} · {} · reference {} · values in {}</p>",
        escape(&m.method),
        escape(&m.input),
        escape(&m.reference),
        escape(&m.unit)
    );
    h.push_str("<dl class=\"meta\">\n");
    let mut meta_rows: Vec<(&str, &str)> = vec![
        ("tool", &m.tool_version),
        ("input", &m.input),
        ("method", &m.method),
        ("reference", &m.reference),
        ("unit", &m.unit),
    ];
    if !m.generated.is_empty() {
        meta_rows.push(("generated", &m.generated));
    }
    meta_rows.extend(m.extra.iter().map(|(k, v)| (k.as_str(), v.as_str())));
    for (k, v) in meta_rows {
        let _ = writeln!(h, "<dt>{}</dt><dd>{}</dd>", escape(k), escape(v));
    }
    h.push_str("</dl>\n");

    // Contents.
    h.push_str("<nav><b>Contents</b>\n<ol>\n");
    if !data.comparison.is_empty() {
        h.push_str("<li><a href=\"#comparison\">Method comparison</a></li>\n");
    }
    let mut number = 0;
    for (run, figs) in &runs {
        let rs = slug(&run.name);
        let _ = write!(h, "<li><a href=\"#run-{rs}\">{}</a>", escape(&run.name));
        let drawn: Vec<String> = figs
            .iter()
            .filter_map(|f| {
                if let FigureContent::Svg(_) = f.content {
                    number += 1;
                    Some(format!("<a href=\"#fig-{rs}-{}\">{number}</a>", f.id))
                } else {
                    None
                }
            })
            .collect();
        if !drawn.is_empty() {
            let _ = write!(h, " — figures {}", drawn.join(" "));
        }
        h.push_str("</li>\n");
    }
    h.push_str("</ol>\n</nav>\n");

    if !data.comparison.is_empty() {
        let _ = writeln!(
            h,
            "<h2 id=\"comparison\">Method comparison</h2>\n<p class=\"note\">Magnitude error |m_cal| − F in {}; heading error in degrees where a true heading is known.</p>",
            escape(&m.unit)
        );
        h.push_str("<table>\n<tr><th>test</th><th>method</th><th>RMSE</th><th>STD</th><th>MEAN</th><th>heading RMSE [deg]</th></tr>\n");
        for r in &data.comparison {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>",
                escape(&r.test),
                escape(&r.method),
                num(r.rmse),
                num(r.std),
                num(r.mean),
                r.heading_rmse_deg.map_or("—".to_string(), num)
            );
        }
        h.push_str("</table>\n");
    }
    for note in &data.notes {
        let _ = writeln!(h, "<p class=\"note\">{}</p>", escape(note));
    }

    let mut number = 0;
    let mut turnable = false;
    for (run, figs) in &runs {
        turnable |= run_section(&mut h, run, figs, &m.unit, &mut number);
    }
    let _ = writeln!(
        h,
        "<footer>Made by the magswarm report crate {}. One self-contained file: one small inline script (the turnable 3-D view), no fonts or links outside it.</footer>\n</main>",
        env!("CARGO_PKG_VERSION")
    );
    if turnable {
        h.push_str(crate::turn::SCRIPT);
    }
    h.push_str("</body>\n</html>\n");
    Ok(h)
}

/// Writes one run's section; true when it holds a turnable 3-D view.
fn run_section(
    h: &mut String,
    run: &RunData,
    figs: &[Figure],
    unit: &str,
    number: &mut usize,
) -> bool {
    let mut turnable = false;
    let rs = slug(&run.name);
    let badge = match &run.verdict {
        Some(v) if v.pass => " <span class=\"badge pass\">PASS</span>",
        Some(_) => " <span class=\"badge fail\">FAIL</span>",
        None => "",
    };
    let _ = writeln!(
        h,
        "<section class=\"run\" id=\"run-{rs}\">\n<h2>{}{badge}</h2>\n<p class=\"sub\">{} samples{}</p>",
        escape(&run.name),
        run.len(),
        match (run.t_s.first(), run.t_s.last()) {
            (Some(a), Some(b)) => format!(", {} s", num(b - a)),
            _ => String::new(),
        }
    );
    let hidden = non_finite(run);
    if hidden > 0 {
        let _ = writeln!(h, "<p class=\"note\">{hidden} non-finite values in the series are not drawn (gaps in the lines).</p>");
    }
    if let Some(v) = &run.verdict {
        let class = if v.pass { "pass" } else { "fail" };
        let _ = writeln!(
            h,
            "<div class=\"verdict {class}\"><b>Verdict: {}</b>\n<ul>",
            if v.pass { "pass" } else { "fail" }
        );
        for r in &v.reasons {
            let _ = writeln!(h, "<li>{}</li>", escape(r));
        }
        h.push_str("</ul></div>\n");
    }
    h.push_str("<div class=\"tables\">\n");
    metrics_table(h, &run.metrics, unit);
    params_table(h, &run.params);
    checks_table(h, &run.checks);
    mount_table(
        h,
        run.mount.as_ref(),
        run.heading_check.map(|c| c.offset_deg),
    );
    h.push_str("</div>\n");
    fit_params_table(h, &run.fit_params);
    for f in figs {
        let paper = f.paper.map_or(String::new(), |p| {
            format!(" <span class=\"note\">(paper {p})</span>")
        });
        match &f.content {
            FigureContent::Svg(svg) => {
                *number += 1;
                // Never wider than drawn: text stays the size it was laid out at.
                let width =
                    svg_width(svg).map_or(String::new(), |w| format!(" style=\"max-width:{w}px\""));
                let _ = writeln!(
                    h,
                    "<figure id=\"fig-{rs}-{}\" data-figure=\"{}\">\n<div class=\"plot\"{width}>{svg}</div>\n<figcaption><b>Figure {}. {}.</b>{paper} {}</figcaption>\n</figure>",
                    f.id,
                    f.id,
                    number,
                    escape(&f.title),
                    escape(&f.caption)
                );
            }
            FigureContent::Skipped(why) => {
                let _ = writeln!(
                    h,
                    "<figure class=\"skipped\" id=\"fig-{rs}-{}\" data-skipped=\"{}\"><b>{}</b>{paper}: not drawn — {}.</figure>",
                    f.id,
                    f.id,
                    escape(&f.title),
                    escape(why)
                );
            }
        }
        if f.id == "cloud" && matches!(f.content, FigureContent::Svg(_)) {
            if let Some(t) = crate::turn::figure(run, &format!("turn-{rs}"), unit) {
                h.push_str(&t);
                turnable = true;
            }
        }
    }
    h.push_str("</section>\n");
    turnable
}

fn checks_table(h: &mut String, rows: &[Check]) {
    if rows.is_empty() {
        return;
    }
    let basis = rows.iter().any(|c| !c.basis.is_empty());
    h.push_str("<div><h3>Verdict checks</h3>\n<table>\n<tr><th>check</th><th>measured</th><th>limit</th><th></th>");
    h.push_str(if basis {
        "<th class=\"text\">measured over</th></tr>\n"
    } else {
        "</tr>\n"
    });
    for c in rows {
        let (class, word) = match c.pass() {
            Some(true) => ("pass", "pass"),
            Some(false) => ("fail", "fail"),
            None if c.limit.is_none() => ("", "not checked"),
            None => ("", "not measured"),
        };
        let unit = if c.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", escape(&c.unit))
        };
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"{class}\">{word}</td>{}</tr>",
            escape(&c.name),
            c.measured.map_or("—".to_string(), |m| format!("{}{unit}", num(m))),
            c.limit.map_or("—".to_string(), |l| format!("{} {}{unit}", if c.at_most { "≤" } else { "≥" }, num(l))),
            if basis { format!("<td class=\"text\">{}</td>", escape(&c.basis)) } else { String::new() },
        );
    }
    h.push_str("</table></div>\n");
}

fn mount_table(h: &mut String, mount: Option<&Mount>, offset_deg: Option<f64>) {
    let Some(m) = mount else {
        return;
    };
    h.push_str("<div><h3>Mount (sensor in the vehicle)</h3>\n<table>\n<tr><th>angle</th><th>degrees</th></tr>\n");
    for (name, v) in ["roll", "pitch", "yaw"].iter().zip(m.roll_pitch_yaw_deg) {
        let _ = writeln!(h, "<tr><td>{name}</td><td class=\"num\">{v:.2}</td></tr>");
    }
    if let Some(o) = offset_deg {
        let _ = writeln!(
            h,
            "<tr><td>heading − course offset removed by the verdict</td><td class=\"num\">{o:.2}</td></tr>"
        );
    }
    h.push_str("</table></div>\n");
}

fn fit_params_table(h: &mut String, rows: &[FitParam]) {
    if rows.is_empty() {
        return;
    }
    let priors = rows
        .iter()
        .any(|r| r.prior_sigma.is_some() || r.estimated.is_some());
    h.push_str("<div><h3>What the data pinned: the fit's parameters</h3>\n<p class=\"note\">σ is the posterior standard deviation from the fit's final Jacobian");
    h.push_str(if priors {
        "; a parameter whose σ is not well below its prior's (under half of it) stays at its prior: the data did not pin it. \
         A fixed one is not fitted at all: the model holds it."
    } else {
        "; a huge or missing σ is a direction the data left unconstrained."
    });
    h.push_str("</p>\n<table>\n<tr><th>parameter</th><th>value</th><th>σ</th>");
    if priors {
        h.push_str("<th>prior σ</th><th>status</th><th class=\"text\">why</th>");
    }
    unit_rows(h, rows, |r| {
        let mut cells = format!(
            "<td class=\"num\">{}</td><td class=\"num\">{}</td>",
            num(r.value),
            r.sigma.map_or("—".to_string(), num)
        );
        if priors {
            let _ = write!(
                cells,
                "<td class=\"num\">{}</td><td>{}</td><td class=\"text\">{}</td>",
                r.prior_sigma.map_or("—".to_string(), num),
                match (r.estimated, r.sigma) {
                    (Some(true), _) => "estimated",
                    (Some(false), Some(_)) => "at its prior",
                    (Some(false), None) => "fixed",
                    (None, _) => "—",
                },
                escape(&r.why)
            );
        }
        (&r.name, cells, &r.unit)
    });
}

/// The end of a parameter table: its last header cell, the unit; each
/// row's name, other cells (`<td>`s) and unit; the closing tags.
fn unit_rows<R>(h: &mut String, rows: &[R], row: impl Fn(&R) -> (&str, String, &str)) {
    h.push_str("<th>unit</th></tr>\n");
    for r in rows {
        let (name, cells, unit) = row(r);
        let _ = writeln!(
            h,
            "<tr><td>{}</td>{cells}<td>{}</td></tr>",
            escape(name),
            escape(unit)
        );
    }
    h.push_str("</table></div>\n");
}

fn metrics_table(h: &mut String, rows: &[MetricRow], unit: &str) {
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        h,
        "<div><h3>Magnitude error [{}]</h3>\n<table>\n<tr><th>samples</th><th>RMSE</th><th>STD</th><th>MEAN</th><th>n</th></tr>",
        escape(unit)
    );
    for r in rows {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>",
            escape(&r.label),
            num(r.rmse),
            num(r.std),
            num(r.mean),
            r.n
        );
    }
    h.push_str("</table></div>\n");
}

fn params_table(h: &mut String, rows: &[ParamRow]) {
    if rows.is_empty() {
        return;
    }
    let truth = rows.iter().any(|r| r.truth.is_some());
    h.push_str(
        "<div><h3>Calibration parameters</h3>\n<table>\n<tr><th>parameter</th><th>estimate</th>",
    );
    if truth {
        h.push_str("<th>truth</th><th>estimate − truth</th>");
    }
    unit_rows(h, rows, |r| {
        let mut cells = format!("<td class=\"num\">{}</td>", num(r.estimate));
        if truth {
            let (t, d) = r.truth.map_or(("—".to_string(), "—".to_string()), |t| {
                (num(t), num(r.estimate - t))
            });
            let _ = write!(
                cells,
                "<td class=\"num\">{t}</td><td class=\"num\">{d}</td>"
            );
        }
        (&r.name, cells, &r.unit)
    });
}

/// The `width` attribute of an SVG document's root element, in pixels.
fn svg_width(svg: &str) -> Option<u32> {
    let head = &svg[..svg.find('>')?];
    let at = head.find(" width=\"")? + " width=\"".len();
    head[at..].split('"').next()?.parse().ok()
}

/// Count of non-finite values among the drawn series of a run.
fn non_finite(run: &RunData) -> usize {
    let bad = |v: &f64| !v.is_finite();
    let bad3 = |v: &[f64; 3]| v.iter().any(|x| !x.is_finite());
    run.t_s.iter().filter(|v| bad(v)).count()
        + run.f_ref.iter().filter(|v| bad(v)).count()
        + run.err.iter().filter(|v| bad(v)).count()
        + run.heading_deg.iter().filter(|v| bad(v)).count()
        + run.true_heading_deg.iter().filter(|v| bad(v)).count()
        + run.lat_deg.iter().filter(|v| bad(v)).count()
        + run.lon_deg.iter().filter(|v| bad(v)).count()
        + run.raw.iter().filter(|v| bad3(v)).count()
        + run.model_ned.iter().filter(|v| bad3(v)).count()
        + run.calibrated.iter().filter(|v| bad3(v)).count()
        + run.truth.iter().filter(|v| bad3(v)).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_parameter_held_at_its_prior_says_so() {
        let rows = [FitParam {
            name: "W_zz".into(),
            value: 1.0,
            sigma: Some(0.25),
            prior_sigma: Some(0.25),
            estimated: Some(false),
            why: "level <drive>".into(),
            unit: String::new(),
        }];
        let mut h = String::new();
        fit_params_table(&mut h, &rows);
        let (_, table) = h.split_once("<table>\n").unwrap();
        assert_eq!(
            table,
            "<tr><th>parameter</th><th>value</th><th>σ</th><th>prior σ</th><th>status</th><th class=\"text\">why</th><th>unit</th></tr>\n\
             <tr><td>W_zz</td><td class=\"num\">1.000</td><td class=\"num\">0.2500</td>\
             <td class=\"num\">0.2500</td><td>at its prior</td><td class=\"text\">level &lt;drive&gt;</td><td></td></tr>\n\
             </table></div>\n"
        );
    }

    #[test]
    fn numbers_have_four_significant_digits() {
        assert_eq!(num(0.0033), "0.003300");
        assert_eq!(num(2.21e-5), "2.210e-5");
        assert_eq!(num(0.5213), "0.5213");
        assert_eq!(num(1234.4), "1234");
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(num(-0.25), "-0.2500");
    }

    #[test]
    fn escapes_markup() {
        assert_eq!(
            escape("<a href=\"x\">&'"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;"
        );
    }

    #[test]
    fn slugs_are_anchors() {
        assert_eq!(slug("Route test (sim.)"), "route-test-sim");
    }
}
