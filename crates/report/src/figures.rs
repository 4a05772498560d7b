//! The figures, drawn with plotters' SVG backend. Each figure is a function
//! of one run; what it needs is checked first and, when absent, the figure is
//! skipped with the reason shown in the page.

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::data::RunData;
use crate::decimate::{envelope, grid, padded_range};
use crate::drive::Made;
use crate::level::wrap180;
use crate::ReportError;

/// One figure of a run: drawn, or skipped with the reason.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Stable identifier, e.g. `"model-field"` (the page's anchors use it).
    pub id: &'static str,
    /// Short title, e.g. "Model field along the route".
    pub title: String,
    /// The paper figure it reproduces, e.g. `"Fig. 4"`.
    pub paper: Option<&'static str>,
    /// What the figure shows and how to read it.
    pub caption: String,
    /// The SVG document, or why the figure is not drawn.
    pub content: FigureContent,
}

/// A figure's body.
#[derive(Debug, Clone, PartialEq)]
pub enum FigureContent {
    /// An SVG document (`<svg ...>...</svg>`) made by plotters.
    Svg(String),
    /// Not drawn: the data it needs is absent; the text says which.
    Skipped(String),
}

pub(crate) type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
/// A per-sample value, by sample index.
type ValueAt<'d> = Box<dyn Fn(usize) -> f64 + 'd>;
pub(crate) type Chart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, Ticked>>;

/// A drawing failure, as text (plotters' error types are generic over the backend).
pub(crate) struct Draw(String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for Draw {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        Draw(e.to_string())
    }
}

const FONT: &str = "sans-serif";
/// plotters' SVG backend writes `size / 1.24` as the font size: 14 px and 16 px.
pub(crate) const LABEL_PT: f64 = 17.36;
const TITLE_PT: f64 = 19.84;
/// Width of the wide figures in SVG pixels; the page scales them to fit.
pub(crate) const WIDE: u32 = 1200;
pub(crate) const LEGEND_ROW: u32 = 26;
/// Most section windows Fig. 6 and 7 draw (the page stays a page).
const MAX_WINDOWS: usize = 8;
pub(crate) const Y_LABEL_AREA: u32 = 84;

pub(crate) const BLUE: RGBColor = RGBColor(0x1F, 0x77, 0xB4);
pub(crate) const ORANGE: RGBColor = RGBColor(0xE8, 0x7A, 0x1B);
const GREEN: RGBColor = RGBColor(0x2C, 0xA0, 0x2C);
pub(crate) const RED: RGBColor = RGBColor(0xD6, 0x27, 0x28);
const PURPLE: RGBColor = RGBColor(0x94, 0x67, 0xBD);
pub(crate) const INK: RGBColor = RGBColor(0x22, 0x22, 0x22);
pub(crate) const GREY: RGBColor = RGBColor(0x99, 0x99, 0x99);
pub(crate) const GRID_BOLD: RGBColor = RGBColor(0xDD, 0xDD, 0xDD);
pub(crate) const BAND: RGBColor = RGBColor(0xFF, 0xE9, 0xA8);
const COMPONENTS: [RGBColor; 3] = [BLUE, ORANGE, GREEN];
const CYCLE: [RGBColor; 6] = [BLUE, ORANGE, GREEN, RED, PURPLE, GREY];

/// All figures of one run, in page order. `unit` is the field unit label.
pub fn figures(run: &RunData, unit: &str) -> Result<Vec<Figure>, ReportError> {
    run.validate()?;
    type Maker = fn(&RunData, &str) -> Made;
    /// A figure whose caption is fixed (see `describe`).
    macro_rules! fixed {
        ($f:ident) => {
            |r: &RunData, u: &str| -> Made { $f(r, u).map(|x| x.map(|svg| (svg, String::new()))) }
        };
    }
    let table: [(&'static str, Option<&'static str>, Maker); 12] = [
        ("model-field", Some("Fig. 4"), fixed!(model_field)),
        ("raw-field", Some("Fig. 5"), fixed!(raw_field)),
        (
            "section-magnitude",
            Some("Fig. 6"),
            fixed!(section_magnitude),
        ),
        ("section-error", Some("Fig. 7"), fixed!(section_error)),
        ("xy-circle", Some("Fig. 8a"), fixed!(xy_circle)),
        ("level-circle", None, crate::drive::level_circle),
        ("cloud", Some("Fig. 8b, 8c"), fixed!(cloud)),
        ("heading", Some("Fig. 9"), fixed!(heading)),
        ("heading-course", None, crate::drive::heading_course),
        ("track", None, fixed!(track)),
        ("convergence", None, fixed!(convergence)),
        ("truth-error", None, fixed!(truth_error)),
    ];
    table
        .into_iter()
        .map(|(id, paper, make)| {
            let (title, mut caption) = describe(id, run, unit);
            let content = if run.is_empty() {
                FigureContent::Skipped("the run has no samples".into())
            } else {
                match make(run, unit) {
                    Ok(Ok((svg, made_caption))) => {
                        if !made_caption.is_empty() {
                            caption = made_caption;
                        }
                        FigureContent::Svg(svg)
                    }
                    Ok(Err(reason)) => FigureContent::Skipped(reason),
                    Err(Draw(message)) => {
                        return Err(ReportError::Draw {
                            run: run.name.clone(),
                            figure: id,
                            message,
                        })
                    }
                }
            };
            Ok(Figure {
                id,
                title,
                paper,
                caption,
                content,
            })
        })
        .collect()
}

