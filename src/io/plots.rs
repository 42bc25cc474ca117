//! SVG plots of a study (plotters): accuracy by order, predicted versus actual on the
//! validation set, and sensitivity bars like the paper's Fig. 9. Each file is drawn into a
//! string and written atomically.

use std::path::Path;

use plotters::prelude::*;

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

/// Accuracy metrics (RS, RAAE, RMAE, RMSE) of each order of one response.
pub fn accuracy_by_order(path: &Path, response: &str, rows: &[(u8, [f64; 4])]) -> Result<(), String> {
    register_fonts();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let ymax = rows.iter().flat_map(|r| r.1).filter(|v| v.is_finite()).fold(1.0f64, f64::max) * 1.05;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("Accuracy by order: {response}"), ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(0.5f64..4.5f64, 0.0f64..ymax)
            .map_err(err)?;
        chart.configure_mesh().x_desc("order").y_desc("metric").x_labels(4).draw().map_err(err)?;
        let names = ["RS", "RAAE", "RMAE", "RMSE"];
        let colors = [BLUE, RED, GREEN, MAGENTA];
        for k in 0..4 {
            let pts: Vec<(f64, f64)> =
                rows.iter().filter(|r| r.1[k].is_finite()).map(|r| (r.0 as f64, r.1[k])).collect();
            let c = colors[k];
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                .map_err(err)?
                .label(names[k])
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled()))).map_err(err)?;
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(err)?;
        root.present().map_err(err)?;
    }
    save(path, svg)
}

/// Predicted versus actual values on the validation set, with the diagonal.
pub fn predicted_vs_actual(path: &Path, title: &str, pairs: &[(f64, f64)]) -> Result<(), String> {
    register_fonts();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (520, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &(a, p) in pairs {
            for v in [a, p] {
                if v.is_finite() {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
        }
        if !lo.is_finite() {
            lo = 0.0;
            hi = 1.0;
        }
        let pad = ((hi - lo) * 0.05).max(1e-12 * hi.abs().max(1.0));
        let (lo, hi) = (lo - pad, hi + pad);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(lo..hi, lo..hi)
            .map_err(err)?;
        chart.configure_mesh().x_desc("actual").y_desc("predicted").draw().map_err(err)?;
        chart.draw_series(LineSeries::new(vec![(lo, lo), (hi, hi)], BLACK.stroke_width(1))).map_err(err)?;
        chart
            .draw_series(
                pairs
                    .iter()
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .map(|&(a, p)| Circle::new((a, p), 3, BLUE.filled())),
            )
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    save(path, svg)
}

/// Sensitivity bars like the paper's Fig. 9: eq. (46) epsilon, |kappa|/max and |sigma|/max per
/// parameter.
pub fn sensitivity_bars(path: &Path, title: &str, names: &[String], series: &[(&str, Vec<f64>)]) -> Result<(), String> {
    register_fonts();
    let mut svg = String::new();
    {
        let w = (140 + 40 * names.len()).max(600) as u32;
        let root = SVGBackend::with_string(&mut svg, (w, 440)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let ymax =
            series.iter().flat_map(|s| s.1.iter()).copied().filter(|v| v.is_finite()).fold(1.0f64, f64::max) * 1.1;
        let n = names.len();
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(50)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..n as f64, 0f64..ymax)
            .map_err(err)?;
        let labels = names.to_vec();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n.max(1) * 2 + 1)
            .x_label_formatter(&move |x| {
                let i = x.floor() as usize;
                if (x - i as f64 - 0.5).abs() < 0.26 && i < labels.len() {
                    labels[i].clone()
                } else {
                    String::new()
                }
            })
            .y_desc("normalized index")
            .draw()
            .map_err(err)?;
        let colors = [BLUE, RED, GREEN];
        let m = series.len().max(1) as f64;
        for (k, (label, vals)) in series.iter().enumerate() {
            let c = colors[k % 3];
            let width = 0.8 / m;
            chart
                .draw_series(vals.iter().enumerate().filter(|(_, v)| v.is_finite()).map(|(i, &v)| {
                    let x0 = i as f64 + 0.1 + k as f64 * width;
                    Rectangle::new([(x0, 0.0), (x0 + width, v)], c.filled())
                }))
                .map_err(err)?
                .label(*label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], c.filled()));
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(err)?;
        root.present().map_err(err)?;
    }
    save(path, svg)
}

/// A heat map of values on a regular grid (e.g. a natural frequency over the workspace, the
/// paper's Fig. 6): `values[i][j]` at `(x[i], y[j])`, drawn as cells centred on the grid
/// values, in the viridis colour map with a colour bar labelled `unit`. A missing value (`None`,
/// e.g. an unreachable pose) is drawn as a light grey cell. `x` and `y` must be non-empty and
/// increasing; `values` has `x.len()` rows of `y.len()` entries.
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
        draw_heat_map(&root, title, x_desc, y_desc, unit, x, y, values, (vmin, vmax))?;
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
