//! 3D fiber centerlines of the deformed mesh: all N_f fibers, both chiralities, from
//! θ(v), r(v), z(v) and the helix kinematics (paper §2.2, Eqs. 3–4). In the parametric
//! plane a right-handed fiber through (u0, 0) is the straight line u = u0 + t cosθ0,
//! v = t sinθ0, t ∈ [0, H0/sinθ0] (left-handed: u = u0 − t cosθ0); it is mapped to space by
//! χ(u, v) = (r(v) cos(u/R0), r(v) sin(u/R0), z(v)), r = R0 cosθ/cosθ0, z = ∫ z_v (Eq. 16).
//! N_f/2 fibers of each hand, evenly spaced in u0.
//!
//! Writes one legacy-VTK polyline file per level (open in ParaView; cell scalar
//! `chirality` = +1 right-handed, −1 left-handed), the (v, r, z) tables used, and an
//! orthographic rendering of all levels side by side (SVG and PNG).
//!
//! `cargo run --release --example mesh_3d` → `results/mesh_3d/`.

mod common;

use braidmesh::run::report::ProfilePoint;
use common::*;
use plotters::style::RGBColor;
use std::fmt::Write as _;

/// Samples along each fiber.
const SAMPLES: usize = 241;
/// View elevation above the horizontal [rad].
const ELEVATION: f64 = 0.35;

/// Linear interpolation of (r, z) [mm] at v [mm] in an equally spaced profile.
fn rz_at(prof: &[ProfilePoint], v: f64) -> (f64, f64) {
    let n = prof.len();
    let h = prof[n - 1].v_mm;
    let s = (v / h * (n - 1) as f64).clamp(0.0, (n - 1) as f64);
    let i = (s.floor() as usize).min(n - 2);
    let w = s - i as f64;
    (
        prof[i].r_mm * (1.0 - w) + prof[i + 1].r_mm * w,
        prof[i].z_mm * (1.0 - w) + prof[i + 1].z_mm * w,
    )
}

/// Centerlines [mm] of all fibers: (points of each fiber, chirality ±1).
fn fibers(prof: &[ProfilePoint], r0_mm: f64, theta0: f64, nf: usize) -> Vec<(Vec<[f64; 3]>, i32)> {
    let h0 = prof[prof.len() - 1].v_mm;
    let l0 = 2.0 * std::f64::consts::PI * r0_mm;
    let per_hand = nf / 2;
    let tmax = h0 / theta0.sin();
    let mut out = Vec::with_capacity(2 * per_hand);
    for hand in [1i32, -1] {
        for k in 0..per_hand {
            let u0 = l0 * k as f64 / per_hand as f64;
            let pts = (0..SAMPLES)
                .map(|j| {
                    let t = tmax * j as f64 / (SAMPLES - 1) as f64;
                    let u = u0 + hand as f64 * t * theta0.cos();
                    let v = t * theta0.sin();
                    let (r, z) = rz_at(prof, v);
                    let a = u / r0_mm;
                    [r * a.cos(), r * a.sin(), z]
                })
                .collect();
            out.push((pts, hand));
        }
    }
    out
}

fn vtk(fibers: &[(Vec<[f64; 3]>, i32)], title: &str) -> String {
    let np: usize = fibers.iter().map(|f| f.0.len()).sum();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# vtk DataFile Version 3.0\n{title}\nASCII\nDATASET POLYDATA"
    );
    let _ = writeln!(s, "POINTS {np} float");
    for (pts, _) in fibers {
        for p in pts {
            let _ = writeln!(s, "{:.5} {:.5} {:.5}", p[0], p[1], p[2]);
        }
    }
    let _ = writeln!(s, "LINES {} {}", fibers.len(), np + fibers.len());
    let mut base = 0;
    for (pts, _) in fibers {
        let idx: Vec<String> = (base..base + pts.len()).map(|i| i.to_string()).collect();
        let _ = writeln!(s, "{} {}", pts.len(), idx.join(" "));
        base += pts.len();
    }
    let _ = writeln!(
        s,
        "CELL_DATA {}\nSCALARS chirality int 1\nLOOKUP_TABLE default",
        fibers.len()
    );
    for (_, h) in fibers {
        let _ = writeln!(s, "{h}");
    }
    s
}

const RIGHT: RGBColor = RGBColor(0, 90, 181);
const LEFT: RGBColor = RGBColor(220, 50, 32);
const RIGHT_BACK: RGBColor = RGBColor(180, 200, 225);
const LEFT_BACK: RGBColor = RGBColor(240, 190, 180);

