//! Publication plots: one style for every figure (the paper-figure examples and
//! `braidmesh study accuracy`), drawn once as SVG and rendered from that SVG to PNG (resvg)
//! and PDF (svg2pdf), so the three files agree and all are antialiased.
//!
//! The style is sized for a journal column: the canvas is [`COLUMN_PX`] = 800 px wide for
//! 8.5 cm, so the PNG ([`PNG_SCALE`]) has 300 dpi at that width and the PDF ([`PDF_DPI`])
//! opens at 8.5 cm with 6.5–7.5 pt text. Text is DejaVu Sans, committed under
//! `assets/fonts/` (Bitstream Vera license) and used both for the text metrics of the
//! layout and for rendering, so no system font is consulted. The colours are the
//! Okabe–Ito set (distinct for colour-blind readers), picked so that the pairs drawn
//! together also differ in lightness (greyscale print); series that share a colour differ
//! by dash or marker. Ticks read `10`, not `10.0` ([`tick`]).
//!
//! A figure is either a [`Plot`] (lines, dots, bands, reference lines, notes, a legend)
//! or any plotters drawing made with [`svg_canvas`]; [`write_figure`] writes the SVG, PNG
//! and PDF of either.

use crate::error::{Error, Result};
pub use plotters;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// Canvas width (px) of a one-column figure (8.5 cm); wider figures span two columns.
pub const COLUMN_PX: u32 = 800;
/// PNG pixels per canvas pixel: 800 px → 1000 px, 8.5 cm at 300 dpi.
pub const PNG_SCALE: f32 = 1.25;
/// Canvas pixels per inch in the PDF: 800 px open as 8.5 cm.
pub const PDF_DPI: f32 = COLUMN_PX as f32 / (8.5 / 2.54);
/// The font family name the SVG uses (mapped to the committed DejaVu Sans).
pub const FAMILY: &str = "sans-serif";
/// The committed DejaVu Sans.
pub static FONT_DATA: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

/// Title size (px).
pub const TITLE_PX: u32 = 23;
/// Axis description size (px).
pub const AXIS_PX: u32 = 22;
/// Tick label size (px).
pub const TICK_PX: u32 = 20;
/// Legend text size (px).
pub const LEGEND_PX: u32 = 19;
/// Note and annotation size (px).
pub const NOTE_PX: u32 = 19;
/// Width of a data line (px).
pub const LINE_PX: u32 = 3;
/// Width of a reference line (axes, θmin, lock onsets) (px).
pub const THIN_PX: u32 = 2;
/// Radius of a dot marker (px).
pub const DOT_PX: u32 = 4;

/// Okabe–Ito blue, darkened (the φ ≡ 0 case; dark in greyscale).
pub const BLUE: RGBColor = RGBColor(0, 84, 147);
/// Okabe–Ito vermillion (the φ-free case; mid grey in greyscale).
pub const VERMILLION: RGBColor = RGBColor(213, 94, 0);
/// Okabe–Ito sky blue.
pub const SKY: RGBColor = RGBColor(86, 180, 233);
/// Okabe–Ito bluish green.
pub const GREEN: RGBColor = RGBColor(0, 158, 115);
/// Okabe–Ito orange.
pub const ORANGE: RGBColor = RGBColor(230, 159, 0);
/// Okabe–Ito reddish purple.
pub const PURPLE: RGBColor = RGBColor(204, 121, 167);
/// Neutral grey of secondary series and reference lines.
pub const GREY: RGBColor = RGBColor(95, 95, 95);
/// Black.
pub const INK: RGBColor = RGBColor(0, 0, 0);

/// Register the committed font for plotters' text metrics (idempotent).
pub fn init_fonts() -> Result<()> {
    plotters::style::register_font(FAMILY, FontStyle::Normal, FONT_DATA).map_err(|_| {
        plot_error(
            Path::new(FAMILY),
            "the committed DejaVu font could not be parsed",
        )
    })
}

fn plot_error(path: &Path, message: impl std::fmt::Display) -> Error {
    Error::io(path, std::io::Error::other(message.to_string()))
}