fn describe(id: &str, run: &RunData, unit: &str) -> (String, String) {
    let whole = run.section_labels.is_empty() || run.section.is_empty();
    let (title, caption) = match id {
        "model-field" => ("Model field along the run", format!(
            "The reference field the model predicts at each GPS fix, in the local NED frame: north, east and down components and the intensity F, in {unit}. \
             Over a short route it barely changes; over a long one it does, which is why a model and not a constant is used.")),
        "raw-field" => ("Raw field", format!(
            "The magnetometer as recorded (sensor frame), components and magnitude |m| in {unit}, with the reference F for comparison.{}",
            if whole { "" } else { " Shaded bands are the labelled sections (e.g. distortion under power lines)." })),
        "section-magnitude" => ("Magnitude around each section", if whole {
            "No section labels: the whole run. Raw |m|, reference F and calibrated |m_cal|; calibrated should lie on the reference.".to_string()
        } else {
            format!("A window around each labelled section (the section shaded, half its length shown each side{}): raw |m|, reference F and calibrated |m_cal|. Calibrated should lie on the reference.",
                if run.section_labels.len() > MAX_WINDOWS { format!("; the first {MAX_WINDOWS} sections only") } else { String::new() })
        }),
        "section-error" => ("Magnitude error per section", format!(
            "Signed error |m_cal| − F in {unit} over the same windows; the black line is 0. {}",
            "A small magnitude error alone does not prove the direction (and so the heading) is right: see the heading and truth figures.")),
        "xy-circle" => ("Calibrated X against Y (sensor frame)", format!("{}{}", match run.level_span {
            Some([a, b]) => format!("Samples {a} to {b} (sensor level, Z down). A calibrated level sensor turned about Z draws a circle centred on 0 of radius H, the horizontal intensity (black, when the model field is known); raw points in orange for contrast. Equal scales on both axes."),
            None => "All samples. A calibrated level sensor turned about Z draws a circle centred on 0 of radius H, the horizontal intensity (black, when the model field is known); raw points in orange. Equal scales on both axes.".to_string(),
        }, if run.gravity.is_empty() { "" } else {
            " This sensor-frame view assumes the sensor's Z axis vertical; the levelled figure next uses the accelerometer instead, and is the one to judge a tilted sensor by."
        })),
        "level-circle" => ("Calibrated field, levelled", String::new()),
        "heading-course" => ("Heading against GPS course", String::new()),
        "cloud" => ("3-D cloud before and after", format!(
            "The field vectors in the sensor frame, projected on its XY, XZ and YZ planes, raw (top) and calibrated (bottom). Calibrated points should lie on a sphere of radius F centred on 0, whose outline is drawn in black (mean F). Equal scales, in {unit}.")),
        "heading" => ("Heading over time", format!("Heading from the calibrated field (degrees clockwise from north, as the caller computed it{}), beside the true heading and GPS course where known; {}",
            match &run.mount {
                Some(m) => format!("; the vehicle's heading, through the estimated mount: roll {:.1}°, pitch {:.1}°, yaw {:.1}°", m.roll_pitch_yaw_deg[0], m.roll_pitch_yaw_deg[1], m.roll_pitch_yaw_deg[2]),
                None => String::new(),
            },
            if run.true_heading_deg.is_empty() && !run.gps_course_deg.is_empty() {
                "the difference against the course is the next figure, unwrapped, over the rows the verdict scores."
            } else {
                "the lower panel is the difference, wrapped to ±180°."
            })),
        "track" => ("Track coloured by error", format!(
            "Latitude against longitude (equal ground scale), each point coloured by |error| in {unit}; the scale tops out at the 99th percentile so one spike does not wash out the rest. Grey: the path; the circle marks the start.{}{}",
            if whole { "" } else { " Yellow bands: the labelled sections, named at their start and scored apart in the magnitude table." },
            if run.disturbed.iter().any(|&d| d) { " Red rings: rows the fit flagged as disturbed and scored apart (they are left out of the magnitude and heading checks)." } else { "" })),
        "convergence" => ("PSO convergence", "Best fitness (| |m_cal| − F |, log scale) after each iteration, for a few samples or windows. A curve that flattens early has converged; one still falling at the last iteration wanted more iterations.".to_string()),
        "truth-error" => ("Component error against the truth", format!(
            "Calibrated minus true field, per sensor axis, in {unit} (simulation only). This is the error the magnitude cannot show: per-sample fitting can match |m| to F while the direction is off.")),
        _ => ("", String::new()),
    };
    (title.to_string(), caption)
}

// ---------------------------------------------------------------- helpers

/// Renders into a string, `width` by `height` SVG pixels.
pub(crate) fn svg(
    width: u32,
    height: u32,
    draw: impl FnOnce(&Area) -> Result<(), Draw>,
) -> Result<String, Draw> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    Ok(buf)
}

pub(crate) fn label_font() -> TextStyle<'static> {
    (FONT, LABEL_PT).into_font().color(&INK)
}

fn title_font() -> TextStyle<'static> {
    (FONT, TITLE_PT)
        .into_font()
        .style(FontStyle::Bold)
        .color(&INK)
}

/// A rough text width in pixels for the naive SVG layout (no font metrics).
fn text_width(s: &str) -> u32 {
    (s.chars().count() as f64 * LABEL_PT / 1.24 * 0.56).ceil() as u32
}

/// A legend item: label and colour; `dot` draws a marker instead of a line.
pub(crate) struct Key {
    label: String,
    color: RGBColor,
    dot: bool,
}

pub(crate) fn key(label: impl Into<String>, color: RGBColor) -> Key {
    Key {
        label: label.into(),
        color,
        dot: false,
    }
}

pub(crate) fn dot_key(label: impl Into<String>, color: RGBColor) -> Key {
    Key {
        label: label.into(),
        color,
        dot: true,
    }
}

/// Rows a legend needs across `width` pixels.
pub(crate) fn legend_rows(keys: &[Key], width: u32) -> u32 {
    let mut rows = 1;
    let mut x = Y_LABEL_AREA;
    for k in keys {
        let w = 30 + text_width(&k.label) + 24;
        if x + w > width && x > Y_LABEL_AREA {
            rows += 1;
            x = Y_LABEL_AREA;
        }
        x += w;
    }
    rows
}

