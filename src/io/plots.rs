//! SVG plots of a study (plotters), all in one [`style`]: accuracy by order, predicted against
//! actual, sensitivity bars like the paper's Fig. 9, the reliability picture, and heat maps of
//! a response over the workspace (the paper's Fig. 6). Plain data in; each file is drawn into a
//! string and written atomically.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::io::tables::atomic_write_bytes;

/// A response name made safe for a file name.
pub fn file_name(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '-' { c } else { '_' }).collect()
}

fn save(path: &Path, svg: String) -> Result<(), String> {
    atomic_write_bytes(path, svg.as_bytes()).map_err(|e| e.to_string())
}

fn err(e: impl std::fmt::Display) -> String {
    format!("plot: {e}")
}

/// Register the font plotters measures text with, once per process. The SVG names only the
/// family (`font-family="sans-serif"`, rendered by the viewer), but plotters needs the width and
/// height of each text to lay out legends and titles: it takes them from the font registered for
/// that family (its `ab_glyph` feature). DejaVu Sans comes from the `dejavu` crate, so no system
/// font library (fontconfig, freetype) and no system font is needed.
fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // A font that does not parse leaves the family unregistered: drawing text then fails
        // with a plotters font error, which the plot functions return.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, measuring_font());
    });
}

/// DejaVu Sans with its `hhea` ascent set so that ascent - descent = 1.24 em. plotters writes a
/// font size of `size / 1.24` px into the SVG (an em of `size / 1.24` px) while `ab_glyph`
/// scales a font so that ascent - descent spans `size` px; with this height both agree, and a
/// text is measured at the width it is rendered at (as with plotters' font-kit backend, which
/// scales to the em). Only the metrics are used: no glyph is drawn from it. The bytes are
/// leaked once (plotters keeps `'static` font data).
fn measuring_font() -> &'static [u8] {
    let mut b = dejavu::sans::regular().to_vec();
    let be16 = |b: &[u8], at: usize| u16::from_be_bytes([b[at], b[at + 1]]);
    let table = |b: &[u8], tag: &[u8; 4]| -> Option<usize> {
        let n = be16(b, 4) as usize;
        (0..n)
            .map(|i| 12 + 16 * i)
            .find(|&r| &b[r..r + 4] == tag)
            .map(|r| u32::from_be_bytes([b[r + 8], b[r + 9], b[r + 10], b[r + 11]]) as usize)
    };
    if let (Some(head), Some(hhea)) = (table(&b, b"head"), table(&b, b"hhea")) {
        let units_per_em = be16(&b, head + 18) as f64;
        let descender = be16(&b, hhea + 6) as i16;
        let ascender = ((1.24 * units_per_em).round() as i32 + descender as i32) as i16;
        b[hhea + 4..hhea + 6].copy_from_slice(&ascender.to_be_bytes());
    }
    Box::leak(b.into_boxed_slice())
}

/// One look for every study figure: the font family and sizes, and the Okabe-Ito palette
/// (colour-blind safe; Okabe and Ito 2008). The workspace heat maps keep viridis for their
/// values and use the same font and sizes.
pub mod style {
    use plotters::style::RGBColor;

    /// Font family (measured with DejaVu Sans, rendered by the viewer's sans-serif).
    pub const FONT: &str = "sans-serif";
    /// Figure and panel titles, px.
    pub const TITLE: u32 = 20;
    /// Panel titles of multi-panel figures, px.
    pub const PANEL_TITLE: u32 = 16;
    /// Axis descriptions, px.
    pub const AXIS: u32 = 15;
    /// Tick labels, px.
    pub const TICK: u32 = 14;
    /// Legends and notes written on a plot, px.
    pub const LEGEND: u32 = 14;

    /// Okabe-Ito orange.
    pub const ORANGE: RGBColor = RGBColor(230, 159, 0);
    /// Okabe-Ito sky blue.
    pub const SKY_BLUE: RGBColor = RGBColor(86, 180, 233);
    /// Okabe-Ito bluish green.
    pub const GREEN: RGBColor = RGBColor(0, 158, 115);
    /// Okabe-Ito yellow.
    pub const YELLOW: RGBColor = RGBColor(240, 228, 66);
    /// Okabe-Ito blue.
    pub const BLUE: RGBColor = RGBColor(0, 114, 178);
    /// Okabe-Ito vermillion.
    pub const VERMILLION: RGBColor = RGBColor(213, 94, 0);
    /// Okabe-Ito reddish purple.
    pub const PURPLE: RGBColor = RGBColor(204, 121, 167);
    /// Okabe-Ito black.
    pub const BLACK: RGBColor = RGBColor(0, 0, 0);

    /// This study's values.
    pub const OURS: RGBColor = BLUE;
    /// The paper's values.
    pub const PAPER: RGBColor = ORANGE;
    /// Training points.
    pub const TRAINING: RGBColor = SKY_BLUE;
    /// Validation points.
    pub const VALIDATION: RGBColor = VERMILLION;
    /// Accepted levels and limits (thresholds, f_allow), dashed.
    pub const LIMIT: RGBColor = BLACK;
}