/// A tick label: at most six decimals, trailing zeros dropped (`10`, `0.25`, `-0.05`),
/// never `-0`.
pub fn tick(v: f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// A tick label of a log axis: `1e-6`, or the plain number from 0.01 to 10⁴.
pub fn tick_log(v: f64) -> String {
    if v > 0.0 && (1e-2..1e4).contains(&v) {
        tick((v * 1e4).round() / 1e4)
    } else {
        format!("{v:.0e}")
    }
}

/// The viridis colour map at `t` in [0, 1]: perceptually ordered and monotone in
/// lightness, so it reads in greyscale and for colour-blind readers.
pub fn ramp(t: f64) -> RGBColor {
    const STOPS: [[f64; 3]; 9] = [
        [68.0, 1.0, 84.0],
        [71.0, 44.0, 122.0],
        [59.0, 81.0, 139.0],
        [44.0, 113.0, 142.0],
        [33.0, 144.0, 141.0],
        [39.0, 173.0, 129.0],
        [92.0, 200.0, 99.0],
        [170.0, 220.0, 50.0],
        [253.0, 231.0, 37.0],
    ];
    let s = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (s.floor() as usize).min(STOPS.len() - 2);
    let w = s - i as f64;
    let c = |k: usize| (STOPS[i][k] + w * (STOPS[i + 1][k] - STOPS[i][k])).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A solid line.
    Solid,
    /// A dashed line (its legend swatch is dashed too).
    Dashed,
    /// A solid line with a dot at every point.
    Markers,
    /// Dots only.
    Dots,
}

/// One curve of a [`Plot`].
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text; `None` keeps the series out of the legend.
    pub label: Option<String>,
    /// Points in data coordinates; non-finite points break the line.
    pub pts: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Line or dots.
    pub kind: Kind,
    /// Line width (px).
    pub width: u32,
}

impl Series {
    /// A series of the default width; an empty `label` keeps it out of the legend.
    pub fn new(label: &str, pts: Vec<(f64, f64)>, color: RGBColor, kind: Kind) -> Self {
        Series {
            label: (!label.is_empty()).then(|| label.to_string()),
            pts,
            color,
            kind,
            width: LINE_PX,
        }
    }
    /// The same series with line width `w` (px).
    pub fn width(mut self, w: u32) -> Self {
        self.width = w;
        self
    }
}

/// Marker of a legend entry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Marker {
    /// No marker.
    None,
    /// A filled dot.
    Dot,
    /// A filled triangle.
    Triangle,
    /// An open circle.
    Ring,
    /// A cross.
    Cross,
}

/// One legend line: a swatch (line, dashed line and/or marker) and its text.
#[derive(Clone, Debug)]
pub struct Entry {
    /// Text.
    pub label: String,
    /// Colour of the swatch.
    pub color: RGBColor,
    /// Line of the swatch: `None`, or `Some(dashed)`.
    pub line: Option<bool>,
    /// Marker drawn at the middle of the swatch.
    pub marker: Marker,
    /// Line width (px).
    pub width: u32,
}

impl Entry {
    /// The legend entry of a labelled series.
    pub fn of(s: &Series) -> Option<Entry> {
        let label = s.label.clone()?;
        let (line, marker) = match s.kind {
            Kind::Solid => (Some(false), Marker::None),
            Kind::Dashed => (Some(true), Marker::None),
            Kind::Markers => (Some(false), Marker::Dot),
            Kind::Dots => (None, Marker::Dot),
        };
        Some(Entry {
            label,
            color: s.color,
            line,
            marker,
            width: s.width,
        })
    }
}

/// Where a legend sits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Corner {
    /// Inside the plotting area, upper left.
    UpperLeft,
    /// Inside the plotting area, upper right.
    UpperRight,
    /// Inside the plotting area, lower left.
    LowerLeft,
    /// Inside the plotting area, lower right.
    LowerRight,
    /// In a column right of the chart.
    Outside,
}

const SWATCH: i32 = 34;

/// Width and height (px) of the legend box of `entries` in `columns` columns.
pub fn legend_box<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
    columns: usize,
) -> (i32, i32) {
    let (w, h, _) = legend_size(area, entries, columns);
    (w, h)
}