/// Draws a legend in its own strip (never over the data), left-aligned with
/// the plot areas; returns the area below it.
pub(crate) fn legend<'a>(area: &Area<'a>, keys: &[Key]) -> Result<Area<'a>, Draw> {
    if keys.is_empty() {
        return Ok(area.clone());
    }
    let (width, _) = area.dim_in_pixel();
    let rows = legend_rows(keys, width);
    let (strip, rest) = area.split_vertically(rows * LEGEND_ROW + 4);
    let (mut x, mut y) = (Y_LABEL_AREA as i32, (LEGEND_ROW / 2 + 2) as i32);
    for k in keys {
        let w = (30 + text_width(&k.label) + 24) as i32;
        if x + w > width as i32 && x > Y_LABEL_AREA as i32 {
            x = Y_LABEL_AREA as i32;
            y += LEGEND_ROW as i32;
        }
        if k.dot {
            strip.draw(&Circle::new((x + 11, y), 4, k.color.filled()))?;
        } else {
            strip.draw(&PathElement::new(
                vec![(x, y), (x + 22, y)],
                k.color.stroke_width(3),
            ))?;
        }
        strip.draw(&Text::new(
            k.label.clone(),
            (x + 30, y),
            label_font().pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
        x += w;
    }
    Ok(rest)
}

/// Panel title in a strip above the panel; returns the rest.
pub(crate) fn titled<'a>(area: &Area<'a>, title: &str) -> Result<Area<'a>, Draw> {
    let (strip, rest) = area.split_vertically(28);
    strip.draw(&Text::new(
        title.to_string(),
        (Y_LABEL_AREA as i32, 16),
        title_font().pos(Pos::new(HPos::Left, VPos::Center)),
    ))?;
    Ok(rest)
}

/// A Cartesian chart with the report's margins and mesh.
pub(crate) fn chart<'a, 'b>(
    area: &'a Area<'b>,
    x: (f64, f64),
    y: (f64, f64),
    x_desc: Option<&str>,
    y_desc: &str,
    y_keys: Option<Vec<f64>>,
) -> Result<Chart<'a, 'b>, Draw> {
    use plotters::coord::ranged1d::Ranged;
    // About one x label per 80 pixels, so narrow panels do not crowd.
    let x_labels = (area.dim_in_pixel().0 as usize / 80).clamp(3, 10);
    let x_keys = RangedCoordf64::from(x.0..x.1).key_points(x_labels);
    let y_keys = y_keys.unwrap_or_else(|| RangedCoordf64::from(y.0..y.1).key_points(5));
    let (fx, fy) = (tick_format(&x_keys), tick_format(&y_keys));
    let mut c = ChartBuilder::on(area)
        .margin_top(6)
        .margin_right(34)
        .margin_bottom(4)
        .margin_left(4)
        .x_label_area_size(if x_desc.is_some() { 46 } else { 26 })
        .y_label_area_size(Y_LABEL_AREA - 4)
        .build_cartesian_2d(
            x.0..x.1,
            Ticked {
                inner: (y.0..y.1).into(),
                keys: y_keys,
            },
        )?;
    let mut mesh = c.configure_mesh();
    mesh.label_style(label_font())
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .axis_desc_style(label_font())
        .light_line_style(TRANSPARENT)
        .bold_line_style(GRID_BOLD)
        .axis_style(GREY)
        .x_labels(x_labels)
        .y_labels(5)
        .y_desc(y_desc);
    if let Some(d) = x_desc {
        mesh.x_desc(d);
    }
    mesh.draw()?;
    Ok(c)
}

/// A linear f64 axis with ticks where the caller wants them (e.g. every 90
/// degrees of heading), which plotters' own 1-2-5 steps cannot give.
pub(crate) struct Ticked {
    inner: RangedCoordf64,
    keys: Vec<f64>,
}

impl plotters::coord::ranged1d::Ranged for Ticked {
    type ValueType = f64;
    // Labels always come from `tick_format`; this only satisfies the mesh.
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<Hint: plotters::coord::ranged1d::KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.keys.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
}

/// Tick labels with the decimals the tick step needs, the same for every
/// tick, and no "-0".
fn tick_format(keys: &[f64]) -> impl Fn(&f64) -> String {
    let step = keys
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let decimals = if step.is_finite() && step > 0.0 {
        (-step.log10() - 1e-9).ceil().max(0.0) as usize
    } else {
        3
    };
    move |v: &f64| {
        let s = format!("{v:.decimals$}");
        if s.trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
        {
            s.trim_start_matches('-').to_string()
        } else {
            s
        }
    }
}

/// Plot-area pixel size a chart on `area` will have (built once to measure).
pub(crate) fn plot_dims(area: &Area, x_desc: bool) -> Result<(u32, u32), Draw> {
    let c = ChartBuilder::on(area)
        .margin_top(6)
        .margin_right(34)
        .margin_bottom(4)
        .margin_left(4)
        .x_label_area_size(if x_desc { 46 } else { 26 })
        .y_label_area_size(Y_LABEL_AREA - 4)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
    Ok(c.plotting_area().dim_in_pixel())
}

