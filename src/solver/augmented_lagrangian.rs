//! The height constraint by an augmented Lagrangian, and the fixed-load variant.
//!
//! For $\min f(x)$ s.t. $c(x) = c_\star$, $l \le x \le u$, each outer iteration minimizes
//! $$L_A(x) = f(x) - \lambda\\,(c(x) - c_\star) + \tfrac{\mu}{2}(c(x) - c_\star)^2$$
//! over the box with [`ProjectedTrustRegion`], then updates
//! $\lambda \leftarrow \lambda - (\mu + \kappa) (c - c_\star)$, a Newton step on the dual with
//! κ the constrained stiffness (the classical $\lambda - \mu(c - c_\star)$ where κ is not
//! available; see `dual_gain`) (and raises μ if the violation does not
//! shrink fast enough). At the inner optimum $\nabla L_A = \nabla f - \lambda_{new}\nabla c$,
//! so the returned multiplier satisfies the KKT conditions to the inner tolerance.
//! The Hessian of $L_A$ is the banded $\nabla^2 f - \nu\nabla^2 c$, $\nu = \lambda - \mu(c - c_\star)$,
//! plus the dense rank-one $\mu\nabla c\nabla c^\top$, kept separate so that all
//! factorizations stay banded.

use super::problem::ConstrainedProblem;
use super::trust_region::{BoundedObjective, Model, ModelHessian, ProjectedTrustRegion, TrState};
use argmin::core::{Executor, State, TerminationReason};

/// Settings of the constrained solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Tolerance on the projected gradient of the Lagrangian (∞-norm).
    pub gradient_tol: f64,
    /// Tolerance on |c − c⋆|.
    pub constraint_tol: f64,
    /// Initial penalty μ.
    pub penalty: f64,
    /// Maximum outer (multiplier) iterations.
    pub max_outer: usize,
    /// Maximum Newton iterations per inner solve.
    pub max_newton: u64,
    /// Initial trust-region radius.
    pub radius: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            gradient_tol: 1e-9,
            constraint_tol: 1e-10,
            penalty: 1.0,
            max_outer: 30,
            max_newton: 200,
            radius: 0.5,
        }
    }
}

/// A converged constrained solve.
#[derive(Clone, Debug)]
pub struct Solution {
    pub x: Vec<f64>,
    /// Multiplier λ of the constraint ($\nabla f = \lambda \nabla c$ on the free set).
    pub lambda: f64,
    pub f: f64,
    pub c: f64,
    pub newton_iterations: u64,
    pub outer_iterations: usize,
    pub projected_gradient: f64,
}

/// Why a solve failed.
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    /// The starting point is outside the problem's domain.
    InfeasibleStart,
    /// The inner Newton solve stopped without converging.
    Inner(String),
    /// The constraint could not be met to tolerance.
    Constraint { violation: f64 },
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::InfeasibleStart => write!(f, "starting point outside the admissible set"),
            Failure::Inner(s) => write!(f, "Newton iterations stopped: {s}"),
            Failure::Constraint { violation } => {
                write!(
                    f,
                    "height constraint violated by {violation:.3e} after all multiplier updates"
                )
            }
        }
    }
}

/// $L_A$ (or $f - \lambda c$ when μ = 0) as a [`BoundedObjective`].
pub struct Augmented<'a, P> {
    pub problem: &'a P,
    pub lambda: f64,
    pub mu: f64,
    pub target: f64,
}

impl<P: ConstrainedProblem> BoundedObjective for Augmented<'_, P> {
    fn dim(&self) -> usize {
        self.problem.dim()
    }
    fn bounds(&self) -> (&[f64], &[f64]) {
        self.problem.bounds()
    }
    fn value(&self, x: &[f64]) -> Option<f64> {
        let (f, c) = self.problem.eval(x)?;
        let r = c - self.target;
        Some(f - self.lambda * r + 0.5 * self.mu * r * r)
    }
    fn model(&self, x: &[f64]) -> Option<Model> {
        // ν depends on c(x); c is cheap, so evaluate it first.
        let (_, c) = self.problem.eval(x)?;
        let r = c - self.target;
        let nu = self.lambda - self.mu * r;
        let d = self.problem.derivatives(x, nu)?;
        let g = d
            .grad_f
            .iter()
            .zip(&d.grad_c)
            .map(|(gf, gc)| gf - nu * gc)
            .collect();
        let rank1 = (self.mu > 0.0).then(|| (self.mu, d.grad_c.clone()));
        Some(Model {
            f: d.f - self.lambda * r + 0.5 * self.mu * r * r,
            g,
            h: ModelHessian {
                base: d.hess,
                rank1,
            },
        })
    }
}