/// The size (px) of a legend box with `columns` columns, and its column widths.
fn legend_size<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
    columns: usize,
) -> (i32, i32, Vec<i32>) {
    let font: TextStyle = (FAMILY, LEGEND_PX).into();
    let rows = entries.len().div_ceil(columns.max(1));
    let mut widths = vec![0i32; columns.max(1)];
    for (k, e) in entries.iter().enumerate() {
        let w = area
            .estimate_text_size(&e.label, &font)
            .map_or(10 * e.label.len() as i32, |s| s.0 as i32);
        let c = k / rows.max(1);
        widths[c] = widths[c].max(SWATCH + 8 + w);
    }
    let pad = 8;
    let w = widths.iter().sum::<i32>() + 14 * (widths.len() as i32 - 1) + 2 * pad;
    let h = rows as i32 * row_height() + 2 * pad - 4;
    (w, h, widths)
}

/// The height (px) of a legend of `rows` rows drawn with [`Corner::Outside`], with its margins.
pub fn legend_rows_px(rows: usize) -> u32 {
    (rows as i32 * row_height() + 16) as u32
}

fn row_height() -> i32 {
    (LEGEND_PX as f64 * 1.4).round() as i32
}

/// Draw a legend whose box has its `corner` at pixel `at` of `area` (for
/// [`Corner::Outside`], `at` is the upper-left corner), entries filled column by column.
pub fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
    corner: Corner,
    at: (i32, i32),
    columns: usize,
) -> std::result::Result<(), String> {
    if entries.is_empty() {
        return Ok(());
    }
    let (w, h, widths) = legend_size(area, entries, columns);
    let (x0, y0) = match corner {
        Corner::UpperLeft | Corner::Outside => at,
        Corner::UpperRight => (at.0 - w, at.1),
        Corner::LowerLeft => (at.0, at.1 - h),
        Corner::LowerRight => (at.0 - w, at.1 - h),
    };
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    if corner != Corner::Outside {
        area.draw(&Rectangle::new(
            [(x0, y0), (x0 + w, y0 + h)],
            WHITE.mix(0.9).filled(),
        ))
        .map_err(e)?;
        area.draw(&Rectangle::new(
            [(x0, y0), (x0 + w, y0 + h)],
            RGBColor(150, 150, 150).stroke_width(1),
        ))
        .map_err(e)?;
    }
    let rows = entries.len().div_ceil(columns.max(1));
    let font = (FAMILY, LEGEND_PX).into_font().color(&INK);
    for (k, en) in entries.iter().enumerate() {
        let (c, r) = (k / rows, k % rows);
        let x = x0 + 8 + widths[..c].iter().sum::<i32>() + 14 * c as i32;
        let y = y0 + 8 + r as i32 * row_height() + row_height() / 2 - 2;
        swatch(area, en, (x, y)).map_err(e)?;
        area.draw(&Text::new(
            en.label.clone(),
            (x + SWATCH + 8, y),
            font.clone().pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(e)?;
    }
    Ok(())
}

fn swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    en: &Entry,
    (x, y): (i32, i32),
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let style = en.color.stroke_width(en.width);
    match en.line {
        Some(false) => area.draw(&PathElement::new(vec![(x, y), (x + SWATCH, y)], style))?,
        Some(true) => {
            let (on, off) = dash(en.width);
            let mut a = x;
            while a < x + SWATCH {
                let b = (a + on as i32).min(x + SWATCH);
                area.draw(&PathElement::new(vec![(a, y), (b, y)], style))?;
                a = b + off as i32;
            }
        }
        None => {}
    }
    marker(area, en.marker, (x + SWATCH / 2, y), en.color)
}

/// Draw a marker at pixel `p`.
fn marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    m: Marker,
    p: (i32, i32),
    c: RGBColor,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    match m {
        Marker::None => Ok(()),
        Marker::Dot => area.draw(&Circle::new(p, DOT_PX + 1, c.filled())),
        Marker::Triangle => area.draw(&TriangleMarker::new(p, 7, c.filled())),
        Marker::Ring => area.draw(&Circle::new(p, 7, c.stroke_width(2))),
        Marker::Cross => area.draw(&Cross::new(p, 7, c.stroke_width(2))),
    }
}

/// Dash and gap (px) of a dashed line of width `w`.
pub fn dash(w: u32) -> (u32, u32) {
    (4 * w + 4, 2 * w + 3)
}

/// A colour bar: what a colour means, with ticks and a label that names the quantity
/// and its unit.
#[derive(Clone, Debug)]
pub struct ColorBar {
    /// Name and unit, e.g. `mean plateau force [N]`.
    pub label: String,
    /// Value at the bottom.
    pub lo: f64,
    /// Value at the top.
    pub hi: f64,
    /// Colours of equal bands from `lo` to `hi` (discrete levels); empty: [`ramp`].
    pub bands: Vec<RGBColor>,
    /// Tick values.
    pub ticks: Vec<f64>,
}

