//! Plots as files: a line plot (a series, a sweep of one parameter, a timing chart) or
//! a heat map (a sweep of two), drawn by `plotters` as SVG and as PNG at print
//! resolution.
//!
//! The layout is geolab's own, not plotters' chart defaults: labelled ticks by the
//! lessons' one tick rule ([`crate::lessons::axis`]: at least three per axis, 1-2-5
//! steps or decades), axis titles with their units, the legend in a strip below the
//! plot (never over the data), failed runs as red crosses, a colour bar beside a
//! heat map. Text is measured and drawn with egui's own font (Ubuntu Light), so no
//! system font is needed.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::lessons::axis::{self, Tick};

use super::colormap;

/// A plot, ready to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct Plot {
    /// The title above it.
    pub title: String,
    /// The x axis's title, with its unit (`λ`, `time (s)`).
    pub x_label: String,
    /// The y axis's title, with its unit.
    pub y_label: String,
    /// Whether x is drawn on a log10 scale (values ≤ 0 are left out).
    pub log_x: bool,
    /// Whether y is drawn on a log10 scale (values ≤ 0 are left out).
    pub log_y: bool,
    /// Labels in place of numbers on x: (position, label) for categories (a method
    /// per column of a heat map); None for numeric ticks.
    pub x_categories: Option<Vec<(f64, String)>>,
    /// The same for y.
    pub y_categories: Option<Vec<(f64, String)>>,
    /// What is drawn.
    pub content: PlotContent,
}

/// Lines and points, or a heat map.
#[derive(Debug, Clone, PartialEq)]
pub enum PlotContent {
    /// Curves against x.
    Lines {
        /// The curves, each with its legend entry.
        lines: Vec<Line>,
        /// x positions of failed runs (a red cross on the x axis each).
        failed_x: Vec<f64>,
        /// Vertical marker lines, each with its label (the lesson's markers: k_PB).
        markers: Vec<(f64, String)>,
    },
    /// One value per cell of an x × y grid.
    Heat(HeatMap),
    /// A timing chart: one bar of seconds per phase at x = 0, 1, 2 …, its value above
    /// it (name the phases through [`Plot::x_categories`]).
    Timings(Vec<f64>),
}

/// One curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Its legend entry.
    pub name: String,
    /// Its points (x, y); non-finite ones are left out.
    pub points: Vec<[f64; 2]>,
    /// Points only (a spectrum), not joined.
    pub points_only: bool,
}

/// A heat map: cells at the grid values `xs` × `ys`.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatMap {
    /// The x values, increasing.
    pub xs: Vec<f64>,
    /// The y values, increasing.
    pub ys: Vec<f64>,
    /// `values[ix * ys.len() + iy]`: the cell's value, None where the run gave none.
    pub values: Vec<Option<f64>>,
    /// Which cells' runs failed (crossed out).
    pub failed: Vec<bool>,
    /// The colour bar's title, with its unit.
    pub value_label: String,
    /// Curves over the map (a stability boundary), each in the legend.
    pub overlays: Vec<Line>,
    /// The values the colours span (beyond them: the end colours, and the bar's end
    /// labels say ≤ and ≥); None: the values' own range.
    pub color_range: Option<(f64, f64)>,
}

/// A plot that cannot be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Nothing to draw: no finite point (on a log axis: no positive one).
    #[error("nothing to plot: {0}")]
    Empty(String),
    /// The drawing backend failed.
    #[error("cannot draw the plot: {0}")]
    Draw(String),
    /// This build draws no PNG plots (the web page: plotters leaves text to the
    /// browser, which a bitmap cannot ask); the SVG is the plot.
    #[error("the web page draws plots as SVG only")]
    NoPng,
}

/// Whether [`to_png`] can draw: not in the web page.
pub const PNG_PLOTS: bool = !cfg!(target_arch = "wasm32");

/// The SVG's size in CSS pixels.
pub const SVG_SIZE: (u32, u32) = (960, 640);
/// The PNG's size: the SVG's at 2× (1920 × 1280, 300 dpi at 6.4 × 4.3 inches).
pub const PNG_SCALE: u32 = 2;

/// The plot as an SVG document.
pub fn to_svg(plot: &Plot) -> Result<String, PlotError> {
    register_font();
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, SVG_SIZE).into_drawing_area();
        draw(&root, plot, 1.0)?;
        root.present().map_err(|e| PlotError::Draw(e.to_string()))?;
    }
    Ok(text)
}

/// The plot as PNG bytes, at [`PNG_SCALE`] times the SVG's size.
pub fn to_png(plot: &Plot) -> Result<Vec<u8>, PlotError> {
    if !PNG_PLOTS {
        return Err(PlotError::NoPng);
    }
    register_font();
    let (w, h) = (SVG_SIZE.0 * PNG_SCALE, SVG_SIZE.1 * PNG_SCALE);
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw(&root, plot, f64::from(PNG_SCALE))?;
        root.present().map_err(|e| PlotError::Draw(e.to_string()))?;
    }
    let image = image::RgbImage::from_raw(w, h, rgb)
        .ok_or_else(|| PlotError::Draw("image size mismatch".into()))?;
    let mut png = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut png, image::ImageFormat::Png)
        .map_err(|e| PlotError::Draw(e.to_string()))?;
    Ok(png.into_inner())
}

