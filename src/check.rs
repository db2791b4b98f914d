//! Derivative checks for researchers who write their own [`EnergyDensity`]; the solver
//! itself never uses finite differences.
//!
//! Two checks, both run by `braidmesh check SCENE` ([`simulation`]):
//!
//! - **The density's contract** ([`density`]): $W(0) = 0$, $\nabla W(0) = 0$, the Hessian
//!   at 0 symmetric positive definite, the energy parts summing to W, and at sample
//!   strains the value in `f64` equal to the
//!   value in dual numbers, and the first, second and third derivatives (the third ones
//!   feed the exact stiffness and the energy curvatures of `crate::path::sensitivity`)
//!   against central differences of the next lower order.
//! - **The assembled problem** ([`derivatives`]): the energy E and the height h as the
//!   solver sees them (values from the `f64` path against the dual path; gradients against
//!   central differences of the `f64` values; Hessians against central differences of the
//!   AD gradients, column by column).
//!
//! **How an entry is judged.** A central difference with step $s$ has a truncation error
//! $O(s^2)$ and a round-off error of about $\epsilon M/s$, where $M$ is the size of the
//! terms that were summed into the differenced values (for the gradient of E, the sum of
//! $|w_q W_q|$ over the quadrature points; for a Hessian row, the same sum of the terms of
//! that gradient entry). The check sweeps the step over [`STEP_FACTORS`] × `step`; at each
//! step it allows
//! $$\text{allowance} = c_\text{noise}\\,\epsilon (M/s + M') + |\mathrm{FD}_s - \mathrm{FD}_{4s}| + r\\,\max(|\mathrm{AD}|, |\mathrm{FD}_s|)$$
//! (round-off, with $M'$ the growth of the terms per unit step, so that the terms at the
//! neighbours $x \pm s e_j$ count; a bound of the truncation error from the step four
//! times larger; and the relative tolerance $r$ of [`Tolerance`]). An entry passes when
//! $|\mathrm{AD} - \mathrm{FD}_s|$ is within the allowance at one step of the sweep. Its
//! ratio $|\mathrm{AD} - \mathrm{FD}_s|/\text{allowance}$ at the best step is what the report
//! ranks by; a ratio above 1 is a failure. An entry whose exact value is a round-off zero
//! (AD = −2e-16 against FD = 8e-12 from differences of values of size 1) is therefore
//! not an alarm, while a dropped derivative, a different `f64` path or a wrong third
//! derivative is off by many allowances at every step.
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
//! assert!(report.passed(), "{report}");
//! // The density on its own: contract at 0 and derivatives up to the third.
//! let p = sim.problem();
//! let w = braidmesh::check::density(p.density(), p.stiffness(), &[[0.1, -0.2, 0.05]]);
//! assert!(w.passed(), "{w}");
//! # Ok::<(), braidmesh::Error>(())
//! ```

use crate::assembly::{to_local, BraidProblem};
use crate::discretization::bspline::LocalBasis;
use crate::discretization::chain::LocalChain;
use crate::discretization::Discretization;
use crate::error::{Error, Result};
use crate::model::energy::{EnergyDensity, Stiffness};
use crate::run::Simulation;
use nalgebra::{Matrix3, SVector};
use num_dual::{hessian, Dual2SVec64, Dual64, HyperHyperDual64};

/// How many worst entries are kept per quantity.
pub const KEEP_WORST: usize = 5;

/// Default finite-difference step (scaled units; θ and φ are in radians): the step sweep
/// is [`STEP_FACTORS`] times it.
pub const DEFAULT_STEP: f64 = 1e-5;

/// The step sweep, as multiples of the base step (each a quarter of the one before).
pub const STEP_FACTORS: [f64; 6] = [256.0, 64.0, 16.0, 4.0, 1.0, 0.25];

const EPS: f64 = f64::EPSILON;

/// How strictly entries are judged (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// Relative tolerance $r$ on top of the finite-difference error estimates.
    pub relative: f64,
    /// Safety factor $c_\text{noise}$ on the round-off estimate $\epsilon M/s$.
    pub noise: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance {
            relative: 1e-6,
            noise: 50.0,
        }
    }
}

