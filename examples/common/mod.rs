//! Shared helpers of the paper-figure examples: running a paper case, SI post-processing,
//! CSV output, and line plots rendered to SVG and PNG with plotters.
//!
//! Fonts: plotters draws text with `ab_glyph` from the DejaVu Sans file committed under
//! `assets/fonts/` (Bitstream Vera license), so the pictures render identically on a
//! machine without system fonts.
#![allow(dead_code)]

use braidmesh::path::continuation::PathPoint;
use braidmesh::path::sensitivity::{tangent, Tangent};
use braidmesh::run::report::{nearest_index, profile};
use braidmesh::{LevelRow, ProfilePoint, RunOptions, Scene, Simulation};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::error::Error;
use std::path::{Path, PathBuf};

pub type Res<T> = Result<T, Box<dyn Error>>;

/// The font file used for every label.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Register the committed font under the family name "sans-serif" (idempotent).
pub fn init_fonts() -> Res<()> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| "the committed DejaVu font could not be parsed")?;
    Ok(())
}

/// `results/NAME/` (created).
pub fn out_dir(name: &str) -> Res<PathBuf> {
    let d = Path::new("results").join(name);
    std::fs::create_dir_all(&d).map_err(|e| format!("{}: {e}", d.display()))?;
    Ok(d)
}

/// Path of a scene under `paper_cases/`.
pub fn paper_case(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("paper_cases")
        .join(file)
}

/// A solved load path with its SI reports.
pub struct Run {
    pub sim: Simulation,
    pub points: Vec<PathPoint>,
    pub reports: Vec<LevelRow>,
    /// Wall-clock time of the continuation alone [s].
    pub seconds: f64,
}

impl Run {
    /// Millimetres per scaled length.
    pub fn mm(&self) -> f64 {
        self.sim.scales().length * 1e3
    }
    /// N/mm per scaled stiffness (also J/mm² → N/mm for energy curvatures).
    pub fn n_per_mm(&self) -> f64 {
        self.sim.scales().force() / self.sim.scales().length * 1e-3
    }
    /// Exact sensitivity at every level.
    pub fn tangents(&self) -> Res<Vec<Tangent>> {
        self.points
            .iter()
            .map(|p| tangent(self.sim.problem(), &p.x, -p.force).map_err(|e| e.into()))
            .collect()
    }
    /// Profile (θ, φ, r, z against v) of level `i` with `n` samples.
    pub fn profile(&self, i: usize, n: usize) -> Vec<ProfilePoint> {
        profile(self.sim.problem(), self.sim.scales(), &self.points[i], n)
    }
    /// Index of the level nearest to δ = `mm`.
    pub fn nearest(&self, mm: f64) -> usize {
        nearest_index(self.reports.iter().map(|r| r.displacement_mm), mm).unwrap_or(0)
    }
    /// Whether some θ coefficient of level `i` sits on the lower bound θmin (the bound
    /// is active: by the convex-hull property θ(v) ≥ θmin everywhere, with equality
    /// reached where the core locks).
    pub fn locked(&self, i: usize) -> bool {
        let pr = self.sim.problem();
        pr.disc
            .theta_coefficients(&self.points[i].x)
            .iter()
            .any(|&t| braidmesh::solver::active_set::on_lower(t, pr.theta_bounds.0))
    }
    /// Lock onset: the first level with a θ coefficient on θmin, if any.
    pub fn lock_onset(&self) -> Option<usize> {
        (0..self.points.len()).find(|&i| self.locked(i))
    }
    /// First level where the locked length (θ within `report::LOCK_TOL` of θmin) is > 0.
    pub fn visible_lock(&self) -> Option<usize> {
        self.reports.iter().position(|r| r.locked_length_mm > 0.0)
    }
    /// Force-displacement series (mm, N).
    pub fn force_curve(&self) -> Vec<(f64, f64)> {
        self.reports
            .iter()
            .map(|r| (r.displacement_mm, r.force_n))
            .collect()
    }
}

/// Solve a paper case with `levels` equally spaced displacement levels (None: the scene's),
/// after an optional textual edit of the scene (e.g. other end conditions), through the
/// library's pipeline ([`Simulation::run_with`]; no profiles, no files).
pub fn run_case(file: &str, levels: Option<usize>, edit: &dyn Fn(String) -> String) -> Res<Run> {
    let path = paper_case(file);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut scene = Scene::from_toml(&edit(text), &path.display().to_string())?;
    if let Some(n) = levels {
        scene.loading.levels = n as i64;
    }
    let sim = Simulation::new(&scene.resolve()?)?;
    let options = RunOptions {
        profiles: false,
        ..RunOptions::default()
    };
    let result = sim.run_with(&options, |_| {});
    if let Some(e) = result.failure {
        return Err(e.to_error().into());
    }
    Ok(Run {
        sim,
        points: result.states,
        reports: result.rows,
        seconds: result.solve_seconds,
    })
}

