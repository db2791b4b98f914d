//! One equality constraint by an augmented Lagrangian, and the fixed-multiplier variant.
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

use super::active_set;
use super::kkt::BandedKkt;
use super::problem::ConstrainedProblem;
use super::trust_region::{BoundedObjective, Model, ModelHessian, ProjectedTrustRegion, TrState};
use argmin::core::observers::{ObserverMode, Observers};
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

/// A converged solve.
#[derive(Clone, Debug)]
pub struct Solution {
    /// The minimizer.
    pub x: Vec<f64>,
    /// Multiplier λ of the constraint ($\nabla f = \lambda \nabla c$ on the free set).
    pub lambda: f64,
    /// $f(x)$.
    pub f: f64,
    /// $c(x)$.
    pub c: f64,
    /// Newton (trust-region) iterations of all inner solves.
    pub newton_iterations: u64,
    /// Outer (multiplier) iterations (1 for a fixed multiplier).
    pub outer_iterations: usize,
    /// Projected gradient of the (augmented) Lagrangian at the end of the last inner solve.
    pub projected_gradient: f64,
    /// $|c(x) - c_\star|$ (0 for a fixed multiplier, which has no constraint).
    pub constraint_violation: f64,
}

impl Solution {
    /// The [`Status::Converged`] of this solution.
    pub fn status(&self) -> Status {
        Status::Converged {
            projected_gradient: self.projected_gradient,
            constraint_violation: self.constraint_violation,
        }
    }
}

/// How a solve ended. The solvers return `Solution` on convergence and the other
/// variants as errors.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// Converged to the tolerances.
    Converged {
        /// Projected gradient (∞-norm) at the solution.
        projected_gradient: f64,
        /// Constraint violation $|c - c_\star|$.
        constraint_violation: f64,
    },
    /// The inner Newton solve reached its iteration limit.
    IterationLimit {
        /// Newton iterations of the inner solve.
        iterations: u64,
        /// Projected gradient at the last accepted point.
        projected_gradient: f64,
    },
    /// The trust region shrank below round-off without convergence.
    TrustRegionCollapsed {
        /// Projected gradient at the last accepted point.
        projected_gradient: f64,
    },
    /// A value, gradient or the result was not finite.
    NonFinite,
    /// The starting point is outside the problem's domain.
    InfeasibleStart,
    /// The constraint could not be met to tolerance after all multiplier updates.
    ConstraintNotMet {
        /// $c - c_\star$ at the last point.
        violation: f64,
        /// Projected gradient of the last inner solve.
        projected_gradient: f64,
    },
    /// The inner solve stopped for another reason (the text says which).
    Aborted(String),
}

impl Status {
    /// Whether this is [`Status::Converged`].
    pub fn is_converged(&self) -> bool {
        matches!(self, Status::Converged { .. })
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Status::Converged {
                projected_gradient,
                constraint_violation,
            } => write!(
                f,
                "converged (projected gradient {projected_gradient:.3e}, constraint violation {constraint_violation:.3e})"
            ),
            Status::IterationLimit {
                iterations,
                projected_gradient,
            } => write!(
                f,
                "Newton iterations stopped: {iterations} iterations without convergence (projected gradient {projected_gradient:.3e})"
            ),
            Status::TrustRegionCollapsed { projected_gradient } => write!(
                f,
                "Newton iterations stopped: trust region collapsed (projected gradient {projected_gradient:.3e})"
            ),
            Status::NonFinite => write!(f, "the solver met a non-finite value"),
            Status::InfeasibleStart => write!(f, "starting point outside the domain"),
            Status::ConstraintNotMet { violation, .. } => write!(
                f,
                "equality constraint violated by {violation:.3e} after all multiplier updates"
            ),
            Status::Aborted(s) => write!(f, "Newton iterations stopped: {s}"),
        }
    }
}

/// Observers of the inner trust-region iterations (argmin's container; empty: none).
pub type TrObservers = Observers<TrState>;

/// A converged bound-constrained minimization ([`minimize_bounded`]).
#[derive(Clone, Debug)]
pub(crate) struct Minimum {
    /// The minimizer.
    pub x: Vec<f64>,
    /// Newton iterations.
    pub iterations: u64,
    /// Projected gradient there.
    pub projected_gradient: f64,
    /// Trust-region radius at the end (to warm-start the next solve).
    pub radius: f64,
}