use style::{AXIS, FONT, LEGEND, PANEL_TITLE, TICK, TITLE};

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy)]
enum Mark {
    /// A solid line with a filled circle.
    LineDot(RGBColor),
    /// A dashed line.
    Dashed(RGBColor),
    /// A solid line.
    Line(RGBColor),
    /// A filled box.
    Box(RGBColor),
    /// A circle outline.
    Circle(RGBColor),
    /// A filled triangle.
    Triangle(RGBColor),
    /// No mark (a line of text).
    Text,
}

/// A legend drawn in its own strip of the figure (below the panels), so that it never covers
/// data: entries flow left to right and wrap.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[(Mark, String)],
) -> Result<(), String> {
    let font = TextStyle::from((FONT, LEGEND).into_font());
    let (w, _) = area.dim_in_pixel();
    let (mut x, mut y) = (12i32, 6i32);
    for (mark, text) in entries {
        let (tw, _) = area.estimate_text_size(text, &font).map_err(err)?;
        let item = 30 + tw as i32 + 24;
        if x > 12 && x + item > w as i32 {
            x = 12;
            y += 22;
        }
        let cy = y + 8;
        match *mark {
            Mark::LineDot(c) => {
                area.draw(&PathElement::new(vec![(x, cy), (x + 24, cy)], c.stroke_width(2))).map_err(err)?;
                area.draw(&Circle::new((x + 12, cy), 4, c.filled())).map_err(err)?;
            }
            Mark::Dashed(c) => {
                for k in 0..3 {
                    let x0 = x + k * 9;
                    area.draw(&PathElement::new(vec![(x0, cy), (x0 + 5, cy)], c.stroke_width(2))).map_err(err)?;
                }
            }
            Mark::Line(c) => {
                area.draw(&PathElement::new(vec![(x, cy), (x + 24, cy)], c.stroke_width(2))).map_err(err)?;
            }
            Mark::Box(c) => area.draw(&Rectangle::new([(x + 4, cy - 6), (x + 20, cy + 6)], c.filled())).map_err(err)?,
            Mark::Circle(c) => area.draw(&Circle::new((x + 12, cy), 4, c.stroke_width(2))).map_err(err)?,
            Mark::Triangle(c) => area.draw(&TriangleMarker::new((x + 12, cy), 6, c.filled())).map_err(err)?,
            Mark::Text => {}
        }
        area.draw(&Text::new(text.clone(), (x + 30, cy), font.pos(Pos::new(HPos::Left, VPos::Center)))).map_err(err)?;
        x += item;
    }
    Ok(())
}

/// Height of a legend strip for these entries at this width (rows of 22 px).
fn legend_height(width: u32, entries: &[(Mark, String)]) -> u32 {
    // Widths estimated at 0.6 em per character (DejaVu Sans averages about 0.55 em).
    let (mut x, mut rows) = (12u32, 1u32);
    for (_, t) in entries {
        let item = 30 + (t.chars().count() as u32 * LEGEND * 6 / 10) + 24;
        if x > 12 && x + item > width {
            x = 12;
            rows += 1;
        }
        x += item;
    }
    14 + 22 * rows
}

/// The accepted side of a threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Accept {
    /// The metric must exceed the threshold (RS > 0.9).
    Above,
    /// The metric must stay below it (RAAE < 0.2).
    Below,
}

/// One panel of [`accuracy_by_order`]: a metric, its accepted level (Table 4), and its value
/// for each order (parallel to the orders; None where undefined or not fitted).
#[derive(Debug, Clone, PartialEq)]
pub struct MetricPanel {
    /// Metric name (`RS`).
    pub name: String,
    /// Accepted level and side, drawn as a dashed line.
    pub threshold: Option<(f64, Accept)>,
    /// Value per order.
    pub values: Vec<Option<f64>>,
    /// Published values per order to set beside ours (the paper's Table 4), or empty.
    pub reference: Vec<Option<f64>>,
}

/// Accuracy by order of one response: one panel per metric (as many as given, in a grid), the
/// orders that were run on the x axis, each panel's accepted level as a dashed line, a log
/// axis where a panel's values span more than a decade. The legend sits below the panels.
/// `reference` names the panels' published values in the legend.
pub fn accuracy_by_order(
    path: &Path,
    response: &str,
    orders: &[u8],
    panels: &[MetricPanel],
    reference: &str,
) -> Result<(), String> {
    register_fonts();
    let cols = (panels.len() as f64).sqrt().ceil().max(1.0) as usize;
    let rows = panels.len().div_ceil(cols).max(1);
    let (pw, ph) = (380u32, 300u32);
    let width = pw * cols as u32;
    let mut legend = vec![(Mark::LineDot(style::OURS), "this study, on the validation set".to_string())];
    if panels.iter().any(|p| p.reference.iter().any(|v| v.is_some())) {
        legend.push((Mark::LineDot(style::PAPER), reference.to_string()));
    }
    legend.push((Mark::Dashed(style::LIMIT), "accepted level (paper's Table 4)".to_string()));
    let lh = legend_height(width, &legend);
    let height = 40 + ph * rows as u32 + lh;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(&format!("Accuracy by order: {response}"), (FONT, TITLE)).map_err(err)?;
        let (grid, strip) = root.split_vertically(ph * rows as u32);
        for (panel, area) in panels.iter().zip(grid.split_evenly((rows, cols))) {
            accuracy_panel(&area, orders, panel)?;
        }
        draw_legend(&strip, &legend)?;
        root.present().map_err(err)?;
    }
    save(path, svg)
}

