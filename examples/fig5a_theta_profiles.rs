//! Paper Fig. 5a: the braiding angle θ(v) at increasing compression (φ ≡ 0), with the
//! locked core at θmin = 90° − θ0 = 19° growing from mid-height; and the locked length
//! against displacement for both φ cases.
//!
//! `cargo run --release --example fig5a_theta_profiles` → `results/fig5a_theta_profiles/`.

mod common;

use common::*;

fn main() -> Res<()> {
    init_fonts()?;
    let dir = out_dir("fig5a_theta_profiles")?;
    let same = |s: String| s;
    let d = run_case("paper-darboux-clamped.toml", None, &same)?;
    let theta_min = d.sim.problem().theta_bounds().0.to_degrees();
    let h0_mm = d.sim.scene().height() * 1e3;

    let mut plot = Plot::new(
        "Braiding angle θ(v), φ ≡ 0 (paper Fig. 5a)",
        "reference height coordinate v [mm]",
        "braiding angle θ [°]",
    );
    let mut rows = Vec::new();
    for (target, color) in profile_levels() {
        let i = d.nearest(target);
        let prof = d.profile(i, 401);
        let pts: Vec<(f64, f64)> = prof.iter().map(|q| (q.v_mm, q.theta_deg)).collect();
        plot.series.push(Series::new(
            "", // the colour bar tells δ
            pts,
            color,
            Kind::Solid,
        ));
        for q in &prof {
            rows.push(vec![d.reports[i].displacement_mm, q.v_mm, q.theta_deg]);
        }
    }
    plot.hlines.push((
        theta_min,
        format!("θmin = 90° − θ0 = {theta_min:.0}° (locked)"),
        PHI_FREE,
    ));
    plot.x_range = Some((0.0, h0_mm));
    plot.hline_labels_below = true;
    plot.y_range = Some((15.0, 75.0));
    plot.colorbar = Some(profile_colorbar());
    wrote(plot.save(&dir, "theta_profiles")?);
    write_csv(
        &dir,
        "theta_profiles.csv",
        "displacement_mm,v_mm,theta_deg",
        &rows,
    )?;

    // Locked length against displacement, fine paths.
    let df = run_case("paper-darboux-clamped.toml", Some(401), &same)?;
    let pf = run_case("paper-phifree-clamped.toml", Some(401), &same)?;
    let curve = |r: &Run| -> Vec<(f64, f64)> {
        r.reports
            .iter()
            .map(|q| (q.displacement_mm, q.locked_length_mm))
            .collect()
    };
    let mut lp = Plot::new(
        "Locked core (θ within 0.06° of θmin)",
        "top-base displacement δ [mm]",
        "locked length in v [mm]",
    );
    lp.series
        .push(Series::new("φ ≡ 0", curve(&df), DARBOUX, Kind::Solid));
    lp.series
        .push(Series::new("φ free", curve(&pf), PHI_FREE, Kind::Solid));
    lp.x_range = Some((0.0, 50.0));
    lp.y_range = Some((0.0, 55.0));
    wrote(lp.save(&dir, "locked_length")?);
    let lrows: Vec<Vec<f64>> = (0..df.reports.len())
        .map(|i| {
            vec![
                df.reports[i].displacement_mm,
                df.reports[i].locked_length_mm,
                pf.reports[i].locked_length_mm,
            ]
        })
        .collect();
    write_csv(
        &dir,
        "locked_length.csv",
        "displacement_mm,locked_length_darboux_mm,locked_length_phifree_mm",
        &lrows,
    )?;

    // Headline numbers.
    for (name, r) in [("φ ≡ 0 ", &df), ("φ free", &pf)] {
        if let Some(i) = r.lock_onset() {
            println!(
                "{name}: first θ coefficient reaches θmin at δ = {:.3} mm (F = {:.3} N)",
                r.reports[i].displacement_mm, r.reports[i].force_n
            );
        }
        match r.visible_lock() {
            Some(i) => {
                let prof = r.profile(i, 4001);
                let vmin = prof
                    .iter()
                    .min_by(|a, b| a.theta_deg.total_cmp(&b.theta_deg))
                    .map_or(f64::NAN, |q| q.v_mm);
                println!(
                    "        θ(v) within 0.057° of θmin from δ = {:.3} mm, first at v = {vmin:.2} mm (H0/2 = {:.2} mm)",
                    r.reports[i].displacement_mm,
                    h0_mm / 2.0
                );
            }
            None => println!("{name}: no locked core up to 50 mm"),
        }
        let at: Vec<String> = [40.0, 45.0, 50.0]
            .iter()
            .map(|t| {
                format!(
                    "{:.1} mm at δ = {t} mm",
                    r.reports[r.nearest(*t)].locked_length_mm
                )
            })
            .collect();
        println!("        locked length: {}", at.join(", "));
    }
    Ok(())
}
