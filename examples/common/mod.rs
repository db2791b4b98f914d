//! Shared helpers of the paper-figure examples: running a paper case, SI post-processing,
//! CSV output; the plots come from `braidmesh::plot` (one style; SVG, PNG and PDF).
#![allow(dead_code)]

use braidmesh::internals::path::continuation::PathPoint;
use braidmesh::internals::path::sensitivity::{tangent, Tangent};
use braidmesh::internals::run::report::{nearest_index, profile};
use braidmesh::{LevelRow, ProfilePoint, RunOptions, Scene, Simulation};
use std::error::Error;
use std::path::{Path, PathBuf};

pub type Res<T> = Result<T, Box<dyn Error>>;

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
        pr.disc()
            .theta_coefficients(&self.points[i].x)
            .iter()
            .any(|&t| braidmesh::internals::solver::active_set::on_lower(t, pr.theta_bounds().0))
    }
    /// Lock onset: the first level with a θ coefficient on θmin, if any.
    pub fn lock_onset(&self) -> Option<usize> {
        (0..self.points.len()).find(|&i| self.locked(i))
    }
    /// First level where the locked length (θ within `assembly::LOCK_TOL` of θmin) is > 0.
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
///
/// The paper-figure examples reproduce the paper's discretization: uniform knots with
/// bounded coefficients (`lock_front = "coefficient_bounds"`), so that every state lives on
/// the one discretization of `sim.problem()` and the figures compare with the paper's. The
/// library's default, fitted lock fronts, is compared with it in `braidmesh study accuracy`.
pub fn run_case(file: &str, levels: Option<usize>, edit: &dyn Fn(String) -> String) -> Res<Run> {
    let path = paper_case(file);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut scene = Scene::from_toml(&edit(text), &path.display().to_string())?;
    scene.discretization.lock_front =
        braidmesh::internals::discretization::LockFront::CoefficientBounds;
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
pub fn write_csv<T: serde::Serialize>(dir: &Path, name: &str, header: &str, rows: &[T]) -> Res<()> {
    let text = braidmesh::internals::output::csv_text(header, rows)?;
    braidmesh::internals::output::write_atomic(dir, name, &text)?;
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Plots: the library's one style (`braidmesh::plot`), with the colours of the two φ cases.
// ---------------------------------------------------------------------------------------

pub use braidmesh::plot::*;
pub use plotters::style::RGBColor;

/// Colour of the φ ≡ 0 (Darboux) case in every figure.
pub const DARBOUX: RGBColor = BLUE;
/// Colour of the φ-free case in every figure.
pub const PHI_FREE: RGBColor = VERMILLION;

/// Colour `k` of `n` levels drawn in sequence (viridis without its lightest yellow, which
/// is too faint for a line on white).
pub fn level_color(k: usize, n: usize) -> RGBColor {
    ramp(0.85 * k as f64 / (n.max(2) - 1) as f64)
}

/// Print the files a figure wrote.
pub fn wrote(files: Vec<PathBuf>) {
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    println!("  wrote {}", names.join(", "));
}

/// The 11 displacement levels δ = 0, 5, …, 50 mm at which Figs. 5a and 7 draw a profile,
/// each with its colour (told by [`profile_colorbar`]).
pub fn profile_levels() -> impl Iterator<Item = (f64, RGBColor)> {
    (0..=10).map(|k| (5.0 * k as f64, level_color(k, 11)))
}

/// The colour bar of [`profile_levels`]: one band per level, labelled in mm.
pub fn profile_colorbar() -> ColorBar {
    ColorBar {
        label: "displacement δ [mm]".into(),
        lo: -2.5,
        hi: 52.5,
        bands: profile_levels().map(|(_, c)| c).collect(),
        ticks: (0..=5).map(|k| 10.0 * k as f64).collect(),
    }
}

/// Ideal McKibben tension (N) at height `h` (m) under the pressure `p_pa` (Pa):
/// $-p\,dV/dh$ of the uniform helix of radius `r0`, height `h0` and braid angle `t0`
/// (no fiber stiffness), $\frac{\pi D_0^2}{4}p\,(3\cos^2\alpha - 1)$ with
/// $\cos\alpha = \sin\theta = (h/h_0)\sin\theta_0$.
pub fn ideal_mckibben_tension(p_pa: f64, r0: f64, h0: f64, t0: f64, h: f64) -> f64 {
    let s = h / h0 * t0.sin(); // sin θ = cos α
    p_pa * std::f64::consts::PI * r0 * r0 / t0.cos().powi(2) * (3.0 * s * s - 1.0)
}

/// The one legend entry of the ideal McKibben law, in a neutral colour: each dashed line
/// has the colour of its model series.
pub fn ideal_law_legend() -> Series {
    Series::new(
        "ideal law (dashed, same colour)",
        Vec::new(),
        GREY,
        Kind::Dashed,
    )
}