fn accuracy_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    orders: &[u8],
    panel: &MetricPanel,
) -> Result<(), String> {
    let k = orders.len().max(1) as i32;
    let mut vals: Vec<f64> =
        panel.values.iter().chain(&panel.reference).flatten().copied().filter(|v| v.is_finite()).collect();
    if let Some((t, _)) = panel.threshold {
        vals.push(t);
    }
    let (lo, hi) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let log = lo > 0.0 && hi / lo > 10.0;
    let title = match panel.threshold {
        Some((t, Accept::Above)) => format!("{} (accepted > {t})", panel.name),
        Some((t, Accept::Below)) => format!("{} (accepted < {t})", panel.name),
        None => panel.name.clone(),
    };
    let points = |values: &[Option<f64>]| -> Vec<(SegmentValue<i32>, f64)> {
        values
            .iter()
            .enumerate()
            .filter_map(|(i, v)| {
                v.filter(|v| v.is_finite() && (!log || *v > 0.0)).map(|v| (SegmentValue::CenterOf(i as i32), v))
            })
            .collect()
    };
    let series = [(points(&panel.reference), style::PAPER), (points(&panel.values), style::OURS)];
    let labels: Vec<String> = orders.iter().map(|o| o.to_string()).collect();
    let xfmt = move |v: &SegmentValue<i32>| match v {
        SegmentValue::CenterOf(i) => labels.get(*i as usize).cloned().unwrap_or_default(),
        _ => String::new(),
    };
    let mut builder = ChartBuilder::on(area);
    builder.caption(title, (FONT, PANEL_TITLE)).margin(8).margin_right(16).x_label_area_size(38).y_label_area_size(62);
    macro_rules! draw {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_desc("order")
                .y_desc(panel.name.as_str())
                .x_label_formatter(&xfmt)
                .y_label_formatter(&|v: &f64| log_label(*v, log))
                .light_line_style(TRANSPARENT)
                .label_style((FONT, TICK))
                .axis_desc_style((FONT, AXIS))
                .draw()
                .map_err(err)?;
            if let Some((t, _)) = panel.threshold {
                chart
                    .draw_series(DashedLineSeries::new(
                        vec![(SegmentValue::Exact(0), t), (SegmentValue::Last, t)],
                        6,
                        4,
                        style::LIMIT.stroke_width(2),
                    ))
                    .map_err(err)?;
            }
            for (pts, color) in &series {
                chart.draw_series(LineSeries::new(pts.clone(), color.stroke_width(2))).map_err(err)?;
                chart.draw_series(pts.iter().map(|p| Circle::new(p.clone(), 4, color.filled()))).map_err(err)?;
            }
        }};
    }
    if log {
        let range = (lo / 2.0)..(hi * 2.0);
        draw!(builder.build_cartesian_2d((0..k - 1).into_segmented(), range.log_scale()).map_err(err)?);
    } else {
        let pad = ((hi - lo) * 0.12).max(1e-3 * hi.abs().max(1e-12));
        draw!(builder.build_cartesian_2d((0..k - 1).into_segmented(), (lo - pad)..(hi + pad)).map_err(err)?);
    }
    Ok(())
}

/// Predicted against actual values of one response: the training points (sky-blue circles)
/// and the validation points (vermillion triangles) of one surface, the line y = x, and a note
/// (the order and its accuracy) in the upper left. `label` names the response with its unit
/// (`f1 (Hz)`). A series of more than [`MAX_MARKERS`] points is thinned to that many, evenly
/// spaced in its order (the legend gives both counts).
pub fn predicted_vs_actual(
    path: &Path,
    title: &str,
    label: &str,
    note: &str,
    training: &[(f64, f64)],
    validation: &[(f64, f64)],
) -> Result<(), String> {
    let (mut t, mut v) = (Thinning::default(), Thinning::default());
    training.iter().for_each(|p| t.count(*p));
    validation.iter().for_each(|p| v.count(*p));
    let (mut ts, mut vs) = (t.selector(), v.selector());
    training.iter().for_each(|p| ts.offer(*p));
    validation.iter().for_each(|p| vs.offer(*p));
    predicted_vs_actual_thinned(path, title, label, note, &ts.finish(), &vs.finish())
}

/// A series of [`predicted_vs_actual`] as it is drawn: at most [`MAX_MARKERS`] of its finite
/// points, how many there were, and the range its points span.
#[derive(Debug, Clone, PartialEq)]
pub struct ThinnedSeries {
    /// The points drawn.
    pub points: Vec<(f64, f64)>,
    /// Finite points of the series.
    pub total: usize,
    /// Least and largest coordinate of its finite points (+inf, -inf without points).
    pub range: (f64, f64),
}

