//! # braidmesh
//!
//! Mechanics of tubular meshes braided from elastic helical fibers (Chinese finger traps,
//! McKibben sleeves, braided stents and hoses), after the envelope model of *Mechanics of
//! tubular meshes formed by elastic helical fibers* (Sections 2–3): two scalar fields over
//! the height, the braiding angle θ(v) and the misalignment φ(v), fibers as inextensible
//! Kirchhoff rods, and equilibria as constrained minima of the elastic energy.
//!
//! ## Quick start
//! ```
//! use braidmesh::{run, Scene, PAPER_CASE};
//!
//! let mut scene = Scene::from_toml(PAPER_CASE, "paper case")?;
//! scene.loading.levels = 6;
//! scene.loading.final_displacement_mm = Some(20.0);
//! let result = run(&scene)?;
//! let last = result.rows.last().unwrap();
//! assert!(result.failure.is_none() && last.force_n > 0.0);
//! # Ok::<(), braidmesh::Error>(())
//! ```
//!
//! ## Layout, in the order of the model
//! - [`model`]: kinematics (Eq. 16), strains (Eqs. 19, 24–28), energy densities W, helix
//!   closed forms; written once, generic over num-dual's `DualNum<f64>`.
//! - [`discretization`]: cubic B-splines, Gauss–Legendre quadrature, unknowns and ends.
//! - [`assembly`]: the discrete problem (energy E and height h with exact gradients and
//!   banded Hessians from num-dual).
//! - [`solver`]: bound-constrained trust-region Newton (an argmin `Solver`) and the
//!   augmented Lagrangian; it knows nothing of braids.
//! - [`path`]: continuation, exact sensitivities, locking, reachable range, snap-through.
//! - [`run`](mod@run): the one pipeline from a resolved scene to SI results ([`RunResult`]).
//! - [`io`]: scene files, error messages, the one writer of result files.
//! - [`apps`]: sweeps, the plateau design search, the accuracy study.
//! - `plot` (feature `plots`): the one figure style; SVG, and PNG and PDF rendered from it.
//! - `cli` (feature `cli`): what the command line prints.
//!
//! Internally lengths are scaled by $R_0$ and energies by $N_f B_1/R_0$ ([`units`]), so
//! that tolerances mean the same for any mesh; results are reported in SI units.
//!
//! ## Features
//! `cli` (default) builds the `braidmesh` binary and turns on `parallel` (rayon sweeps) and
//! `plots` (SVG, PNG and PDF plots of the accuracy study and the examples). A library user who needs
//! none of them depends with `default-features = false`.

#![warn(missing_docs)]

pub mod apps;
pub mod assembly;
pub mod check;
#[cfg(feature = "cli")]
pub mod cli;
pub mod discretization;
pub mod error;
pub mod io;
pub mod model;
pub mod path;
#[cfg(feature = "plots")]
pub mod plot;
pub mod run;
pub mod solver;
pub mod units;

pub use discretization::{Ends, PhiMode};
pub use error::{Error, Result};
pub use io::scene::{Control, EnergyChoice, Resolved, Scene};
pub use model::energy::{EnergyDensity, Quadratic, Stiffness, Superquadratic};
pub use model::registry::{Builtin, Registry};
pub use run::metrics::PlateauMetrics;
pub use run::report::{LevelRow, ProfilePoint};
pub use run::{
    run, FailureKind, Profile, Reach, ReachableRange, RunFailure, RunOptions, RunResult, Simulation,
};

/// The built-in paper case (`paper_cases/paper-darboux-clamped.toml`: Darboux hypothesis
/// φ ≡ 0, clamped ends, 41 levels to δ = 50 mm), which `braidmesh` runs with no command.
pub const PAPER_CASE: &str = include_str!("../paper_cases/paper-darboux-clamped.toml");

/// The README's examples, compiled and run as doctests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
