//! Heat maps of the plateau over two design parameters: braid angle θ0 × fiber diameter.
//!
//! Runs (or resumes) a 13 × 11 sweep of the paper mesh (φ ≡ 0, clamped ends, θmin = 90° − θ0,
//! θmax = θ0) with `braidmesh::apps::sweep`, then draws the mean plateau force and the plateau
//! width as heat maps (SVG and PNG) under `results/sweep_maps/`.
//!
//! `cargo run --release --example sweep_maps`

mod common;
use braidmesh::apps::sweep::{run, Progress, Shard, Sweep, SweepSpec};
use common::*;
use plotters::prelude::*;
use std::path::Path;

const SPEC: &str = r#"
name = "sweep_maps"
base = "paper-darboux-clamped.toml"
unset = ["mesh.theta_min_deg", "mesh.theta_max_deg"]
[grid]
"mesh.braid_angle_deg" = { from = 62.0, to = 80.0, steps = 13 }
"fiber.diameter_mm" = { from = 0.20, to = 0.35, steps = 11 }
[metrics]
plateau_fraction = 0.1
"#;

struct Cell {
    angle: f64,
    diameter: f64,
    force: Option<f64>,
    width: Option<f64>,
}

fn main() -> Res<()> {
    init_fonts()?;
    let dir = out_dir("sweep_maps")?;
    let spec: SweepSpec = toml::from_str(SPEC)?;
    let sweep = Sweep::new(
        spec,
        SPEC.to_string(),
        &paper_case("paper-darboux-clamped.toml"),
    )?;
    let t0 = std::time::Instant::now();
    let rep = run(&sweep, &dir, Shard::ALL, 0, &|_: Progress| {})?;
    println!(
        "sweep: {} points ({} computed now, {} resumed) in {:.2} s",
        sweep.len(),
        rep.computed,
        rep.already_done,
        t0.elapsed().as_secs_f64()
    );
    let cells = read_cells(&rep.file)?;
    let with_plateau: Vec<&Cell> = cells.iter().filter(|c| c.force.is_some()).collect();
    println!(
        "{} of {} designs have a plateau (k < 10% k0)",
        with_plateau.len(),
        cells.len()
    );
    if let (Some(lo), Some(hi)) = (
        with_plateau
            .iter()
            .min_by(|a, b| a.force.unwrap().total_cmp(&b.force.unwrap())),
        with_plateau
            .iter()
            .max_by(|a, b| a.force.unwrap().total_cmp(&b.force.unwrap())),
    ) {
        println!(
            "plateau force from {:.3} N (θ0 = {:.1}°, d = {:.3} mm) to {:.3} N (θ0 = {:.1}°, d = {:.3} mm)",
            lo.force.unwrap(),
            lo.angle,
            lo.diameter,
            hi.force.unwrap(),
            hi.angle,
            hi.diameter
        );
    }
    let wmax = with_plateau
        .iter()
        .filter_map(|c| c.width)
        .fold(0.0, f64::max);
    println!("widest plateau {wmax:.2} mm");
    heat_map(
        &dir,
        "plateau_force",
        "Mean plateau force [N]",
        &cells,
        |c| c.force,
    )?;
    heat_map(&dir, "plateau_width", "Plateau width [mm]", &cells, |c| {
        c.width
    })?;
    Ok(())
}

fn read_cells(path: &Path) -> Res<Vec<Cell>> {
    let text = std::fs::read_to_string(path)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("empty sweep file")?.split(',').collect();
    let col = |n: &str| {
        header
            .iter()
            .position(|c| braidmesh::run::metrics::current_column_name(c) == n)
            .ok_or(format!("no column {n}"))
    };
    let (ia, id) = (col("mesh.braid_angle_deg")?, col("fiber.diameter_mm")?);
    let (iforce, iwidth) = (col("plateau_mean_force_n")?, col("plateau_width_mm")?);
    let mut out = Vec::new();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let num = |i: usize| f.get(i).and_then(|s| s.parse::<f64>().ok());
        out.push(Cell {
            angle: num(ia).ok_or("bad angle")?,
            diameter: num(id).ok_or("bad diameter")?,
            force: num(iforce),
            width: num(iwidth),
        });
    }
    Ok(out)
}

fn heat_map(
    dir: &Path,
    stem: &str,
    title: &str,
    cells: &[Cell],
    value: impl Fn(&Cell) -> Option<f64>,
) -> Res<()> {
    let svg = dir.join(format!("{stem}.svg"));
    let png = dir.join(format!("{stem}.png"));
    draw(
        SVGBackend::new(&svg, (900, 640)).into_drawing_area(),
        title,
        cells,
        &value,
    )?;
    draw(
        BitMapBackend::new(&png, (900, 640)).into_drawing_area(),
        title,
        cells,
        &value,
    )?;
    println!("  wrote {} and {}", svg.display(), png.display());
    Ok(())
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    cells: &[Cell],
    value: &dyn Fn(&Cell) -> Option<f64>,
) -> Res<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (map, bar) = root.split_horizontally(760);
    let mut angles: Vec<f64> = cells.iter().map(|c| c.angle).collect();
    let mut diams: Vec<f64> = cells.iter().map(|c| c.diameter).collect();
    angles.sort_by(f64::total_cmp);
    angles.dedup();
    diams.sort_by(f64::total_cmp);
    diams.dedup();
    let da = (angles[angles.len() - 1] - angles[0]) / (angles.len() - 1).max(1) as f64;
    let dd = (diams[diams.len() - 1] - diams[0]) / (diams.len() - 1).max(1) as f64;
    let vals: Vec<f64> = cells.iter().filter_map(value).collect();
    let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut chart = ChartBuilder::on(&map)
        .caption(title, ("sans-serif", 26))
        .margin(15)
        .x_label_area_size(55)
        .y_label_area_size(75)
        .build_cartesian_2d(
            (angles[0] - 0.5 * da)..(angles[angles.len() - 1] + 0.5 * da),
            (diams[0] - 0.5 * dd)..(diams[diams.len() - 1] + 0.5 * dd),
        )?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("braid angle θ0 [°]      (grey ×: no plateau, k never below 10% of k0)")
        .y_desc("fiber diameter [mm]")
        .label_style(("sans-serif", 18))
        .axis_desc_style(("sans-serif", 20))
        .draw()?;
    for c in cells {
        let rect = [
            (c.angle - 0.5 * da, c.diameter - 0.5 * dd),
            (c.angle + 0.5 * da, c.diameter + 0.5 * dd),
        ];
        match value(c) {
            Some(v) => {
                let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
                chart.draw_series(std::iter::once(Rectangle::new(
                    rect,
                    ramp_color(t).filled(),
                )))?;
            }
            None => {
                chart.draw_series(std::iter::once(Rectangle::new(
                    rect,
                    RGBColor(225, 225, 225).filled(),
                )))?;
                chart.draw_series(std::iter::once(Cross::new((c.angle, c.diameter), 5, GREY)))?;
            }
        }
    }
    // Color bar
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(60)
        .margin_bottom(70)
        .margin_right(10)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, lo..hi.max(lo + 1e-12))?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .label_style(("sans-serif", 16))
        .draw()?;
    let steps = 100;
    for k in 0..steps {
        let a = lo + (hi - lo) * k as f64 / steps as f64;
        let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
        cb.draw_series(std::iter::once(Rectangle::new(
            [(0.0, a), (1.0, b)],
            ramp_color((k as f64 + 0.5) / steps as f64).filled(),
        )))?;
    }
    root.present()?;
    Ok(())
}