/// The font family every plot uses.
const FONT: &str = "sans-serif";

/// Registers egui's Ubuntu Light as the plots' sans-serif (once). In the web page
/// plotters leaves text to the browser: its own font, no registry.
#[cfg(target_arch = "wasm32")]
fn register_font() {}

/// Registers egui's Ubuntu Light as the plots' sans-serif (once).
#[cfg(not(target_arch = "wasm32"))]
fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The font is egui's own and known good; should it ever fail to parse, text
        // would be missing from the plots, which the tests would see.
        let _ = plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

/// A data range on one axis (in axis units: log10 of the value on a log axis).
#[derive(Debug, Clone, Copy)]
struct Range {
    lo: f64,
    hi: f64,
}

impl Range {
    /// The range of `values` with 4 % of room each side (1 each side for one value).
    fn of(values: impl Iterator<Item = f64>, pad: bool) -> Option<Self> {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if !lo.is_finite() {
            return None;
        }
        if hi - lo <= 1e-12 * lo.abs().max(1e-300) {
            let room = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
            return Some(Self {
                lo: lo - room,
                hi: hi + room,
            });
        }
        let room = if pad { 0.04 * (hi - lo) } else { 0.0 };
        Some(Self {
            lo: lo - room,
            hi: hi + room,
        })
    }
}

/// A value in axis units: log10 on a log axis (None for v ≤ 0 there).
fn axis_value(v: f64, log: bool) -> Option<f64> {
    match (log, v.is_finite()) {
        (_, false) => None,
        (true, _) if v <= 0.0 => None,
        (true, _) => Some(v.log10()),
        (false, _) => Some(v),
    }
}

/// The labelled ticks of one axis, `length` pixels long, labels `min_gap` pixels apart.
fn ticks(range: Range, log: bool, length: f64, min_gap: f64) -> Vec<Tick> {
    let gap = min_gap / length * (range.hi - range.lo);
    if log {
        axis::log_ticks(range.lo, range.hi, gap)
    } else {
        axis::linear_ticks(range.lo, range.hi, gap)
    }
}

/// The colours of the lines, in order (a colour-blind-safe set, Okabe–Ito).
const LINE_COLORS: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
    RGBColor(0, 0, 0),
];
const FAILED: RGBColor = RGBColor(200, 30, 30);
const GRID: RGBColor = RGBColor(225, 225, 225);
const MARKER: RGBColor = RGBColor(110, 110, 110);