/// Widens one of the ranges so that a unit is the same length on both axes;
/// `x_scale` is the ground length of one x unit relative to a y unit
/// (cos(latitude) for longitude against latitude, 1 otherwise).
pub(crate) fn equal_aspect(
    x: (f64, f64),
    y: (f64, f64),
    x_scale: f64,
    (pw, ph): (u32, u32),
) -> ((f64, f64), (f64, f64)) {
    let per_px_x = (x.1 - x.0) * x_scale / f64::from(pw.max(1));
    let per_px_y = (y.1 - y.0) / f64::from(ph.max(1));
    if per_px_x > per_px_y {
        let half = per_px_x * f64::from(ph) / 2.0;
        let mid = (y.0 + y.1) / 2.0;
        (x, (mid - half, mid + half))
    } else {
        let half = per_px_y * f64::from(pw) / x_scale / 2.0;
        let mid = (x.0 + x.1) / 2.0;
        ((mid - half, mid + half), y)
    }
}

/// A line of a time panel: the value of sample `i`.
pub(crate) struct Line<'d> {
    color: RGBColor,
    width: u32,
    y: ValueAt<'d>,
}

pub(crate) fn line<'d>(color: RGBColor, width: u32, y: impl Fn(usize) -> f64 + 'd) -> Line<'d> {
    Line {
        color,
        width,
        y: Box::new(y),
    }
}

/// Draws lines over samples `span` (half-open) against `t_s`, decimated to
/// the panel's pixel columns, with shaded `bands` `(t_start, t_end, label)`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn time_panel(
    area: &Area,
    t: &[f64],
    span: (usize, usize),
    lines: &[Line],
    y_desc: &str,
    x_desc: Option<&str>,
    bands: &[(f64, f64, String)],
    zero_line: bool,
) -> Result<(), Draw> {
    let (a, b) = span;
    let x = padded_range(t[a..b].iter().copied(), 0.0);
    let mut y = padded_range(
        lines
            .iter()
            .flat_map(|l| (a..b).map(|i| (l.y)(i)))
            .chain(zero_line.then_some(0.0)),
        0.08,
    );
    if zero_line {
        y = (y.0.min(0.0), y.1.max(0.0));
    }
    let mut c = chart(area, x, y, x_desc, y_desc, None)?;
    let visible: Vec<_> = bands
        .iter()
        .filter(|(s, e, _)| *e >= x.0 && *s <= x.1)
        .collect();
    c.draw_series(visible.iter().map(|(s, e, _)| {
        Rectangle::new(
            [(s.max(x.0), y.0), (e.min(x.1), y.1)],
            BAND.mix(0.55).filled(),
        )
    }))?;
    c.draw_series(visible.iter().map(|(s, _, label)| {
        Text::new(
            label.clone(),
            (s.max(x.0), y.1),
            label_font().pos(Pos::new(HPos::Left, VPos::Top)),
        )
    }))?;
    if zero_line {
        c.draw_series(LineSeries::new(
            [(x.0, 0.0), (x.1, 0.0)],
            INK.stroke_width(1),
        ))?;
    }
    let columns = c.plotting_area().dim_in_pixel().0 as usize;
    for l in lines {
        for seg in envelope((a..b).map(|i| (t[i], (l.y)(i))), x, columns, |_, _| false) {
            c.draw_series(LineSeries::new(seg, l.color.stroke_width(l.width)))?;
        }
    }
    Ok(())
}

fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Shaded section bands in time, one per labelled section.
pub(crate) fn bands(run: &RunData) -> Vec<(f64, f64, String)> {
    run.section_spans()
        .into_iter()
        .map(|(label, a, b)| (run.t_s[a], run.t_s[b], label))
        .collect()
}

/// Sample windows around each section (half the section's length each side,
/// at least 10 samples), or the whole run when there are none.
fn windows(run: &RunData) -> Vec<(String, usize, usize)> {
    let n = run.len();
    let spans = run.section_spans();
    if spans.is_empty() {
        return vec![("whole run".to_string(), 0, n)];
    }
    spans
        .into_iter()
        .take(MAX_WINDOWS)
        .map(|(label, a, b)| {
            let pad = ((b - a) / 2).max(10);
            (label, a.saturating_sub(pad), (b + 1 + pad).min(n))
        })
        .collect()
}

pub(crate) fn missing(what: &str) -> Result<Result<String, String>, Draw> {
    Ok(Err(what.to_string()))
}

/// A grid of per-window panels, two per row, with a shared legend.
fn window_grid(
    run: &RunData,
    keys: Vec<Key>,
    y_desc: &str,
    zero_line: bool,
    lines: &[Line],
) -> Result<String, Draw> {
    let wins = windows(run);
    let cols = wins.len().min(2) as u32;
    let rows = wins.len().div_ceil(2) as u32;
    let panel_h = 300;
    let legend_h = legend_rows(&keys, WIDE) * LEGEND_ROW + 4;
    let bands = bands(run);
    svg(WIDE, legend_h + rows * panel_h, |root| {
        let body = legend(root, &keys)?;
        let panels = body.split_evenly((rows as usize, cols as usize));
        for ((label, a, b), p) in wins.iter().zip(panels.iter()) {
            let p = titled(p, label)?;
            time_panel(
                &p,
                &run.t_s,
                (*a, *b),
                lines,
                y_desc,
                Some("time [s]"),
                &bands,
                zero_line,
            )?;
        }
        Ok(())
    })
}

// ---------------------------------------------------------------- figures

fn model_field(run: &RunData, unit: &str) -> Result<Result<String, String>, Draw> {
    if run.model_ned.is_empty() {
        return missing("no model field components (model_ned) in the data: the reference was not a field model");
    }
    let n = run.len();
    let names = ["north X", "east Y", "down Z"];
    let panel_h = 170;
    let svg = svg(WIDE, 4 * panel_h + 28, |root| {
        let panels = root.split_evenly((4, 1));
        for (k, p) in panels.iter().enumerate() {
            let last = k == 3;
            let l = if last {
                line(INK, 2, |i| norm(&run.model_ned[i]))
            } else {
                line(COMPONENTS[k], 2, move |i| run.model_ned[i][k])
            };
            let desc = if last {
                format!("F [{unit}]")
            } else {
                format!("{} [{unit}]", names[k])
            };
            time_panel(
                p,
                &run.t_s,
                (0, n),
                &[l],
                &desc,
                last.then_some("time [s]"),
                &[],
                false,
            )?;
        }
        Ok(())
    })?;
    Ok(Ok(svg))
}