/// The first of the two passes that thin a series of any length to a [`ThinnedSeries`] without
/// holding it ([`Thinning::count`] every point, then [`Thinning::selector`] and
/// [`Selector::offer`] every point again in the same order): its count and range.
#[derive(Debug, Clone, Copy)]
pub struct Thinning {
    total: usize,
    lo: f64,
    hi: f64,
}

impl Default for Thinning {
    fn default() -> Self {
        Thinning { total: 0, lo: f64::INFINITY, hi: f64::NEG_INFINITY }
    }
}

impl Thinning {
    /// First pass: counts a point (non-finite points are not drawn and not counted).
    pub fn count(&mut self, (a, p): (f64, f64)) {
        if a.is_finite() && p.is_finite() {
            self.total += 1;
            self.lo = self.lo.min(a.min(p));
            self.hi = self.hi.max(a.max(p));
        }
    }

    /// Merges the counts of two parts of a series (min and max are exact in any order).
    pub fn merge(self, o: Thinning) -> Thinning {
        Thinning { total: self.total + o.total, lo: self.lo.min(o.lo), hi: self.hi.max(o.hi) }
    }

    /// The second pass.
    pub fn selector(&self) -> Selector {
        Selector { thinning: *self, seen: 0, next: 0, points: Vec::with_capacity(self.total.min(MAX_MARKERS)) }
    }
}

/// The second pass of [`Thinning`]: keeps the finite points of rank j n / [`MAX_MARKERS`]
/// (all of them up to [`MAX_MARKERS`]).
#[derive(Debug, Clone)]
pub struct Selector {
    thinning: Thinning,
    seen: usize,
    next: usize,
    points: Vec<(f64, f64)>,
}

impl Selector {
    /// Offers the next point of the series.
    pub fn offer(&mut self, (a, p): (f64, f64)) {
        if !(a.is_finite() && p.is_finite()) {
            return;
        }
        let n = self.thinning.total;
        let wanted = if n <= MAX_MARKERS { self.next } else { self.next * n / MAX_MARKERS };
        if self.next < MAX_MARKERS.min(n) && self.seen == wanted {
            self.points.push((a, p));
            self.next += 1;
        }
        self.seen += 1;
    }

    /// The series to draw.
    pub fn finish(self) -> ThinnedSeries {
        ThinnedSeries { points: self.points, total: self.thinning.total, range: (self.thinning.lo, self.thinning.hi) }
    }
}

/// [`predicted_vs_actual`] of series thinned already ([`Thinning`]), so that the points of a
/// large study need not be held to draw them.
pub fn predicted_vs_actual_thinned(
    path: &Path,
    title: &str,
    label: &str,
    note: &str,
    training: &ThinnedSeries,
    validation: &ThinnedSeries,
) -> Result<(), String> {
    register_fonts();
    let lo = training.range.0.min(validation.range.0);
    let hi = training.range.1.max(validation.range.1);
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let pad = ((hi - lo) * 0.06).max(1e-9 * hi.abs().max(1.0));
    let (lo, hi) = (lo - pad, hi + pad);
    let legend_count = |s: &ThinnedSeries| {
        if s.total <= MAX_MARKERS {
            s.total.to_string()
        } else {
            format!("{}, {MAX_MARKERS} drawn", s.total)
        }
    };
    let legend = vec![
        (Mark::Circle(style::TRAINING), format!("training points ({})", legend_count(training))),
        (Mark::Triangle(style::VALIDATION), format!("validation points ({})", legend_count(validation))),
        (Mark::Line(style::BLACK), "y = x".to_string()),
    ];
    let (training, validation) = (&training.points, &validation.points);
    let (w, ph) = (600u32, 560u32);
    let lh = legend_height(w, &legend);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, ph + lh)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (top, strip) = root.split_vertically(ph);
        let mut chart = ChartBuilder::on(&top)
            .caption(title, (FONT, TITLE))
            .margin(10)
            .margin_right(20)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(lo..hi, lo..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .light_line_style(TRANSPARENT)
            .x_desc(format!("actual {label}"))
            .y_desc(format!("predicted {label}"))
            .label_style((FONT, TICK))
            .axis_desc_style((FONT, AXIS))
            .draw()
            .map_err(err)?;
        chart.draw_series(LineSeries::new(vec![(lo, lo), (hi, hi)], style::BLACK.stroke_width(1))).map_err(err)?;
        chart.draw_series(training.iter().map(|&p| Circle::new(p, 3, style::TRAINING.stroke_width(1)))).map_err(err)?;
        chart
            .draw_series(validation.iter().map(|&p| TriangleMarker::new(p, 4, style::VALIDATION.mix(0.85).filled())))
            .map_err(err)?;
        let (x0, y0) = chart.backend_coord(&(lo, hi));
        for (i, line) in note.lines().enumerate() {
            root.draw(&Text::new(line.to_string(), (x0 + 10, y0 + 10 + 20 * i as i32), (FONT, LEGEND).into_font()))
                .map_err(err)?;
        }
        draw_legend(&strip, &legend)?;
        root.present().map_err(err)?;
    }
    save(path, svg)
}