/// Width (px) that [`draw_colorbar`] needs.
pub const COLORBAR_PX: u32 = 130;

/// Draw a colour bar whose bar has its left edge at pixel `x` of `area`, from pixel row
/// `top` (the `hi` end) to `bottom` (the `lo` end).
pub fn draw_colorbar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    bar: &ColorBar,
    x: i32,
    top: i32,
    bottom: i32,
) -> std::result::Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let bw = 22;
    let span = (bar.hi - bar.lo).max(f64::MIN_POSITIVE);
    let ypx = |v: f64| bottom as f64 - (v - bar.lo) / span * (bottom - top) as f64;
    let n = if bar.bands.is_empty() {
        120
    } else {
        bar.bands.len()
    };
    for k in 0..n {
        let a = bar.lo + span * k as f64 / n as f64;
        let b = bar.lo + span * (k + 1) as f64 / n as f64;
        let c = if bar.bands.is_empty() {
            ramp((k as f64 + 0.5) / n as f64)
        } else {
            bar.bands[k]
        };
        area.draw(&Rectangle::new(
            [(x, ypx(b).floor() as i32), (x + bw, ypx(a).ceil() as i32)],
            c.filled(),
        ))
        .map_err(e)?;
    }
    area.draw(&Rectangle::new(
        [(x, top), (x + bw, bottom)],
        INK.stroke_width(1),
    ))
    .map_err(e)?;
    let font: TextStyle = (FAMILY, TICK_PX).into();
    let mut widest = 0;
    for t in &bar.ticks {
        let y = ypx(*t).round() as i32;
        area.draw(&PathElement::new(
            vec![(x + bw, y), (x + bw + 5, y)],
            INK.stroke_width(1),
        ))
        .map_err(e)?;
        let label = tick(*t);
        widest = widest.max(
            area.estimate_text_size(&label, &font)
                .map_or(10 * label.len() as u32, |s| s.0),
        );
        area.draw(&Text::new(
            label,
            (x + bw + 8, y),
            font.clone().pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(e)?;
    }
    area.draw(&Text::new(
        bar.label.clone(),
        (x + bw + 16 + widest as i32, (top + bottom) / 2),
        TextStyle::from(
            (FAMILY, AXIS_PX)
                .into_font()
                .transform(FontTransform::Rotate270),
        )
        .pos(Pos::new(HPos::Center, VPos::Top)),
    ))
    .map_err(e)?;
    Ok(())
}

/// A line plot with optional reference lines, bands, notes, a scale bar and a legend.
#[derive(Clone, Debug)]
pub struct Plot {
    /// Title above the chart (empty: none).
    pub title: String,
    /// Description of the x axis.
    pub x_label: String,
    /// Description of the y axis.
    pub y_label: String,
    /// The curves, drawn in order.
    pub series: Vec<Series>,
    /// Vertical dashed lines: x, label, colour.
    pub vlines: Vec<(f64, String, RGBColor)>,
    /// Horizontal dashed lines: y, label, colour.
    pub hlines: Vec<(f64, String, RGBColor)>,
    /// Shaded vertical bands: x0, x1, label (lines split at `\n`), colour.
    pub bands: Vec<(f64, f64, String, RGBColor)>,
    /// Text centred above the data point (x, y).
    pub notes: Vec<(f64, f64, String)>,
    /// A horizontal scale bar: left end (x, y), length in x units, label.
    pub scale_bar: Option<(f64, f64, f64, String)>,
    /// Fixed x range (None: the data's, padded).
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range (None: the data's, padded).
    pub y_range: Option<(f64, f64)>,
    /// Canvas size (px); see [`COLUMN_PX`].
    pub size: (u32, u32),
    /// Where the legend sits.
    pub legend: Corner,
    /// Columns of the legend.
    pub legend_columns: usize,
    /// Put the labels of vertical lines near the top instead of near the bottom.
    pub vline_labels_top: bool,
    /// Put the labels of horizontal lines below the line at its left end, instead of above
    /// it at its right end.
    pub hline_labels_below: bool,
    /// Draw no x axis (pictures whose horizontal position means nothing; give a scale bar).
    pub hide_x_axis: bool,
    /// Draw no grid.
    pub no_grid: bool,
    /// A colour bar right of the chart (for series coloured by a parameter).
    pub colorbar: Option<ColorBar>,
}

impl Plot {
    /// An empty one-column plot.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Plot {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: vec![],
            vlines: vec![],
            hlines: vec![],
            bands: vec![],
            notes: vec![],
            scale_bar: None,
            x_range: None,
            y_range: None,
            size: (COLUMN_PX, 540),
            legend: Corner::UpperLeft,
            legend_columns: 1,
            vline_labels_top: false,
            hline_labels_below: false,
            hide_x_axis: false,
            no_grid: false,
            colorbar: None,
        }
    }

    fn range(&self, axis: usize) -> (f64, f64) {
        let fixed = if axis == 0 {
            self.x_range
        } else {
            self.y_range
        };
        if let Some(r) = fixed {
            return r;
        }
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for s in &self.series {
            for p in &s.pts {
                let v = if axis == 0 { p.0 } else { p.1 };
                if v.is_finite() {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
        }
        if !lo.is_finite() {
            return (0.0, 1.0);
        }
        let pad = if hi > lo { 0.05 * (hi - lo) } else { 1.0 };
        (lo - pad, hi + pad)
    }

    /// Write `dir/stem.svg`, `.png` and `.pdf` ([`write_figure`]); returns the three paths.
    pub fn save(&self, dir: &Path, stem: &str) -> Result<Vec<PathBuf>> {
        let target = dir.join(format!("{stem}.svg"));
        let svg = svg_canvas(&target, self.size, |root| self.draw(root))?;
        write_figure(dir, stem, &svg)
    }

    /// Draw into a plotters drawing area.
    pub fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let entries: Vec<Entry> = self.series.iter().filter_map(Entry::of).collect();
        let (root, bar_area) = match &self.colorbar {
            Some(_) => {
                let (pw, _) = root.dim_in_pixel();
                let (l, r) = root.split_horizontally(pw.saturating_sub(COLORBAR_PX));
                (l, Some(r))
            }
            None => (root, None),
        };
        let (root, legend_area) = if self.legend == Corner::Outside && !entries.is_empty() {
            let (w, _, _) = legend_size(&root, &entries, self.legend_columns);
            let (pw, _) = root.dim_in_pixel();
            let (l, r) = root.split_horizontally(pw.saturating_sub(w as u32 + 10));
            (l, Some(r))
        } else {
            (root, None)
        };
        let (x0, x1) = self.range(0);
        let (y0, y1) = self.range(1);
        let mut builder = ChartBuilder::on(&root);
        if !self.title.is_empty() {
            builder.caption(&self.title, (FAMILY, TITLE_PX));
        }
        let mut chart = builder
            .margin(14)
            .margin_right(22)
            .x_label_area_size(if self.hide_x_axis { 0 } else { 62 })
            .y_label_area_size(82)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        {
            let mut mesh = chart.configure_mesh();
            mesh.x_desc(&self.x_label)
                .y_desc(&self.y_label)
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| tick(*v))
                .label_style((FAMILY, TICK_PX))
                .axis_desc_style((FAMILY, AXIS_PX))
                .axis_style(INK.stroke_width(1))
                .light_line_style(RGBColor(240, 240, 240))
                .bold_line_style(RGBColor(215, 215, 215))
                .x_labels(7)
                .y_labels(7);
            if self.hide_x_axis {
                mesh.disable_x_axis().disable_x_mesh();
            }
            if self.no_grid {
                mesh.disable_mesh();
            }
            mesh.draw().map_err(e)?;
        }
        for (a, b, label, c) in &self.bands {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(*a, y0), (*b, y1)],
                    c.mix(0.12).filled(),
                )))
                .map_err(e)?;
            // one text line per '\n', centred in the band
            for (k, line) in label.lines().enumerate() {
                chart
                    .draw_series(std::iter::once(Text::new(
                        line.to_string(),
                        (0.5 * (a + b), y0 + (0.66 - 0.055 * k as f64) * (y1 - y0)),
                        (FAMILY, NOTE_PX)
                            .into_font()
                            .color(c)
                            .pos(Pos::new(HPos::Center, VPos::Bottom)),
                    )))
                    .map_err(e)?;
            }
        }
        for (y, label, c) in &self.hlines {
            let (on, off) = dash(THIN_PX);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(x0, *y), (x1, *y)],
                    on,
                    off,
                    c.stroke_width(THIN_PX),
                ))
                .map_err(e)?;
            if !label.is_empty() {
                chart
                    .draw_series(std::iter::once(Text::new(
                        label.clone(),
                        if self.hline_labels_below {
                            (x0 + 0.01 * (x1 - x0), *y - 0.012 * (y1 - y0))
                        } else {
                            (x1 - 0.01 * (x1 - x0), *y + 0.012 * (y1 - y0))
                        },
                        (FAMILY, NOTE_PX)
                            .into_font()
                            .color(c)
                            .pos(if self.hline_labels_below {
                                Pos::new(HPos::Left, VPos::Top)
                            } else {
                                Pos::new(HPos::Right, VPos::Bottom)
                            }),
                    )))
                    .map_err(e)?;
            }
        }
        let (px, py) = chart.plotting_area().get_pixel_range();
        let per_px = (x1 - x0) / (px.end - px.start).max(1) as f64;
        let note_font: TextStyle = (FAMILY, NOTE_PX).into();
        for (j, (x, label, c)) in self.vlines.iter().enumerate() {
            // The label goes right of its line unless it would reach the frame or the next
            // line; then left of it.
            let w = root
                .estimate_text_size(label, &note_font)
                .map_or(10.0 * label.len() as f64, |s| s.0 as f64)
                * per_px;
            let right = *x + 0.008 * (x1 - x0) + w < x1
                && !self
                    .vlines
                    .iter()
                    .any(|o| o.0 > *x && o.0 < *x + 0.016 * (x1 - x0) + w);
            let (on, off) = dash(THIN_PX);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(*x, y0), (*x, y1)],
                    on,
                    off,
                    c.stroke_width(THIN_PX),
                ))
                .map_err(e)?;
            if !label.is_empty() {
                let y = if self.vline_labels_top {
                    y1 - (0.04 + 0.07 * j as f64) * (y1 - y0)
                } else {
                    y0 + (0.04 + 0.07 * j as f64) * (y1 - y0)
                };
                let (at, h) = if right {
                    (*x + 0.008 * (x1 - x0), HPos::Left)
                } else {
                    (*x - 0.008 * (x1 - x0), HPos::Right)
                };
                chart
                    .draw_series(std::iter::once(Text::new(
                        label.clone(),
                        (at, y),
                        (FAMILY, NOTE_PX)
                            .into_font()
                            .color(c)
                            .pos(Pos::new(h, VPos::Center)),
                    )))
                    .map_err(e)?;
            }
        }
        let inside = |p: &(f64, f64)| p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1;
        for s in &self.series {
            let style = s.color.stroke_width(s.width);
            let dots: Vec<(f64, f64)> = s.pts.iter().copied().filter(inside).collect();
            if s.kind != Kind::Dots {
                for r in clip_polyline(&s.pts, (x0, x1), (y0, y1)) {
                    if s.kind == Kind::Dashed {
                        let (on, off) = dash(s.width);
                        chart
                            .draw_series(DashedLineSeries::new(r, on, off, style))
                            .map_err(e)?;
                    } else {
                        chart.draw_series(LineSeries::new(r, style)).map_err(e)?;
                    }
                }
            }
            if matches!(s.kind, Kind::Markers | Kind::Dots) {
                chart
                    .draw_series(
                        dots.iter()
                            .map(|p| Circle::new(*p, DOT_PX, s.color.filled())),
                    )
                    .map_err(e)?;
            }
        }
        for (x, y, t) in &self.notes {
            chart
                .draw_series(std::iter::once(Text::new(
                    t.clone(),
                    (*x, *y),
                    (FAMILY, NOTE_PX)
                        .into_font()
                        .color(&INK)
                        .pos(Pos::new(HPos::Center, VPos::Bottom)),
                )))
                .map_err(e)?;
        }
        if let Some((x, y, len, label)) = &self.scale_bar {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(*x, *y), (*x + *len, *y)],
                    INK.stroke_width(LINE_PX + 1),
                )))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    label.clone(),
                    (*x + 0.5 * len, *y + 0.012 * (y1 - y0)),
                    (FAMILY, NOTE_PX)
                        .into_font()
                        .color(&INK)
                        .pos(Pos::new(HPos::Center, VPos::Bottom)),
                )))
                .map_err(e)?;
        }
        if let (Some(area), Some(bar)) = (&bar_area, &self.colorbar) {
            draw_colorbar(area, bar, 6, py.start, py.end)?;
        }
        match (&legend_area, self.legend) {
            (Some(area), _) => draw_legend(
                area,
                &entries,
                Corner::Outside,
                (0, py.start),
                self.legend_columns,
            )?,
            (None, corner) => {
                let at = match corner {
                    Corner::UpperLeft | Corner::Outside => (px.start + 10, py.start + 10),
                    Corner::UpperRight => (px.end - 10, py.start + 10),
                    Corner::LowerLeft => (px.start + 10, py.end - 10),
                    Corner::LowerRight => (px.end - 10, py.end - 10),
                };
                draw_legend(&root, &entries, corner, at, self.legend_columns)?
            }
        }
        root.present().map_err(e)?;
        Ok(())
    }
}