fn raw_field(run: &RunData, unit: &str) -> Result<Result<String, String>, Draw> {
    let n = run.len();
    let mut keys = vec![
        key("raw x", BLUE),
        key("raw y", ORANGE),
        key("raw z", GREEN),
        key("raw |m|", RED),
    ];
    if !run.f_ref.is_empty() {
        keys.push(key("reference F", INK));
    }
    let bands = bands(run);
    let panel_h = 170;
    let legend_h = legend_rows(&keys, WIDE) * LEGEND_ROW + 4;
    let svg = svg(WIDE, legend_h + 4 * panel_h + 28, |root| {
        let body = legend(root, &keys)?;
        let panels = body.split_evenly((4, 1));
        for (k, p) in panels.iter().enumerate().take(3) {
            let l = line(COMPONENTS[k], 1, move |i| run.raw[i][k]);
            time_panel(
                p,
                &run.t_s,
                (0, n),
                &[l],
                &format!("{} [{unit}]", ["x", "y", "z"][k]),
                None,
                &bands,
                false,
            )?;
        }
        let mut ls = vec![line(RED, 1, |i| norm(&run.raw[i]))];
        if !run.f_ref.is_empty() {
            ls.push(line(INK, 2, |i| run.f_ref[i]));
        }
        time_panel(
            &panels[3],
            &run.t_s,
            (0, n),
            &ls,
            &format!("|m| [{unit}]"),
            Some("time [s]"),
            &bands,
            false,
        )?;
        Ok(())
    })?;
    Ok(Ok(svg))
}

fn section_magnitude(run: &RunData, unit: &str) -> Result<Result<String, String>, Draw> {
    if run.calibrated.is_empty() || run.f_ref.is_empty() {
        return missing("needs the calibrated field and the reference magnitude F_ref");
    }
    let keys = vec![
        key("raw |m|", RED),
        key("reference F", INK),
        key("calibrated |m_cal|", BLUE),
    ];
    let lines = [
        line(RED, 1, |i| norm(&run.raw[i])),
        line(INK, 2, |i| run.f_ref[i]),
        line(BLUE, 2, |i| norm(&run.calibrated[i])),
    ];
    let svg = window_grid(run, keys, &format!("magnitude [{unit}]"), false, &lines)?;
    Ok(Ok(svg))
}

fn section_error(run: &RunData, unit: &str) -> Result<Result<String, String>, Draw> {
    if run.err.is_empty() {
        return missing("needs the per-sample error err = |m_cal| − F_ref");
    }
    let keys = vec![key("error |m_cal| − F", BLUE)];
    let lines = [line(BLUE, 1, |i| run.err[i])];
    let svg = window_grid(run, keys, &format!("error [{unit}]"), true, &lines)?;
    Ok(Ok(svg))
}

/// A square scatter panel with equal scales: `layers` of points (decimated
/// per 2-pixel cell), reference circles `(radius, colour)` centred on 0.
#[allow(clippy::too_many_arguments)]
fn scatter_panel(
    area: &Area,
    layers: &[(Vec<(f64, f64)>, RGBColor)],
    range: (f64, f64),
    circles: &[f64],
    x_desc: &str,
    y_desc: &str,
    max_dots: usize,
) -> Result<(), Draw> {
    let dims = plot_dims(area, true)?;
    let (x, y) = equal_aspect(range, range, 1.0, dims);
    let mut c = chart(area, x, y, Some(x_desc), y_desc, None)?;
    c.draw_series(LineSeries::new(
        [(x.0, 0.0), (x.1, 0.0)],
        GREY.stroke_width(1),
    ))?;
    c.draw_series(LineSeries::new(
        [(0.0, y.0), (0.0, y.1)],
        GREY.stroke_width(1),
    ))?;
    for &r in circles {
        if r.is_finite() && r > 0.0 {
            let pts = (0..=180).map(|k| {
                let a = k as f64 * std::f64::consts::PI / 90.0;
                (r * a.cos(), r * a.sin())
            });
            c.draw_series(LineSeries::new(pts, INK.stroke_width(2)))?;
        }
    }
    for (pts, color) in layers {
        // Coarsen the cells until the layer has at most `max_dots` points: a
        // dense cloud then reads as a stipple and the file stays small.
        // Coarsening runs on the points already kept, not on every sample.
        let mut kept = grid(pts.iter().map(|p| (p.0, p.1, 0.0)), x, y, dims, 2);
        let mut cell = 2;
        while kept.len() > max_dots && cell < 16 {
            cell += 1;
            kept = grid(kept.into_iter(), x, y, dims, cell);
        }
        c.draw_series(
            kept.into_iter()
                .map(|p| Circle::new((p.0, p.1), 2, color.mix(0.7).filled())),
        )?;
    }
    Ok(())
}

/// Symmetric range about 0 covering every component of `vs` and `extra`.
pub(crate) fn symmetric(vs: &[[f64; 3]], extra: f64) -> (f64, f64) {
    let m = vs
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .fold(extra.abs(), |m, v| m.max(v.abs()));
    let m = if m > 0.0 { m * 1.08 } else { 1.0 };
    (-m, m)
}

pub(crate) fn mean(vs: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = vs
        .filter(|v| v.is_finite())
        .fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}

