//! Paper Fig. 4: axial force against top-base displacement for φ ≡ 0 (Darboux hypothesis)
//! and φ free, with the plateau and the lock onsets marked, the tangent stiffness
//! (exact, `braidmesh::internals::path::sensitivity`), and the equilibrium meridian profiles r(z) at 11
//! compression levels (the figure's insets).
//!
//! `cargo run --release --example fig4_force_displacement` → `results/fig4_force_displacement/`.

mod common;

use common::*;

/// Plateau: levels before the lock onset whose tangent stiffness is below this fraction
/// of the initial stiffness.
const PLATEAU_FRACTION: f64 = 0.1;

/// Repetitions of the 41-level paths for the timing (minimum and median reported).
const TIMING_REPEATS: usize = 7;

struct Summary {
    k0: f64,
    onset: Option<(f64, f64)>,
    plateau: Option<(f64, f64, f64, f64)>,
    kmin: (f64, f64),
}

fn summarize(run: &Run, k: &[f64]) -> Summary {
    let onset_i = run.lock_onset();
    let end = onset_i.unwrap_or(run.points.len());
    let k0 = k[0];
    let plateau_idx: Vec<usize> = (0..end)
        .filter(|&i| k[i].abs() < PLATEAU_FRACTION * k0)
        .collect();
    let plateau = match (plateau_idx.first(), plateau_idx.last()) {
        (Some(&a), Some(&b)) => {
            let f: Vec<f64> = (a..=b).map(|i| run.reports[i].force_n).collect();
            Some((
                run.reports[a].displacement_mm,
                run.reports[b].displacement_mm,
                f.iter().cloned().fold(f64::INFINITY, f64::min),
                f.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            ))
        }
        _ => None,
    };
    let (mut kmin, mut at) = (f64::INFINITY, 0.0);
    for (ki, r) in k.iter().zip(&run.reports).take(end) {
        if *ki < kmin {
            kmin = *ki;
            at = r.displacement_mm;
        }
    }
    Summary {
        k0,
        onset: onset_i.map(|i| (run.reports[i].displacement_mm, run.reports[i].force_n)),
        plateau,
        kmin: (kmin, at),
    }
}

