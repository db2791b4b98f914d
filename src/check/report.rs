//! The reports of the checks and how they print: one compared [`Entry`], a
//! [`QuantityCheck`] of all entries of a quantity, the [`DerivativeReport`] of the
//! assembled problem, the [`Condition`]s and [`DensityReport`] of the density, and the
//! [`SceneCheck`] of `braidmesh check SCENE`.

use super::judge::STEP_FACTORS;

/// One compared entry.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Row (gradient index, or Hessian row; the sample point for [`density`](super::density)).
    pub i: usize,
    /// Hessian column (equal to `i` for gradients; the derivative's index for [`density`](super::density)).
    pub j: usize,
    /// Where: the unknowns (`θ_3`, `θ_3, φ_5`) or the derivative and strain point.
    pub at: String,
    /// Exact value from automatic differentiation.
    pub ad: f64,
    /// Central finite-difference estimate at the step that judged the entry.
    pub fd: f64,
    /// That step.
    pub step: f64,
    /// What |ad − fd| was allowed to be at that step (see the module docs).
    pub allowance: f64,
    /// |ad − fd| / allowance at the best step: above 1 is a failure.
    pub ratio: f64,
    /// |ad − fd| / max(|ad|, |fd|, 1e-8 · largest |entry| of the quantity, tiny), for
    /// information.
    pub relative_error: f64,
}

/// Comparison of one quantity (e.g. the Hessian of E).
#[derive(Clone, Debug, PartialEq)]
pub struct QuantityCheck {
    /// `"E"`, `"h"`, `"grad E"`, `"grad h"`, `"Hess E"`, `"Hess h"`; for [`density`](super::density)
    /// `"W"`, `"dW"`, `"d2W"`, `"d3W"`.
    pub name: &'static str,
    /// Largest |AD entry| (the scale of the quantity).
    pub scale: f64,
    /// Number of entries compared.
    pub entries: usize,
    /// Number of entries beyond their allowance.
    pub failures: usize,
    /// Largest relative error over all entries.
    pub max_relative: f64,
    /// The worst entries by ratio, worst first (at most [`KEEP_WORST`](super::KEEP_WORST)).
    pub worst: Vec<Entry>,
}

impl QuantityCheck {
    /// Largest relative error of the quantity (0 when it has no entries).
    pub fn max_relative_error(&self) -> f64 {
        self.max_relative
    }
    /// Largest ratio error / allowance (0 when it has no entries).
    pub fn worst_ratio(&self) -> f64 {
        self.worst.first().map_or(0.0, |e| e.ratio)
    }
    /// Whether every entry is within its allowance.
    pub fn passed(&self) -> bool {
        self.failures == 0
    }
}

impl std::fmt::Display for QuantityCheck {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "  {:<7} {}: worst error/allowance {:.2e}, {} of {} entries fail, max rel. error {:.2e} (scale {:.3e})",
            self.name,
            if self.passed() { "ok  " } else { "FAIL" },
            self.worst_ratio(),
            self.failures,
            self.entries,
            self.max_relative,
            self.scale
        )?;
        for e in &self.worst {
            if e.ratio <= 1.0 && self.passed() && !f.alternate() {
                break;
            }
            writeln!(
                f,
                "    [{}] AD {:+.12e}  FD {:+.12e}  |AD−FD| {:.2e}  allowed {:.2e}  (step {:.1e}){}",
                e.at,
                e.ad,
                e.fd,
                (e.ad - e.fd).abs(),
                e.allowance,
                e.step,
                if e.ratio > 1.0 { "  ← fails" } else { "" }
            )?;
        }
        Ok(())
    }
}

/// The result of [`derivatives`](super::derivatives).
#[derive(Clone, Debug, PartialEq)]
pub struct DerivativeReport {
    /// Number of unknowns.
    pub dim: usize,
    /// Base finite-difference step (scaled units, radians).
    pub step: f64,
    /// The name of each unknown: `θ_k` or `φ_k` with k the B-spline coefficient.
    pub unknowns: Vec<String>,
    /// Values of E and h: the `f64` path against the dual-number path.
    pub values: [QuantityCheck; 2],
    /// Gradient of E, gradient of h, Hessian of E, Hessian of h.
    pub quantities: [QuantityCheck; 4],
}

