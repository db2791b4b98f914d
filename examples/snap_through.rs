//! The φ-free paper mesh under force control, traced through both folds of its plateau by
//! pseudo-arclength continuation (the default for `control = "force"`): the S-curve of
//! force against displacement, stable levels (no negative eigenvalue) and unstable ones
//! coloured apart, with the displacement-controlled path beside it.
//!
//! The folds are located, not read off the arclength levels (whose steps jump over them):
//! a fold of force control is a zero of the tangent stiffness k = dF/dδ on the
//! displacement-controlled path. Between the two of its 201 levels where k changes sign,
//! the cubic through F and its exact slope k at both ends gives the fold δ*, and a
//! displacement-controlled run to δ* gives F(δ*) and k(δ*) (|k| ≪ the path's k, a check).
//!
//! `cargo run --release --example snap_through` → `results/snap_through/`.

mod common;

use common::*;

fn main() -> Res<()> {
    init_fonts()?;
    let dir = out_dir("snap_through")?;
    let force = |s: String| {
        s.replace(
            "control = \"displacement\"\nfinal_displacement_mm = 50.0",
            "control = \"force\"\nfinal_force_n = 1.5",
        )
    };
    let f = run_case("paper-phifree-clamped.toml", Some(41), &force)?;
    let d = run_case("paper-phifree-clamped.toml", Some(201), &|s| {
        s.replace(
            "final_displacement_mm = 50.0",
            "final_displacement_mm = 40.0",
        )
    })?;
    let pts = |keep: &dyn Fn(i64) -> bool| -> Vec<(f64, f64)> {
        f.reports
            .iter()
            .filter(|r| keep(r.negative_eigenvalues))
            .map(|r| (r.displacement_mm, r.force_n))
            .collect()
    };
    let mut plot = Plot::new(
        "φ free, force control through the folds (pseudo-arclength)",
        "top-base displacement δ [mm]",
        "compressive force F [N]",
    );
    let disp: Vec<(f64, f64)> = d
        .reports
        .iter()
        .map(|r| (r.displacement_mm, r.force_n))
        .collect();
    plot.series.push(Series::new(
        "displacement control (201 levels)",
        disp,
        GREY,
        Kind::Dashed,
    ));
    let all: Vec<(f64, f64)> = f
        .reports
        .iter()
        .map(|r| (r.displacement_mm, r.force_n))
        .collect();
    plot.series
        .push(Series::new("", all, DARBOUX, Kind::Solid).width(1));
    plot.series.push(Series::new(
        "force control, stable (0 negative eigenvalues)",
        pts(&|n| n == 0),
        DARBOUX,
        Kind::Dots,
    ));
    plot.series.push(Series::new(
        "force control, unstable (1 negative eigenvalue)",
        pts(&|n| n == 1),
        PHI_FREE,
        Kind::Dots,
    ));
    let folds = locate_folds(&d.reports)?;
    plot.series.push(Series::new(
        "folds of force control, located",
        folds.iter().map(|f| (f.at_mm, f.force_n)).collect(),
        INK,
        Kind::Dots,
    ));
    for (i, f) in folds.iter().enumerate() {
        // The maximum's label above it, the minimum's below.
        let dy = if i % 2 == 0 { 0.03 } else { -0.08 };
        let label = if f.kink.is_some() {
            "fold (lock onset)"
        } else {
            "fold"
        };
        plot.notes.push((f.at_mm, f.force_n + dy, label.into()));
    }
    plot.x_range = Some((0.0, 40.0));
    plot.save(&dir, "snap_through")?;
    // level and negative_eigenvalues are integers, fold is true or false.
    let rows: Vec<(usize, f64, f64, f64, i64, bool)> = f
        .reports
        .iter()
        .map(|r| {
            (
                r.level,
                r.displacement_mm,
                r.force_n,
                r.stiffness_n_per_mm,
                r.negative_eigenvalues,
                r.event == "fold",
            )
        })
        .collect();
    write_csv(
        &dir,
        "snap_through.csv",
        "level,displacement_mm,force_N,stiffness_N_per_mm,negative_eigenvalues,fold",
        &rows,
    )?;
    println!(
        "{} force-controlled levels in {:.2} s ({} Newton iterations); displacement control: {} levels in {:.2} s",
        f.reports.len(),
        f.seconds,
        f.reports.iter().map(|r| r.iterations).sum::<u64>(),
        d.reports.len(),
        d.seconds
    );
    for r in f.reports.iter().filter(|r| !r.event.is_empty()) {
        println!(
            "  {} detected at level {} (the first level past it): δ = {:.3} mm, F = {:.5} N, {} negative eigenvalue(s)",
            r.event, r.level, r.displacement_mm, r.force_n, r.negative_eigenvalues
        );
    }
    for f in &folds {
        let how = match f.kink {
            None => format!("k = {:.1e} N/mm there", f.stiffness),
            Some((a, b)) => {
                format!("a kink: k jumps from {a:.4} to {b:.4} N/mm within 1e-6 mm")
            }
        };
        println!(
            "  fold located at δ = {:.3} mm, F = {:.5} N ({how}; displacement control to δ)",
            f.at_mm, f.force_n
        );
    }
    let unstable: Vec<&braidmesh::LevelRow> = f
        .reports
        .iter()
        .filter(|r| r.negative_eigenvalues == 1)
        .collect();
    if let (Some(a), Some(b)) = (unstable.first(), unstable.last()) {
        println!(
            "  unstable levels: {} from δ = {:.3} to {:.3} mm",
            unstable.len(),
            a.displacement_mm,
            b.displacement_mm
        );
    }
    Ok(())
}