fn main() -> Res<()> {
    init_fonts()?;
    let dir = out_dir("fig4_force_displacement")?;
    let same = |s: String| s;
    let pinned = |s: String| s.replace("ends = \"clamped\"", "ends = \"pinned\"");

    // The paper's continuation (41 levels), timed over a few repetitions.
    let d41 = run_case("paper-darboux-clamped.toml", None, &same)?;
    let p41 = run_case("paper-phifree-clamped.toml", None, &same)?;
    let timing = |file: &str| -> Res<(f64, f64)> {
        let mut t: Vec<f64> = (0..TIMING_REPEATS)
            .map(|_| run_case(file, None, &same).map(|r| r.seconds))
            .collect::<Res<_>>()?;
        t.sort_by(f64::total_cmp);
        Ok((t[0], t[t.len() / 2]))
    };
    let td = timing("paper-darboux-clamped.toml")?;
    let tp = timing("paper-phifree-clamped.toml")?;
    // Fine paths (0.125 mm steps) for smooth curves and a sharp lock onset.
    let fine = 401;
    let d = run_case("paper-darboux-clamped.toml", Some(fine), &same)?;
    let p = run_case("paper-phifree-clamped.toml", Some(fine), &same)?;
    let dp = run_case("paper-darboux-clamped.toml", Some(fine), &pinned)?;
    let kd: Vec<f64> = d.reports.iter().map(|r| r.stiffness_n_per_mm).collect();
    let kp: Vec<f64> = p.reports.iter().map(|r| r.stiffness_n_per_mm).collect();
    let kdp: Vec<f64> = dp.reports.iter().map(|r| r.stiffness_n_per_mm).collect();
    let sd = summarize(&d, &kd);
    let sp = summarize(&p, &kp);

    let rows: Vec<Vec<f64>> = (0..fine)
        .map(|i| {
            vec![
                d.reports[i].displacement_mm,
                d.reports[i].force_n,
                p.reports[i].force_n,
                dp.reports[i].force_n,
                kd[i],
                kp[i],
                kdp[i],
            ]
        })
        .collect();
    write_csv(
        &dir,
        "force_displacement.csv",
        "displacement_mm,force_darboux_N,force_phifree_N,force_darboux_pinned_N,stiffness_darboux_N_per_mm,stiffness_phifree_N_per_mm,stiffness_darboux_pinned_N_per_mm",
        &rows,
    )?;
    let rows41: Vec<Vec<f64>> = (0..d41.reports.len())
        .map(|i| {
            vec![
                d41.reports[i].displacement_mm,
                d41.reports[i].force_n,
                p41.reports[i].force_n,
            ]
        })
        .collect();
    write_csv(
        &dir,
        "paper_levels.csv",
        "displacement_mm,force_darboux_N,force_phifree_N",
        &rows41,
    )?;

    // Force-displacement.
    let mut fp = Plot::new(
        "Axial force vs. displacement (paper Fig. 4)",
        "top-base displacement δ [mm]",
        "compressive force F [N]",
    );
    fp.series.push(Series::new(
        "φ ≡ 0 (Darboux), clamped",
        d.force_curve(),
        DARBOUX,
        Kind::Solid,
    ));
    fp.series
        .push(Series::new("", d41.force_curve(), DARBOUX, Kind::Dots));
    fp.series.push(Series::new(
        "φ free, clamped",
        p.force_curve(),
        PHI_FREE,
        Kind::Solid,
    ));
    fp.series
        .push(Series::new("", p41.force_curve(), PHI_FREE, Kind::Dots));
    fp.series.push(Series::new(
        "φ ≡ 0, pinned (θ_v free)",
        dp.force_curve(),
        GREY,
        Kind::Dashed,
    ));
    fp.series.push(Series::new(
        "dots: solved levels (41)",
        vec![],
        GREY,
        Kind::Dots,
    ));
    if let Some((a, b, f0, f1)) = sd.plateau {
        fp.bands
            .push((a, b, format!("plateau, φ ≡ 0:\n{f0:.2}–{f1:.2} N"), DARBOUX));
    }
    if let Some((a, _)) = sd.onset {
        fp.vlines
            .push((a, format!("φ ≡ 0 locks: {a:.1} mm"), DARBOUX));
    }
    if let Some((a, _)) = sp.onset {
        fp.vlines
            .push((a, format!("φ free locks: {a:.1} mm"), PHI_FREE));
    }
    fp.x_range = Some((0.0, 50.0));
    fp.y_range = Some((0.0, 4.6));
    wrote(fp.save(&dir, "force_displacement")?);

    // Tangent stiffness.
    let mut kpl = Plot::new(
        "Tangent stiffness (exact sensitivity)",
        "top-base displacement δ [mm]",
        "dF/dδ [N/mm]",
    );
    let curve = |r: &Run, k: &[f64]| -> Vec<(f64, f64)> {
        r.reports
            .iter()
            .zip(k)
            .map(|(r, k)| (r.displacement_mm, *k))
            .collect()
    };
    kpl.series.push(Series::new(
        "φ ≡ 0, clamped",
        curve(&d, &kd),
        DARBOUX,
        Kind::Solid,
    ));
    kpl.series.push(Series::new(
        "φ free, clamped",
        curve(&p, &kp),
        PHI_FREE,
        Kind::Solid,
    ));
    kpl.series.push(Series::new(
        "φ ≡ 0, pinned",
        curve(&dp, &kdp),
        GREY,
        Kind::Dashed,
    ));
    kpl.hlines.push((0.0, String::new(), INK));
    if let Some((a, _)) = sd.onset {
        kpl.vlines.push((a, "φ ≡ 0 locks".into(), DARBOUX));
    }
    if let Some((a, _)) = sp.onset {
        kpl.vlines.push((a, "φ free locks".into(), PHI_FREE));
    }
    kpl.x_range = Some((0.0, 50.0));
    kpl.y_range = Some((-0.05, 0.6));
    kpl.legend = Corner::UpperLeft;
    kpl.vline_labels_top = true;
    wrote(kpl.save(&dir, "stiffness")?);

    // Meridian profiles at 11 levels (φ ≡ 0), side by side, to scale: each labelled by
    // its δ, a gap of GAP mm between neighbours, a scale bar instead of an x axis.
    const GAP: f64 = 5.0;
    let targets: Vec<f64> = (0..11).map(|k| 5.0 * k as f64).collect();
    let theta_min = d.sim.problem().theta_bounds().0.to_degrees();
    let mut shapes = Plot::new(
        "Equilibrium shapes, φ ≡ 0, clamped (paper Fig. 4 insets)",
        "",
        "height z [mm]",
    );
    shapes.hide_x_axis = true;
    let mut srows = Vec::new();
    let mut off = 0.0;
    let mut prev_r = 0.0;
    for (j, t) in targets.iter().enumerate() {
        let i = d.nearest(*t);
        let prof = d.profile(i, 301);
        let rmax = prof.iter().map(|q| q.r_mm).fold(0.0, f64::max);
        if j > 0 {
            off += prev_r + GAP + rmax;
        }
        prev_r = rmax;
        let c = level_color(j, targets.len());
        for side in [-1.0, 1.0] {
            let pts: Vec<(f64, f64)> = prof.iter().map(|q| (off + side * q.r_mm, q.z_mm)).collect();
            shapes.series.push(Series::new("", pts, c, Kind::Solid));
            // the locked part, drawn over in vermillion
            let mut run: Vec<(f64, f64)> = Vec::new();
            for q in &prof {
                if q.theta_deg <= theta_min + 0.06 {
                    run.push((off + side * q.r_mm, q.z_mm));
                } else if !run.is_empty() {
                    shapes.series.push(
                        Series::new("", std::mem::take(&mut run), PHI_FREE, Kind::Solid)
                            .width(LINE_PX + 3),
                    );
                }
            }
            if !run.is_empty() {
                shapes
                    .series
                    .push(Series::new("", run, PHI_FREE, Kind::Solid).width(LINE_PX + 3));
            }
        }
        let label = d.reports[i].displacement_mm.abs();
        let top = prof.last().map_or(0.0, |q| q.z_mm);
        shapes.notes.push((
            off,
            top + 1.5,
            if j == 0 {
                format!("δ = {label:.0} mm")
            } else {
                format!("{label:.0} mm")
            },
        ));
        for q in &prof {
            srows.push(vec![
                d.reports[i].displacement_mm,
                q.v_mm,
                q.r_mm,
                q.z_mm,
                q.theta_deg,
            ]);
        }
    }
    shapes.series.push(
        Series::new("locked core, θ = θmin", vec![], PHI_FREE, Kind::Solid).width(LINE_PX + 3),
    );
    let right = off + prev_r + 12.0;
    shapes.scale_bar = Some((right - 10.0, 3.0, 10.0, "10 mm".into()));
    shapes.x_range = Some((-10.0, right + 2.0));
    shapes.y_range = Some((-2.0, 106.0));
    shapes.legend = Corner::UpperRight;
    // equal scales on both axes: plotting area ≈ 5 px/mm, plus the label areas
    let px = 5.0;
    shapes.size = ((px * (right + 12.0)) as u32 + 110, (px * 108.0) as u32 + 90);
    wrote(shapes.save(&dir, "shapes")?);
    write_csv(
        &dir,
        "shapes.csv",
        "displacement_mm,v_mm,r_mm,z_mm,theta_deg",
        &srows,
    )?;

    // Headline numbers.
    println!("paper case, clamped ends (θ = θ0, θ_v = 0 at both ends)");
    for (name, s, r41, fine_run, tm) in
        [("φ ≡ 0 ", &sd, &d41, &d, td), ("φ free", &sp, &p41, &p, tp)]
    {
        println!(
            "{name}: k(0) = {:.4} N/mm; min k before locking = {:.4} N/mm at δ = {:.2} mm; F(50 mm) = {:.3} N",
            s.k0,
            s.kmin.0,
            s.kmin.1,
            fine_run.reports.last().map_or(f64::NAN, |r| r.force_n)
        );
        match s.plateau {
            Some((a, b, f0, f1)) => println!(
                "        plateau (|k| < {:.0}% of k(0)): δ = {a:.2}–{b:.2} mm, F = {f0:.3}–{f1:.3} N",
                PLATEAU_FRACTION * 100.0
            ),
            None => println!("        no plateau by the {:.0}% criterion", PLATEAU_FRACTION * 100.0),
        }
        if let Some((a, f)) = s.onset {
            println!(
                "        lock onset (first θ coefficient at θmin): δ = {a:.3} mm, F = {f:.3} N"
            );
        }
        println!(
            "        41 paper levels ({} unknowns) solved in {:.1} ms (min of {TIMING_REPEATS}; median {:.1} ms; {} Newton iterations); the paper: 4.71 s",
            r41.sim.problem().disc().ndof(),
            tm.0 * 1e3,
            tm.1 * 1e3,
            r41.points.iter().map(|p| p.newton_iterations).sum::<u64>()
        );
    }
    let spin = summarize(&dp, &kdp);
    if let (Some((a, b, f0, f1)), Some((o, fo))) = (spin.plateau, spin.onset) {
        println!(
            "φ ≡ 0 pinned ends: k(0) = {:.4} N/mm; plateau δ = {a:.2}–{b:.2} mm, F = {f0:.3}–{f1:.3} N; lock onset δ = {o:.3} mm, F = {fo:.3} N",
            spin.k0
        );
    }
    println!(
        "φ ≡ 0 pinned ends: F(35 mm) = {:.3} N (clamped {:.3} N), F(50 mm) = {:.3} N (clamped {:.3} N)",
        dp.reports[dp.nearest(35.0)].force_n,
        d.reports[d.nearest(35.0)].force_n,
        dp.reports.last().map_or(f64::NAN, |r| r.force_n),
        d.reports.last().map_or(f64::NAN, |r| r.force_n)
    );
    Ok(())
}
