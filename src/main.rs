//! The `braidmesh` command line.

use braidmesh::continuation::PathPoint;
use braidmesh::metrics::{PlateauMetrics, DEFAULT_FRACTION};
use braidmesh::output::{clear_run_files, prepare_dir, write_atomic, Overwrite};
use braidmesh::report::{
    level_report, nearest_levels, profile, LevelReport, PATH_COLUMNS, PROFILE_COLUMNS,
};
use braidmesh::scene::Scene;
use braidmesh::simulation::Simulation;
use braidmesh::Result;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The built-in paper case (Darboux hypothesis, clamped ends), run by `braidmesh` alone.
const PAPER_CASE: &str = include_str!("../paper_cases/paper-darboux-clamped.toml");

#[derive(Parser)]
#[command(
    name = "braidmesh",
    version,
    about = "Mechanics of tubular braided meshes (envelope model)"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene: solve its load path and write path.csv, profiles.csv, scene.toml, run.toml.
    Run {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output folder (default: results/<scene name>/, replacing an earlier run there).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite a non-empty --out folder.
        #[arg(long)]
        force: bool,
    },
    /// Studies of the numerics.
    #[command(subcommand)]
    Study(StudyCommand),
}

#[derive(Subcommand)]
enum StudyCommand {
    /// Accuracy against cost: sweep n, q and the solver tolerance over the scene's path and
    /// write accuracy.md, accuracy.csv and accuracy.svg.
    Accuracy {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output folder (default: results/<scene name>/study-accuracy/).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        None => {
            println!("braidmesh: no command given, running the built-in paper case (see `braidmesh --help`)");
            Scene::from_toml(PAPER_CASE, "built-in paper case").and_then(|s| run(&s, None, false))
        }
        Some(Command::Run { scene, out, force }) => {
            Scene::from_file(&scene).and_then(|s| run(&s, out, force))
        }
        Some(Command::Study(StudyCommand::Accuracy { scene, out })) => Scene::from_file(&scene)
            .and_then(|s| s.resolve())
            .and_then(|r| {
                let dir = out
                    .unwrap_or_else(|| Path::new("results").join(&r.name).join("study-accuracy"));
                braidmesh::study::accuracy_command(&r, &dir, Default::default()).map(|_| ())
            }),
    };
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run(scene: &Scene, out: Option<PathBuf>, force: bool) -> Result<()> {
    let resolved = scene.resolve()?;
    let full = scene.with_defaults()?;
    let (dir, policy) = match out {
        Some(d) => (
            d,
            if force {
                Overwrite::Force
            } else {
                Overwrite::Never
            },
        ),
        None => (
            Path::new("results").join(&resolved.name),
            Overwrite::OwnOutput,
        ),
    };
    let sim = Simulation::new(&resolved)?;
    let replacing = prepare_dir(&dir, policy)?;
    if replacing {
        println!("replacing the earlier output in {}", dir.display());
        clear_run_files(&dir)?;
    }
    println!("scene `{}`: {}", resolved.name, sim.describe());
    write_atomic(&dir, "scene.toml", &full.to_toml())?;
    println!(
        "{:>5} {:>10} {:>11} {:>11} {:>9} {:>9} {:>10} {:>5} {:>8}",
        "level", "δ [mm]", "F [N]", "E [mJ]", "θp [°]", "θmin [°]", "lock [mm]", "iter", "ms"
    );
    let t0 = Instant::now();
    let mut rows: Vec<LevelReport> = Vec::new();
    let outcome = sim.run(|pt: &PathPoint| {
        let r = level_report(&sim.problem, &sim.scales, resolved.probe_v_fraction, pt);
        println!(
            "{:>5} {:>10.4} {:>11.5} {:>11.5} {:>9.3} {:>9.3} {:>10.3} {:>5} {:>8.3}",
            r.level,
            r.displacement_mm,
            r.force_n,
            r.energy_j * 1e3,
            r.theta_probe_deg,
            r.min_theta_deg,
            r.locked_length_mm,
            r.iterations,
            r.solve_ms
        );
        rows.push(r);
    });
    let total = t0.elapsed().as_secs_f64();
    let mut csv = String::from(PATH_COLUMNS);
    csv.push('\n');
    for r in &rows {
        csv.push_str(&r.csv_row());
        csv.push('\n');
    }
    write_atomic(&dir, "path.csv", &csv)?;
    if let Some(m) =
        PlateauMetrics::from_path(&rows, resolved.theta_min.to_degrees(), DEFAULT_FRACTION)
    {
        let json = serde_json::to_string_pretty(&m).unwrap_or_default();
        write_atomic(&dir, "metrics.json", &(json + "\n"))?;
        println!("{}", m.summary());
    }
    let targets: Vec<f64> = resolved
        .profiles_at
        .iter()
        .map(|d| d / sim.scales.length)
        .collect();
    let mut prof = String::from(PROFILE_COLUMNS);
    prof.push('\n');
    for i in nearest_levels(&outcome.points, &targets) {
        for p in profile(
            &sim.problem,
            &sim.scales,
            &outcome.points[i],
            resolved.profile_points,
        ) {
            prof.push_str(&p.csv_row());
            prof.push('\n');
        }
    }
    write_atomic(&dir, "profiles.csv", &prof)?;
    let newton: u64 = rows.iter().map(|r| r.iterations).sum();
    let status = if outcome.failure.is_some() {
        "failed"
    } else {
        "complete"
    };
    let meta = format!(
        "braidmesh_version = \"{}\"\nscene = \"{}\"\nstatus = \"{}\"\nlevels_requested = {}\nlevels_solved = {}\nnewton_iterations = {}\nsolve_seconds = {:.6}\nproblem = \"{}\"\n{}",
        env!("CARGO_PKG_VERSION"),
        resolved.name,
        status,
        resolved.levels,
        rows.len(),
        newton,
        total,
        sim.describe().replace('"', "'"),
        outcome
            .failure
            .as_ref()
            .map(|e| format!("failure = \"{}\"\n", e.to_string().replace('"', "'")))
            .unwrap_or_default()
    );
    write_atomic(&dir, "run.toml", &meta)?;
    println!(
        "{} levels in {:.1} ms ({} Newton iterations, {:.2} per level); results in {}",
        rows.len(),
        total * 1e3,
        newton,
        newton as f64 / rows.len().max(1) as f64,
        dir.display()
    );
    match outcome.failure {
        Some(e) => Err(e),
        None => Ok(()),
    }
}