/// Minimize a [`BoundedObjective`] from `x0` by projected trust-region Newton (argmin).
/// Returns the point, its value, Newton iterations and the final projected gradient.
pub fn minimize_bounded<O: BoundedObjective>(
    objective: O,
    x0: Vec<f64>,
    tol: f64,
    radius: f64,
    max_iters: u64,
) -> Result<(Vec<f64>, f64, u64, f64, f64), Failure> {
    let solver = ProjectedTrustRegion::new(tol, radius);
    let res = Executor::new(objective, solver)
        .configure(|s: TrState| s.param(x0).max_iters(max_iters))
        .run()
        .map_err(|e| {
            if e.to_string().contains("outside the domain") {
                Failure::InfeasibleStart
            } else {
                Failure::Inner(e.to_string())
            }
        })?;
    let pg = res.solver.projected_gradient();
    let r = res.solver.radius;
    let state = res.state;
    let iters = state.get_iter();
    match state.get_termination_reason() {
        Some(TerminationReason::SolverConverged) => {}
        Some(TerminationReason::MaxItersReached) => {
            return Err(Failure::Inner(format!(
                "{iters} iterations without convergence (projected gradient {pg:.3e})"
            )))
        }
        Some(other) => {
            return Err(Failure::Inner(format!(
                "{} (projected gradient {pg:.3e})",
                other.text()
            )))
        }
        None => return Err(Failure::Inner("no termination reason".into())),
    }
    let f = state.get_cost();
    let x = state.get_param().cloned().ok_or(Failure::InfeasibleStart)?;
    Ok((x, f, iters, pg, r))
}

/// Solve $\min f$ s.t. $c = c_\star$ and bounds, from `x0` and multiplier guess `lambda0`.
pub fn solve_constrained<P: ConstrainedProblem>(
    problem: &P,
    x0: &[f64],
    lambda0: f64,
    target: f64,
    s: &Settings,
) -> Result<Solution, Failure> {
    let mut x = x0.to_vec();
    problem.eval(&x).ok_or(Failure::InfeasibleStart)?;
    let mut lambda = lambda0;
    let mut mu = s.penalty;
    let mut newton = 0;
    let mut radius = s.radius;
    let mut prev_violation = f64::INFINITY;
    for outer in 1..=s.max_outer {
        let obj = Augmented {
            problem,
            lambda,
            mu,
            target,
        };
        let (xn, _, it, pg, r) = minimize_bounded(obj, x, s.gradient_tol, radius, s.max_newton)?;
        x = xn;
        newton += it;
        radius = r.max(1e-6);
        let (f, c) = problem.eval(&x).ok_or(Failure::InfeasibleStart)?;
        let viol = c - target;
        if viol.abs() <= s.constraint_tol {
            // The multiplier of the KKT conditions at x, then one Newton step of the KKT
            // system (see `polish`).
            let nu = lambda - mu * viol;
            let (x, lambda, f, c) =
                polish(problem, &x, nu, target, viol, s.constraint_tol).unwrap_or((x, nu, f, c));
            return Ok(Solution {
                x,
                lambda,
                f,
                c,
                newton_iterations: newton,
                outer_iterations: outer,
                projected_gradient: pg,
            });
        }
        // Newton step on the dual: λ ← λ − (μ + κ) r (see `dual_gain`), the classical
        // λ ← λ − μ r if κ is not available.
        let gain = dual_gain(problem, &x, lambda - mu * viol, mu).unwrap_or(mu);
        lambda -= gain * viol;
        if viol.abs() > 0.1 * prev_violation {
            mu = (mu * 10.0).min(1e12);
        }
        prev_violation = viol.abs();
    }
    let c = problem.eval(&x).map(|v| v.1).unwrap_or(f64::NAN);
    Err(Failure::Constraint {
        violation: c - target,
    })
}

/// The gain $\mu + \kappa$ of the Newton update of the multiplier,
/// $\lambda \leftarrow \lambda - (\mu + \kappa)(c - c_\star)$, where
/// $\kappa = 1/(a^\top K^{-1} a)$ with $a = \nabla c$ and $K = \nabla^2 f - \nu\nabla^2 c$ on the
/// free variables (the stiffness of the constrained structure along the constraint).
///
/// The inner optimum $x(\lambda)$ of $L_A$ has $dr/d\lambda = s/(1 + \mu s)$, $s = a^\top K^{-1}a$,
/// so this update zeroes the linearized violation; the classical $\lambda - \mu r$ is its
/// limit $\mu \gg \kappa$. Costs one banded factorization (the Hessian at `x` is the one the
/// inner solve ended with, memoized by [`crate::assembly::BraidProblem`]). `None` if $K$ is
/// singular or the gain is not positive.
fn dual_gain<P: ConstrainedProblem>(problem: &P, x: &[f64], nu: f64, mu: f64) -> Option<f64> {
    let gain = mu + 1.0 / constraint_direction(problem, x, nu)?.s;
    (gain.is_finite() && gain > 0.0).then_some(gain)
}

