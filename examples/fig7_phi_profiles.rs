//! Paper Fig. 7: the misalignment angle φ(v) at several compression levels (φ free),
//! with its antisymmetry about mid-height and its peaks checked.
//!
//! `cargo run --release --example fig7_phi_profiles` → `results/fig7_phi_profiles/`.

mod common;

use common::*;

fn main() -> Res<()> {
    init_fonts()?;
    let dir = out_dir("fig7_phi_profiles")?;
    let same = |s: String| s;
    let p = run_case("paper-phifree-clamped.toml", None, &same)?;
    let h0_mm = p.sim.scene().height() * 1e3;
    let mut plot = Plot::new(
        "Misalignment angle φ(v), φ free (paper Fig. 7)",
        "reference height coordinate v [mm]",
        "misalignment angle φ [°]",
    );
    let mut rows = Vec::new();
    println!("  δ [mm]  max φ [°] at v [mm]  min φ [°] at v [mm]  |φ(v)+φ(H0−v)| max [°]  φ_v(H0/2) [°/mm]");
    for (target, color) in profile_levels() {
        let i = p.nearest(target);
        let n = 951; // v step 0.1 mm, symmetric about H0/2
        let prof = p.profile(i, n);
        let pts: Vec<(f64, f64)> = prof.iter().map(|q| (q.v_mm, q.phi_deg)).collect();
        let dmm = p.reports[i].displacement_mm.abs();
        plot.series.push(Series::new(
            "", // the colour bar tells δ
            pts,
            color,
            Kind::Solid,
        ));
        for q in &prof {
            rows.push(vec![p.reports[i].displacement_mm, q.v_mm, q.phi_deg]);
        }
        let max = prof.iter().max_by(|a, b| a.phi_deg.total_cmp(&b.phi_deg));
        let min = prof.iter().min_by(|a, b| a.phi_deg.total_cmp(&b.phi_deg));
        let anti = (0..n)
            .map(|j| (prof[j].phi_deg + prof[n - 1 - j].phi_deg).abs())
            .fold(0.0, f64::max);
        let m = n / 2;
        let slope =
            (prof[m + 1].phi_deg - prof[m - 1].phi_deg) / (prof[m + 1].v_mm - prof[m - 1].v_mm);
        if let (Some(a), Some(b)) = (max, min) {
            println!(
                "  {dmm:6.1}  {:9.3} at {:6.2}    {:9.3} at {:6.2}    {anti:22.2e}  {slope:16.4}",
                a.phi_deg, a.v_mm, b.phi_deg, b.v_mm
            );
        }
    }
    plot.hlines.push((0.0, String::new(), GREY));
    plot.vlines.push((h0_mm / 2.0, "H0/2".into(), GREY));
    plot.x_range = Some((0.0, h0_mm));
    plot.colorbar = Some(profile_colorbar());
    wrote(plot.save(&dir, "phi_profiles")?);
    write_csv(
        &dir,
        "phi_profiles.csv",
        "displacement_mm,v_mm,phi_deg",
        &rows,
    )?;
    let peak = p
        .reports
        .iter()
        .map(|r| r.max_abs_phi_deg)
        .fold(0.0, f64::max);
    println!("largest |φ| over the path: {peak:.2}° (paper: peaks above 40°)");
    Ok(())
}
