//! What a run produces: [`RunResult`], in SI units, and the options that say what to
//! compute beyond the path itself.

use super::metrics::PlateauMetrics;
use super::report::{nearest_index, LevelRow, ProfilePoint, PATH_COLUMNS};
use crate::error::Error;
use crate::path::continuation::PathPoint;
use crate::path::runner::{PathError, PathErrorKind};
use serde::Serialize;

/// When to compute the reachable height range (two optimizations over the admissible set,
/// about as costly as the path itself; see `crate::path::reach`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Reach {
    /// Only when a level needs it: a prescribed height beyond the heights that are certainly
    /// reachable, or a failed level close to the lowest height (the default).
    #[default]
    WhenNeeded,
    /// Always (`braidmesh run --reach`).
    Always,
}

/// What a run computes besides the levels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunOptions {
    /// Profiles at the scene's `output.profiles_at_mm` (default true).
    pub profiles: bool,
    /// Plateau metrics with this stiffness fraction (default
    /// `super::metrics::DEFAULT_FRACTION`); `None`: none.
    pub plateau_fraction: Option<f64>,
    /// When to compute the reachable range.
    pub reach: Reach,
    /// Print one line per load-step attempt, per trust-region iteration and per arclength
    /// corrector step to stderr, under every control (`Runner::trace`;
    /// default false).
    pub trace: bool,
    /// Stop the path before the next level once this flag is set (e.g. by a Ctrl-C
    /// handler); the result keeps the levels solved, its failure says "interrupted".
    /// Default none.
    pub stop: Option<StopFlag>,
}

/// A flag that asks a run to stop ([`RunOptions::stop`]); equal when it is the same flag.
#[derive(Clone, Copy, Debug)]
pub struct StopFlag(pub &'static std::sync::atomic::AtomicBool);

impl PartialEq for StopFlag {
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self.0, other.0)
    }
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            profiles: true,
            plateau_fraction: Some(super::metrics::DEFAULT_FRACTION),
            reach: Reach::WhenNeeded,
            trace: false,
            stop: None,
        }
    }
}

/// Why a path stopped early.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    /// The prescribed height lies outside the reachable range.
    Unreachable,
    /// The solver did not converge at the level.
    NotConverged,
    /// Under force control the path passed a limit point (snap-through).
    Snap,
    /// Anything else (e.g. a non-finite result).
    Other,
}

/// The failure that stopped a path: the level, its kind, and the message (the same text
/// as the command line prints).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunFailure {
    /// The level that failed (the levels before it are in [`RunResult::rows`]).
    pub level: usize,
    /// What kind of failure.
    pub kind: FailureKind,
    /// The reason, without the level prefix.
    pub reason: String,
    /// The whole message, as [`Error`]'s `Display` gives it.
    pub message: String,
    /// The typed cause, when the path layer stopped the path ([`PathErrorKind`]: the
    /// solver's status, the unreachable limit, a non-finite result, …); `None` for a
    /// failure found after the path (a result that cannot be written, sensitivities not
    /// defined).
    #[serde(skip)]
    pub cause: Option<PathErrorKind>,
}

impl RunFailure {
    /// From the typed error that stopped a path (its kind kept as [`RunFailure::cause`]).
    pub fn from_path(e: &PathError) -> Self {
        RunFailure {
            cause: Some(e.kind.clone()),
            ..RunFailure::from_error(&e.to_error())
        }
    }

    /// From the error that stopped a path (no typed cause).
    pub fn from_error(e: &Error) -> Self {
        let (level, kind, reason) = match e {
            Error::Unreachable { level, reason } => (*level, FailureKind::Unreachable, reason),
            Error::NotConverged { level, reason } => (*level, FailureKind::NotConverged, reason),
            Error::Snap { level, reason } => (*level, FailureKind::Snap, reason),
            other => {
                return RunFailure {
                    level: 0,
                    kind: FailureKind::Other,
                    reason: other.to_string(),
                    message: other.to_string(),
                    cause: None,
                }
            }
        };
        RunFailure {
            level,
            kind,
            reason: reason.clone(),
            message: e.to_string(),
            cause: None,
        }
    }