/// Most markers of one series drawn in [`predicted_vs_actual`]: a larger series is thinned.
pub const MAX_MARKERS: usize = 5000;

/// One panel of [`sensitivity_panels`]: a title, the index axis label (what the index is and
/// how it is normalized), and per parameter (name, this study's index, the paper's if known).
#[derive(Debug, Clone, PartialEq)]
pub struct SensitivityPanel {
    /// Panel title.
    pub title: String,
    /// Index axis label.
    pub axis: String,
    /// (parameter, ours, paper).
    pub bars: Vec<(String, f64, Option<f64>)>,
}

/// Sensitivity bars like the paper's Fig. 9, one panel per index, side by side: horizontal
/// bars in rank order (largest at the top, by this study's index), the paper's bar beside ours
/// where given, on a log axis (so that small indices stay readable when one parameter
/// dominates; an index below 1e-4 of the panel's largest is drawn at that floor).
pub fn sensitivity_panels(
    path: &Path,
    title: &str,
    ours: &str,
    paper: &str,
    panels: &[SensitivityPanel],
) -> Result<(), String> {
    register_fonts();
    let n = panels.iter().map(|p| p.bars.len()).max().unwrap_or(0).max(1);
    let with_paper = panels.iter().any(|p| p.bars.iter().any(|b| b.2.is_some()));
    let name_w = panels.iter().flat_map(|p| p.bars.iter()).map(|b| b.0.chars().count()).max().unwrap_or(4) as u32;
    let pw = 300 + name_w * 9;
    let width = pw * panels.len().max(1) as u32;
    let mut legend = vec![(Mark::Box(style::OURS), ours.to_string())];
    if with_paper {
        legend.push((Mark::Box(style::PAPER), paper.to_string()));
    }
    let lh = legend_height(width, &legend);
    let ph = 120 + n as u32 * if with_paper { 24 } else { 18 };
    let mut svg = String::new();
    {
        let full = SVGBackend::with_string(&mut svg, (width, 40 + ph + lh)).into_drawing_area();
        full.fill(&WHITE).map_err(err)?;
        let root = full.titled(title, (FONT, TITLE)).map_err(err)?;
        let (row, strip) = root.split_vertically(ph);
        let areas = row.split_evenly((1, panels.len().max(1)));
        for (panel, area) in panels.iter().zip(&areas) {
            // Names are drawn at backend coordinates: on the whole (unshifted) area.
            sensitivity_panel(&full, area, panel, name_w)?;
        }
        draw_legend(&strip, &legend)?;
        root.present().map_err(err)?;
    }
    save(path, svg)
}