fn main() -> Res<()> {
    init_fonts()?;
    let dir = out_dir("mesh_3d")?;
    let same = |s: String| s;
    let run = run_case("paper-darboux-clamped.toml", None, &same)?;
    let r0_mm = run.sim.scene().radius() * 1e3;
    let theta0 = run.sim.scene().theta0();
    let nf = run.sim.scene().fibers();
    let targets = [0.0, 10.0, 20.0, 30.0, 40.0, 50.0];
    let spacing = 30.0;
    let (se, ce) = ELEVATION.sin_cos();
    let mut back: Vec<Series> = Vec::new();
    let mut front: Vec<Series> = Vec::new();
    let mut plot = Plot::new(
        "Fiber centerlines, φ ≡ 0, clamped ends (orthographic view, 20° elevation)",
        "horizontal [mm] (meshes 30 mm apart)",
        "vertical [mm]",
    );
    for (j, t) in targets.iter().enumerate() {
        let i = run.nearest(*t);
        let dmm = run.reports[i].displacement_mm.abs();
        let prof = run.profile(i, 2001);
        let fib = fibers(&prof, r0_mm, theta0, nf);
        let name = format!("fibers_delta_{dmm:02.0}mm");
        let path = dir.join(format!("{name}.vtk"));
        std::fs::write(
            &path,
            vtk(
                &fib,
                &format!("braidmesh fiber centerlines [mm], delta = {dmm:.2} mm, phi = 0, clamped"),
            ),
        )
        .map_err(|e| format!("{}: {e}", path.display()))?;
        println!(
            "  wrote {} ({} fibers × {SAMPLES} points)",
            path.display(),
            fib.len()
        );
        let rows: Vec<Vec<f64>> = prof
            .iter()
            .map(|q| vec![q.v_mm, q.r_mm, q.z_mm, q.theta_deg])
            .collect();
        write_csv(
            &dir,
            &format!("{name}_profile.csv"),
            "v_mm,r_mm,z_mm,theta_deg",
            &rows,
        )?;
        // Orthographic projection: viewer at +x, elevated; front half is x > 0.
        let off = spacing * j as f64;
        for (pts, hand) in &fib {
            let mut run_pts: Vec<(f64, f64)> = Vec::new();
            let mut run_front: Option<bool> = None;
            let flush = |pts: Vec<(f64, f64)>,
                         is_front: bool,
                         back: &mut Vec<Series>,
                         front: &mut Vec<Series>| {
                if pts.len() < 2 {
                    return;
                }
                let c = match (*hand > 0, is_front) {
                    (true, true) => RIGHT,
                    (false, true) => LEFT,
                    (true, false) => RIGHT_BACK,
                    (false, false) => LEFT_BACK,
                };
                let s = Series::new("", pts, c, Kind::Solid).width(1);
                if is_front {
                    front.push(s)
                } else {
                    back.push(s)
                }
            };
            for p in pts {
                let is_front = p[0] >= 0.0;
                let q = (off + p[1], p[2] * ce - p[0] * se);
                if run_front.is_some_and(|f| f != is_front) {
                    let last = *run_pts.last().unwrap_or(&q);
                    flush(
                        std::mem::take(&mut run_pts),
                        run_front.unwrap_or(true),
                        &mut back,
                        &mut front,
                    );
                    run_pts.push(last);
                }
                run_front = Some(is_front);
                run_pts.push(q);
            }
            flush(run_pts, run_front.unwrap_or(true), &mut back, &mut front);
        }
        plot.notes
            .push((off - 7.0, 104.0, format!("δ = {dmm:.0} mm")));
        println!(
            "  δ = {dmm:5.1} mm: height {:.2} mm, largest radius {:.2} mm",
            prof[prof.len() - 1].z_mm,
            prof.iter().map(|q| q.r_mm).fold(0.0, f64::max)
        );
    }
    plot.series.extend(back);
    plot.series.extend(front);
    plot.series
        .push(Series::new("right-handed", vec![], RIGHT, Kind::Solid));
    plot.series
        .push(Series::new("left-handed", vec![], LEFT, Kind::Solid));
    plot.x_range = Some((-0.6 * spacing, spacing * (targets.len() as f64 - 0.4)));
    plot.y_range = Some((-8.0, 108.0));
    plot.legend_outside = true;
    let px = 7.0;
    plot.size = (
        (px * spacing * targets.len() as f64) as u32 + 390,
        (px * 116.0) as u32 + 160,
    );
    plot.save(&dir, "fibers")?;
    Ok(())
}