/// Draws `plot` on `root` with every size multiplied by `s`.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    plot: &Plot,
    s: f64,
) -> Result<(), PlotError> {
    let fail = |e: DrawingAreaErrorKind<DB::ErrorType>| PlotError::Draw(e.to_string());
    root.fill(&WHITE).map_err(fail)?;
    let (width, height) = root.dim_in_pixel();
    let px = |v: f64| (v * s).round() as i32;
    let font = |size: f64| TextStyle::from((FONT, size * s).into_font()).color(&BLACK);

    // Data ranges in axis units.
    let (xr, yr, heat) = match &plot.content {
        PlotContent::Lines {
            lines,
            failed_x,
            markers,
        } => {
            let xs = lines
                .iter()
                .flat_map(|l| l.points.iter().map(|p| p[0]))
                .chain(failed_x.iter().copied())
                .chain(markers.iter().map(|m| m.0))
                .filter_map(|x| axis_value(x, plot.log_x));
            let ys = lines
                .iter()
                .flat_map(|l| l.points.iter())
                .filter(|p| axis_value(p[0], plot.log_x).is_some())
                .filter_map(|p| axis_value(p[1], plot.log_y));
            let none = || PlotError::Empty(plot.title.clone());
            let xr = Range::of(xs, true).ok_or_else(none)?;
            // With failed runs only, the y axis still has a range to put them on.
            let yr = Range::of(ys, true).unwrap_or(Range { lo: 0.0, hi: 1.0 });
            (xr, yr, None)
        }
        PlotContent::Heat(map) => {
            let (xe, ye) = (
                cell_edges(&map.xs, plot.log_x),
                cell_edges(&map.ys, plot.log_y),
            );
            let none = || PlotError::Empty(format!("{}: no grid", plot.title));
            let xr = Range::of(xe.iter().copied(), false).ok_or_else(none)?;
            let yr = Range::of(ye.iter().copied(), false).ok_or_else(none)?;
            (xr, yr, Some((map, xe, ye)))
        }
        PlotContent::Timings(values) => {
            let top = values
                .iter()
                .copied()
                .filter(|v| v.is_finite())
                .fold(f64::NEG_INFINITY, f64::max);
            if values.is_empty() || !(top.is_finite()) {
                return Err(PlotError::Empty(plot.title.clone()));
            }
            let xr = Range {
                lo: -0.6,
                hi: values.len() as f64 - 0.4,
            };
            let yr = Range {
                lo: 0.0,
                hi: if top > 0.0 { top * 1.08 } else { 1.0 },
            };
            (xr, yr, None)
        }
    };

    // The frame: title on top, y title and labels left, x labels and title below,
    // the legend strip below that, the colour bar right of a heat map.
    let legend_names: Vec<(String, Option<RGBColor>, bool)> = legend_entries(plot, xr, yr);
    let left = px(92.0);
    let right = width as i32 - px(if heat.is_some() { 150.0 } else { 28.0 });
    // Each entry is a sample (24 px), a gap, its text and 28 px before the next; a
    // row ends before the plot's right edge.
    let mut legend_at = Vec::with_capacity(legend_names.len());
    let (mut lx, mut row) = (left, 0usize);
    for (name, _, _) in &legend_names {
        let text_width = root
            .estimate_text_size(name, &font(14.0))
            .map_or(name.chars().count() as i32 * px(8.0), |(w, _)| w as i32);
        let entry = px(32.0) + text_width + px(28.0);
        if lx > left && lx + entry > right {
            lx = left;
            row += 1;
        }
        legend_at.push((lx, row));
        lx += entry;
    }
    let legend_rows = legend_at.last().map_or(0, |(_, r)| r + 1);
    let bottom_of = |rows: usize| height as i32 - px(72.0 + 24.0 * rows as f64);
    let legend_at: Vec<(i32, i32)> = legend_at
        .into_iter()
        .map(|(x, r)| (x, bottom_of(legend_rows) + px(66.0 + 24.0 * r as f64)))
        .collect();
    let top = px(48.0);
    let bottom = height as i32 - px(72.0 + 24.0 * legend_rows as f64);
    if right - left < px(100.0) || bottom - top < px(100.0) {
        return Err(PlotError::Draw("the picture is too small".into()));
    }
    let map_x = |v: f64| left as f64 + (v - xr.lo) / (xr.hi - xr.lo) * f64::from(right - left);
    let map_y = |v: f64| bottom as f64 - (v - yr.lo) / (yr.hi - yr.lo) * f64::from(bottom - top);
    let at = |x: f64, y: f64| (map_x(x).round() as i32, map_y(y).round() as i32);

    root.draw(&Text::new(
        plot.title.clone(),
        (width as i32 / 2, px(14.0)),
        font(20.0).pos(Pos::new(HPos::Center, VPos::Top)),
    ))
    .map_err(fail)?;

    // Grid lines and tick labels.
    let categories = |c: &Option<Vec<(f64, String)>>| {
        c.as_ref().map(|c| {
            c.iter()
                .map(|(position, label)| Tick {
                    position: *position,
                    gap: 1.0,
                    label: label.clone(),
                })
                .collect::<Vec<_>>()
        })
    };
    let x_ticks = categories(&plot.x_categories)
        .unwrap_or_else(|| ticks(xr, plot.log_x, f64::from(right - left), 90.0 * s));
    let y_ticks = categories(&plot.y_categories)
        .unwrap_or_else(|| ticks(yr, plot.log_y, f64::from(bottom - top), 48.0 * s));
    for t in &x_ticks {
        let x = map_x(t.position).round() as i32;
        root.draw(&PathElement::new(
            vec![(x, top), (x, bottom)],
            GRID.stroke_width(px(1.0).max(1) as u32),
        ))
        .map_err(fail)?;
        root.draw(&PathElement::new(
            vec![(x, bottom), (x, bottom + px(6.0))],
            BLACK.stroke_width(px(1.0).max(1) as u32),
        ))
        .map_err(fail)?;
        root.draw(&Text::new(
            t.label.clone(),
            (x, bottom + px(9.0)),
            font(15.0).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(fail)?;
    }
    for t in &y_ticks {
        let y = map_y(t.position).round() as i32;
        root.draw(&PathElement::new(
            vec![(left, y), (right, y)],
            GRID.stroke_width(px(1.0).max(1) as u32),
        ))
        .map_err(fail)?;
        root.draw(&PathElement::new(
            vec![(left - px(6.0), y), (left, y)],
            BLACK.stroke_width(px(1.0).max(1) as u32),
        ))
        .map_err(fail)?;
        root.draw(&Text::new(
            t.label.clone(),
            (left - px(9.0), y),
            font(15.0).pos(Pos::new(HPos::Right, VPos::Center)),
        ))
        .map_err(fail)?;
    }
    root.draw(&Text::new(
        plot.x_label.clone(),
        ((left + right) / 2, bottom + px(34.0)),
        font(16.0).pos(Pos::new(HPos::Center, VPos::Top)),
    ))
    .map_err(fail)?;
    root.draw(&Text::new(
        plot.y_label.clone(),
        (px(14.0), (top + bottom) / 2),
        font(16.0)
            .transform(FontTransform::Rotate270)
            .pos(Pos::new(HPos::Center, VPos::Top)),
    ))
    .map_err(fail)?;

    // The data, clipped to the plot area.
    let area = root
        .clone()
        .shrink((left, top), ((right - left) as u32, (bottom - top) as u32));
    let local = |(x, y): (i32, i32)| (x - left, y - top);
    let thin = px(2.0).max(1) as u32;
    match &plot.content {
        PlotContent::Timings(values) => {
            for (i, v) in values.iter().enumerate() {
                if !v.is_finite() {
                    continue;
                }
                let (x0, y0) = local(at(i as f64 - 0.3, *v));
                let (x1, y1) = local(at(i as f64 + 0.3, 0.0));
                area.draw(&Rectangle::new(
                    [(x0, y0), (x1, y1)],
                    LINE_COLORS[0].filled(),
                ))
                .map_err(fail)?;
                // Its value above it, in the one formatter's words.
                area.draw(&Text::new(
                    crate::lessons::format::seconds(*v),
                    ((x0 + x1) / 2, y0 - px(4.0)),
                    font(13.0).pos(Pos::new(HPos::Center, VPos::Bottom)),
                ))
                .map_err(fail)?;
            }
        }
        PlotContent::Lines {
            lines,
            failed_x,
            markers,
        } => {
            for (m, label) in markers {
                if let Some(x) = axis_value(*m, plot.log_x) {
                    let (x, _) = local(at(x, yr.lo));
                    area.draw(&PathElement::new(
                        vec![(x, 0), (x, bottom - top)],
                        MARKER.stroke_width(thin),
                    ))
                    .map_err(fail)?;
                    area.draw(&Text::new(
                        label.clone(),
                        (x + px(4.0), px(4.0)),
                        font(13.0)
                            .color(&MARKER)
                            .pos(Pos::new(HPos::Left, VPos::Top)),
                    ))
                    .map_err(fail)?;
                }
            }
            for (i, line) in lines.iter().enumerate() {
                let color = LINE_COLORS[i % LINE_COLORS.len()];
                draw_line(&area, line, color, s, &|p: [f64; 2]| {
                    Some(local(at(
                        axis_value(p[0], plot.log_x)?,
                        axis_value(p[1], plot.log_y)?,
                    )))
                })
                .map_err(fail)?;
            }
            for x in failed_x {
                if let Some(x) = axis_value(*x, plot.log_x) {
                    let (cx, _) = local(at(x, yr.lo));
                    let cy = bottom - top - px(10.0);
                    cross(&area, (cx, cy), px(6.0), FAILED, px(2.5).max(1) as u32).map_err(fail)?;
                }
            }
        }
        PlotContent::Heat(_) => {
            let (map, xe, ye) = heat
                .as_ref()
                .map(|(m, x, y)| (*m, x, y))
                .ok_or_else(|| PlotError::Draw("heat map".into()))?;
            let scale = ColourScale::within(&map.values, map.color_range);
            let ny = map.ys.len();
            for ix in 0..map.xs.len() {
                for iy in 0..ny {
                    let k = ix * ny + iy;
                    let (x0, y0) = local(at(xe[ix], ye[iy + 1]));
                    let (x1, y1) = local(at(xe[ix + 1], ye[iy]));
                    let failed = map.failed.get(k).copied().unwrap_or(false);
                    let fill = match (failed, map.values.get(k).copied().flatten()) {
                        (true, _) => RGBColor(235, 235, 235),
                        (false, Some(v)) => scale.color(v),
                        (false, None) => RGBColor(250, 250, 250),
                    };
                    area.draw(&Rectangle::new([(x0, y0), (x1, y1)], fill.filled()))
                        .map_err(fail)?;
                    if failed {
                        let (cx, cy) = ((x0 + x1) / 2, (y0 + y1) / 2);
                        let r = ((x1 - x0).abs().min((y1 - y0).abs()) / 3).max(px(2.0));
                        cross(&area, (cx, cy), r, FAILED, px(1.5).max(1) as u32).map_err(fail)?;
                    }
                }
            }
            for (i, line) in map.overlays.iter().enumerate() {
                let color = OVERLAY_COLORS[i % OVERLAY_COLORS.len()];
                draw_line(&area, line, color, s * 1.5, &|p: [f64; 2]| {
                    let (x, y) = (axis_value(p[0], plot.log_x)?, axis_value(p[1], plot.log_y)?);
                    // Only inside the map (the curve is clipped, not squashed).
                    ((xr.lo..=xr.hi).contains(&x) && (yr.lo..=yr.hi).contains(&y))
                        .then(|| local(at(x, y)))
                })
                .map_err(fail)?;
            }
            colour_bar(
                root,
                &scale,
                &map.value_label,
                (right + px(28.0), top, bottom),
                s,
            )
            .map_err(fail)?;
        }
    }
    root.draw(&Rectangle::new(
        [(left, top), (right, bottom)],
        BLACK.stroke_width(px(1.0).max(1) as u32),
    ))
    .map_err(fail)?;

    // The legend strip, below the x axis's title: entries flow left to right.
    for ((name, color, is_cross), (x, y)) in legend_names.iter().zip(&legend_at) {
        let (x, y) = (*x, *y);
        match (color, is_cross) {
            (_, true) => cross(
                root,
                (x + px(12.0), y),
                px(6.0),
                FAILED,
                px(2.5).max(1) as u32,
            )
            .map_err(fail)?,
            (Some(c), false) => root
                .draw(&PathElement::new(
                    vec![(x, y), (x + px(24.0), y)],
                    c.stroke_width(px(3.0) as u32),
                ))
                .map_err(fail)?,
            (None, false) => {}
        }
        root.draw(&Text::new(
            name.clone(),
            (x + px(32.0), y),
            font(14.0).pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(fail)?;
    }
    Ok(())
}

/// Overlay colours on a heat map: visible on viridis's blue and its yellow.
/// The overlays' colours, in order (sRGB): white, magenta, orange, black — visible on
/// viridis's blue and its yellow. The window's heat map uses them too.
pub const OVERLAY_RGB: [[u8; 3]; 4] = [[255, 255, 255], [230, 40, 140], [255, 140, 0], [0, 0, 0]];

const OVERLAY_COLORS: [RGBColor; 4] = [
    RGBColor(OVERLAY_RGB[0][0], OVERLAY_RGB[0][1], OVERLAY_RGB[0][2]),
    RGBColor(OVERLAY_RGB[1][0], OVERLAY_RGB[1][1], OVERLAY_RGB[1][2]),
    RGBColor(OVERLAY_RGB[2][0], OVERLAY_RGB[2][1], OVERLAY_RGB[2][2]),
    RGBColor(OVERLAY_RGB[3][0], OVERLAY_RGB[3][1], OVERLAY_RGB[3][2]),
];

/// The legend's entries: (name, colour, whether it is the failed-run cross).
fn legend_entries(plot: &Plot, xr: Range, yr: Range) -> Vec<(String, Option<RGBColor>, bool)> {
    let mut out = Vec::new();
    match &plot.content {
        PlotContent::Timings(_) => {}
        PlotContent::Lines {
            lines, failed_x, ..
        } => {
            for (i, l) in lines.iter().enumerate() {
                out.push((
                    l.name.clone(),
                    Some(LINE_COLORS[i % LINE_COLORS.len()]),
                    false,
                ));
            }
            if !failed_x.is_empty() {
                out.push((format!("failed run ({})", failed_x.len()), None, true));
            }
        }
        PlotContent::Heat(map) => {
            for (i, l) in map.overlays.iter().enumerate() {
                if !visible(l, plot, xr, yr) {
                    continue;
                }
                let c = OVERLAY_COLORS[i % OVERLAY_COLORS.len()];
                // White on white would not show in the strip: a grey stands for it.
                let c = if c == RGBColor(255, 255, 255) {
                    RGBColor(150, 150, 150)
                } else {
                    c
                };
                out.push((l.name.clone(), Some(c), false));
            }
            let failed = map.failed.iter().filter(|&&f| f).count();
            if failed > 0 {
                out.push((format!("failed run ({failed})"), None, true));
            }
        }
    }
    out
}

/// Whether some point of `line` lies inside the plot's ranges (an overlay outside
/// them is neither drawn nor in the legend).
fn visible(line: &Line, plot: &Plot, xr: Range, yr: Range) -> bool {
    line.points.iter().any(|p| {
        let (x, y) = (axis_value(p[0], plot.log_x), axis_value(p[1], plot.log_y));
        matches!((x, y), (Some(x), Some(y)) if (xr.lo..=xr.hi).contains(&x) && (yr.lo..=yr.hi).contains(&y))
    })
}

/// Draws a curve: its runs of consecutive drawable points joined (or dots).
fn draw_line<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    line: &Line,
    color: RGBColor,
    s: f64,
    to_pixel: &dyn Fn([f64; 2]) -> Option<(i32, i32)>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let width = (2.0 * s).round().max(1.0) as u32;
    if line.points_only {
        for p in &line.points {
            if let Some(at) = to_pixel(*p) {
                area.draw(&Circle::new(at, (3.0 * s).round() as i32, color.filled()))?;
            }
        }
        return Ok(());
    }
    let mut run: Vec<(i32, i32)> = Vec::new();
    let flush = |run: &mut Vec<(i32, i32)>| -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        if run.len() == 1 {
            area.draw(&Circle::new(
                run[0],
                (3.0 * s).round() as i32,
                color.filled(),
            ))?;
        } else if run.len() > 1 {
            area.draw(&PathElement::new(
                std::mem::take(run),
                color.stroke_width(width),
            ))?;
        }
        run.clear();
        Ok(())
    };
    for p in &line.points {
        match to_pixel(*p) {
            Some(at) => run.push(at),
            None => flush(&mut run)?,
        }
    }
    flush(&mut run)
}

/// An ✕ of half-size `r` at `c`.
fn cross<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    c: (i32, i32),
    r: i32,
    color: RGBColor,
    width: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let style = color.stroke_width(width);
    area.draw(&PathElement::new(
        vec![(c.0 - r, c.1 - r), (c.0 + r, c.1 + r)],
        style,
    ))?;
    area.draw(&PathElement::new(
        vec![(c.0 - r, c.1 + r), (c.0 + r, c.1 - r)],
        style,
    ))
}

/// The cell edges around grid values (midpoints; the outer cells as wide as their
/// neighbour's half-gap), in axis units.
pub fn cell_edges(values: &[f64], log: bool) -> Vec<f64> {
    let v: Vec<f64> = values
        .iter()
        .map(|&x| axis_value(x, log).unwrap_or(f64::NAN))
        .collect();
    match v.len() {
        0 => Vec::new(),
        1 => vec![v[0] - 0.5, v[0] + 0.5],
        n => {
            let mut edges = Vec::with_capacity(n + 1);
            edges.push(v[0] - 0.5 * (v[1] - v[0]));
            edges.extend(v.windows(2).map(|w| 0.5 * (w[0] + w[1])));
            edges.push(v[n - 1] + 0.5 * (v[n - 1] - v[n - 2]));
            edges
        }
    }
}

/// How a heat map's values map to viridis: linearly, or by log10 where the values are
/// positive and span more than a factor of 100 (a blow-up would wash out the rest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColourScale {
    /// The range, in scale units (log10 of the values when `log`).
    pub lo: f64,
    /// The range's top.
    pub hi: f64,
    /// Whether the scale is log10.
    pub log: bool,
    /// Whether some value lies below `lo` (a fixed range): the bar says ≤.
    pub below: bool,
    /// Whether some value lies above `hi`: the bar says ≥.
    pub above: bool,
}

