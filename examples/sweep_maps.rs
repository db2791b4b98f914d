//! Heat maps of the plateau over two design parameters: braid angle θ0 × fiber diameter.
//!
//! Runs (or resumes) a 13 × 11 sweep of the paper mesh (φ ≡ 0, clamped ends, θmin = 90° − θ0,
//! θmax = θ0) with `braidmesh::internals::apps::sweep`, then draws the mean plateau force and the plateau
//! width as heat maps (SVG, PNG and PDF) under `results/sweep_maps/`; a grey cell with a
//! cross has no plateau (the stiffness never falls below 10% of its initial value).
//!
//! `cargo run --release --example sweep_maps`

mod common;
use braidmesh::internals::apps::sweep::{run, Progress, Shard, Sweep, SweepSpec};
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
        "Mean plateau force (×: no plateau)",
        "mean plateau force [N]",
        &cells,
        |c| c.force,
    )?;
    heat_map(
        &dir,
        "plateau_width",
        "Plateau width (×: no plateau)",
        "plateau width [mm]",
        &cells,
        |c| c.width,
    )?;
    Ok(())
}

fn read_cells(path: &Path) -> Res<Vec<Cell>> {
    let text = std::fs::read_to_string(path)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("empty sweep file")?.split(',').collect();
    let col = |n: &str| {
        header
            .iter()
            .position(|c| braidmesh::internals::run::metrics::current_column_name(c) == n)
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
    unit_label: &str,
    cells: &[Cell],
    value: impl Fn(&Cell) -> Option<f64>,
) -> Res<()> {
    let target = dir.join(format!("{stem}.svg"));
    let svg = svg_canvas(&target, (COLUMN_PX, 560), |root| {
        draw(root, title, unit_label, cells, &value)
    })?;
    wrote(write_figure(dir, stem, &svg)?);
    Ok(())
}

fn draw(
    root: DrawingArea<Svg<'_>, plotters::coord::Shift>,
    title: &str,
    unit_label: &str,
    cells: &[Cell],
    value: &dyn Fn(&Cell) -> Option<f64>,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (map, bar) = root.split_horizontally(COLUMN_PX - COLORBAR_PX);
    let mut angles: Vec<f64> = cells.iter().map(|c| c.angle).collect();
    let mut diams: Vec<f64> = cells.iter().map(|c| c.diameter).collect();
    angles.sort_by(f64::total_cmp);
    angles.dedup();
    diams.sort_by(f64::total_cmp);
    diams.dedup();
    if angles.is_empty() || diams.is_empty() {
        return Err("the sweep has no points".into());
    }
    let da = (angles[angles.len() - 1] - angles[0]) / (angles.len() - 1).max(1) as f64;
    let dd = (diams[diams.len() - 1] - diams[0]) / (diams.len() - 1).max(1) as f64;
    let vals: Vec<f64> = cells.iter().filter_map(value).collect();
    let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut chart = ChartBuilder::on(&map)
        .caption(title, (FAMILY, TITLE_PX))
        .margin(14)
        .x_label_area_size(62)
        .y_label_area_size(82)
        .build_cartesian_2d(
            (angles[0] - 0.5 * da)..(angles[angles.len() - 1] + 0.5 * da),
            (diams[0] - 0.5 * dd)..(diams[diams.len() - 1] + 0.5 * dd),
        )
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("braid angle θ0 [°]")
        .y_desc("fibre diameter d [mm]")
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style((FAMILY, TICK_PX))
        .axis_desc_style((FAMILY, AXIS_PX))
        .draw()
        .map_err(e)?;
    for c in cells {
        // a hair larger than the cell, so that neighbours overlap and no seam shows
        let rect = [
            (c.angle - 0.5 * da, c.diameter - 0.5 * dd),
            (c.angle + 0.52 * da, c.diameter + 0.52 * dd),
        ];
        match value(c) {
            Some(v) => {
                let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
                chart
                    .draw_series(std::iter::once(Rectangle::new(rect, ramp(t).filled())))
                    .map_err(e)?;
            }
            None => {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        rect,
                        RGBColor(225, 225, 225).filled(),
                    )))
                    .map_err(e)?;
                chart
                    .draw_series(std::iter::once(Cross::new(
                        (c.angle, c.diameter),
                        5,
                        GREY.stroke_width(2),
                    )))
                    .map_err(e)?;
            }
        }
    }
    let (_, py) = chart.plotting_area().get_pixel_range();
    let hi = hi.max(lo + 1e-12);
    draw_colorbar(
        &bar,
        &ColorBar {
            label: unit_label.into(),
            lo,
            hi,
            bands: vec![],
            ticks: nice_ticks(lo, hi, 6),
        },
        6,
        py.start,
        py.end,
    )?;
    root.present().map_err(e)?;
    Ok(())
}

/// About `n` round tick values inside [lo, hi] (steps 1, 2 or 5 × 10^k).
fn nice_ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let raw = (hi - lo) / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}