impl DerivativeReport {
    /// Largest relative error over the four derivative quantities (for information; the
    /// judgement is [`DerivativeReport::passed`]).
    pub fn max_relative_error(&self) -> f64 {
        self.quantities
            .iter()
            .map(|q| q.max_relative_error())
            .fold(0.0, f64::max)
    }
    /// Whether every entry's relative error is at most `tol` (a crude criterion that
    /// raises false alarms on entries that are zero up to round-off; prefer
    /// [`DerivativeReport::passed`]).
    pub fn passes(&self, tol: f64) -> bool {
        self.max_relative_error() <= tol
    }
    /// Whether every value, gradient and Hessian entry is within its allowance.
    pub fn passed(&self) -> bool {
        self.values
            .iter()
            .chain(&self.quantities)
            .all(|q| q.passed())
    }
    /// Largest ratio error / allowance over all quantities.
    pub fn worst_ratio(&self) -> f64 {
        self.values
            .iter()
            .chain(&self.quantities)
            .map(|q| q.worst_ratio())
            .fold(0.0, f64::max)
    }
    /// The quantities that fail.
    pub fn failing(&self) -> Vec<&QuantityCheck> {
        self.values
            .iter()
            .chain(&self.quantities)
            .filter(|q| !q.passed())
            .collect()
    }
}

impl std::fmt::Display for DerivativeReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "derivative check of E and h: {} unknowns, central differences with steps {:.1e} … {:.1e}: {}",
            self.dim,
            self.step * STEP_FACTORS[0],
            self.step * STEP_FACTORS[STEP_FACTORS.len() - 1],
            if self.passed() { "passed" } else { "FAILED" }
        )?;
        for q in self.values.iter().chain(&self.quantities) {
            if f.alternate() {
                write!(f, "{q:#}")?;
            } else {
                write!(f, "{q}")?;
            }
        }
        Ok(())
    }
}

/// One condition of the density's contract at $\Delta u = 0$.
#[derive(Clone, Debug, PartialEq)]
pub struct Condition {
    /// What is required, e.g. `"W(0) = 0"`.
    pub what: String,
    /// The measured value (|W(0)|, max |∇W(0)|, the asymmetry, the smallest eigenvalue).
    pub value: f64,
    /// The limit it is held to.
    pub limit: f64,
    /// Whether it holds.
    pub holds: bool,
}

/// The result of [`density`](super::density).
#[derive(Clone, Debug, PartialEq)]
pub struct DensityReport {
    /// The density's name.
    pub name: String,
    /// The strain deviations Δu checked (in the density's units), the first one 0.
    pub points: Vec<[f64; 3]>,
    /// W(0) = 0, ∇W(0) = 0, the Hessian at 0 symmetric and positive definite, and the
    /// energy parts summing to W at every point.
    pub contract: Vec<Condition>,
    /// `W`: the value in `f64` against the value in dual numbers; `dW`, `d2W`, `d3W`:
    /// first, second and third derivatives against central differences.
    pub quantities: [QuantityCheck; 4],
}

impl DensityReport {
    /// Whether the contract holds and every derivative is within its allowance.
    pub fn passed(&self) -> bool {
        self.contract.iter().all(|c| c.holds) && self.quantities.iter().all(|q| q.passed())
    }
}

impl std::fmt::Display for DensityReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "density check of W = {} at Δu = 0 and {} strain points: {}",
            self.name,
            self.points.len() - 1,
            if self.passed() { "passed" } else { "FAILED" }
        )?;
        for c in &self.contract {
            writeln!(
                f,
                "  {:<40} {}: {:.3e} (limit {:.1e})",
                c.what,
                if c.holds { "ok  " } else { "FAIL" },
                c.value,
                c.limit
            )?;
        }
        for q in &self.quantities {
            if f.alternate() {
                write!(f, "{q:#}")?;
            } else {
                write!(f, "{q}")?;
            }
        }
        Ok(())
    }
}

/// Everything `braidmesh check SCENE` runs: the density's contract and derivatives (at the
/// sample strains and the strains of the solved states), and the assembled problem at the
/// reference state, a random admissible state and solved states of the scene's path.
#[derive(Clone, Debug)]
pub struct SceneCheck {
    /// The density check.
    pub density: DensityReport,
    /// The problem checks, each with the state it was taken at.
    pub states: Vec<(String, DerivativeReport)>,
    /// What else happened (a failed solve, a state that could not be checked).
    pub notes: Vec<String>,
}

impl SceneCheck {
    /// Whether every check passed.
    pub fn passed(&self) -> bool {
        self.density.passed() && self.states.iter().all(|(_, r)| r.passed())
    }
}

impl std::fmt::Display for SceneCheck {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.density)?;
        for (what, r) in &self.states {
            writeln!(f, "at {what}:")?;
            write!(f, "{r}")?;
        }
        for n in &self.notes {
            writeln!(f, "note: {n}")?;
        }
        writeln!(
            f,
            "derivative check {}",
            if self.passed() {
                "passed"
            } else {
                "FAILED: the entries marked ← fails disagree with finite differences beyond their round-off and truncation allowance"
            }
        )
    }
}