fn xy_circle(run: &RunData, unit: &str) -> Result<Result<String, String>, Draw> {
    if run.calibrated.is_empty() {
        return missing("needs the calibrated field");
    }
    let [a, b] = run.level_span.unwrap_or([0, run.len()]);
    let h = if run.model_ned.is_empty() {
        f64::NAN
    } else {
        mean(run.model_ned[a..b].iter().map(|v| v[0].hypot(v[1])))
    };
    let raw: Vec<_> = run.raw[a..b].iter().map(|v| (v[0], v[1])).collect();
    let cal: Vec<_> = run.calibrated[a..b].iter().map(|v| (v[0], v[1])).collect();
    let mut keys = vec![dot_key("raw", ORANGE), dot_key("calibrated", BLUE)];
    if h.is_finite() {
        keys.push(key(
            format!("circle of radius H = {}", crate::html::num(h)),
            INK,
        ));
    }
    let size = 640;
    let legend_h = legend_rows(&keys, size) * LEGEND_ROW + 4;
    let horizontal =
        |vs: &[[f64; 3]]| -> Vec<[f64; 3]> { vs.iter().map(|v| [v[0], v[1], 0.0]).collect() };
    let range = symmetric(&horizontal(&run.raw[a..b]), h)
        .max_abs(symmetric(&horizontal(&run.calibrated[a..b]), h));
    let svg = svg(size, size - 40 + legend_h, |root| {
        let body = legend(root, &keys)?;
        scatter_panel(
            &body,
            &[(raw, ORANGE), (cal, BLUE)],
            range,
            &[h],
            &format!("X [{unit}]"),
            &format!("Y [{unit}]"),
            1500,
        )
    })?;
    Ok(Ok(svg))
}

trait MaxAbs {
    fn max_abs(self, other: Self) -> Self;
}

impl MaxAbs for (f64, f64) {
    fn max_abs(self, other: Self) -> Self {
        let m = self.1.max(other.1);
        (-m, m)
    }
}

fn cloud(run: &RunData, unit: &str) -> Result<Result<String, String>, Draw> {
    if run.calibrated.is_empty() {
        return missing("needs the calibrated field");
    }
    let f = if run.f_ref.is_empty() {
        f64::NAN
    } else {
        mean(run.f_ref.iter().copied())
    };
    let planes = [(0, 1, "X", "Y"), (0, 2, "X", "Z"), (1, 2, "Y", "Z")];
    let raw_range = symmetric(&run.raw, f);
    let cal_range = symmetric(&run.calibrated, f);
    let mut keys = vec![
        dot_key("raw (top row)", ORANGE),
        dot_key("calibrated (bottom row)", BLUE),
    ];
    if f.is_finite() {
        keys.push(key(
            format!("sphere outline, radius mean F = {}", crate::html::num(f)),
            INK,
        ));
    }
    let cell = WIDE / 3;
    let legend_h = legend_rows(&keys, WIDE) * LEGEND_ROW + 4;
    let svg = svg(WIDE, legend_h + 2 * (cell + 24), |root| {
        let body = legend(root, &keys)?;
        let panels = body.split_evenly((2, 3));
        for (row, (vs, color, range, name)) in [
            (&run.raw, ORANGE, raw_range, "raw"),
            (&run.calibrated, BLUE, cal_range, "calibrated"),
        ]
        .into_iter()
        .enumerate()
        {
            for (k, &(i, j, xi, yj)) in planes.iter().enumerate() {
                let p = titled(&panels[row * 3 + k], &format!("{name}: {xi}{yj}"))?;
                let pts: Vec<_> = vs.iter().map(|v| (v[i], v[j])).collect();
                scatter_panel(
                    &p,
                    &[(pts, color)],
                    range,
                    &[f],
                    &format!("{xi} [{unit}]"),
                    &format!("{yj} [{unit}]"),
                    600,
                )?;
            }
        }
        Ok(())
    })?;
    Ok(Ok(svg))
}

fn heading(run: &RunData, _unit: &str) -> Result<Result<String, String>, Draw> {
    if run.heading_deg.is_empty() {
        return missing("needs the heading from the calibrated field (heading_deg)");
    }
    let n = run.len();
    let t = &run.t_s;
    let has_true = !run.true_heading_deg.is_empty();
    let has_gps = !run.gps_course_deg.is_empty();
    let mut keys = vec![key("heading from calibrated field", BLUE)];
    if has_true {
        keys.push(key("true heading", INK));
    }
    if has_gps {
        keys.push(key("GPS course", ORANGE));
    }
    // Against GPS course alone the difference is the heading-course figure.
    let reference: Option<(&str, ValueAt)> = if has_true {
        Some(("true heading", Box::new(|i| run.true_heading_deg[i])))
    } else {
        None
    };
    let panel_h = 300;
    let lower_h = if reference.is_some() { 220 } else { 0 };
    let legend_h = legend_rows(&keys, WIDE) * LEGEND_ROW + 4;
    let bands = bands(run);
    let wraps = |a: f64, b: f64| (a - b).abs() > 180.0;
    let svg =
        svg(WIDE, legend_h + panel_h + lower_h, |root| {
            let body = legend(root, &keys)?;
            let (upper, lower) = body.split_vertically(panel_h);
            let x = padded_range(t.iter().copied(), 0.0);
            let mut c = chart(
                &upper,
                x,
                (0.0, 360.0),
                reference.is_none().then_some("time [s]"),
                "heading [deg]",
                Some(vec![0.0, 90.0, 180.0, 270.0, 360.0]),
            )?;
            c.draw_series(bands.iter().map(|(s, e, _)| {
                Rectangle::new([(*s, 0.0), (*e, 360.0)], BAND.mix(0.55).filled())
            }))?;
            let columns = c.plotting_area().dim_in_pixel().0 as usize;
            let mut series: Vec<(RGBColor, u32, ValueAt)> = Vec::new();
            if has_gps {
                series.push((
                    ORANGE,
                    2,
                    Box::new(|i| run.gps_course_deg[i].map_or(f64::NAN, |d| d.rem_euclid(360.0))),
                ));
            }
            if has_true {
                series.push((
                    INK,
                    2,
                    Box::new(|i| run.true_heading_deg[i].rem_euclid(360.0)),
                ));
            }
            series.push((BLUE, 1, Box::new(|i| run.heading_deg[i].rem_euclid(360.0))));
            for (color, w, f) in &series {
                for seg in envelope((0..n).map(|i| (t[i], f(i))), x, columns, wraps) {
                    c.draw_series(LineSeries::new(seg, color.stroke_width(*w)))?;
                }
            }
            if let Some((name, r)) = &reference {
                let d = line(BLUE, 1, |i| wrap180(run.heading_deg[i] - r(i)));
                time_panel(
                    &lower,
                    t,
                    (0, n),
                    &[d],
                    &format!("minus {name} [deg]"),
                    Some("time [s]"),
                    &bands,
                    true,
                )?;
            }
            Ok(())
        })?;
    Ok(Ok(svg))
}