/// A located extremum of F on the displacement-controlled path: δ (mm), F (N), the
/// tangent stiffness there (N/mm), and whether k jumps there (a kink of F: the values of k
/// on both sides) instead of passing through zero (a smooth fold).
struct Fold {
    at_mm: f64,
    force_n: f64,
    stiffness: f64,
    kink: Option<(f64, f64)>,
}

/// The displacement-controlled level at `x` mm (φ free, a run to it at ≤ 0.25 mm steps).
fn level_at(x: f64) -> Res<braidmesh::LevelRow> {
    let levels = (x / 0.25).ceil() as usize + 1;
    let run = run_case("paper-phifree-clamped.toml", Some(levels), &|s| {
        s.replace(
            "final_displacement_mm = 50.0",
            &format!("final_displacement_mm = {x}"),
        )
    })?;
    Ok(run.reports.last().ok_or("the run solved no level")?.clone())
}

/// The folds of force control on the displacement-controlled path `rows`: for each sign
/// change of the tangent stiffness k between two levels, the zero of k, by regula falsi
/// (Illinois) on runs to δ started at the extremum of the cubic Hermite interpolant of F
/// (values and exact slopes at both levels), to 1e-9 N/mm or a bracket of 1e-6 mm (then
/// k jumps: a kink).
fn locate_folds(rows: &[braidmesh::LevelRow]) -> Res<Vec<Fold>> {
    let mut folds = Vec::new();
    for w in rows.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let (ka, kb) = (a.stiffness_n_per_mm, b.stiffness_n_per_mm);
        if !(ka.is_finite() && kb.is_finite()) || ka.signum() == kb.signum() || ka == 0.0 {
            continue;
        }
        let (mut lo, mut hi) = ((a.displacement_mm, ka), (b.displacement_mm, kb));
        let mut x = hermite_extremum(
            (a.displacement_mm, a.force_n, ka),
            (b.displacement_mm, b.force_n, kb),
        )
        .unwrap_or(0.5 * (lo.0 + hi.0));
        let mut side = 0;
        let mut best = level_at(x)?;
        for _ in 0..60 {
            let k = best.stiffness_n_per_mm;
            if k.abs() < 1e-9 || hi.0 - lo.0 < 1e-6 {
                break;
            }
            if k.signum() == lo.1.signum() {
                lo = (x, k);
                if side == -1 {
                    hi.1 *= 0.5;
                }
                side = -1;
            } else {
                hi = (x, k);
                if side == 1 {
                    lo.1 *= 0.5;
                }
                side = 1;
            }
            x = lo.0 - lo.1 * (hi.0 - lo.0) / (hi.1 - lo.1);
            if !(x > lo.0 && x < hi.0) {
                x = 0.5 * (lo.0 + hi.0);
            }
            best = level_at(x)?;
        }
        let k = best.stiffness_n_per_mm;
        folds.push(Fold {
            at_mm: best.displacement_mm,
            force_n: best.force_n,
            stiffness: k,
            kink: (k.abs() >= 1e-6).then_some((lo.1, hi.1)),
        });
    }
    Ok(folds)
}

/// The δ in [δa, δb] where the cubic Hermite interpolant of (δ, F, dF/dδ) at both ends
/// has zero slope, if it has one there.
fn hermite_extremum(a: (f64, f64, f64), b: (f64, f64, f64)) -> Option<f64> {
    let h = b.0 - a.0;
    let (f0, f1, m0, m1) = (a.1, b.1, a.2 * h, b.2 * h);
    // p(t) = (2t³ − 3t² + 1) f0 + (t³ − 2t² + t) m0 + (−2t³ + 3t²) f1 + (t³ − t²) m1;
    // p'(t) = c2 t² + c1 t + c0.
    let c2 = 6.0 * f0 + 3.0 * m0 - 6.0 * f1 + 3.0 * m1;
    let c1 = -6.0 * f0 - 4.0 * m0 + 6.0 * f1 - 2.0 * m1;
    let c0 = m0;
    let roots: Vec<f64> = if c2.abs() < 1e-14 * (c1.abs() + c0.abs()) {
        vec![-c0 / c1]
    } else {
        let disc = c1 * c1 - 4.0 * c2 * c0;
        if disc < 0.0 {
            return None;
        }
        let q = -0.5 * (c1 + c1.signum() * disc.sqrt());
        vec![q / c2, c0 / q]
    };
    roots
        .into_iter()
        .find(|t| t.is_finite() && (0.0..=1.0).contains(t))
        .map(|t| a.0 + t * h)
}
