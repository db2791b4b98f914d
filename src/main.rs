//! The `braidmesh` command line.

use braidmesh::apps::metrics::{PlateauMetrics, DEFAULT_FRACTION};
use braidmesh::io::output::{clear_run_files, prepare_dir, write_atomic, Overwrite};
use braidmesh::io::scene::Scene;
use braidmesh::path::continuation::PathPoint;
use braidmesh::run::report::{
    level_report, nearest_levels, profile, LevelReport, PATH_COLUMNS, PROFILE_COLUMNS,
};
use braidmesh::run::simulation::Simulation;
use braidmesh::{Error, Result};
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
    /// Search mesh parameters whose plateau meets a target force and width (Nelder–Mead).
    Design {
        /// Design file (TOML: name, base scene, [target], [vary], [search]).
        design: PathBuf,
        /// Output folder (default: results/designs/<design name>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite a non-empty output folder.
        #[arg(long)]
        force: bool,
    },
    /// Run a parameter sweep (grid over scene keys) in parallel: one row of plateau metrics per point.
    /// Resumes an interrupted sweep in the same folder without redoing finished points.
    Sweep {
        /// Sweep file (TOML: name, base scene, [grid]).
        sweep: PathBuf,
        /// Output folder (default: results/sweeps/<sweep name>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run only the K-th of N slices (1-based), e.g. --shard 3/10 for a job array.
        #[arg(long, value_name = "K/N")]
        shard: Option<braidmesh::apps::sweep::Shard>,
        /// Worker threads (default: all cores).
        #[arg(long, default_value_t = 0)]
        jobs: usize,
        /// Merge the shard files of the folder into points.csv instead of running.
        #[arg(long)]
        merge: bool,
        /// Discard earlier results in the folder and start over.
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
        Some(Command::Sweep {
            sweep,
            out,
            shard,
            jobs,
            merge,
            force,
        }) => run_sweep(&sweep, out, shard, jobs, merge, force),
        Some(Command::Design { design, out, force }) => run_design(&design, out, force),
        Some(Command::Study(StudyCommand::Accuracy { scene, out })) => Scene::from_file(&scene)
            .and_then(|s| s.resolve())
            .and_then(|r| {
                let dir = out
                    .unwrap_or_else(|| Path::new("results").join(&r.name).join("study-accuracy"));
                braidmesh::apps::study::accuracy_command(&r, &dir, Default::default()).map(|_| ())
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
    println!("{}", sim.describe_reach());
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
            tidy(r.displacement_mm),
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

fn run_sweep(
    file: &Path,
    out: Option<PathBuf>,
    shard: Option<braidmesh::apps::sweep::Shard>,
    jobs: usize,
    merge: bool,
    force: bool,
) -> Result<()> {
    use braidmesh::apps::sweep::{Progress, Shard, Sweep};
    let sweep = Sweep::from_file(file)?;
    let dir = out.unwrap_or_else(|| Path::new("results/sweeps").join(&sweep.spec.name));
    if force {
        if let Ok(rd) = std::fs::read_dir(&dir) {
            for e in rd.flatten() {
                let n = e.file_name().to_string_lossy().to_string();
                if n == "sweep.toml" || (n.starts_with("points") && n.ends_with(".csv")) {
                    std::fs::remove_file(e.path()).map_err(|er| Error::io(e.path(), er))?;
                }
            }
        }
    }
    if merge {
        let p = braidmesh::apps::sweep::merge(&sweep, &dir)?;
        println!("merged {} points into {}", sweep.len(), p.display());
        return Ok(());
    }
    let shard = shard.unwrap_or(Shard::ALL);
    let axes: Vec<String> = sweep
        .axes
        .iter()
        .map(|a| format!("{} ({} values)", a.key, a.values.len()))
        .collect();
    println!(
        "sweep `{}`: {} points over {}; shard {}/{} → {}",
        sweep.spec.name,
        sweep.len(),
        axes.join(" × "),
        shard.k,
        shard.n,
        dir.join(shard.file_name()).display()
    );
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} points, {elapsed} elapsed, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = Instant::now();
    let report = braidmesh::apps::sweep::run(&sweep, &dir, shard, jobs, &|p| match p {
        Progress::Start { todo } => bar.set_length(todo),
        Progress::Done => bar.inc(1),
    })?;
    bar.finish_and_clear();
    if report.dropped_partial_row {
        println!("dropped the incomplete last row of the interrupted run (that point was redone)");
    }
    println!(
        "{} points computed, {} already done (resumed), {} in this shard; {:.2} s ({:.1} ms per point); results in {}",
        report.computed,
        report.already_done,
        report.total_in_shard,
        t0.elapsed().as_secs_f64(),
        t0.elapsed().as_secs_f64() * 1e3 / report.computed.max(1) as f64,
        report.file.display()
    );
    Ok(())
}

fn run_design(file: &Path, out: Option<PathBuf>, force: bool) -> Result<()> {
    use braidmesh::apps::design::{log_csv, Design};
    let design = Design::from_file(file)?;
    let dir = out.unwrap_or_else(|| Path::new("results/designs").join(&design.spec.name));
    prepare_dir(
        &dir,
        if force {
            Overwrite::Force
        } else {
            Overwrite::Never
        },
    )?;
    let t = design.spec.target;
    let vary: Vec<String> = design
        .parameters
        .iter()
        .map(|p| format!("{} in [{}, {}] from {}", p.key, p.min, p.max, p.start))
        .collect();
    println!(
        "design `{}`: target plateau force {} N, width {} mm; varying {}",
        design.spec.name,
        t.plateau_force_n,
        t.plateau_width_mm,
        vary.join(", ")
    );
    let t0 = Instant::now();
    let best = design.search()?;
    let evals = design.log.lock().map(|l| l.len()).unwrap_or(0);
    println!(
        "{} evaluations in {:.1} s; best misfit {:.3e}",
        evals,
        t0.elapsed().as_secs_f64(),
        best.misfit
    );
    for (p, v) in design.parameters.iter().zip(&best.values) {
        println!("  {} = {:.6}", p.key, v);
    }
    if let Some(m) = &best.metrics {
        println!(
            "  plateau force {} N (target {}), width {} mm (target {})",
            m.plateau_mean_force_n
                .map_or("—".into(), |v| format!("{v:.4}")),
            t.plateau_force_n,
            m.plateau_width_mm.map_or("—".into(), |v| format!("{v:.3}")),
            t.plateau_width_mm
        );
    }
    println!("the path of the best design:");
    let scene = design.scene(&best.values)?;
    run(&scene, Some(dir.clone()), true)?;
    write_atomic(&dir, "evaluations.csv", &log_csv(&design))?;
    let mut summary = format!(
        "design = \"{}\"\nevaluations = {}\nmisfit = {:e}\ntarget_plateau_force_n = {}\ntarget_plateau_width_mm = {}\n",
        design.spec.name, evals, best.misfit, t.plateau_force_n, t.plateau_width_mm
    );
    if let Some(m) = &best.metrics {
        summary.push_str(&format!(
            "plateau_mean_force_n = {}\nplateau_width_mm = {}\n",
            m.plateau_mean_force_n.unwrap_or(f64::NAN),
            m.plateau_width_mm.unwrap_or(f64::NAN)
        ));
    }
    summary.push_str("\n[parameters]\n");
    for (p, v) in design.parameters.iter().zip(&best.values) {
        summary.push_str(&format!("\"{}\" = {}\n", p.key, v));
    }
    write_atomic(&dir, "design.toml", &summary)?;
    println!("design, evaluation log and best path in {}", dir.display());
    Ok(())
}

/// A value for the printed table: round-off below the shown digits prints as 0, not −0.
fn tidy(x: f64) -> f64 {
    if x.abs() < 5e-5 {
        0.0
    } else {
        x
    }
}