/// $L_A$ (or $f - \lambda c$ when μ = 0) as a [`BoundedObjective`].
pub struct Augmented<'a, P> {
    /// The constrained problem.
    pub problem: &'a P,
    /// Multiplier estimate λ.
    pub lambda: f64,
    /// Penalty μ (0: the plain Lagrangian $f - \lambda c$).
    pub mu: f64,
    /// Constraint target $c_\star$.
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
        let low_rank = if self.mu > 0.0 {
            vec![(self.mu, d.grad_c.clone())]
        } else {
            Vec::new()
        };
        Some(Model {
            f: d.f - self.lambda * r + 0.5 * self.mu * r * r,
            g,
            h: ModelHessian {
                base: d.hess,
                low_rank,
            },
        })
    }
}

/// Minimize a [`BoundedObjective`] from `x0` by projected trust-region Newton (argmin),
/// reporting every iteration to `observers`.
pub(crate) fn minimize_bounded<O: BoundedObjective>(
    objective: O,
    x0: Vec<f64>,
    tol: f64,
    radius: f64,
    max_iters: u64,
    observers: &TrObservers,
) -> Result<Minimum, Status> {
    let mut solver = ProjectedTrustRegion::new(tol, radius);
    solver.report = !observers.is_empty();
    let mut exec =
        Executor::new(objective, solver).configure(|s: TrState| s.param(x0).max_iters(max_iters));
    if !observers.is_empty() {
        exec = exec.add_observer(observers.clone(), ObserverMode::Always);
    }
    let res = exec.run().map_err(|e| {
        let e = e.to_string();
        if e.contains("initial point outside the domain") {
            Status::InfeasibleStart
        } else {
            Status::Aborted(e)
        }
    })?;
    let pg = res.solver.projected_gradient();
    let r = res.solver.radius;
    let state = res.state;
    let iters = state.get_iter();
    match state.get_termination_reason() {
        Some(TerminationReason::SolverConverged) => {}
        Some(TerminationReason::MaxItersReached) => {
            return Err(Status::IterationLimit {
                iterations: iters,
                projected_gradient: pg,
            })
        }
        Some(_) if res.solver.collapsed() => {
            return Err(Status::TrustRegionCollapsed {
                projected_gradient: pg,
            })
        }
        Some(other) => {
            return Err(Status::Aborted(format!(
                "{} (projected gradient {pg:.3e})",
                other.text()
            )))
        }
        None => return Err(Status::Aborted("no termination reason".into())),
    }
    let f = state.get_cost();
    let x = state.get_param().cloned().ok_or(Status::InfeasibleStart)?;
    if !(f.is_finite() && pg.is_finite()) {
        return Err(Status::NonFinite);
    }
    Ok(Minimum {
        x,
        iterations: iters,
        projected_gradient: pg,
        radius: r,
    })
}

/// Solve $\min f$ s.t. $c = c_\star$ and bounds, from `x0` and multiplier guess `lambda0`.
///
/// The problem is evaluated as given: wrap a costly one in [`crate::solver::Memo`].
pub fn solve_constrained<P: ConstrainedProblem>(
    problem: &P,
    x0: &[f64],
    lambda0: f64,
    target: f64,
    s: &Settings,
) -> Result<Solution, Status> {
    solve_constrained_observed(problem, x0, lambda0, target, s, &TrObservers::new())
}

