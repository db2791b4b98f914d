//! Derivative check: the exact (AD) gradients and Hessians of the energy E and the height
//! h, as assembled by [`BraidProblem::assemble`], against central finite differences.
//!
//! This is a diagnostic for researchers who write their own [`EnergyDensity`]; the solver
//! itself never uses finite differences. Gradients are compared with central differences
//! of the values, Hessians with central differences of the AD gradients (column by
//! column). Relative errors are taken against the largest entry of the same quantity, so
//! that entries that are zero by structure do not produce spurious huge ratios.
//!
//! At a solved, compressed state of the paper case (a short path at a coarse
//! discretization, so that the check runs in a moment):
//!
//! ```
//! use braidmesh::{Scene, Simulation, PAPER_CASE};
//!
//! let mut scene = Scene::from_toml(PAPER_CASE, "paper case")?;
//! scene.discretization.coefficients = 11;
//! scene.loading.levels = 5;
//! scene.loading.final_displacement_mm = Some(20.0);
//! let sim = Simulation::new(&scene.resolve()?)?;
//! let result = sim.run();
//! let x = &result.states.last().unwrap().x;
//! let report = braidmesh::check::derivatives(sim.problem(), x)?;
//! println!("{report}");
//! assert!(report.passes(1e-5));
//! # Ok::<(), braidmesh::Error>(())
//! ```

use crate::assembly::BraidProblem;
use crate::error::{Error, Result};
use crate::model::energy::EnergyDensity;

/// How many worst entries are kept per quantity.
pub const KEEP_WORST: usize = 5;

/// One compared entry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Entry {
    /// Row (gradient index, or Hessian row).
    pub i: usize,
    /// Hessian column (equal to `i` for gradients).
    pub j: usize,
    /// Exact value from automatic differentiation.
    pub ad: f64,
    /// Central finite-difference estimate.
    pub fd: f64,
    /// |ad − fd| / max(|ad|, |fd|, 1e-8 · largest |entry| of the quantity, tiny).
    pub relative_error: f64,
}

/// Comparison of one quantity (e.g. the Hessian of E).
#[derive(Clone, Debug, PartialEq)]
pub struct QuantityCheck {
    /// `"grad E"`, `"grad h"`, `"Hess E"` or `"Hess h"`.
    pub name: &'static str,
    /// Largest |AD entry| (the scale of the quantity).
    pub scale: f64,
    /// Number of entries compared.
    pub entries: usize,
    /// The worst entries, worst first (at most [`KEEP_WORST`]).
    pub worst: Vec<Entry>,
}

impl QuantityCheck {
    /// Largest relative error of the quantity (0 when it has no entries).
    pub fn max_relative_error(&self) -> f64 {
        self.worst.first().map_or(0.0, |e| e.relative_error)
    }
}

/// The result of [`derivatives`].
#[derive(Clone, Debug, PartialEq)]
pub struct DerivativeReport {
    /// Number of unknowns.
    pub dim: usize,
    /// Finite-difference step used (scaled units, radians).
    pub step: f64,
    /// Gradient of E, gradient of h, Hessian of E, Hessian of h.
    pub quantities: [QuantityCheck; 4],
}

impl DerivativeReport {
    /// Largest relative error over all four quantities.
    pub fn max_relative_error(&self) -> f64 {
        self.quantities
            .iter()
            .map(|q| q.max_relative_error())
            .fold(0.0, f64::max)
    }
    /// Whether every entry agrees to `tol` (relative).
    pub fn passes(&self, tol: f64) -> bool {
        self.max_relative_error() <= tol
    }
}

impl std::fmt::Display for DerivativeReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "derivative check: {} unknowns, central differences with step {:.1e}",
            self.dim, self.step
        )?;
        for q in &self.quantities {
            writeln!(
                f,
                "  {:<7} max rel. error {:.2e} over {} entries (scale {:.3e})",
                q.name,
                q.max_relative_error(),
                q.entries,
                q.scale
            )?;
            for e in &q.worst {
                writeln!(
                    f,
                    "    [{:>4},{:>4}] AD {:+.12e}  FD {:+.12e}  rel {:.2e}",
                    e.i, e.j, e.ad, e.fd, e.relative_error
                )?;
            }
        }
        Ok(())
    }
}

/// Default finite-difference step (scaled units; θ and φ are in radians).
pub const DEFAULT_STEP: f64 = 1e-5;

/// Compare AD and finite-difference derivatives of E and h at `state` (the unknowns).
///
/// The state must be admissible (embeddable, with the step's neighbourhood embeddable
/// too); bounds are not required, since E and h are defined outside them.
pub fn derivatives<W: EnergyDensity>(
    problem: &BraidProblem<W>,
    state: &[f64],
) -> Result<DerivativeReport> {
    derivatives_with_step(problem, state, DEFAULT_STEP)
}