/// Draw with `f` on an SVG canvas of `size` px and return the SVG text; `target` names
/// the file in error messages.
pub fn svg_canvas(
    target: &Path,
    size: (u32, u32),
    f: impl FnOnce(DrawingArea<SVGBackend, Shift>) -> std::result::Result<(), String>,
) -> Result<String> {
    init_fonts()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        f(root).map_err(|m| plot_error(target, m))?;
    }
    Ok(svg)
}

/// The usvg tree of an SVG with the committed font as its only font (`sans-serif`).
fn tree(svg: &str, target: &Path) -> Result<resvg::usvg::Tree> {
    let mut opt = resvg::usvg::Options {
        font_family: "DejaVu Sans".into(),
        ..Default::default()
    };
    let db = opt.fontdb_mut();
    db.load_font_data(FONT_DATA.to_vec());
    db.set_sans_serif_family("DejaVu Sans");
    resvg::usvg::Tree::from_str(svg, &opt).map_err(|e| plot_error(target, e))
}

/// PNG bytes of an SVG at `scale` PNG pixels per SVG pixel (antialiased, white where the
/// SVG draws nothing); at [`PNG_SCALE`] it declares 300 dpi.
pub fn png(svg: &str, scale: f32, target: &Path) -> Result<Vec<u8>> {
    use resvg::tiny_skia;
    let tree = tree(svg, target)?;
    let size = tree.size();
    let (w, h) = (
        (size.width() * scale).ceil() as u32,
        (size.height() * scale).ceil() as u32,
    );
    let mut pixmap =
        tiny_skia::Pixmap::new(w, h).ok_or_else(|| plot_error(target, "empty picture"))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    // Opaque RGB (the background is white), best compression, 300 dpi declared.
    let rgb: Vec<u8> = pixmap
        .pixels()
        .iter()
        .flat_map(|p| {
            let c = p.demultiply();
            [c.red(), c.green(), c.blue()]
        })
        .collect();
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Best);
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let dots_per_metre = (300.0 / 0.0254 * scale as f64 / PNG_SCALE as f64).round() as u32;
        enc.set_pixel_dims(Some(png::PixelDimensions {
            xppu: dots_per_metre,
            yppu: dots_per_metre,
            unit: png::Unit::Meter,
        }));
        let mut writer = enc.write_header().map_err(|e| plot_error(target, e))?;
        writer
            .write_image_data(&rgb)
            .map_err(|e| plot_error(target, e))?;
    }
    Ok(out)
}