fn sensitivity_panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    area: &DrawingArea<DB, plotters::coord::Shift>,
    panel: &SensitivityPanel,
    name_w: u32,
) -> Result<(), String> {
    let mut bars: Vec<&(String, f64, Option<f64>)> = panel.bars.iter().collect();
    // Rank order: largest of ours first (ties keep the given order).
    bars.sort_by(|a, b| b.1.abs().partial_cmp(&a.1.abs()).unwrap_or(std::cmp::Ordering::Equal));
    let max =
        bars.iter().flat_map(|b| [b.1.abs(), b.2.unwrap_or(0.0).abs()]).filter(|v| v.is_finite()).fold(0.0, f64::max);
    let max = if max > 0.0 { max } else { 1.0 };
    let floor = max * 1e-4;
    let min_pos = bars
        .iter()
        .flat_map(|b| [b.1.abs(), b.2.unwrap_or(0.0).abs()])
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold(max, f64::min)
        .max(floor);
    let lo = min_pos / 2.0;
    let n = bars.len().max(1) as f64;
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, PANEL_TITLE))
        .margin(8)
        .margin_right(18)
        .x_label_area_size(48)
        .y_label_area_size(16 + name_w * 9)
        .build_cartesian_2d((lo..max * 1.6).log_scale(), 0f64..n)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(0)
        .light_line_style(TRANSPARENT)
        .x_desc(panel.axis.as_str())
        .x_label_formatter(&|v| log_label(*v, true))
        .label_style((FONT, TICK))
        .axis_desc_style((FONT, AXIS))
        .draw()
        .map_err(err)?;
    let two = bars.iter().any(|b| b.2.is_some());
    let clip = |v: f64| v.abs().max(lo);
    for (i, b) in bars.iter().enumerate() {
        // Row i from the top.
        let top = n - i as f64 - 0.1;
        let (ours_y, paper_y) =
            if two { ((top - 0.4, top), Some((top - 0.8, top - 0.4))) } else { ((top - 0.8, top), None) };
        if b.1.is_finite() {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(lo, ours_y.0), (clip(b.1), ours_y.1)],
                    style::OURS.filled(),
                )))
                .map_err(err)?;
        }
        if let (Some(p), Some(py)) = (b.2, paper_y) {
            if p.is_finite() {
                chart
                    .draw_series(std::iter::once(Rectangle::new([(lo, py.0), (clip(p), py.1)], style::PAPER.filled())))
                    .map_err(err)?;
            }
        }
        let (x, y) = chart.backend_coord(&(lo, n - i as f64 - 0.5));
        root.draw(&Text::new(
            b.0.clone(),
            (x - 6, y),
            TextStyle::from((FONT, TICK).into_font()).pos(Pos::new(HPos::Right, VPos::Center)),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// The reliability picture: a histogram (as a density) of `samples` (the response on the
/// surrogate under the input distribution), the normal density with the moment method's mean and
/// standard deviation (`normal`, if given), and the allowable value as a vertical dashed line;
/// `legend` adds the labels (R_p by each method). `label` names the response with its unit.
pub fn reliability_histogram(
    path: &Path,
    title: &str,
    label: &str,
    samples: &[f64],
    allowable: f64,
    normal: Option<(f64, f64)>,
    legend: &[String],
) -> Result<(), String> {
    register_fonts();
    let xs: Vec<f64> = samples.iter().copied().filter(|v| v.is_finite()).collect();
    let (mut lo, mut hi) = xs.iter().fold((allowable, allowable), |(a, b), &v| (a.min(v), b.max(v)));
    if let Some((m, s)) = normal {
        lo = lo.min(m - 4.0 * s);
        hi = hi.max(m + 4.0 * s);
    }
    if hi - lo <= 1e-12 * hi.abs().max(1.0) {
        (lo, hi) = (lo - 0.5, hi + 0.5);
    }
    let bins = 60usize;
    let width = (hi - lo) / bins as f64;
    let mut counts = vec![0usize; bins];
    for &v in &xs {
        counts[(((v - lo) / width) as usize).min(bins - 1)] += 1;
    }
    let total = xs.len().max(1) as f64;
    let density: Vec<f64> = counts.iter().map(|&c| c as f64 / (total * width)).collect();
    let pdf = |x: f64, m: f64, s: f64| (-0.5 * ((x - m) / s).powi(2)).exp() / (s * (2.0 * std::f64::consts::PI).sqrt());
    let mut ymax = density.iter().copied().fold(0.0, f64::max);
    if let Some((m, s)) = normal.filter(|n| n.1 > 0.0) {
        ymax = ymax.max(pdf(m, m, s));
    }
    let ymax = if ymax > 0.0 { ymax * 1.1 } else { 1.0 };
    let mut entries = vec![(Mark::Box(style::SKY_BLUE), legend.first().cloned().unwrap_or_default())];
    if normal.is_some() {
        entries.push((Mark::Line(style::BLUE), legend.get(1).cloned().unwrap_or_default()));
    }
    entries.push((Mark::Dashed(style::LIMIT), legend.get(2).cloned().unwrap_or_default()));
    for extra in legend.iter().skip(3) {
        entries.push((Mark::Text, extra.clone()));
    }
    let (w, ph) = (720u32, 440u32);
    let lh = legend_height(w, &entries);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, ph + lh)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (top, strip) = root.split_vertically(ph);
        let mut chart = ChartBuilder::on(&top)
            .caption(title, (FONT, TITLE))
            .margin(10)
            .margin_right(20)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(lo..hi, 0.0..ymax)
            .map_err(err)?;
        chart
            .configure_mesh()
            .light_line_style(TRANSPARENT)
            .x_desc(label)
            .y_desc(format!("probability density (1/{})", unit_of(label)))
            .label_style((FONT, TICK))
            .axis_desc_style((FONT, AXIS))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(density.iter().enumerate().map(|(i, &d)| {
                let x0 = lo + i as f64 * width;
                Rectangle::new([(x0, 0.0), (x0 + width, d)], style::SKY_BLUE.filled())
            }))
            .map_err(err)?;
        if let Some((m, s)) = normal.filter(|n| n.1 > 0.0) {
            let curve: Vec<(f64, f64)> =
                (0..=200).map(|i| lo + (hi - lo) * i as f64 / 200.0).map(|x| (x, pdf(x, m, s))).collect();
            chart.draw_series(LineSeries::new(curve, style::BLUE.stroke_width(2))).map_err(err)?;
        }
        chart
            .draw_series(DashedLineSeries::new(
                vec![(allowable, 0.0), (allowable, ymax)],
                8,
                5,
                style::LIMIT.stroke_width(2),
            ))
            .map_err(err)?;
        draw_legend(&strip, &entries)?;
        root.present().map_err(err)?;
    }
    save(path, svg)
}

/// A tick label: on a log axis only 1, 2 and 5 times a power of ten are labelled (as `0.05`,
/// `1`, `2e-5`); on a linear axis, the value with at most 6 significant digits.
fn log_label(v: f64, log: bool) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let exp = v.abs().log10().floor();
    let mantissa = v.abs() / 10f64.powf(exp);
    let round = |m: f64| (m - m.round()).abs() < 1e-6 * m.max(1.0);
    if log && !(round(mantissa) && [1.0, 2.0, 5.0].contains(&mantissa.round())) {
        return String::new();
    }
    if (1e-3..1e4).contains(&v.abs()) {
        let digits = (if log { 0.0 } else { 5.0 } - exp).max(0.0) as usize;
        let t = format!("{v:.digits$}");
        if t.contains('.') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t
        }
    } else {
        format!("{v:.0e}")
    }
}