/// The bordered KKT system at `x` on the free variables (strictly inside their bounds):
/// $K = \nabla^2 f - \nu\nabla^2 c$, $a = \nabla c$, $z = K^{-1}a$, $s = a^\top z$, and for the
/// gradient of the Lagrangian $g = \nabla f - \nu\nabla c$, $w = K^{-1}g$.
struct Bordered {
    free: Vec<usize>,
    z: Vec<f64>,
    s: f64,
    w: Vec<f64>,
    aw: f64,
}

/// [`Bordered`] at `x`; `None` if there is no free variable or $K$ is singular.
fn constraint_direction<P: ConstrainedProblem>(
    problem: &P,
    x: &[f64],
    nu: f64,
) -> Option<Bordered> {
    let d = problem.derivatives(x, nu)?;
    let (lo, hi) = problem.bounds();
    let free: Vec<usize> = (0..x.len())
        .filter(|&i| x[i] > lo[i] && x[i] < hi[i])
        .collect();
    if free.is_empty() {
        return None;
    }
    let k = if free.len() == x.len() {
        d.hess
    } else {
        d.hess.restrict(&free)
    };
    let a: Vec<f64> = free.iter().map(|&i| d.grad_c[i]).collect();
    let g: Vec<f64> = free
        .iter()
        .map(|&i| d.grad_f[i] - nu * d.grad_c[i])
        .collect();
    let factor = k.ldlt()?;
    let z = factor.solve(&a);
    let w = factor.solve(&g);
    let s: f64 = a.iter().zip(&z).map(|(p, q)| p * q).sum();
    let aw: f64 = a.iter().zip(&w).map(|(p, q)| p * q).sum();
    (s.is_finite() && s != 0.0 && aw.is_finite()).then_some(Bordered { free, z, s, w, aw })
}

/// One Newton step of the KKT system at a converged inner solution, with the active set
/// fixed: $K\\,dx - d\nu\\,a = -g$, $a^\top dx = -r$ (notation of [`Bordered`], $r = c - c_\star$),
/// i.e. $d\nu = (a^\top w - r)/s$, $dx = d\nu\\,z - w$. The outer loop stops at
/// $|r| \le$ `constraint_tol` and the inner one at a projected gradient $\le$ `gradient_tol`;
/// this step removes both residuals to second order, so the returned height, energy and
/// force are those at the target to $O(r^2 + |g|^2)$, for one banded factorization (of the
/// memoized Hessian), two solves and one evaluation. Returns `(x, λ, f, c)`, or `None` if
/// the step is not small (|dx|∞ > 1e-3) or does not keep the violation within `tol`.
fn polish<P: ConstrainedProblem>(
    problem: &P,
    x: &[f64],
    nu: f64,
    target: f64,
    r: f64,
    tol: f64,
) -> Option<(Vec<f64>, f64, f64, f64)> {
    let b = constraint_direction(problem, x, nu)?;
    let (lo, hi) = problem.bounds();
    let dnu = (b.aw - r) / b.s;
    let mut y = x.to_vec();
    let mut big = 0.0f64;
    for (k, &i) in b.free.iter().enumerate() {
        let dx = dnu * b.z[k] - b.w[k];
        big = big.max(dx.abs());
        y[i] = (x[i] + dx).clamp(lo[i], hi[i]);
    }
    if big.is_nan() || big > 1e-3 {
        return None;
    }
    let (f, c) = problem.eval(&y)?;
    ((c - target).abs() <= r.abs().max(1e-3 * tol)).then_some((y, nu + dnu, f, c))
}

/// Solve $\min f - \lambda c$ over the box for a fixed multiplier (a prescribed load).
pub fn solve_fixed_multiplier<P: ConstrainedProblem>(
    problem: &P,
    x0: &[f64],
    lambda: f64,
    s: &Settings,
) -> Result<Solution, Failure> {
    problem.eval(x0).ok_or(Failure::InfeasibleStart)?;
    let obj = Augmented {
        problem,
        lambda,
        mu: 0.0,
        target: 0.0,
    };
    let (x, _, it, pg, _) =
        minimize_bounded(obj, x0.to_vec(), s.gradient_tol, s.radius, s.max_newton)?;
    let (f, c) = problem.eval(&x).ok_or(Failure::InfeasibleStart)?;
    Ok(Solution {
        x,
        lambda,
        f,
        c,
        newton_iterations: it,
        outer_iterations: 1,
        projected_gradient: pg,
    })
}