    /// The failure as an [`Error`] (for `?` in code that treats it as one).
    pub fn to_error(&self) -> Error {
        let (level, reason) = (self.level, self.reason.clone());
        match self.kind {
            FailureKind::Unreachable => Error::Unreachable { level, reason },
            FailureKind::NotConverged => Error::NotConverged { level, reason },
            FailureKind::Snap => Error::Snap { level, reason },
            FailureKind::Other => Error::Inadmissible(reason),
        }
    }
}

impl std::fmt::Display for RunFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// The reachable height range in mm (see `crate::path::reach`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ReachableRange {
    /// Lowest height found, in mm.
    pub min_height_mm: f64,
    /// Tallest height found, in mm.
    pub max_height_mm: f64,
    /// Whether the lowest height is attained (false: it is the infimum, on the
    /// embeddability limit z_v = 0, which no admissible state reaches).
    pub min_attained: bool,
    /// Whether the tallest height is attained.
    pub max_attained: bool,
    /// Whether the searches for both extremes converged (if not, the extremes are
    /// estimates from inside the range: `(estimate)` in [`Self::describe`]).
    pub converged: bool,
    /// Change of the extremes over the last step of the search's barrier continuation, in
    /// mm: an estimate of their error (see `crate::path::reach`).
    pub change_mm: f64,
    /// Largest shortening, H0 − min height, in mm.
    pub max_compression_mm: f64,
    /// Largest extension, max height − H0, in mm (0 where θmax = θ0).
    pub max_extension_mm: f64,
    /// The elastic limit δ* of the compressive path in mm, when a level failed past it:
    /// the largest shortening that converges, to the height tolerance, short of
    /// `max_compression_mm` because the equilibrium's end layer folds flat there
    /// (`crate::run::ElasticLimit`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elastic_limit_mm: Option<f64>,
    /// The height at the elastic limit, H0 − δ*, in mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elastic_limit_height_mm: Option<f64>,
}

impl ReachableRange {
    /// One line for people, in mm.
    pub fn describe(&self) -> String {
        format!(
            "reachable heights {:.4}{} .. {:.4}{} mm: displacement from {:.4} (extension) to {:.4} mm (compression)",
            self.min_height_mm,
            if !self.converged {
                " (estimate)"
            } else if self.min_attained {
                ""
            } else {
                " (infimum, z_v → 0)"
            },
            self.max_height_mm,
            if self.converged { "" } else { " (estimate)" },
            // round-off below the printed digits is shown as 0, not −0.0000
            Some(-self.max_extension_mm)
                .filter(|e| e.abs() >= 5e-5)
                .unwrap_or(0.0),
            self.max_compression_mm
        ) + &self
            .elastic_limit_mm
            .map(|d| format!("; elastic limit δ* = {d:.6} mm (the end layer folds flat there)"))
            .unwrap_or_default()
    }
}

/// The profile of one level: θ, φ, r, z against v.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// The level it belongs to.
    pub level: usize,
    /// The level's shortening, in mm.
    pub displacement_mm: f64,
    /// The points, bottom to top.
    pub points: Vec<ProfilePoint>,
}