/// The unit in a label `name (unit)`, or `unit of name`.
fn unit_of(label: &str) -> String {
    match label.rsplit_once('(') {
        Some((_, u)) if u.ends_with(')') => u.trim_end_matches(')').to_string(),
        _ => format!("unit of {label}"),
    }
}

/// A heat map of values on a regular grid (e.g. a natural frequency over the workspace, the
/// paper's Fig. 6): `values[i][j]` at `(x[i], y[j])`, drawn as cells centred on the grid
/// values, in the viridis colour map with a colour bar labelled `unit`. A missing value (`None`,
/// e.g. an unreachable pose) is drawn as a light grey cell. `x` and `y` must be non-empty and
/// increasing; `values` has `x.len()` rows of `y.len()` entries.
#[allow(clippy::too_many_arguments)]
pub fn heat_map(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    unit: &str,
    x: &[f64],
    y: &[f64],
    values: &[Vec<Option<f64>>],
) -> Result<(), String> {
    marked_heat_map(path, title, x_desc, y_desc, unit, x, y, values, &[])
}

/// [`heat_map`] with points marked on it (`(x, y, label)`: a white-edged black cross and its
/// label), e.g. a study's pose on its workspace map.
#[allow(clippy::too_many_arguments)]
pub fn marked_heat_map(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    unit: &str,
    x: &[f64],
    y: &[f64],
    values: &[Vec<Option<f64>>],
    marks: &[(f64, f64, String)],
) -> Result<(), String> {
    if x.is_empty() || y.is_empty() || values.len() != x.len() || values.iter().any(|r| r.len() != y.len()) {
        return Err("plot: heat map grid and values do not match".into());
    }
    let finite: Vec<f64> = values.iter().flatten().flatten().copied().filter(|v| v.is_finite()).collect();
    let (mut vmin, mut vmax) =
        finite.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    if finite.is_empty() {
        (vmin, vmax) = (0.0, 1.0);
    }
    if vmax - vmin <= 1e-12 * vmax.abs().max(1.0) {
        (vmin, vmax) = (vmin - 0.5, vmax + 0.5);
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 540)).into_drawing_area();
        draw_heat_map(&root, title, x_desc, y_desc, unit, x, y, values, (vmin, vmax), marks)?;
    }
    save(path, svg)
}