/// One compared entry.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Row (gradient index, or Hessian row; the sample point for [`density`]).
    pub i: usize,
    /// Hessian column (equal to `i` for gradients; the derivative's index for [`density`]).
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
    /// `"E"`, `"h"`, `"grad E"`, `"grad h"`, `"Hess E"`, `"Hess h"`; for [`density`]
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
    /// The worst entries by ratio, worst first (at most [`KEEP_WORST`]).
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

/// The result of [`derivatives`].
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

/// The name of each unknown of a discretization: `θ_k` / `φ_k`, k the coefficient.
pub fn unknown_names(disc: &Discretization) -> Vec<String> {
    let mut names = vec![String::new(); disc.ndof];
    for (k, d) in disc.theta.dof.iter().enumerate() {
        if let Some(i) = d {
            names[*i] = format!("θ_{k}");
        }
    }
    if let Some(p) = &disc.phi {
        for (k, d) in p.dof.iter().enumerate() {
            if let Some(i) = d {
                names[*i] = format!("φ_{k}");
            }
        }
    }
    names
}

/// One entry to judge: its exact value, its finite differences along the step sweep
/// (`None` where a neighbour was not admissible) and the size $M$ of the differenced terms.
struct Candidate {
    i: usize,
    j: usize,
    at: String,
    ad: f64,
    fd: Vec<Option<f64>>,
    magnitude: f64,
    /// The growth of the differenced terms per unit step (the terms at $x \pm s e_j$ are
    /// larger by about $s$ times it), which adds $c_\text{noise}\epsilon$ times it.
    slope: f64,
}

fn judge(
    name: &'static str,
    cands: Vec<Candidate>,
    steps: &[f64],
    tol: Tolerance,
) -> QuantityCheck {
    let scale = cands.iter().map(|c| c.ad.abs()).fold(0.0, f64::max);
    let floor = (1e-8 * scale).max(1e-300);
    let mut all: Vec<Entry> = Vec::with_capacity(cands.len());
    let mut max_relative: f64 = 0.0;
    for c in cands {
        // (ratio, fd, step, allowance) at the best step.
        let mut best: Option<(f64, f64, f64, f64)> = None;
        for s in 1..steps.len() {
            let (Some(fd), Some(fd_coarse)) = (c.fd[s], c.fd[s - 1]) else {
                continue;
            };
            let allowance = tol.noise * EPS * (c.magnitude / steps[s] + c.slope)
                + (fd - fd_coarse).abs()
                + tol.relative * c.ad.abs().max(fd.abs())
                + EPS * scale;
            let err = (c.ad - fd).abs();
            let ratio = if !(c.ad.is_finite() && fd.is_finite()) {
                f64::INFINITY
            } else if err == 0.0 {
                0.0
            } else {
                err / allowance.max(1e-300)
            };
            if best.is_none_or(|b| ratio < b.0) {
                best = Some((ratio, fd, steps[s], allowance));
            }
        }
        let (ratio, fd, step, allowance) = best.unwrap_or((f64::INFINITY, f64::NAN, 0.0, 0.0));
        let relative_error = if c.ad.is_finite() && fd.is_finite() {
            (c.ad - fd).abs() / c.ad.abs().max(fd.abs()).max(floor)
        } else {
            f64::INFINITY
        };
        max_relative = max_relative.max(relative_error);
        all.push(Entry {
            i: c.i,
            j: c.j,
            at: c.at,
            ad: c.ad,
            fd,
            step,
            allowance,
            ratio,
            relative_error,
        });
    }
    let entries = all.len();
    let failures = all
        .iter()
        .filter(|e| e.ratio.is_nan() || e.ratio > 1.0)
        .count();
    all.sort_by(|a, b| b.ratio.total_cmp(&a.ratio));
    all.truncate(KEEP_WORST);
    QuantityCheck {
        name,
        scale,
        entries,
        failures,
        max_relative,
        worst: all,
    }
}

