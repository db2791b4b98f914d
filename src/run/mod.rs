//! The one pipeline: from a resolved scene to results in SI units.
//!
//! [`Simulation`] builds the scaled problem of a [`Resolved`](crate::scene::Resolved)
//! scene; [`Simulation::run`] solves the load path and reports every level
//! ([`report::LevelRow`]), the profiles, the plateau [`metrics`] and, when it was needed
//! or asked for, the reachable range, as one [`RunResult`]. The command line, sweeps, the
//! design search, the accuracy study and the examples all call it; the result files are
//! written from a `RunResult` by [`crate::output::write_run`].

pub(crate) mod metrics;
pub(crate) mod report;
pub(crate) mod result;
pub(crate) mod sensitivities;
pub(crate) mod simulation;

pub use result::{
    FailureKind, Profile, Reach, ReachableRange, RunFailure, RunOptions, RunResult, StopFlag,
};
pub use simulation::Simulation;

use crate::error::Result;
use crate::scene::Scene;

/// Validate a scene and run it with the default options: the shortest way from a scene to
/// results. Errors are invalid scenes only; a path that fails part-way is a result with
/// [`RunResult::failure`] set.
pub fn run(scene: &Scene) -> Result<RunResult> {
    Ok(Simulation::new(&scene.resolve()?)?.run())
}