/// Draw the heat map of [`heat_map`] on any plotters drawing area (640 x 540 px expected),
/// with the colour scale `range` (min, max).
#[allow(clippy::too_many_arguments)]
pub(crate) fn draw_heat_map<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    unit: &str,
    x: &[f64],
    y: &[f64],
    values: &[Vec<Option<f64>>],
    range: (f64, f64),
    marks: &[(f64, f64, String)],
) -> Result<(), String> {
    register_fonts();
    let (vmin, vmax) = range;
    let half = |v: &[f64], i: usize| -> (f64, f64) {
        let d = if v.len() > 1 { (v[v.len() - 1] - v[0]) / (v.len() - 1) as f64 } else { 1.0 };
        (v[i] - d / 2.0, v[i] + d / 2.0)
    };
    let (x0, x1) = (half(x, 0).0, half(x, x.len() - 1).1);
    let (y0, y1) = (half(y, 0).0, half(y, y.len() - 1).1);
    let color = |v: f64| ViridisRGB.get_color_normalized(v, vmin, vmax);
    // Mark labels are drawn at backend coordinates: on the whole (unshifted) area.
    let full = root;
    {
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(title, ("sans-serif", 20)).map_err(err)?;
        let (main, bar) = root.split_horizontally(540);
        let mut chart = ChartBuilder::on(&main)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(err)?;
        let mut cells = Vec::with_capacity(x.len() * y.len());
        for (i, row) in values.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let (xa, xb) = half(x, i);
                let (ya, yb) = half(y, j);
                let c = match v {
                    Some(v) if v.is_finite() => color(*v),
                    _ => RGBColor(225, 225, 225),
                };
                cells.push(Rectangle::new([(xa, ya), (xb, yb)], c.filled()));
            }
        }
        chart.draw_series(cells).map_err(err)?;
        for (mx, my, label) in marks {
            for (c, w) in [(WHITE, 5), (BLACK, 2)] {
                chart.draw_series(std::iter::once(Cross::new((*mx, *my), 9, c.stroke_width(w)))).map_err(err)?;
            }
            let (px, py) = chart.backend_coord(&(*mx, *my));
            let text = |c: RGBColor, dx: i32, dy: i32| {
                Text::new(
                    label.clone(),
                    (px + 12 + dx, py - 20 + dy),
                    (style::FONT, style::LEGEND).into_font().color(&c),
                )
            };
            // A white halo keeps the label readable on any colour of the map.
            for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                full.draw(&text(WHITE, dx, dy)).map_err(err)?;
            }
            full.draw(&text(BLACK, 0, 0)).map_err(err)?;
        }
        let mut cbar = ChartBuilder::on(&bar)
            .margin_top(10)
            .margin_bottom(50)
            .margin_right(10)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..1f64, vmin..vmax)
            .map_err(err)?;
        cbar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(unit)
            .y_label_formatter(&|v| format!("{v:.1}"))
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(err)?;
        let n = 100;
        cbar.draw_series((0..n).map(|k| {
            let a = vmin + (vmax - vmin) * k as f64 / n as f64;
            let b = vmin + (vmax - vmin) * (k + 1) as f64 / n as f64;
            Rectangle::new([(0.0, a), (1.0, b)], color((a + b) / 2.0).filled())
        }))
        .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two streamed passes of [`Thinning`] keep what thinning the whole series keeps: its
    /// finite points j n / MAX_MARKERS (all of them up to MAX_MARKERS), the count, the range.
    #[test]
    fn streamed_thinning_keeps_the_points_of_the_whole_series() {
        for n in [0, 1, 7, MAX_MARKERS - 1, MAX_MARKERS, MAX_MARKERS + 1, 12_345] {
            // Every 97th pair is not finite (a NaN or an infinity): not drawn, not counted.
            let series: Vec<(f64, f64)> = (0..n + n / 96)
                .map(|i| match i % 97 {
                    13 => (f64::NAN, 1.0),
                    50 => (2.0, f64::INFINITY),
                    _ => ((i as f64).sin() * 30.0, (i as f64 * 0.7).cos() * 20.0 + 5.0),
                })
                .collect();
            let finite: Vec<(f64, f64)> =
                series.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
            let m = finite.len();
            let want: Vec<(f64, f64)> = if m <= MAX_MARKERS {
                finite.clone()
            } else {
                (0..MAX_MARKERS).map(|j| finite[j * m / MAX_MARKERS]).collect()
            };
            // Counted in two halves and merged, as blocks of a study are.
            let (a, b) = series.split_at(series.len() / 3);
            let (mut t1, mut t2) = (Thinning::default(), Thinning::default());
            a.iter().for_each(|p| t1.count(*p));
            b.iter().for_each(|p| t2.count(*p));
            let mut sel = t1.merge(t2).selector();
            series.iter().for_each(|p| sel.offer(*p));
            let got = sel.finish();
            assert_eq!(got.total, m);
            assert_eq!(got.points, want, "n = {n}");
            let lo = finite.iter().fold(f64::INFINITY, |l, p| l.min(p.0.min(p.1)));
            let hi = finite.iter().fold(f64::NEG_INFINITY, |h, p| h.max(p.0.max(p.1)));
            assert_eq!(got.range, (lo, hi));
        }
    }

    #[test]
    fn tick_labels_are_short_and_log_axes_label_1_2_5_only() {
        assert_eq!(log_label(0.05, true), "0.05");
        assert_eq!(log_label(1.0, true), "1");
        assert_eq!(log_label(0.2, true), "0.2");
        assert_eq!(log_label(2e-5, true), "2e-5");
        assert_eq!(log_label(0.3, true), "");
        assert_eq!(log_label(0.15000000000000002, false), "0.15");
        assert_eq!(log_label(47.5, false), "47.5");
        assert_eq!(unit_of("f1 (Hz)"), "Hz");
    }

    #[test]
    fn every_figure_writes_one_svg_document() {
        let dir = std::env::temp_dir().join(format!("paquad-plots-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let panel = |name: &str, values: Vec<Option<f64>>| MetricPanel {
            name: name.into(),
            threshold: Some((0.2, Accept::Below)),
            values,
            reference: vec![Some(0.01), None],
        };
        accuracy_by_order(&dir.join("a.svg"), "y", &[1, 3], &[panel("E", vec![Some(0.5), Some(1e-4)])], "ref").unwrap();
        let bars = vec![("a".to_string(), 1.0, Some(0.5)), ("b".to_string(), 0.0, None), ("c".to_string(), 1e-9, None)];
        sensitivity_panels(
            &dir.join("s.svg"),
            "t",
            "ours",
            "paper",
            &[SensitivityPanel { title: "p".into(), axis: "x".into(), bars }],
        )
        .unwrap();
        reliability_histogram(&dir.join("r.svg"), "t", "y (m)", &[1.0, 2.0, 2.5], 1.5, Some((2.0, 0.5)), &[]).unwrap();
        predicted_vs_actual(&dir.join("p.svg"), "t", "y", "note", &[(1.0, 1.1)], &[]).unwrap();
        for f in ["a.svg", "s.svg", "r.svg", "p.svg"] {
            let text = std::fs::read_to_string(dir.join(f)).unwrap();
            assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"), "{f}");
        }
        let a = std::fs::read_to_string(dir.join("a.svg")).unwrap();
        // Orders 1 and 3 are the two categories: no 2 on the axis.
        let texts: Vec<&str> = a.lines().collect();
        assert!(texts.contains(&"1") && texts.contains(&"3") && !texts.contains(&"2"), "{a}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