/// PDF bytes of an SVG (vector, text embedded as a DejaVu subset), [`PDF_DPI`] canvas
/// pixels per inch.
pub fn pdf(svg: &str, target: &Path) -> Result<Vec<u8>> {
    let tree = tree(svg, target)?;
    svg2pdf::to_pdf(
        &tree,
        svg2pdf::ConversionOptions::default(),
        svg2pdf::PageOptions { dpi: PDF_DPI },
    )
    .map_err(|e| plot_error(target, e))
}

/// Write `dir/stem.svg`, `dir/stem.png` (rendered from the SVG at [`PNG_SCALE`]) and
/// `dir/stem.pdf`; returns the three paths.
pub fn write_figure(dir: &Path, stem: &str, svg: &str) -> Result<Vec<PathBuf>> {
    let svg_path = dir.join(format!("{stem}.svg"));
    let png_path = dir.join(format!("{stem}.png"));
    let pdf_path = dir.join(format!("{stem}.pdf"));
    let png_bytes = png(svg, PNG_SCALE, &png_path)?;
    let pdf_bytes = pdf(svg, &pdf_path)?;
    for (p, bytes) in [
        (&svg_path, svg.as_bytes()),
        (&png_path, &png_bytes[..]),
        (&pdf_path, &pdf_bytes[..]),
    ] {
        std::fs::write(p, bytes).map_err(|e| Error::io(p, e))?;
    }
    Ok(vec![svg_path, png_path, pdf_path])
}