/// A value computed two ways (no step): allowed $c_\text{noise}\epsilon M + r|v|$.
fn judge_values(
    name: &'static str,
    cands: Vec<(String, f64, f64, f64)>,
    tol: Tolerance,
) -> QuantityCheck {
    let cands = cands
        .into_iter()
        .enumerate()
        .map(|(i, (at, ad, other, m))| Candidate {
            i,
            j: i,
            at,
            ad,
            // Two identical "steps" give a zero truncation estimate; the step 1 makes the
            // round-off term c ε M.
            fd: vec![Some(other), Some(other)],
            magnitude: m,
            slope: 0.0,
        })
        .collect();
    let mut q = judge(name, cands, &[1.0, 1.0], tol);
    for e in &mut q.worst {
        e.step = 0.0;
    }
    q
}

/// Compare AD and finite-difference derivatives of E and h at `state` (the unknowns),
/// with the default step and [`Tolerance`].
///
/// The state must be admissible (embeddable, with the step's neighbourhood embeddable
/// too); bounds are not required, since E and h are defined outside them.
pub fn derivatives<W: EnergyDensity>(
    problem: &BraidProblem<W>,
    state: &[f64],
) -> Result<DerivativeReport> {
    derivatives_with(problem, state, DEFAULT_STEP, Tolerance::default())
}

/// [`derivatives`] with a chosen base step (the default tolerance).
pub fn derivatives_with_step<W: EnergyDensity>(
    problem: &BraidProblem<W>,
    state: &[f64],
    step: f64,
) -> Result<DerivativeReport> {
    derivatives_with(problem, state, step, Tolerance::default())
}

/// Sizes of the terms summed into E, h and each entry of their gradients: the same sums
/// with every factor replaced by its absolute value. For E each term also counts the
/// round-off of the strain deviations $\Delta u = u - u_0$ (of size $\epsilon|u|$), as
/// $|\partial W/\partial u|\,|u| + \max_i b_i\,\epsilon|u|^2$.
fn term_magnitudes<W: EnergyDensity>(
    p: &BraidProblem<W>,
    x: &[f64],
) -> Option<(f64, f64, Vec<f64>, Vec<f64>)> {
    let n = p.disc.ndof;
    let (mut me, mut mh) = (0.0, 0.0);
    let mut ge = vec![0.0; n];
    let mut gh = vec![0.0; n];
    let bmax = p.stiffness.b.iter().fold(0.0f64, |m, b| m.max(b.abs()));
    for (q, f) in p.disc.quad.iter().zip(p.fields_at_quadrature(x)) {
        let ((ve, g_e, _), (vh, g_h, _)) = p.local_hessians(&f)?;
        let w = q.weight.abs();
        let u = p.reference.strains(&to_local(&f))?;
        let du = [u[0] - p.u0[0], u[1] - p.u0[1], u[2] - p.u0[2]];
        let (_, gw, _) = w_hessian(&p.density, &p.stiffness, du);
        let unorm = u.iter().chain(&p.u0).fold(0.0f64, |m, v| m.max(v.abs()));
        let gnorm = gw.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let strain_roundoff = (gnorm * unorm + bmax * EPS * unorm * unorm) / p.reference.sin0;
        me += w * (ve.abs() + strain_roundoff);
        mh += w * vh.abs();
        let abs_basis = LocalBasis {
            index: q.basis.index,
            d: q.basis.d.map(|r| r.map(f64::abs)),
        };
        let chain = LocalChain::new(&abs_basis, p.disc.local_dofs(&q.basis));
        chain.add_gradient::<5>(w, &g_e.map(f64::abs), &mut ge);
        chain.add_gradient::<2>(w, &[g_h[0].abs(), g_h[1].abs(), 0.0, 0.0, 0.0], &mut gh);
    }
    Some((me, mh, ge, gh))
}