/// Write a CSV file (header line + rows) through the library's writer.
pub fn write_csv(dir: &Path, name: &str, header: &str, rows: &[Vec<f64>]) -> Res<()> {
    let text = braidmesh::io::output::csv_text(header, rows)?;
    braidmesh::io::output::write_atomic(dir, name, &text)?;
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Plots
// ---------------------------------------------------------------------------------------

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    Solid,
    Dashed,
    /// Solid line with a dot at every point.
    Markers,
    /// Dots only.
    Dots,
}

/// One curve.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: Option<String>,
    pub pts: Vec<(f64, f64)>,
    pub color: RGBColor,
    pub kind: Kind,
    pub width: u32,
}

impl Series {
    pub fn new(label: &str, pts: Vec<(f64, f64)>, color: RGBColor, kind: Kind) -> Self {
        Series {
            label: (!label.is_empty()).then(|| label.to_string()),
            pts,
            color,
            kind,
            width: 2,
        }
    }
    pub fn width(mut self, w: u32) -> Self {
        self.width = w;
        self
    }
}

/// A line plot with optional reference lines and text notes.
#[derive(Clone, Debug)]
pub struct Plot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Vertical dashed lines: x, label, color.
    pub vlines: Vec<(f64, String, RGBColor)>,
    /// Horizontal dashed lines: y, label, color.
    pub hlines: Vec<(f64, String, RGBColor)>,
    /// Shaded vertical bands: x0, x1, label, color.
    pub bands: Vec<(f64, f64, String, RGBColor)>,
    /// Text at data coordinates.
    pub notes: Vec<(f64, f64, String)>,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    pub size: (u32, u32),
    pub legend: SeriesLabelPosition,
    /// Draw the legend in a column right of the chart instead of inside it.
    pub legend_outside: bool,
    /// Put the labels of vertical lines near the top instead of near the bottom.
    pub vline_labels_top: bool,
}

impl Plot {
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
            x_range: None,
            y_range: None,
            size: (1000, 650),
            legend: SeriesLabelPosition::UpperLeft,
            legend_outside: false,
            vline_labels_top: false,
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

    /// Write `dir/stem.svg` and `dir/stem.png`.
    pub fn save(&self, dir: &Path, stem: &str) -> Res<()> {
        let svg = dir.join(format!("{stem}.svg"));
        let png = dir.join(format!("{stem}.png"));
        self.draw(SVGBackend::new(&svg, self.size).into_drawing_area())?;
        self.draw(BitMapBackend::new(&png, self.size).into_drawing_area())?;
        println!("  wrote {} and {}", svg.display(), png.display());
        Ok(())
    }