/// [`solve_constrained`] with `observers` attached to every inner trust-region solve
/// (e.g. [`crate::solver::StderrTrace`]).
pub(crate) fn solve_constrained_observed<P: ConstrainedProblem>(
    problem: &P,
    x0: &[f64],
    lambda0: f64,
    target: f64,
    s: &Settings,
    observers: &TrObservers,
) -> Result<Solution, Status> {
    let mut x = x0.to_vec();
    problem.eval(&x).ok_or(Status::InfeasibleStart)?;
    let mut lambda = lambda0;
    let mut mu = s.penalty;
    let mut newton = 0;
    let mut radius = s.radius;
    let mut prev_violation = f64::INFINITY;
    let mut pg = f64::INFINITY;
    for outer in 1..=s.max_outer {
        let obj = Augmented {
            problem,
            lambda,
            mu,
            target,
        };
        let m = minimize_bounded(obj, x, s.gradient_tol, radius, s.max_newton, observers)?;
        x = m.x;
        newton += m.iterations;
        pg = m.projected_gradient;
        radius = m.radius.max(1e-6);
        let (f, c) = problem.eval(&x).ok_or(Status::NonFinite)?;
        let viol = c - target;
        if !viol.is_finite() {
            return Err(Status::NonFinite);
        }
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
                constraint_violation: (c - target).abs(),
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
    Err(Status::ConstraintNotMet {
        violation: c - target,
        projected_gradient: pg,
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
/// inner solve ended with, memoized by a [`crate::solver::Memo`]). `None` if $K$ is
/// singular or the gain is not positive.
fn dual_gain<P: ConstrainedProblem>(problem: &P, x: &[f64], nu: f64, mu: f64) -> Option<f64> {
    let (_, kkt, _) = free_kkt(problem, x, nu)?;
    let gain = mu + 1.0 / kkt.compliance();
    (gain.is_finite() && gain > 0.0).then_some(gain)
}

/// The banded KKT system at `x` on the variables on no bound ([`active_set::free`]):
/// $K = \nabla^2 f - \nu\nabla^2 c$, $a = \nabla c$, and the gradient of the Lagrangian
/// $g = \nabla f - \nu\nabla c$ there. `None` if there is no free variable, $K$ is singular
/// or $a^\top K^{-1}a$ is zero or not finite.
fn free_kkt<P: ConstrainedProblem>(
    problem: &P,
    x: &[f64],
    nu: f64,
) -> Option<(Vec<usize>, BandedKkt, Vec<f64>)> {
    let d = problem.derivatives(x, nu)?;
    let (lo, hi) = problem.bounds();
    let free = active_set::free(x, lo, hi);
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
    let kkt = BandedKkt::new(&k, a)?;
    let s = kkt.compliance();
    (s.is_finite() && s != 0.0).then_some((free, kkt, g))
}

/// One Newton step of the KKT system at a converged inner solution, with the active set
/// fixed: $K\\,dx - d\nu\\,a = -g$, $a^\top dx = -r$ (notation of [`free_kkt`],
/// $r = c - c_\star$), solved as the bordered system of [`BandedKkt::solve`] with
/// $(u, \mu) = (dx, -d\nu)$. The outer loop stops at
/// $|r| \le$ `constraint_tol` and the inner one at a projected gradient $\le$ `gradient_tol`;
/// this step removes both residuals to second order, so the returned constraint value,
/// objective and multiplier are those at the target to $O(r^2 + |g|^2)$, for one banded factorization (of the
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
    let (free, kkt, g) = free_kkt(problem, x, nu)?;
    let neg_g: Vec<f64> = g.iter().map(|v| -v).collect();
    let (dx, minus_dnu) = kkt.solve(&neg_g, -r)?;
    let dnu = -minus_dnu;
    let (lo, hi) = problem.bounds();
    let mut y = x.to_vec();
    let mut big = 0.0f64;
    for (k, &i) in free.iter().enumerate() {
        big = big.max(dx[k].abs());
        y[i] = (x[i] + dx[k]).clamp(lo[i], hi[i]);
    }
    if big.is_nan() || big > 1e-3 {
        return None;
    }
    let (f, c) = problem.eval(&y)?;
    ((c - target).abs() <= r.abs().max(1e-3 * tol)).then_some((y, nu + dnu, f, c))
}

/// Solve $\min f - \lambda c$ over the box for a fixed multiplier (a prescribed load).
#[cfg(test)]
pub(crate) fn solve_fixed_multiplier<P: ConstrainedProblem>(
    problem: &P,
    x0: &[f64],
    lambda: f64,
    s: &Settings,
) -> Result<Solution, Status> {
    solve_fixed_multiplier_observed(problem, x0, lambda, s, &TrObservers::new())
}

/// [`solve_fixed_multiplier`] with `observers` attached to the trust-region solve.
pub(crate) fn solve_fixed_multiplier_observed<P: ConstrainedProblem>(
    problem: &P,
    x0: &[f64],
    lambda: f64,
    s: &Settings,
    observers: &TrObservers,
) -> Result<Solution, Status> {
    problem.eval(x0).ok_or(Status::InfeasibleStart)?;
    let obj = Augmented {
        problem,
        lambda,
        mu: 0.0,
        target: 0.0,
    };
    let m = minimize_bounded(
        obj,
        x0.to_vec(),
        s.gradient_tol,
        s.radius,
        s.max_newton,
        observers,
    )?;
    let (f, c) = problem.eval(&m.x).ok_or(Status::NonFinite)?;
    Ok(Solution {
        x: m.x,
        lambda,
        f,
        c,
        newton_iterations: m.iterations,
        outer_iterations: 1,
        projected_gradient: m.projected_gradient,
        constraint_violation: 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::SymBanded;
    use crate::solver::problem::Parts;
    use argmin::core::observers::Observe;
    use argmin::core::KV;
    use std::sync::{Arc, Mutex};

    /// f = ½ Σ (x_i − i)², c = Σ x_i, bounds [0, 10]: a problem with no braid in it.
    struct Quadratic {
        lo: Vec<f64>,
        hi: Vec<f64>,
    }

    impl Quadratic {
        fn new(n: usize) -> Self {
            Quadratic {
                lo: vec![0.0; n],
                hi: vec![10.0; n],
            }
        }
    }

    impl ConstrainedProblem for Quadratic {
        fn dim(&self) -> usize {
            self.lo.len()
        }
        fn bounds(&self) -> (&[f64], &[f64]) {
            (&self.lo, &self.hi)
        }
        fn eval(&self, x: &[f64]) -> Option<(f64, f64)> {
            let f = x
                .iter()
                .enumerate()
                .map(|(i, v)| 0.5 * (v - i as f64).powi(2))
                .sum();
            Some((f, x.iter().sum()))
        }
        fn parts(&self, x: &[f64]) -> Option<Parts> {
            let n = x.len();
            let (f, c) = self.eval(x)?;
            let mut hess_f = SymBanded::zeros(n, 1);
            hess_f.add_diagonal(1.0);
            Some(Parts {
                f,
                c,
                grad_f: x.iter().enumerate().map(|(i, v)| v - i as f64).collect(),
                grad_c: vec![1.0; n],
                hess_f,
                hess_c: SymBanded::zeros(n, 1),
            })
        }
    }

    /// Records the keys of every iteration's key-value pairs.
    #[derive(Clone, Default)]
    struct Keys(Arc<Mutex<Vec<Vec<String>>>>);

    impl<I> Observe<I> for Keys {
        fn observe_iter(&mut self, _state: &I, kv: &KV) -> Result<(), argmin::core::Error> {
            let mut k: Vec<String> = kv.keys().into_iter().map(|(k, _)| k).collect();
            k.sort();
            self.0.lock().unwrap().push(k);
            Ok(())
        }
    }

    #[test]
    fn converges_with_multiplier_and_reports_to_observers() {
        let p = Quadratic::new(4);
        // min ½Σ(x_i − i)² s.t. Σx = 2 over [0, 10]⁴.
        let keys = Keys::default();
        let mut obs = TrObservers::new();
        obs.push(keys.clone(), ObserverMode::Always);
        let s = solve_constrained_observed(&p, &[1.0; 4], 0.0, 2.0, &Settings::default(), &obs)
            .unwrap();
        // KKT: ∇f − λ∇c = 0 on the free unknowns, ≥ 0 on those held at 0.
        assert!((s.c - 2.0).abs() < 1e-9 && s.constraint_violation < 1e-9);
        assert!(s.status().is_converged());
        for (i, &xi) in s.x.iter().enumerate() {
            let g = xi - i as f64 - s.lambda; // ∇f − λ∇c
            assert!(xi == 0.0 && g >= -1e-8 || g.abs() < 1e-8, "{i}: {xi} {g}");
        }
        let seen = keys.0.lock().unwrap();
        assert!(!seen.is_empty());
        for k in seen.iter() {
            assert_eq!(
                k,
                &["accept", "f", "free", "pg", "pred", "radius", "rho", "step"]
            );
        }
    }

    #[test]
    fn failures_are_statuses_with_generic_messages() {
        let p = Quadratic::new(3);
        let s = Settings {
            max_newton: 1,
            ..Settings::default()
        };
        let e = solve_fixed_multiplier(&p, &[5.0; 3], 0.3, &s).unwrap_err();
        assert!(
            matches!(e, Status::IterationLimit { iterations: 1, .. }),
            "{e:?}"
        );
        assert!(e.to_string().contains("iterations without convergence"));
        // an unreachable target: Σx ≤ 30
        let e = solve_constrained(&p, &[1.0; 3], 0.0, 40.0, &Settings::default()).unwrap_err();
        let Status::ConstraintNotMet { violation, .. } = e else {
            panic!("{e:?}")
        };
        assert!(violation < 0.0);
        assert!(e.to_string().starts_with("equality constraint violated by"));
        assert!(!e.to_string().contains("height"));
        let e = solve_constrained(&p, &[-1.0; 3], 0.0, 1.0, &Settings::default());
        assert!(e.is_ok(), "bounds are not the domain: {e:?}");
    }
}
