//! The φ-free paper mesh under force control, traced through both folds of its plateau by
//! pseudo-arclength continuation (the default for `control = "force"`): the S-curve of
//! force against displacement, stable levels (no negative eigenvalue) and unstable ones
//! coloured apart, with the displacement-controlled path beside it.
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
    for r in f.reports.iter().filter(|r| r.event == "fold") {
        plot.notes
            .push((r.displacement_mm, r.force_n + 0.03, "fold".into()));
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
            "  {} at level {}: δ = {:.3} mm, F = {:.5} N, {} negative eigenvalue(s)",
            r.event, r.level, r.displacement_mm, r.force_n, r.negative_eigenvalues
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