/// [`derivatives`] with a chosen base step and tolerance.
pub fn derivatives_with<W: EnergyDensity>(
    problem: &BraidProblem<W>,
    state: &[f64],
    step: f64,
    tol: Tolerance,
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
    let names = unknown_names(&problem.disc);
    let p0 = problem
        .assemble_parts(state)
        .ok_or_else(|| not_embeddable("the state"))?;
    let (e64, h64) = problem
        .energy_and_height(state)
        .ok_or_else(|| not_embeddable("the state"))?;
    let (me, mh, mge, mgh) =
        term_magnitudes(problem, state).ok_or_else(|| not_embeddable("the state"))?;
    let steps: Vec<f64> = STEP_FACTORS.iter().map(|f| f * step).collect();
    let ns = steps.len();
    // fd[s][j]: differences along unknown j at step s (None: a neighbour not embeddable).
    let mut grad_e = vec![vec![None; n]; ns];
    let mut grad_h = vec![vec![None; n]; ns];
    // hess[s][j][i]: column j (the direction), row i.
    let mut hess_e: Vec<Vec<Option<Vec<f64>>>> = vec![vec![None; n]; ns];
    let mut hess_h: Vec<Vec<Option<Vec<f64>>>> = vec![vec![None; n]; ns];
    let mut xp = state.to_vec();
    for (s, &h) in steps.iter().enumerate() {
        for j in 0..n {
            xp[j] = state[j] + h;
            let plus = problem
                .energy_and_height(&xp)
                .zip(problem.assemble_parts(&xp));
            xp[j] = state[j] - h;
            let minus = problem
                .energy_and_height(&xp)
                .zip(problem.assemble_parts(&xp));
            xp[j] = state[j];
            let (Some(((ep, hp), gp)), Some(((em, hm), gm))) = (plus, minus) else {
                continue;
            };
            grad_e[s][j] = Some((ep - em) / (2.0 * h));
            grad_h[s][j] = Some((hp - hm) / (2.0 * h));
            hess_e[s][j] = Some(
                (0..n)
                    .map(|i| (gp.grad_f[i] - gm.grad_f[i]) / (2.0 * h))
                    .collect(),
            );
            hess_h[s][j] = Some(
                (0..n)
                    .map(|i| (gp.grad_c[i] - gm.grad_c[i]) / (2.0 * h))
                    .collect(),
            );
        }
    }
    // Every unknown needs two neighbouring steps that are admissible.
    for j in 0..n {
        if !(1..ns).any(|s| grad_e[s][j].is_some() && grad_e[s - 1][j].is_some()) {
            return Err(not_embeddable(&format!(
                "a finite-difference neighbour along {}",
                names[j]
            )));
        }
    }
    let grad_cands =
        |ad: &[f64], fd: &[Vec<Option<f64>>], m: f64, slope: &[f64]| -> Vec<Candidate> {
            (0..n)
                .map(|i| Candidate {
                    i,
                    j: i,
                    at: names[i].clone(),
                    ad: ad[i],
                    fd: (0..ns).map(|s| fd[s][i]).collect(),
                    magnitude: m,
                    slope: slope[i],
                })
                .collect()
        };
    let hess_cands = |ad: &crate::linalg::SymBanded,
                      fd: &[Vec<Option<Vec<f64>>>],
                      m: &[f64]|
     -> Vec<Candidate> {
        let mut v = Vec::with_capacity(n * n);
        for i in 0..n {
            let row: f64 = (0..n).map(|j| ad.get(i, j).abs()).sum();
            for j in 0..n {
                v.push(Candidate {
                    i,
                    j,
                    at: format!("{}, {}", names[i], names[j]),
                    ad: ad.get(i, j),
                    fd: (0..ns)
                        .map(|s| fd[s][j].as_ref().map(|col| col[i]))
                        .collect(),
                    magnitude: m[i],
                    slope: row,
                });
            }
        }
        v
    };
    Ok(DerivativeReport {
        dim: n,
        step,
        values: [
            judge_values(
                "E",
                vec![("dual path vs f64 path".into(), p0.f, e64, me)],
                tol,
            ),
            judge_values(
                "h",
                vec![("dual path vs f64 path".into(), p0.c, h64, mh)],
                tol,
            ),
        ],
        quantities: [
            judge(
                "grad E",
                grad_cands(&p0.grad_f, &grad_e, me, &mge),
                &steps,
                tol,
            ),
            judge(
                "grad h",
                grad_cands(&p0.grad_c, &grad_h, mh, &mgh),
                &steps,
                tol,
            ),
            judge("Hess E", hess_cands(&p0.hess_f, &hess_e, &mge), &steps, tol),
            judge("Hess h", hess_cands(&p0.hess_c, &hess_h, &mgh), &steps, tol),
        ],
        unknowns: names,
    })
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

/// $|a - b|$ relative to the larger of $|a|$, $|b|$ (0 when both are 0, ∞ with a NaN).
fn relative_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).abs() / a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
    if d.is_nan() {
        f64::INFINITY
    } else {
        d
    }
}