    /// Draw into any plotters drawing area.
    pub fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Res<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let root = if self.legend_outside {
            let (w, _) = root.dim_in_pixel();
            let (left, right) = root.split_horizontally(w.saturating_sub(250));
            let mut y = 70;
            for s in self.series.iter().filter(|s| s.label.is_some()) {
                let label = s.label.clone().unwrap_or_default();
                right.draw(&PathElement::new(
                    vec![(5, y), (35, y)],
                    s.color.stroke_width(3),
                ))?;
                right.draw(&Text::new(
                    label,
                    (42, y - 10),
                    ("sans-serif", 18).into_font(),
                ))?;
                y += 26;
            }
            left
        } else {
            root
        };
        let (x0, x1) = self.range(0);
        let (y0, y1) = self.range(1);
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, ("sans-serif", 26))
            .margin(18)
            .x_label_area_size(60)
            .y_label_area_size(85)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 18))
            .axis_desc_style(("sans-serif", 21))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(205, 205, 205))
            .x_labels(10)
            .y_labels(8)
            .draw()?;
        for (a, b, label, c) in &self.bands {
            chart.draw_series(std::iter::once(Rectangle::new(
                [(*a, y0), (*b, y1)],
                c.mix(0.15).filled(),
            )))?;
            chart.draw_series(std::iter::once(Text::new(
                label.clone(),
                (*a + 0.01 * (x1 - x0), y0 + 0.55 * (y1 - y0)),
                ("sans-serif", 17).into_font().color(c),
            )))?;
        }
        for (y, label, c) in &self.hlines {
            chart.draw_series(DashedLineSeries::new(
                vec![(x0, *y), (x1, *y)],
                8,
                5,
                c.stroke_width(1),
            ))?;
            if !label.is_empty() {
                chart.draw_series(std::iter::once(Text::new(
                    label.clone(),
                    (x0 + 0.01 * (x1 - x0), *y - 0.015 * (y1 - y0)),
                    ("sans-serif", 16).into_font().color(c),
                )))?;
            }
        }
        for (j, (x, label, c)) in self.vlines.iter().enumerate() {
            chart.draw_series(DashedLineSeries::new(
                vec![(*x, y0), (*x, y1)],
                8,
                5,
                c.stroke_width(2),
            ))?;
            if !label.is_empty() {
                chart.draw_series(std::iter::once(Text::new(
                    label.clone(),
                    (
                        *x + 0.008 * (x1 - x0),
                        if self.vline_labels_top {
                            y1 - (0.06 + 0.06 * j as f64) * (y1 - y0)
                        } else {
                            y0 + (0.04 + 0.06 * j as f64) * (y1 - y0)
                        },
                    ),
                    ("sans-serif", 16).into_font().color(c),
                )))?;
            }
        }
        let inside = |p: &(f64, f64)| p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1;
        for s in &self.series {
            let style = s.color.stroke_width(s.width);
            let runs = clip_polyline(&s.pts, (x0, x1), (y0, y1));
            let dots: Vec<(f64, f64)> = s.pts.iter().copied().filter(inside).collect();
            let mut first = true;
            match s.kind {
                Kind::Solid | Kind::Markers | Kind::Dashed => {
                    if runs.is_empty() && s.label.is_some() {
                        let a = chart.draw_series(LineSeries::new(Vec::new(), style))?;
                        add_legend(a, s);
                    }
                    for r in runs {
                        let a = if s.kind == Kind::Dashed {
                            chart.draw_series(DashedLineSeries::new(r, 9, 6, style))?
                        } else {
                            chart.draw_series(LineSeries::new(r, style))?
                        };
                        if first {
                            add_legend(a, s);
                            first = false;
                        }
                    }
                    if s.kind == Kind::Markers {
                        chart.draw_series(
                            dots.iter().map(|p| Circle::new(*p, 3, s.color.filled())),
                        )?;
                    }
                }
                Kind::Dots => {
                    let a = chart
                        .draw_series(dots.iter().map(|p| Circle::new(*p, 3, s.color.filled())))?;
                    add_legend(a, s);
                }
            }
        }
        for (x, y, t) in &self.notes {
            chart.draw_series(std::iter::once(Text::new(
                t.clone(),
                (*x, *y),
                ("sans-serif", 16).into_font().color(&BLACK),
            )))?;
        }
        if !self.legend_outside && self.series.iter().any(|s| s.label.is_some()) {
            chart
                .configure_series_labels()
                .position(self.legend.clone())
                .background_style(WHITE.mix(0.9))
                .border_style(RGBColor(120, 120, 120))
                .label_font(("sans-serif", 18))
                .draw()?;
        }
        root.present()?;
        Ok(())
    }
}

/// Attach the legend entry of `s` (if labelled) to a drawn series.
fn add_legend<'a, DB: DrawingBackend + 'a>(
    anno: &mut plotters::chart::SeriesAnno<'a, DB>,
    s: &Series,
) {
    if let Some(l) = &s.label {
        let c = s.color;
        let dots = s.kind == Kind::Dots;
        anno.label(l.clone()).legend(move |(x, y)| {
            let path = if dots { vec![] } else { vec![(0, 0), (24, 0)] };
            EmptyElement::at((x, y))
                + Circle::new((12, 0), if dots { 4 } else { 0 }, c.filled())
                + PathElement::new(path, c.stroke_width(3))
        });
    }
}

/// Clip a polyline to the box [x0, x1] × [y0, y1] (Liang–Barsky per segment); returns
/// the visible runs.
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

/// Colors of the two φ cases (used consistently in every figure).
pub const DARBOUX: RGBColor = RGBColor(0, 90, 181);
pub const PHI_FREE: RGBColor = RGBColor(220, 50, 32);
pub const GREY: RGBColor = RGBColor(90, 90, 90);
pub const GREEN: RGBColor = RGBColor(0, 140, 70);

/// A perceptually ordered color ramp (dark blue → teal → yellow-green, viridis-like),
/// `t` in [0, 1].
pub fn ramp_color(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [68.0, 1.0, 84.0]),
        (0.25, [59.0, 82.0, 139.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [94.0, 201.0, 98.0]),
        (1.0, [220.0, 200.0, 20.0]),
    ];
    let t = t.clamp(0.0, 1.0);
    for w in STOPS.windows(2) {
        let (t0, c0) = w[0];
        let (t1, c1) = w[1];
        if t <= t1 {
            let s = (t - t0) / (t1 - t0);
            let c = |k: usize| (c0[k] + s * (c1[k] - c0[k])).round() as u8;
            return RGBColor(c(0), c(1), c(2));
        }
    }
    RGBColor(220, 200, 20)
}