/// The `q` quantile (0..=1) of the finite values.
pub(crate) fn quantile(vs: impl Iterator<Item = f64>, q: f64) -> f64 {
    let mut v: Vec<f64> = vs.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    let k = ((v.len() - 1) as f64 * q).round() as usize;
    let (_, x, _) = v.select_nth_unstable_by(k, f64::total_cmp);
    *x
}

fn track(run: &RunData, unit: &str) -> Result<Result<String, String>, Draw> {
    if run.lat_deg.is_empty() || run.lon_deg.is_empty() {
        return missing("needs GPS latitude and longitude");
    }
    if run.err.is_empty() {
        return missing("needs the per-sample error to colour the track");
    }
    let n = run.len();
    let top = quantile(run.err.iter().map(|e| e.abs()), 0.99);
    let top = if top.is_finite() && top > 0.0 {
        top
    } else {
        1.0
    };
    let cmap = ViridisRGB;
    let colour = |e: f64| cmap.get_color_normalized((e.abs().min(top) / top) as f32, 0.0, 1.0);
    let lat0 = mean(run.lat_deg.iter().copied());
    let x_scale = lat0.to_radians().cos().abs().max(1e-6);
    let (w, h) = (WIDE, 760);
    let svg = svg(w, h, |root| {
        let (main, bar) = root.split_horizontally(w - 150);
        let dims = plot_dims(&main, true)?;
        let x = padded_range(run.lon_deg.iter().copied(), 0.05);
        let y = padded_range(run.lat_deg.iter().copied(), 0.05);
        let (x, y) = equal_aspect(x, y, x_scale, dims);
        let mut c = chart(&main, x, y, Some("longitude [deg]"), "latitude [deg]", None)?;
        // The path, strided to about 3000 vertices (it only guides the eye).
        let stride = (n / 3000).max(1);
        let path: Vec<_> = (0..n)
            .step_by(stride)
            .map(|i| (run.lon_deg[i], run.lat_deg[i]))
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        c.draw_series(LineSeries::new(
            path,
            RGBColor(0xC8, 0xC8, 0xC8).stroke_width(5),
        ))?;
        // The labelled sections, scored apart in the magnitude table: wide
        // bands under the points (the time figures' shading), each stretch
        // named at its start.
        let mut stretches: Vec<(u16, Vec<(f64, f64)>)> = Vec::new();
        let mut prev = None;
        for (i, &s) in run.section.iter().enumerate() {
            let p = (run.lon_deg[i], run.lat_deg[i]);
            let Some(k) = s else {
                prev = None;
                continue;
            };
            if !(p.0.is_finite() && p.1.is_finite()) {
                continue;
            }
            match stretches.last_mut() {
                Some(st) if prev == s => st.1.push(p),
                _ => stretches.push((k, vec![p])),
            }
            prev = s;
        }
        // At most about 200 vertices a stretch, its ends kept: a band only
        // has to show where the section lies.
        c.draw_series(stretches.iter().map(|(_, pts)| {
            let step = (pts.len() / 200).max(1);
            let mut band: Vec<(f64, f64)> = pts.iter().copied().step_by(step).collect();
            if (pts.len() - 1) % step != 0 {
                band.extend(pts.last());
            }
            PathElement::new(band, BAND.stroke_width(14))
        }))?;
        c.draw_series(stretches.iter().map(|(k, pts)| {
            EmptyElement::at(pts[0])
                + Text::new(
                    run.section_labels[usize::from(*k)].clone(),
                    (10, 8),
                    label_font().pos(Pos::new(HPos::Left, VPos::Top)),
                )
        }))?;
        let kept = grid(
            (0..n).map(|i| (run.lon_deg[i], run.lat_deg[i], run.err[i].abs())),
            x,
            y,
            dims,
            3,
        );
        c.draw_series(
            kept.into_iter()
                .map(|p| Circle::new((p.0, p.1), 3, colour(p.2).filled())),
        )?;
        if run.disturbed.iter().any(|&d| d) {
            let flagged = grid(
                (0..n)
                    .filter(|&i| run.disturbed[i])
                    .map(|i| (run.lon_deg[i], run.lat_deg[i], 0.0)),
                x,
                y,
                dims,
                6,
            );
            c.draw_series(
                flagged
                    .into_iter()
                    .map(|p| Circle::new((p.0, p.1), 5, RED.stroke_width(1))),
            )?;
        }
        if let Some(i) = (0..n).find(|&i| run.lon_deg[i].is_finite() && run.lat_deg[i].is_finite())
        {
            let start = EmptyElement::at((run.lon_deg[i], run.lat_deg[i]))
                + Circle::new((0, 0), 8, INK.stroke_width(2))
                + Text::new(
                    "start",
                    (12, -12),
                    label_font().pos(Pos::new(HPos::Left, VPos::Bottom)),
                );
            c.draw_series([start])?;
        }
        // Colour scale: a narrow chart of horizontal bands, 0..top.
        bar.draw(&Text::new(
            format!("|err| [{unit}]"),
            (10, 20),
            label_font().pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
        let bar = bar.margin(40, 60, 0, 10);
        let mut cb = ChartBuilder::on(&bar)
            .y_label_area_size(0)
            .right_y_label_area_size(64)
            .x_label_area_size(0)
            .build_cartesian_2d(0.0..1.0, 0.0..top)?;
        let fmt = {
            use plotters::coord::ranged1d::Ranged;
            tick_format(&RangedCoordf64::from(0.0..top).key_points(10))
        };
        cb.configure_mesh()
            .y_label_formatter(&fmt)
            .disable_x_mesh()
            .disable_y_mesh()
            .disable_x_axis()
            .label_style(label_font())
            .axis_style(GREY)
            .draw()?;
        let steps = 64;
        cb.draw_series((0..steps).map(|k| {
            let lo = top * k as f64 / steps as f64;
            let hi = top * (k + 1) as f64 / steps as f64;
            Rectangle::new([(0.0, lo), (1.0, hi)], colour((lo + hi) / 2.0).filled())
        }))?;
        Ok(())
    })?;
    Ok(Ok(svg))
}

fn convergence(run: &RunData, unit: &str) -> Result<Result<String, String>, Draw> {
    let curves: Vec<_> = run
        .convergence
        .iter()
        .filter(|c| !c.best_fitness.is_empty())
        .collect();
    if curves.is_empty() {
        return missing("no PSO convergence curves recorded (methods without a PSO, or none kept)");
    }
    let positive = || {
        curves
            .iter()
            .flat_map(|c| c.best_fitness.iter().copied())
            .filter(|v| v.is_finite() && *v > 0.0)
    };
    let lo = positive().fold(f64::INFINITY, f64::min);
    let hi = positive().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        return missing(
            "every convergence value is zero or not finite: nothing to show on a log axis",
        );
    }
    let (lo, hi) = (lo / 2.0, if hi > lo { hi * 2.0 } else { lo * 10.0 });
    let iters = curves
        .iter()
        .map(|c| c.best_fitness.len())
        .max()
        .unwrap_or(1);
    let keys: Vec<_> = curves
        .iter()
        .enumerate()
        .map(|(k, c)| key(c.label.clone(), CYCLE[k % CYCLE.len()]))
        .collect();
    let legend_h = legend_rows(&keys, WIDE) * LEGEND_ROW + 4;
    let svg = svg(WIDE, legend_h + 420, |root| {
        let body = legend(root, &keys)?;
        let mut c = ChartBuilder::on(&body)
            .margin_top(6)
            .margin_right(34)
            .margin_left(4)
            .margin_bottom(4)
            .x_label_area_size(46)
            .y_label_area_size(Y_LABEL_AREA - 4)
            .build_cartesian_2d(0.0..(iters.max(2) - 1) as f64, (lo..hi).log_scale())?;
        c.configure_mesh()
            .label_style(label_font())
            .axis_desc_style(label_font())
            .light_line_style(TRANSPARENT)
            .bold_line_style(GRID_BOLD)
            .axis_style(GREY)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .x_desc("iteration")
            .y_desc(format!("best fitness [{unit}]"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()?;
        for (k, curve) in curves.iter().enumerate() {
            let pts = curve
                .best_fitness
                .iter()
                .enumerate()
                .filter(|(_, v)| v.is_finite())
                .map(|(i, &v)| (i as f64, v.max(lo)));
            c.draw_series(LineSeries::new(pts, CYCLE[k % CYCLE.len()].stroke_width(2)))?;
        }
        Ok(())
    })?;
    Ok(Ok(svg))
}

fn truth_error(run: &RunData, unit: &str) -> Result<Result<String, String>, Draw> {
    if run.truth.is_empty() || run.calibrated.is_empty() {
        return missing("needs the true field (simulation truth) and the calibrated field");
    }
    let n = run.len();
    let keys = vec![key("x", BLUE), key("y", ORANGE), key("z", GREEN)];
    let legend_h = legend_rows(&keys, WIDE) * LEGEND_ROW + 4;
    let bands = bands(run);
    let svg = svg(WIDE, legend_h + 340, |root| {
        let body = legend(root, &keys)?;
        let ls: Vec<_> = (0..3)
            .map(|k| {
                line(COMPONENTS[k], 1, move |i| {
                    run.calibrated[i][k] - run.truth[i][k]
                })
            })
            .collect();
        time_panel(
            &body,
            &run.t_s,
            (0, n),
            &ls,
            &format!("calibrated − true [{unit}]"),
            Some("time [s]"),
            &bands,
            true,
        )
    })?;
    Ok(Ok(svg))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_have_the_decimals_of_the_step() {
        assert_eq!(tick_format(&[0.0, 200.0, 400.0])(&200.0), "200");
        assert_eq!(tick_format(&[-0.002, -0.001, 0.0])(&0.001), "0.001");
        assert_eq!(tick_format(&[0.1779, 0.17795, 0.178])(&0.17805), "0.17805");
        assert_eq!(tick_format(&[-0.5, 0.0, 0.5])(&-0.0), "0.0");
    }

    #[test]
    fn equal_aspect_gives_equal_units_per_pixel() {
        let (x, y) = equal_aspect((0.0, 1.0), (0.0, 4.0), 1.0, (200, 400));
        let per_x = (x.1 - x.0) / 200.0;
        let per_y = (y.1 - y.0) / 400.0;
        assert!((per_x - per_y).abs() < 1e-12, "{per_x} vs {per_y}");
    }
}