/// [`derivatives`] with a chosen finite-difference step.
pub fn derivatives_with_step<W: EnergyDensity>(
    problem: &BraidProblem<W>,
    state: &[f64],
    step: f64,
) -> Result<DerivativeReport> {
    let n = problem.disc.ndof;
    if state.len() != n {
        return Err(Error::Inadmissible(format!(
            "state has {} entries, the problem has {n} unknowns",
            state.len()
        )));
    }
    if state.iter().any(|v| !v.is_finite()) {
        return Err(Error::Inadmissible("state has non-finite entries".into()));
    }
    if !(step.is_finite() && step > 0.0) {
        return Err(Error::Inadmissible(format!(
            "finite-difference step must be > 0, got {step}"
        )));
    }
    let not_embeddable = |what: &str| {
        Error::Inadmissible(format!(
            "{what} is not embeddable (|θ_v| ≥ 1/(R0 tan θ0) or θ ≤ 0 somewhere)"
        ))
    };
    // ν = 0: Hessian of E; ν = 1: Hessian of E − h.
    let d0 = problem
        .assemble(state, 0.0)
        .ok_or_else(|| not_embeddable("the state"))?;
    let d1 = problem
        .assemble(state, 1.0)
        .ok_or_else(|| not_embeddable("the state"))?;
    let mut grad_e = Vec::with_capacity(n);
    let mut grad_h = Vec::with_capacity(n);
    let mut hess_e = vec![vec![0.0; n]; n];
    let mut hess_h = vec![vec![0.0; n]; n];
    let mut xp = state.to_vec();
    for j in 0..n {
        xp[j] = state[j] + step;
        let (ep, hp) = problem
            .energy_and_height(&xp)
            .ok_or_else(|| not_embeddable("a finite-difference neighbour"))?;
        let gp = problem
            .assemble(&xp, 0.0)
            .ok_or_else(|| not_embeddable("a finite-difference neighbour"))?;
        xp[j] = state[j] - step;
        let (em, hm) = problem
            .energy_and_height(&xp)
            .ok_or_else(|| not_embeddable("a finite-difference neighbour"))?;
        let gm = problem
            .assemble(&xp, 0.0)
            .ok_or_else(|| not_embeddable("a finite-difference neighbour"))?;
        xp[j] = state[j];
        grad_e.push((ep - em) / (2.0 * step));
        grad_h.push((hp - hm) / (2.0 * step));
        for i in 0..n {
            hess_e[i][j] = (gp.grad_f[i] - gm.grad_f[i]) / (2.0 * step);
            hess_h[i][j] = (gp.grad_c[i] - gm.grad_c[i]) / (2.0 * step);
        }
    }
    let ad_hess_e = |i: usize, j: usize| d0.hess.get(i, j);
    let ad_hess_h = |i: usize, j: usize| d0.hess.get(i, j) - d1.hess.get(i, j);
    let vec_pairs = |ad: &[f64], fd: &[f64]| -> Vec<(usize, usize, f64, f64)> {
        (0..n).map(|i| (i, i, ad[i], fd[i])).collect()
    };
    let mat_pairs = |ad: &dyn Fn(usize, usize) -> f64, fd: &[Vec<f64>]| {
        let mut v = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                v.push((i, j, ad(i, j), fd[i][j]));
            }
        }
        v
    };
    Ok(DerivativeReport {
        dim: n,
        step,
        quantities: [
            compare("grad E", vec_pairs(&d0.grad_f, &grad_e)),
            compare("grad h", vec_pairs(&d0.grad_c, &grad_h)),
            compare("Hess E", mat_pairs(&ad_hess_e, &hess_e)),
            compare("Hess h", mat_pairs(&ad_hess_h, &hess_h)),
        ],
    })
}

fn compare(name: &'static str, pairs: Vec<(usize, usize, f64, f64)>) -> QuantityCheck {
    let scale = pairs.iter().map(|p| p.2.abs()).fold(0.0, f64::max);
    let floor = (1e-8 * scale).max(1e-300);
    let mut all: Vec<Entry> = pairs
        .iter()
        .map(|&(i, j, ad, fd)| Entry {
            i,
            j,
            ad,
            fd,
            relative_error: if ad.is_finite() && fd.is_finite() {
                (ad - fd).abs() / ad.abs().max(fd.abs()).max(floor)
            } else {
                f64::INFINITY
            },
        })
        .collect();
    all.sort_by(|a, b| b.relative_error.total_cmp(&a.relative_error));
    all.truncate(KEEP_WORST);
    QuantityCheck {
        name,
        scale,
        entries: pairs.len(),
        worst: all,
    }
}
