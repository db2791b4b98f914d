//! The `braidmesh` command line as a library entry: [`main_with`] gives a researcher's
//! binary of a few lines the whole command line (`run`, `sweep`, `design`, `study`,
//! `check`) with their own densities registered by name
//! ([`crate::model::registry::Registry`]; see `examples/custom_cli.rs`). `src/main.rs` is
//! `main_with(Registry::new())`.

use super::RunFlags;
use crate::apps::sweep::Shard;
use crate::error::Result;
use crate::model::registry::Registry;
use crate::scene::Scene;
use crate::PAPER_CASE;
use clap::{Parser, Subcommand};
use std::ffi::OsString;
use std::path::{Path, PathBuf};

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
    /// Run a scene: solve its load path and write path.csv, profiles.csv, metrics.json,
    /// scene.toml and run.toml.
    Run {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output folder (default: results/<scene name>/, replacing an earlier run there).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite a non-empty --out folder.
        #[arg(long)]
        force: bool,
        /// Also compute the reachable height range (otherwise only when a level needs it)
        /// and record it in run.toml.
        #[arg(long)]
        reach: bool,
        /// Print one line per load-step attempt, per trust-region (Newton) iteration and per
        /// arclength corrector step to stderr (under every control).
        #[arg(long)]
        trace: bool,
    },
    /// Search mesh parameters whose plateau meets a target force and width: `[search] method`
    /// "nelder_mead" (the default, derivative-free) or "gradient" (projected
    /// Levenberg–Marquardt with the exact force sensitivities).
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
        shard: Option<Shard>,
        /// Worker threads; 0, the default, uses all cores.
        #[arg(long, default_value_t = 0, hide_default_value = true)]
        jobs: usize,
        /// Merge the shard files of the folder into points.csv instead of running.
        #[arg(long)]
        merge: bool,
        /// Discard earlier results in the folder and start over.
        #[arg(long)]
        force: bool,
    },
    /// Check the energy density and the assembled derivatives against finite differences:
    /// W(0) = 0, ∇W(0) = 0, Hessian at 0 positive definite, derivatives of W up to the third,
    /// and E, h with their gradients and Hessians at the reference, a random and solved
    /// states of the scene. Exits with 1 when a check fails.
    Check {
        /// Scene file (TOML).
        scene: PathBuf,
    },
    /// Studies of the numerics.
    #[command(subcommand)]
    Study(StudyCommand),
}

#[derive(Subcommand)]
enum StudyCommand {
    /// Accuracy against cost: sweep n, q and the solver tolerance over the scene's path and
    /// write accuracy.md, accuracy.csv and accuracy.svg (with .png and .pdf).
    Accuracy {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output folder (default: results/studies/<scene name>/accuracy/).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// Run the command line given by `args` with the densities of `registry`, which every
/// command resolves its scenes with ([`crate::Scene::resolve_with`])
/// (`args[0]` is the program name, as in [`std::env::args_os`]). Returns the command's
/// error; `--help`, `--version` and malformed arguments print clap's text and exit the
/// process as clap does.
pub fn main_with_args<I, T>(registry: Registry, args: I) -> Result<()>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = Cli::parse_from(args);
    match cli.command {
        None => {
            println!("braidmesh: no command given, running the built-in paper case (see `braidmesh --help`)");
            Scene::from_toml(PAPER_CASE, "built-in paper case")
                .and_then(|s| super::run_command(&s, &registry, None, RunFlags::default()))
        }
        Some(Command::Run {
            scene,
            out,
            force,
            reach,
            trace,
        }) => Scene::from_file(&scene).and_then(|s| {
            let flags = RunFlags {
                force,
                reach,
                trace,
            };
            super::run_command(&s, &registry, out, flags)
        }),
        Some(Command::Sweep {
            sweep,
            out,
            shard,
            jobs,
            merge,
            force,
        }) => super::sweep_command(&sweep, &registry, out, shard, jobs, merge, force),
        Some(Command::Design { design, out, force }) => {
            super::design_command(&design, &registry, out, force)
        }
        Some(Command::Check { scene }) => {
            Scene::from_file(&scene).and_then(|s| super::check_command(&s, &registry))
        }
        Some(Command::Study(StudyCommand::Accuracy { scene, out })) => Scene::from_file(&scene)
            .and_then(|s| s.resolve_with(&registry))
            .and_then(|r| {
                let dir = out.unwrap_or_else(|| {
                    Path::new("results/studies").join(r.name()).join("accuracy")
                });
                super::study_accuracy_command(&r, &dir, Default::default()).map(|_| ())
            }),
    }
}

/// The whole `braidmesh` command line with the densities of `registry`: parse the process
/// arguments, run the command, print an error and exit with 1 when it fails.
///
/// ```no_run
/// use braidmesh::Registry;
/// let registry = Registry::new(); // .register("cosh", ...) your densities here
/// braidmesh::cli::main_with(registry);
/// ```
pub fn main_with(registry: Registry) {
    if let Err(e) = main_with_args(registry, std::env::args_os()) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
