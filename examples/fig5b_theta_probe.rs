//! Paper Fig. 5b: the braiding angle at v ≈ 0.36 H0 (where the paper's two red fibers
//! cross) against the top-base displacement, for φ ≡ 0 and φ free.
//!
//! `cargo run --release --example fig5b_theta_probe` → `results/fig5b_theta_probe/`.

mod common;

use common::*;

fn main() -> Res<()> {
    init_fonts()?;
    let dir = out_dir("fig5b_theta_probe")?;
    let same = |s: String| s;
    let d = run_case("paper-darboux-clamped.toml", Some(401), &same)?;
    let p = run_case("paper-phifree-clamped.toml", Some(401), &same)?;
    let d41 = run_case("paper-darboux-clamped.toml", None, &same)?;
    let p41 = run_case("paper-phifree-clamped.toml", None, &same)?;
    let frac = d.sim.scene().probe_v_fraction();
    let curve = |r: &Run| -> Vec<(f64, f64)> {
        r.reports
            .iter()
            .map(|q| (q.displacement_mm, q.theta_probe_deg))
            .collect()
    };
    let mut plot = Plot::new(
        &format!("Braiding angle at v = {frac:.2} H0 (paper Fig. 5b)"),
        "top-base displacement δ [mm]",
        "braiding angle θ [°]",
    );
    plot.series
        .push(Series::new("φ ≡ 0", curve(&d), DARBOUX, Kind::Solid));
    plot.series
        .push(Series::new("", curve(&d41), DARBOUX, Kind::Dots));
    plot.series
        .push(Series::new("φ free", curve(&p), PHI_FREE, Kind::Solid));
    plot.series
        .push(Series::new("", curve(&p41), PHI_FREE, Kind::Dots));
    plot.series.push(Series::new(
        "dots: solved levels (41)",
        vec![],
        GREY,
        Kind::Dots,
    ));
    let tmin = d.sim.problem().theta_bounds().0.to_degrees();
    plot.hlines.push((tmin, format!("θmin = {tmin:.0}°"), GREY));
    plot.x_range = Some((0.0, 50.0));
    plot.hline_labels_below = true;
    plot.y_range = Some((15.0, 75.0));
    plot.legend = Corner::UpperRight;
    wrote(plot.save(&dir, "theta_probe")?);
    let rows: Vec<Vec<f64>> = (0..d.reports.len())
        .map(|i| {
            vec![
                d.reports[i].displacement_mm,
                d.reports[i].theta_probe_deg,
                p.reports[i].theta_probe_deg,
            ]
        })
        .collect();
    write_csv(
        &dir,
        "theta_probe.csv",
        "displacement_mm,theta_probe_darboux_deg,theta_probe_phifree_deg",
        &rows,
    )?;
    println!("θ at v = {frac:.2} H0 [°]:");
    println!("  δ [mm]   φ ≡ 0   φ free");
    for t in [0.0, 10.0, 20.0, 30.0, 40.0, 50.0] {
        println!(
            "  {t:6.1} {:7.2} {:8.2}",
            d.reports[d.nearest(t)].theta_probe_deg,
            p.reports[p.nearest(t)].theta_probe_deg
        );
    }
    Ok(())
}