/// The largest relative gap, over `points`, between [`EnergyDensity::parametric_density`]
/// at the stiffnesses `k` and the density's own parameters and [`EnergyDensity::density`],
/// in value and gradient ([`Dual64`]); `None` when the density gives no parametric form.
pub(crate) fn parametric_gap<W: EnergyDensity + ?Sized>(
    w: &W,
    k: &Stiffness,
    points: &[[f64; 3]],
) -> Option<f64> {
    let c: Vec<Dual64> = w
        .parameters()
        .iter()
        .map(|(_, v)| Dual64::from(*v))
        .collect();
    let mut worst = 0.0f64;
    for du in points {
        for i in 0..3 {
            let x: [Dual64; 3] = std::array::from_fn(|a| {
                let d = Dual64::from(du[a]);
                if a == i {
                    d.derivative()
                } else {
                    d
                }
            });
            let pw = w.parametric_density(x, k.b.map(Dual64::from), &c)?;
            let d = w.density(x, k);
            worst = worst
                .max(relative_gap(pw.re, d.re))
                .max(relative_gap(pw.eps, d.eps));
        }
    }
    Some(worst)
}

/// The largest relative gap allowed between [`EnergyDensity::parametric_density`] and
/// [`EnergyDensity::density`] (written once, they agree to round-off).
const PARAMETRIC_LIMIT: f64 = 1e-10;

/// The contract condition that [`EnergyDensity::parametric_density`] at the density's own
/// stiffnesses and parameters is [`EnergyDensity::density`], from the largest relative gap
/// `gap` of their values and gradients.
fn parametric_condition(gap: f64) -> Condition {
    Condition {
        what: "parametric_density = density at its own stiffnesses and parameters (largest relative gap, value and gradient)".into(),
        value: gap,
        limit: PARAMETRIC_LIMIT,
        holds: gap <= PARAMETRIC_LIMIT,
    }
}