/// Clip a polyline to the box [x0, x1] × [y0, y1] (Liang–Barsky per segment); returns
/// the visible runs. Non-finite points break the line.
pub fn clip_polyline(pts: &[(f64, f64)], x: (f64, f64), y: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let clip = |p: (f64, f64), q: (f64, f64)| -> Option<((f64, f64), (f64, f64))> {
        let (dx, dy) = (q.0 - p.0, q.1 - p.1);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (pk, qk) in [
            (-dx, p.0 - x.0),
            (dx, x.1 - p.0),
            (-dy, p.1 - y.0),
            (dy, y.1 - p.1),
        ] {
            if pk == 0.0 {
                if qk < 0.0 {
                    return None;
                }
            } else {
                let t = qk / pk;
                if pk < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
        (t0 <= t1).then_some((
            (p.0 + t0 * dx, p.1 + t0 * dy),
            (p.0 + t1 * dx, p.1 + t1 * dy),
        ))
    };
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for w in pts.windows(2) {
        let (p, q) = (w[0], w[1]);
        if !(p.0.is_finite() && p.1.is_finite() && q.0.is_finite() && q.1.is_finite()) {
            if cur.len() >= 2 {
                runs.push(std::mem::take(&mut cur));
            }
            cur.clear();
            continue;
        }
        match clip(p, q) {
            Some((a, b)) => {
                if cur.last() != Some(&a) {
                    if cur.len() >= 2 {
                        runs.push(std::mem::take(&mut cur));
                    }
                    cur = vec![a];
                }
                cur.push(b);
            }
            None => {
                if cur.len() >= 2 {
                    runs.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() >= 2 {
        runs.push(cur);
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_drop_trailing_zeros() {
        assert_eq!(tick(10.0), "10");
        assert_eq!(tick(0.25), "0.25");
        assert_eq!(tick(-0.05), "-0.05");
        assert_eq!(tick(0.1 + 0.2), "0.3");
        assert_eq!(tick(-1e-12), "0");
        assert_eq!(tick_log(1e-6), "1e-6");
        assert_eq!(tick_log(100.0), "100");
    }

    #[test]
    fn ramp_is_monotone_in_lightness() {
        let l = |c: RGBColor| 0.2126 * c.0 as f64 + 0.7152 * c.1 as f64 + 0.0722 * c.2 as f64;
        let ls: Vec<f64> = (0..=20).map(|k| l(ramp(k as f64 / 20.0))).collect();
        assert!(ls.windows(2).all(|w| w[1] > w[0]), "{ls:?}");
    }

    /// A plot renders to SVG, PNG and PDF; the PNG has the scaled size and antialiased
    /// (intermediate) grey levels, the PDF embeds the font.
    #[test]
    fn plot_renders_to_svg_png_pdf() {
        let mut p = Plot::new("t", "x [mm]", "y [N]");
        p.series.push(Series::new(
            "a",
            vec![(0.0, 0.0), (1.0, 1.0)],
            BLUE,
            Kind::Dashed,
        ));
        p.size = (200, 150);
        let svg = svg_canvas(Path::new("t.svg"), p.size, |r| p.draw(r)).unwrap();
        assert!(svg.contains("<svg") && svg.contains("x [mm]"));
        let png = png(&svg, 2.0, Path::new("t.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let w = u32::from_be_bytes([png[16], png[17], png[18], png[19]]);
        assert_eq!(w, 400);
        let pdf = pdf(&svg, Path::new("t.pdf")).unwrap();
        assert!(pdf.starts_with(b"%PDF"));
        assert!(pdf.windows(6).any(|w| w == b"DejaVu"));
    }
}