/// Everything one run of a scene produces, in SI units (plus the scaled states for
/// post-processing such as [`crate::path::sensitivity::tangent`]).
#[derive(Clone, Debug)]
pub struct RunResult {
    /// The scene's name.
    pub scene: String,
    /// One line on the problem size and the effects simulated.
    pub description: String,
    /// Levels requested by the scene.
    pub levels_requested: usize,
    /// One row per solved level (the rows of `path.csv`).
    pub rows: Vec<LevelRow>,
    /// Profiles at the requested levels (the rows of `profiles.csv`).
    pub profiles: Vec<Profile>,
    /// Plateau metrics of the solved levels (`metrics.json`), if asked for and defined.
    pub metrics: Option<PlateauMetrics>,
    /// The failure that stopped the path, if any.
    pub failure: Option<RunFailure>,
    /// The reachable height range, when it was computed.
    pub reach: Option<ReachableRange>,
    /// Newton iterations over the whole path: every attempt's, the failed ones, a failed
    /// level's and a hidden preparation's (the ramp to a held axial condition) included.
    pub newton_iterations: u64,
    /// Wall time of the path's solves alone, in s, a failed level's and a hidden
    /// preparation's included.
    pub solve_seconds: f64,
    /// Wall time of the whole run (solves, reports, profiles, metrics, reach), in s.
    pub total_seconds: f64,
    /// The solved states in the solver's scaled units, one per row.
    pub states: Vec<PathPoint>,
    /// The names of the density's energy parts ([`crate::EnergyDensity::part_names`]).
    pub part_names: Vec<String>,
    /// Every energy part of each row, in J, in the order of `part_names`; they sum to
    /// the row's `energy_j`. `path.csv` writes them as `energy_<name>_J` (for the
    /// default names the three `energy_bend1_J`, `energy_bend2_J`, `energy_twist_J`).
    pub part_energies: Vec<Vec<f64>>,
    /// Per state: the fitted discretization its `x` belongs to (`lock_front = "fitted"`,
    /// locked levels), or `None` for the scene's uniform one
    /// ([`crate::run::Simulation::problem`]).
    pub fitted: Vec<Option<crate::discretization::Discretization>>,
    /// The keys of `[output] sensitivities` (empty when none were asked for).
    pub sensitivity_keys: Vec<crate::scene::Param>,
    /// Per row, $dF/dp$ of each key of `sensitivity_keys`, in N per unit of the key (per
    /// mm, per GPa, per fiber, ...; `crate::run::sensitivities`); `path.csv` writes them
    /// as the columns `dforce_d_<key>`. Empty when no sensitivities were asked for.
    pub sensitivities: Vec<Vec<f64>>,
    /// With `lock_front = "fitted"`: the rows whose coefficient-bound state holds a contact
    /// (a θ coefficient on θmin) but that no fitted discretization followed, so that they
    /// stand with the coefficient bounds (empty when every locked level was fitted).
    pub unfitted_levels: Vec<usize>,
}

impl RunResult {
    /// Keep the first `n` levels: every per-level field (rows, states, energy parts,
    /// fitted discretizations, sensitivities, the unfitted levels and the profiles of
    /// dropped levels) cut together, so that they never disagree in length.
    #[cfg_attr(not(feature = "cli"), allow(dead_code))] // the command line's end at an unwritable level
    pub(crate) fn keep_levels(&mut self, n: usize) {
        self.rows.truncate(n);
        self.states.truncate(n);
        self.part_energies.truncate(n);
        self.fitted.truncate(n);
        self.sensitivities.truncate(n);
        self.unfitted_levels.retain(|&l| l < n);
        self.profiles.retain(|p| p.level < n);
    }

    /// Whether every requested level was solved.
    pub fn is_complete(&self) -> bool {
        self.failure.is_none()
    }
    /// The row of the level nearest to a shortening of `mm` millimetres.
    pub fn nearest(&self, mm: f64) -> Option<&LevelRow> {
        nearest_index(self.rows.iter().map(|r| r.displacement_mm), mm).map(|i| &self.rows[i])
    }
    /// One column of `path.csv` by its name (e.g. `"force_N"`), or `None` for an unknown
    /// name. The names are those of [`PATH_COLUMNS`] (the serde names of [`LevelRow`]);
    /// a value `path.csv` could not hold (NaN) comes back as NaN.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        if let Some(k) = self
            .part_names
            .iter()
            .position(|n| crate::run::report::part_column(n) == name)
        {
            return Some(self.part_energies.iter().map(|r| r[k]).collect());
        }
        if let Some(k) = self
            .sensitivity_keys
            .iter()
            .position(|key| key.column() == name)
        {
            return Some(self.sensitivities.iter().map(|r| r[k]).collect());
        }
        if !PATH_COLUMNS.split(',').any(|c| c == name) {
            return None;
        }
        self.rows
            .iter()
            .map(|r| {
                let v = serde_json::to_value(r).ok()?;
                Some(v.get(name)?.as_f64().unwrap_or(f64::NAN))
            })
            .collect()
    }
}