impl ColourScale {
    /// The scale of `values` (those present and finite).
    pub fn of(values: &[Option<f64>]) -> Self {
        let present: Vec<f64> = values
            .iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        let (lo, hi) = present
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        if !lo.is_finite() {
            return Self {
                lo: 0.0,
                hi: 1.0,
                log: false,
                below: false,
                above: false,
            };
        }
        let log = lo > 0.0 && hi / lo > 100.0;
        let (lo, hi) = if log {
            (lo.log10(), hi.log10())
        } else {
            (lo, hi)
        };
        let hi = if hi > lo { hi } else { lo + 1.0 };
        Self {
            lo,
            hi,
            log,
            below: false,
            above: false,
        }
    }

    /// The scale of `values` over a fixed `range` when given (linear; the values
    /// beyond it take the end colours), else [`ColourScale::of`].
    pub fn within(values: &[Option<f64>], range: Option<(f64, f64)>) -> Self {
        match range {
            Some((lo, hi)) if hi > lo => {
                let present = || values.iter().flatten().filter(|v| v.is_finite());
                Self {
                    lo,
                    hi,
                    log: false,
                    below: present().any(|&v| v < lo),
                    above: present().any(|&v| v > hi),
                }
            }
            _ => Self::of(values),
        }
    }

    /// Where `v` falls, 0 to 1.
    pub fn fraction(&self, v: f64) -> f64 {
        let v = if self.log { v.max(1e-300).log10() } else { v };
        ((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0)
    }

    fn color(&self, v: f64) -> RGBColor {
        let [r, g, b] = colormap::viridis(self.fraction(v) as f32);
        RGBColor((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8)
    }
}

/// The colour bar: a column of viridis from `top` to `bottom` at `x`, labelled ticks,
/// its title rotated beside it.
fn colour_bar<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    scale: &ColourScale,
    title: &str,
    (x, top, bottom): (i32, i32, i32),
    s: f64,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let w = (18.0 * s).round() as i32;
    let steps = 64;
    for i in 0..steps {
        let f0 = i as f64 / steps as f64;
        let f1 = (i + 1) as f64 / steps as f64;
        let y0 = bottom - ((bottom - top) as f64 * f1).round() as i32;
        let y1 = bottom - ((bottom - top) as f64 * f0).round() as i32;
        let [r, g, b] = colormap::viridis(((f0 + f1) / 2.0) as f32);
        root.draw(&Rectangle::new(
            [(x, y0), (x + w, y1)],
            RGBColor((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8).filled(),
        ))?;
    }
    root.draw(&Rectangle::new(
        [(x, top), (x + w, bottom)],
        BLACK.stroke_width(1),
    ))?;
    let range = Range {
        lo: scale.lo,
        hi: scale.hi,
    };
    let font = |size: f64| TextStyle::from((FONT, size * s).into_font()).color(&BLACK);
    let mut bar_ticks = ticks(range, scale.log, f64::from(bottom - top), 40.0 * s);
    // A fixed range's ends, marked ≤ / ≥ where values lie beyond them.
    for (flag, at, sign) in [(scale.below, scale.lo, "≤ "), (scale.above, scale.hi, "≥ ")] {
        if flag {
            bar_ticks.retain(|t| (t.position - at).abs() > 0.08 * (scale.hi - scale.lo));
            bar_ticks.push(Tick {
                position: at,
                gap: 1.0,
                label: format!("{sign}{}", crate::lessons::format::number(at)),
            });
        }
    }
    for t in bar_ticks {
        let y = bottom
            - ((t.position - scale.lo) / (scale.hi - scale.lo) * f64::from(bottom - top)).round()
                as i32;
        root.draw(&PathElement::new(
            vec![(x + w, y), (x + w + (5.0 * s) as i32, y)],
            BLACK.stroke_width(1),
        ))?;
        root.draw(&Text::new(
            t.label,
            (x + w + (8.0 * s) as i32, y),
            font(13.0).pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    let (width, _) = root.dim_in_pixel();
    root.draw(&Text::new(
        title.to_owned(),
        (width as i32 - (22.0 * s) as i32, (top + bottom) / 2),
        font(15.0)
            .transform(FontTransform::Rotate90)
            .pos(Pos::new(HPos::Center, VPos::Top)),
    ))?;
    Ok(())
}

/// What `geolab plot` draws from a CSV file geolab wrote.
#[derive(Debug, Clone, Default)]
pub struct CsvPlotSpec {
    /// The x column.
    pub x: String,
    /// The y columns (one line each), or the one y column of a heat map.
    pub ys: Vec<String>,
    /// The heat map's value column: then x and the one y are the grid's axes.
    pub heat: Option<String>,
    /// Log10 x axis.
    pub log_x: bool,
    /// Log10 y axis.
    pub log_y: bool,
}

/// A plot of columns of a CSV text (a sweep's rows, a series): lines of `ys` against
/// `x` (rows whose `status` column says `failed` as crosses), or a heat map of `heat`
/// over the distinct values of `x` and `y`. Errors name the missing column and list
/// the file's columns; a cell that is not a number is a gap.
pub fn from_csv(text: &str, name: &str, spec: &CsvPlotSpec) -> Result<Plot, String> {
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| format!("{name}: cannot read its header: {e}"))?
        .iter()
        .map(str::to_owned)
        .collect();
    let column = |c: &str| {
        header.iter().position(|h| h == c).ok_or_else(|| {
            format!(
                "{name} has no column `{c}`; its columns are {}",
                header.join(", ")
            )
        })
    };
    let x = column(&spec.x)?;
    let ys = spec
        .ys
        .iter()
        .map(|c| column(c))
        .collect::<Result<Vec<_>, _>>()?;
    if ys.is_empty() {
        return Err("name at least one y column (--y COL)".into());
    }
    let status = header.iter().position(|h| h == "status");
    let mut rows: Vec<Vec<String>> = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let record = record.map_err(|e| format!("{name}: row {}: {e}", i + 2))?;
        rows.push(record.iter().map(str::to_owned).collect());
    }
    let number = |row: &[String], c: usize| row.get(c).and_then(|v| v.trim().parse::<f64>().ok());
    let failed = |row: &[String]| status.is_some_and(|s| row.get(s).is_some_and(|v| v == "failed"));
    if let Some(heat) = &spec.heat {
        let [y] = ys[..] else {
            return Err("a heat map takes one --y column (the grid's second axis)".into());
        };
        let z = column(heat)?;
        let distinct = |c: usize| {
            let mut v: Vec<f64> = rows.iter().filter_map(|r| number(r, c)).collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        };
        let (xs, yv) = (distinct(x), distinct(y));
        if xs.is_empty() || yv.is_empty() {
            return Err(format!(
                "{name}: no numbers in `{}` or `{}`",
                spec.x, spec.ys[0]
            ));
        }
        let mut values = vec![None; xs.len() * yv.len()];
        let mut fails = vec![false; xs.len() * yv.len()];
        for r in &rows {
            let (Some(a), Some(b)) = (number(r, x), number(r, y)) else {
                continue;
            };
            let (Ok(ix), Ok(iy)) = (
                xs.binary_search_by(|v| v.total_cmp(&a)),
                yv.binary_search_by(|v| v.total_cmp(&b)),
            ) else {
                continue;
            };
            values[ix * yv.len() + iy] = number(r, z);
            fails[ix * yv.len() + iy] = failed(r);
        }
        return Ok(Plot {
            title: format!("{heat} over {} × {}", spec.x, spec.ys[0]),
            x_label: spec.x.clone(),
            y_label: spec.ys[0].clone(),
            log_x: spec.log_x,
            log_y: spec.log_y,
            x_categories: None,
            y_categories: None,
            content: PlotContent::Heat(HeatMap {
                xs,
                ys: yv,
                values,
                failed: fails,
                value_label: heat.clone(),
                overlays: Vec::new(),
                color_range: None,
            }),
        });
    }
    let lines = ys
        .iter()
        .zip(&spec.ys)
        .map(|(&c, label)| Line {
            name: label.clone(),
            points: rows
                .iter()
                .filter_map(|r| Some([number(r, x)?, number(r, c).unwrap_or(f64::NAN)]))
                .collect(),
            points_only: false,
        })
        .collect();
    let failed_x = rows
        .iter()
        .filter(|r| failed(r))
        .filter_map(|r| number(r, x))
        .collect();
    Ok(Plot {
        title: format!("{} against {}", spec.ys.join(", "), spec.x),
        x_label: spec.x.clone(),
        y_label: match &spec.ys[..] {
            [one] => one.clone(),
            _ => "value".to_owned(),
        },
        log_x: spec.log_x,
        log_y: spec.log_y,
        x_categories: None,
        y_categories: None,
        content: PlotContent::Lines {
            lines,
            failed_x,
            markers: Vec::new(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines() -> Plot {
        Plot {
            title: "volume against λ".into(),
            x_label: "λ".into(),
            y_label: "volume ratio".into(),
            log_x: false,
            log_y: false,
            x_categories: None,
            y_categories: None,
            content: PlotContent::Lines {
                lines: vec![Line {
                    name: "volume_ratio".into(),
                    points: vec![[0.1, 0.9], [0.2, 0.8], [0.3, f64::NAN], [0.4, 0.6]],
                    points_only: false,
                }],
                failed_x: vec![0.3],
                markers: vec![(0.25, "k_PB".into())],
            },
        }
    }

    fn heat() -> Plot {
        Plot {
            title: "volume kept".into(),
            x_label: "λ".into(),
            y_label: "μ".into(),
            log_x: false,
            log_y: false,
            x_categories: None,
            y_categories: Some(vec![(-0.5, "low".into()), (-0.3, "high".into())]),
            content: PlotContent::Heat(HeatMap {
                xs: vec![0.1, 0.2, 0.3],
                ys: vec![-0.5, -0.3],
                values: vec![Some(1.0), Some(2.0), None, Some(1e6), Some(0.5), Some(0.9)],
                failed: vec![false, false, true, false, false, false],
                value_label: "volume ratio".into(),
                overlays: vec![Line {
                    name: "μ = −λ".into(),
                    points: vec![[0.1, -0.1], [0.3, -0.3]],
                    points_only: false,
                }],
                color_range: None,
            }),
        }
    }

    /// The SVG is XML with the axis titles and at least three tick labels per axis;
    /// the PNG decodes at print size.
    #[test]
    fn svg_carries_its_labels_and_png_decodes() {
        for plot in [lines(), heat()] {
            let svg = to_svg(&plot).unwrap();
            assert!(
                svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
                "{}",
                &svg[..80]
            );
            assert!(
                svg.contains(&plot.x_label)
                    && svg.contains(&plot.y_label)
                    && svg.contains(&plot.title)
            );
            let texts = svg.matches("<text").count();
            assert!(texts >= 3 + 3 + 3, "{texts} text elements");
            let png = to_png(&plot).unwrap();
            let image = image::load_from_memory(&png).unwrap();
            assert_eq!((image.width(), image.height()), (1920, 1280));
        }
        let svg = to_svg(&lines()).unwrap();
        assert!(svg.contains("failed run (1)") && svg.contains("k_PB"));
    }

    #[test]
    fn a_csv_plots_as_lines_or_a_heat_map_and_names_a_missing_column() {
        let text = "a,b,status,v\n1,1,ok,0.5\n1,2,failed,\n2,1,ok,0.7\n2,2,ok,0.9\n";
        let spec = CsvPlotSpec {
            x: "a".into(),
            ys: vec!["v".into()],
            ..Default::default()
        };
        let plot = from_csv(text, "t.csv", &spec).unwrap();
        let PlotContent::Lines {
            lines, failed_x, ..
        } = &plot.content
        else {
            panic!()
        };
        assert_eq!(
            (lines[0].points.len(), failed_x.as_slice()),
            (4, &[1.0][..])
        );
        let heat = CsvPlotSpec {
            x: "a".into(),
            ys: vec!["b".into()],
            heat: Some("v".into()),
            ..Default::default()
        };
        let PlotContent::Heat(map) = from_csv(text, "t.csv", &heat).unwrap().content else {
            panic!()
        };
        assert_eq!(
            (map.values.clone(), map.failed.clone()),
            (
                vec![Some(0.5), None, Some(0.7), Some(0.9)],
                vec![false, true, false, false]
            )
        );
        let bad = CsvPlotSpec {
            x: "nope".into(),
            ys: vec!["v".into()],
            ..Default::default()
        };
        let e = from_csv(text, "t.csv", &bad).unwrap_err();
        assert!(e.contains("`nope`") && e.contains("a, b, status, v"), "{e}");
    }

    #[test]
    fn an_empty_plot_is_an_error_not_a_blank_picture() {
        let mut plot = lines();
        plot.content = PlotContent::Lines {
            lines: Vec::new(),
            failed_x: Vec::new(),
            markers: Vec::new(),
        };
        assert!(matches!(to_svg(&plot), Err(PlotError::Empty(_))));
    }

    #[test]
    fn a_colour_scale_goes_log_over_a_blow_up() {
        let s = ColourScale::of(&[Some(1.0), Some(1e6), None]);
        assert!(s.log && (s.fraction(1e3) - 0.5).abs() < 1e-12);
        let s = ColourScale::of(&[Some(-1.0), Some(1.0)]);
        assert!(!s.log && s.fraction(0.0) == 0.5);
        let s = ColourScale::within(&[Some(-3e16), Some(1.0), Some(4e15)], Some((0.5, 1.5)));
        assert!(!s.log && s.below && s.above && s.fraction(1.0) == 0.5 && s.fraction(4e15) == 1.0);
    }
}
