//! The paper mesh as a McKibben muscle held at fixed lengths (the isometric test): the
//! tension against the pressure (`control = "pressure"`, `axial = "height"`, clamped ends,
//! φ ≡ 0), with the ideal McKibben law at the same heights beside it.
//!
//! `cargo run --release --example mckibben_isometric` → `results/mckibben_isometric/`.

mod common;

use common::*;

fn main() -> Res<()> {
    init_fonts()?;
    let dir = out_dir("mckibben_isometric")?;
    let lengths = [0.0, 10.0, 20.0, 30.0];
    let colors = [GREY, DARBOUX, GREEN, PHI_FREE];
    let mut plot = Plot::new(
        "Isometric McKibben test on the paper mesh (clamped ends, φ ≡ 0)",
        "pressure p [kPa]",
        "tension −F [N]",
    );
    let mut rows = Vec::new();
    for (&d, &c) in lengths.iter().zip(&colors) {
        let run = run_case("paper-darboux-clamped.toml", Some(21), &|s| {
            s.replace(
                "control = \"displacement\"\nfinal_displacement_mm = 50.0",
                &format!(
                    "control = \"pressure\"\nfinal_pressure_kpa = 4.0\naxial = \"height\"\ndisplacement_mm = {d}"
                ),
            )
        })?;
        let sc = run.sim.scene();
        let (r0, h0, t0) = (sc.radius(), sc.height(), sc.theta0());
        let h = h0 - d * 1e-3;
        let slope = ideal_mckibben_tension(1.0, r0, h0, t0, h); // N per Pa
        let model: Vec<(f64, f64)> = run
            .reports
            .iter()
            .map(|r| (r.pressure_kpa, -r.force_n))
            .collect();
        let law: Vec<(f64, f64)> = run
            .reports
            .iter()
            .map(|r| (r.pressure_kpa, slope * r.pressure_kpa * 1e3))
            .collect();
        for (r, (_, t)) in run.reports.iter().zip(&law) {
            rows.push(vec![
                d,
                r.pressure_kpa,
                -r.force_n,
                *t,
                r.volume_ml,
                r.negative_eigenvalues as f64,
            ]);
        }
        let (m0, m1) = (model[0].1, model.last().map_or(f64::NAN, |m| m.1));
        let p1 = model.last().map_or(f64::NAN, |m| m.0);
        println!(
            "δ = {d} mm: tension {m0:.4} N at 0 kPa, {m1:.4} N at {p1} kPa; slope {:.4} N/kPa (ideal {:.4} N/kPa); {} unstable levels",
            (m1 - m0) / p1,
            slope * 1e3,
            run.reports.iter().filter(|r| r.negative_eigenvalues != 0).count()
        );
        plot.series.push(Series::new(
            &format!("model, δ = {d} mm"),
            model,
            c,
            Kind::Markers,
        ));
        plot.series.push(Series::new("", law, c, Kind::Dashed));
    }
    plot.series.push(ideal_law_legend());
    plot.legend = Corner::UpperLeft;
    plot.size = (COLUMN_PX, 560);
    plot.save(&dir, "isometric")?;
    write_csv(
        &dir,
        "isometric.csv",
        "held_contraction_mm,pressure_kPa,tension_N,ideal_tension_N,volume_ml,negative_eigenvalues",
        &rows,
    )?;
    Ok(())
}