/// The result of [`density`].
#[derive(Clone, Debug, PartialEq)]
pub struct DensityReport {
    /// The density's name.
    pub name: String,
    /// The strain deviations Δu checked (scaled units), the first one 0.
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

/// Value, gradient and Hessian of W at Δu from second-order dual numbers.
fn w_hessian<W: EnergyDensity>(
    w: &W,
    k: &Stiffness,
    du: [f64; 3],
) -> (f64, [f64; 3], [[f64; 3]; 3]) {
    let x = SVector::<f64, 3>::from(du);
    let (v, g, h) = hessian(
        |y: SVector<Dual2SVec64<3>, 3>| w.density([y[0], y[1], y[2]], k),
        &x,
    );
    (
        v,
        [g[0], g[1], g[2]],
        std::array::from_fn(|a| std::array::from_fn(|b| h[(a, b)])),
    )
}

/// $\partial^3 W/\partial\Delta u_a\partial\Delta u_b\partial\Delta u_c$ and the value, from
/// one hyper-hyper-dual evaluation (the number type of [`crate::path::sensitivity`]).
fn w_third<W: EnergyDensity>(
    w: &W,
    k: &Stiffness,
    du: [f64; 3],
    a: usize,
    b: usize,
    c: usize,
) -> (f64, f64) {
    let e = |i: usize, j: usize| if i == j { 1.0 } else { 0.0 };
    let y: [HyperHyperDual64; 3] = std::array::from_fn(|i| {
        HyperHyperDual64::new(du[i], e(i, a), e(i, b), e(i, c), 0.0, 0.0, 0.0, 0.0)
    });
    let r = w.density(y, k);
    (r.re, r.eps1eps2eps3)
}

/// `du` moved by `h` along strain `c`.
fn shift(du: [f64; 3], c: usize, h: f64) -> [f64; 3] {
    let mut y = du;
    y[c] += h;
    y
}

const DU: [&str; 3] = ["Δu1", "Δu2", "Δu3"];

/// Deterministic sample strains: three random directions at each of the magnitudes
/// 0.01, 0.1 and 0.5 (scaled units, strains × R0).
pub fn sample_strains() -> Vec<[f64; 3]> {
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut out = Vec::new();
    for m in [0.01, 0.1, 0.5] {
        for _ in 0..3 {
            out.push([m * next(), m * next(), m * next()]);
        }
    }
    out
}

/// The density's contract and its derivatives up to the third at Δu = 0 and at `points`
/// (strain deviations in scaled units), with the default step and tolerance.
pub fn density<W: EnergyDensity>(w: &W, k: &Stiffness, points: &[[f64; 3]]) -> DensityReport {
    density_with(w, k, points, DEFAULT_STEP, Tolerance::default())
}

/// [`density`] with a chosen base step and tolerance.
pub fn density_with<W: EnergyDensity>(
    w: &W,
    k: &Stiffness,
    points: &[[f64; 3]],
    step: f64,
    tol: Tolerance,
) -> DensityReport {
    let mut pts = vec![[0.0; 3]];
    pts.extend(points.iter().filter(|p| p.iter().all(|v| v.is_finite())));
    let bmax = k.b.iter().fold(0.0f64, |m, b| m.max(b.abs())).max(1e-300);
    // The contract at 0.
    let (w0, g0, h0) = w_hessian(w, k, [0.0; 3]);
    let w0_64 = w.density([0.0; 3], k);
    let mut contract = Vec::new();
    let lim = 1e-12 * bmax;
    let v = w0.abs().max(w0_64.abs());
    contract.push(Condition {
        what: "W(0) = 0".into(),
        value: v,
        limit: lim,
        holds: v <= lim,
    });
    let v = g0.iter().fold(0.0f64, |m, g| m.max(g.abs()));
    contract.push(Condition {
        what: "∇W(0) = 0 (largest |∂W/∂Δu_i|)".into(),
        value: v,
        limit: lim,
        holds: v <= lim,
    });
    let hmax = h0.iter().flatten().fold(0.0f64, |m, h| m.max(h.abs()));
    let asym = (0..3)
        .flat_map(|a| (0..3).map(move |b| (a, b)))
        .fold(0.0f64, |m, (a, b)| m.max((h0[a][b] - h0[b][a]).abs()));
    contract.push(Condition {
        what: "Hessian at 0 symmetric (largest |H_ab − H_ba|)".into(),
        value: asym,
        limit: 1e-12 * hmax.max(bmax),
        holds: asym <= 1e-12 * hmax.max(bmax),
    });
    let sym = Matrix3::from_fn(|a, b| 0.5 * (h0[a][b] + h0[b][a]));
    let eig = sym.symmetric_eigenvalues();
    let lmin = eig.iter().copied().fold(f64::INFINITY, f64::min);
    let lmax = eig.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let limit = 1e-12 * lmax.abs().max(bmax);
    contract.push(Condition {
        what: "Hessian at 0 positive definite (smallest eigenvalue)".into(),
        value: lmin,
        limit,
        holds: lmin.is_finite() && lmin > limit,
    });

    // A density that opts in to the sensitivities: its parametric form is W.
    if let Some(gap) = parametric_gap(w, k, &pts) {
        contract.push(parametric_condition(gap));
    }

    // The parts: one per name, summing to W.
    let names = w.part_names();
    let mut worst_sum: f64 = 0.0;
    let mut count_ok = true;
    for du in &pts {
        let parts = w.parts(*du, k);
        count_ok &= parts.len() == names.len();
        let total = w.density(*du, k);
        let sum: f64 = parts.iter().sum();
        let size = parts.iter().map(|p| p.abs()).sum::<f64>().max(total.abs());
        if size > 0.0 || sum != total {
            worst_sum = worst_sum.max((sum - total).abs() / size.max(1e-300));
        }
    }
    contract.push(Condition {
        what: format!(
            "parts {} sum to W (largest |Σ parts − W| / |W|)",
            names.join(", ")
        ),
        value: if count_ok { worst_sum } else { f64::INFINITY },
        limit: 1e-12,
        holds: count_ok && worst_sum <= 1e-12,
    });

    let steps: Vec<f64> = STEP_FACTORS.iter().map(|f| f * step).collect();
    let mut values = Vec::new();
    let mut first = Vec::new();
    let mut second = Vec::new();
    let mut third = Vec::new();
    for (p, &du) in pts.iter().enumerate() {
        let (v2, g, hs) = w_hessian(w, k, du);
        let v64 = w.density(du, k);
        let at = format!("[{:.3e}, {:.3e}, {:.3e}]", du[0], du[1], du[2]);
        values.push((
            format!("f64 vs dual2 at Δu = {at}"),
            v2,
            v64,
            v64.abs().max(v2.abs()),
        ));
        let gmax = g.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let hmax = hs.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        for c in 0..3 {
            // First derivatives from f64 values; second from AD gradients; third from AD
            // Hessians, all along Δu_c.
            let mut fd1 = Vec::new();
            let mut fd2 = Vec::new();
            let mut fd3 = Vec::new();
            let mut m1: f64 = v64.abs();
            for &h in &steps {
                let (wp, wm) = (
                    w.density(shift(du, c, h), k),
                    w.density(shift(du, c, -h), k),
                );
                m1 = m1.max(wp.abs()).max(wm.abs());
                fd1.push(Some((wp - wm) / (2.0 * h)));
                let (_, gp, hp) = w_hessian(w, k, shift(du, c, h));
                let (_, gm, hm) = w_hessian(w, k, shift(du, c, -h));
                fd2.push(std::array::from_fn::<f64, 3, _>(|a| {
                    (gp[a] - gm[a]) / (2.0 * h)
                }));
                fd3.push(std::array::from_fn::<[f64; 3], 3, _>(|a| {
                    std::array::from_fn(|b| (hp[a][b] - hm[a][b]) / (2.0 * h))
                }));
            }
            first.push(Candidate {
                i: p,
                j: c,
                at: format!("∂W/∂{} at Δu = {at}", DU[c]),
                ad: g[c],
                fd: fd1,
                magnitude: m1,
                slope: gmax,
            });
            for a in 0..3 {
                second.push(Candidate {
                    i: p,
                    j: 3 * a + c,
                    at: format!("∂²W/∂{}∂{} at Δu = {at}", DU[a], DU[c]),
                    ad: hs[a][c],
                    fd: fd2.iter().map(|d| Some(d[a])).collect(),
                    magnitude: gmax,
                    slope: hmax,
                });
                for b in a..3 {
                    let (_, d3) = w_third(w, k, du, a, b, c);
                    third.push(Candidate {
                        i: p,
                        j: 9 * a + 3 * b + c,
                        at: format!("∂³W/∂{}∂{}∂{} at Δu = {at}", DU[a], DU[b], DU[c]),
                        ad: d3,
                        fd: fd3.iter().map(|d| Some(d[a][b])).collect(),
                        magnitude: hmax,
                        slope: 0.0,
                    });
                }
            }
        }
        // The value in the third-order number type, too.
        let (v3, _) = w_third(w, k, du, 0, 0, 0);
        values.push((
            format!("f64 vs hyper-hyper-dual at Δu = {at}"),
            v3,
            v64,
            v64.abs().max(v3.abs()),
        ));
    }
    DensityReport {
        name: w.name(),
        points: pts,
        contract,
        quantities: [
            judge_values("W", values, tol),
            judge("dW", first, &steps, tol),
            judge("d2W", second, &steps, tol),
            judge("d3W", third, &steps, tol),
        ],
    }
}

/// The strain deviations Δu at the quadrature points of a state (every `every`-th point).
pub fn strains_of<W: EnergyDensity>(p: &BraidProblem<W>, x: &[f64], every: usize) -> Vec<[f64; 3]> {
    p.fields_at_quadrature(x)
        .iter()
        .step_by(every.max(1))
        .filter_map(|f| {
            let u = p.reference.strains(&to_local(f))?;
            Some([u[0] - p.u0[0], u[1] - p.u0[1], u[2] - p.u0[2]])
        })
        .collect()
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

/// Run both checks on a simulation (see [`SceneCheck`]); the path is solved first (a
/// failed level is a note, the levels before it are still checked).
pub fn simulation<W: EnergyDensity>(sim: &Simulation<W>) -> SceneCheck {
    let p = sim.problem();
    let mut notes = Vec::new();
    let outcome = sim.solve_path(|_| {});
    if let Some(e) = &outcome.failure {
        notes.push(format!("the path stopped early: {e}"));
    }
    let x0 = p.disc.uniform_state(sim.scene().theta0);
    // A random admissible state near the reference one (θ and φ perturbed by up to 0.02
    // rad, halved until embeddable).
    let mut s: u64 = 12345;
    let mut amp = 0.02;
    let mut random = None;
    for _ in 0..10 {
        let x: Vec<f64> = x0
            .iter()
            .map(|v| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                v + amp * (((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0)
            })
            .collect();
        if p.energy_and_height(&x).is_some() {
            random = Some(x);
            break;
        }
        amp *= 0.5;
    }
    let mut states: Vec<(String, Vec<f64>)> = vec![("the reference state".into(), x0)];
    if let Some(x) = random {
        states.push((
            format!("a random state (θ, φ within {amp} rad of the reference)"),
            x,
        ));
    }
    let pts = &outcome.points;
    let mut picks: Vec<usize> = Vec::new();
    if pts.len() > 1 {
        picks.push(pts.len() / 2);
    }
    if pts.len() > 2 {
        picks.push(pts.len() - 1);
    }
    let mm = sim.scales().length * 1e3;
    for &i in &picks {
        let pt = &pts[i];
        states.push((
            format!(
                "the solved level {} (δ = {:.4} mm)",
                pt.level,
                pt.displacement * mm
            ),
            pt.x.clone(),
        ));
    }
    let mut strains = sample_strains();
    for (_, x) in &states {
        let every = (p.disc.quad.len() / 8).max(1);
        strains.extend(strains_of(p, x, every));
    }
    let mut density = density(&p.density, &p.stiffness, &strains);
    // A registered density is checked in its scaled form above; its parametric form
    // (opt-in to the sensitivities) is checked against it in SI units.
    if let Some(c) = sim.scene().custom_density() {
        let (r0, bref) = (sim.scales().length, sim.scales().stiffness);
        let si: Vec<[f64; 3]> = strains.iter().map(|d| d.map(|v| v / r0)).collect();
        let k = Stiffness {
            b: p.stiffness.b.map(|b| b * bref),
        };
        if let Some(gap) = c.parametric_mismatch(&si, &k) {
            density.contract.push(parametric_condition(gap));
        }
    }
    let mut reports = Vec::new();
    for (what, x) in states {
        match derivatives(p, &x) {
            Ok(r) => reports.push((what, r)),
            Err(e) => notes.push(format!("{what} not checked: {e}")),
        }
    }
    SceneCheck {
        density,
        states: reports,
        notes,
    }
}
