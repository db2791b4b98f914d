//! Several equality constraints by an augmented Lagrangian, each either prescribed (its
//! multiplier unknown) or loaded by a prescribed multiplier.
//!
//! For $\min f(x)$ s.t. $c_j(x) = c_j^\star$ ($j \in T$, the targets), $l \le x \le u$, with
//! the loads $\lambda_j$ ($j \notin T$) prescribed, each outer iteration minimizes
//! $$L_A(x) = f(x) - \sum_j \lambda_j\\,r_j(x) + \sum_{j\in T}\tfrac{\mu_j}{2} r_j(x)^2,
//! \qquad r_j = c_j - c_j^\star\ (j \in T),\quad r_j = c_j\ (j \notin T)$$
//! over the box with [`super::trust_region::ProjectedTrustRegion`] (the Hessian is the banded
//! $\nabla^2 f - \sum_j\nu_j\nabla^2 c_j$, $\nu_j = \lambda_j - \mu_j r_j$, plus the dense
//! rank-one terms $\mu_j\nabla c_j\nabla c_j^\top$, kept apart so that factorizations stay
//! banded), then takes a Newton step on the dual, $\lambda_T \leftarrow \lambda_T - (M +
//! S^{-1})\\,r_T$ with $M = \mathrm{diag}(\mu_j)$ and $S = A^\top K^{-1} A$ the compliance
//! matrix of the targets on the free unknowns (the classical $\lambda - \mu r$ where $S$
//! is not available). The inner optimum $x(\lambda)$ of $L_A$ has $dr/d\lambda = (I +
//! SM)^{-1}S$, so this update zeroes the linearized violations. One prescribed constraint
//! is [`crate::solver::solve_constrained`], one load
//! [`crate::solver::solve_fixed_multiplier`]; this module is the case of several, e.g. a
//! height and a volume held at once, whose multipliers are a force and a pressure.

use super::active_set;
use super::augmented_lagrangian::{minimize_bounded, Settings, Status, TrObservers};
use super::kkt::MultiKkt;
use super::problem::{MultiConstrainedProblem, MultiParts};
use super::trust_region::{BoundedObjective, Model, ModelHessian};

/// One equality constraint of a [`MultiConstrainedProblem`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Equality {
    /// Prescribed value $c_j = c_j^\star$, met to `tol`; the multiplier is an output.
    Target {
        /// $c_j^\star$.
        value: f64,
        /// Tolerance on $|c_j - c_j^\star|$.
        tol: f64,
    },
    /// Prescribed multiplier λ: the objective carries $-\lambda c_j$ (a load).
    Load(f64),
}

/// A converged solve with several constraints.
#[derive(Clone, Debug)]
pub(crate) struct MultiSolution {
    /// The minimizer.
    pub x: Vec<f64>,
    /// The multipliers ($\nabla f = \sum_j\lambda_j\nabla c_j$ on the free set), the
    /// prescribed ones for [`Equality::Load`].
    pub lambda: Vec<f64>,
    /// $f(x)$.
    pub f: f64,
    /// $c_j(x)$.
    pub c: Vec<f64>,
    /// Newton (trust-region) iterations of all inner solves.
    pub newton_iterations: u64,
    /// Outer (multiplier) iterations.
    pub outer_iterations: usize,
    /// Projected gradient of the augmented Lagrangian at the end of the last inner solve.
    pub projected_gradient: f64,
    /// The largest $|c_j - c_j^\star|$ of the targets.
    pub constraint_violation: f64,
}

/// $L_A$ of several constraints as a [`BoundedObjective`].
struct MultiAugmented<'a, P> {
    problem: &'a P,
    eqs: &'a [Equality],
    lambda: &'a [f64],
    mu: &'a [f64],
}

impl<P: MultiConstrainedProblem> MultiAugmented<'_, P> {
    /// The residuals $r_j$ of the constraint values `c`.
    fn residuals(&self, c: &[f64]) -> Vec<f64> {
        residuals(self.eqs, c)
    }
    /// $L_A$ from $f$ and the residuals.
    fn value_of(&self, f: f64, r: &[f64]) -> f64 {
        let mut v = f;
        for j in 0..r.len() {
            v += -self.lambda[j] * r[j] + 0.5 * self.mu[j] * r[j] * r[j];
        }
        v
    }
}

/// $r_j = c_j - c_j^\star$ for targets, $c_j$ for loads.
fn residuals(eqs: &[Equality], c: &[f64]) -> Vec<f64> {
    eqs.iter()
        .zip(c)
        .map(|(e, cj)| match e {
            Equality::Target { value, .. } => cj - value,
            Equality::Load(_) => *cj,
        })
        .collect()
}

impl<P: MultiConstrainedProblem> BoundedObjective for MultiAugmented<'_, P> {
    fn dim(&self) -> usize {
        self.problem.dim()
    }
    fn bounds(&self) -> (&[f64], &[f64]) {
        self.problem.bounds()
    }
    fn value(&self, x: &[f64]) -> Option<f64> {
        let (f, c) = self.problem.eval(x)?;
        Some(self.value_of(f, &self.residuals(&c)))
    }
    fn model(&self, x: &[f64]) -> Option<Model> {
        let d = self.problem.parts(x)?;
        let r = self.residuals(&d.values());
        let nu: Vec<f64> = (0..r.len())
            .map(|j| self.lambda[j] - self.mu[j] * r[j])
            .collect();
        let low_rank = d
            .constraints
            .iter()
            .zip(self.mu)
            .filter(|(_, mu)| **mu > 0.0)
            .map(|(c, mu)| (*mu, c.grad.clone()))
            .collect();
        Some(Model {
            f: self.value_of(d.f, &r),
            g: d.lagrangian_gradient(&nu),
            h: ModelHessian {
                base: d.lagrangian_hessian(&nu),
                low_rank,
            },
        })
    }
}

/// Solve $\min f$ subject to the constraints `eqs` (one per constraint of the problem)
/// and the bounds, from `x0` and the multiplier guesses `lambda0` (those of the loads are
/// ignored: the loads' own multipliers are used), with `observers` attached to every
/// inner trust-region solve. A target's penalty starts at $\mu_j$ with $\mu_j t_j^2 = \mu
/// t^2$ ($t_j$ its tolerance, $(\mu, t)$ = (`s.penalty`, `s.constraint_tol`)); `s.max_outer`,
/// `s.max_newton`, `s.gradient_tol` and `s.radius` mean what they mean for one
/// constraint (`s.constraint_tol` only scales the penalties: each target has its own
/// tolerance).
pub(crate) fn solve_equalities_observed<P: MultiConstrainedProblem>(
    problem: &P,
    x0: &[f64],
    lambda0: &[f64],
    eqs: &[Equality],
    s: &Settings,
    observers: &TrObservers,
) -> Result<MultiSolution, Status> {
    let m = problem.constraints();
    if eqs.len() != m || lambda0.len() != m {
        return Err(Status::Aborted(format!(
            "{m} constraints, {} equalities and {} multipliers given",
            eqs.len(),
            lambda0.len()
        )));
    }
    let mut x = x0.to_vec();
    problem.eval(&x).ok_or(Status::InfeasibleStart)?;
    let mut lambda: Vec<f64> = eqs
        .iter()
        .zip(lambda0)
        .map(|(e, l)| match e {
            Equality::Load(v) => *v,
            Equality::Target { .. } => *l,
        })
        .collect();
    let targets: Vec<usize> = (0..m)
        .filter(|&j| matches!(eqs[j], Equality::Target { .. }))
        .collect();
    let tol = |j: usize| match eqs[j] {
        Equality::Target { tol, .. } => tol,
        Equality::Load(_) => f64::INFINITY,
    };
    // Penalties: each violation weighed by its tolerance, μ_j tol_j² = μ tol² with
    // (μ, tol) = (`s.penalty`, `s.constraint_tol`), so that a constraint of another scale
    // (a volume beside a height) is penalized alike.
    let mut mu: Vec<f64> = (0..m)
        .map(|j| match eqs[j] {
            Equality::Target { tol, .. } if tol > 0.0 && s.constraint_tol > 0.0 => {
                s.penalty * (s.constraint_tol / tol).powi(2)
            }
            Equality::Target { .. } => s.penalty,
            Equality::Load(_) => 0.0,
        })
        .collect();
    let mut newton = 0;
    let mut radius = s.radius;
    let mut prev = vec![f64::INFINITY; m];
    let mut pg = f64::INFINITY;
    for outer in 1..=s.max_outer {
        let obj = MultiAugmented {
            problem,
            eqs,
            lambda: &lambda,
            mu: &mu,
        };
        let mm = minimize_bounded(obj, x, s.gradient_tol, radius, s.max_newton, observers)?;
        x = mm.x;
        newton += mm.iterations;
        pg = mm.projected_gradient;
        radius = mm.radius.max(1e-6);
        let parts = problem.parts(&x).ok_or(Status::NonFinite)?;
        let r = residuals(eqs, &parts.values());
        if r.iter().any(|v| !v.is_finite()) {
            return Err(Status::NonFinite);
        }
        let nu: Vec<f64> = (0..m).map(|j| lambda[j] - mu[j] * r[j]).collect();
        if targets.iter().all(|&j| r[j].abs() <= tol(j)) {
            // The multipliers of the KKT conditions at x, then one Newton step of the KKT
            // system with the active set fixed.
            let (x, nu, f, c) = polish(problem, &parts, &x, &nu, eqs, &targets)
                .unwrap_or_else(|| (x.clone(), nu.clone(), parts.f, parts.values()));
            let r = residuals(eqs, &c);
            let violation = targets.iter().fold(0.0f64, |a, &j| a.max(r[j].abs()));
            return Ok(MultiSolution {
                x,
                lambda: nu,
                f,
                c,
                newton_iterations: newton,
                outer_iterations: outer,
                projected_gradient: pg,
                constraint_violation: violation,
            });
        }
        // Newton step on the dual: λ_T ← λ_T − (M + S⁻¹) r_T, else λ − μ r.
        let step = dual_step(problem, &parts, &x, &nu, &targets, &r, &mu);
        for (k, &j) in targets.iter().enumerate() {
            lambda[j] -= match &step {
                Some(st) => st[k],
                None => mu[j] * r[j],
            };
            if r[j].abs() > tol(j) && r[j].abs() > 0.1 * prev[j] {
                mu[j] = (mu[j] * 10.0).min(1e12);
            }
            prev[j] = r[j].abs();
        }
    }
    let c = problem.eval(&x).map(|v| v.1).unwrap_or_default();
    let r = residuals(eqs, &c);
    let worst = targets
        .iter()
        .map(|&j| r.get(j).copied().unwrap_or(f64::NAN))
        .fold(0.0f64, |a, v| if v.abs() > a.abs() { v } else { a });
    Err(Status::ConstraintNotMet {
        violation: worst,
        projected_gradient: pg,
    })
}

/// The KKT system at `x` on the unknowns on no bound: $K = \nabla^2 f - \sum_j\nu_j\nabla^2
/// c_j$ bordered by the gradients of the targets, and the Lagrangian gradient there.
fn free_kkt<P: MultiConstrainedProblem>(
    problem: &P,
    parts: &MultiParts,
    x: &[f64],
    nu: &[f64],
    targets: &[usize],
) -> Option<(Vec<usize>, MultiKkt, Vec<f64>)> {
    let (lo, hi) = problem.bounds();
    let free = active_set::free(x, lo, hi);
    if free.is_empty() {
        return None;
    }
    let k = parts.lagrangian_hessian(nu).restrict(&free);
    let a: Vec<Vec<f64>> = targets
        .iter()
        .map(|&j| free.iter().map(|&i| parts.constraints[j].grad[i]).collect())
        .collect();
    let g = parts.lagrangian_gradient(nu);
    let g: Vec<f64> = free.iter().map(|&i| g[i]).collect();
    Some((free, MultiKkt::new(&k, a)?, g))
}

/// The dual Newton step $(M + S^{-1})\\,r_T$ on the targets; `None` where $S$ is singular
/// or the step is not finite.
fn dual_step<P: MultiConstrainedProblem>(
    problem: &P,
    parts: &MultiParts,
    x: &[f64],
    nu: &[f64],
    targets: &[usize],
    r: &[f64],
    mu: &[f64],
) -> Option<Vec<f64>> {
    let (_, kkt, _) = free_kkt(problem, parts, x, nu, targets)?;
    let rt = nalgebra::DVector::from_iterator(targets.len(), targets.iter().map(|&j| r[j]));
    let sr = kkt.compliance().clone().lu().solve(&rt)?;
    let step: Vec<f64> = targets
        .iter()
        .enumerate()
        .map(|(k, &j)| mu[j] * r[j] + sr[k])
        .collect();
    step.iter().all(|v| v.is_finite()).then_some(step)
}

/// One Newton step of the KKT system at a converged inner solution with the active set
/// fixed: $K\\,dx - A\\,d\nu = -g$, $A^\top dx = -r_T$, solved as the bordered system of
/// [`MultiKkt::solve`] with $(u, \mu) = (dx, -d\nu)$. Returns `(x, ν, f, c)`, or `None`
/// if the step is not small (|dx|∞ > 1e-3) or makes any violation worse than its
/// tolerance allows.
#[allow(clippy::type_complexity)]
fn polish<P: MultiConstrainedProblem>(
    problem: &P,
    parts: &MultiParts,
    x: &[f64],
    nu: &[f64],
    eqs: &[Equality],
    targets: &[usize],
) -> Option<(Vec<f64>, Vec<f64>, f64, Vec<f64>)> {
    let (free, kkt, g) = free_kkt(problem, parts, x, nu, targets)?;
    let r = residuals(eqs, &parts.values());
    let neg_g: Vec<f64> = g.iter().map(|v| -v).collect();
    let rhs: Vec<f64> = targets.iter().map(|&j| -r[j]).collect();
    let (dx, minus_dnu) = kkt.solve(&neg_g, &rhs)?;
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
    let r_new = residuals(eqs, &c);
    let mut nu_new = nu.to_vec();
    for (k, &j) in targets.iter().enumerate() {
        let Equality::Target { tol, .. } = eqs[j] else {
            continue;
        };
        if r_new[j].abs() > r[j].abs().max(1e-3 * tol) {
            return None;
        }
        nu_new[j] -= minus_dnu[k];
    }
    Some((y, nu_new, f, c))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::SymBanded;
    use crate::solver::problem::ConstraintParts;

    /// f = ½ Σ (x_i − i)², c₀ = Σ x_i, c₁ = Σ i x_i² / 2, bounds [0, 10]: no braid in it.
    struct Two {
        lo: Vec<f64>,
        hi: Vec<f64>,
    }

    impl MultiConstrainedProblem for Two {
        fn dim(&self) -> usize {
            self.lo.len()
        }
        fn bounds(&self) -> (&[f64], &[f64]) {
            (&self.lo, &self.hi)
        }
        fn constraints(&self) -> usize {
            2
        }
        fn eval(&self, x: &[f64]) -> Option<(f64, Vec<f64>)> {
            let f = x
                .iter()
                .enumerate()
                .map(|(i, v)| 0.5 * (v - i as f64).powi(2))
                .sum();
            let c1 = x
                .iter()
                .enumerate()
                .map(|(i, v)| 0.5 * (i + 1) as f64 * v * v)
                .sum();
            Some((f, vec![x.iter().sum(), c1]))
        }
        fn parts(&self, x: &[f64]) -> Option<MultiParts> {
            let n = x.len();
            let (f, c) = self.eval(x)?;
            let mut hess_f = SymBanded::zeros(n, 1);
            hess_f.add_diagonal(1.0);
            let mut h1 = SymBanded::zeros(n, 1);
            for i in 0..n {
                h1.add(i, i, (i + 1) as f64);
            }
            Some(MultiParts {
                f,
                grad_f: x.iter().enumerate().map(|(i, v)| v - i as f64).collect(),
                hess_f,
                constraints: vec![
                    ConstraintParts {
                        c: c[0],
                        grad: vec![1.0; n],
                        hess: SymBanded::zeros(n, 1),
                    },
                    ConstraintParts {
                        c: c[1],
                        grad: x
                            .iter()
                            .enumerate()
                            .map(|(i, v)| (i + 1) as f64 * v)
                            .collect(),
                        hess: h1,
                    },
                ],
            })
        }
    }

    #[test]
    fn two_targets_and_a_target_with_a_load_meet_the_kkt_conditions() {
        let p = Two {
            lo: vec![0.0; 4],
            hi: vec![10.0; 4],
        };
        let s = Settings::default();
        let tol = 1e-10;
        let eqs = [
            Equality::Target { value: 5.0, tol },
            Equality::Target { value: 9.0, tol },
        ];
        let sol =
            solve_equalities_observed(&p, &[1.0; 4], &[0.0; 2], &eqs, &s, &TrObservers::new())
                .unwrap();
        assert!((sol.c[0] - 5.0).abs() < 1e-9 && (sol.c[1] - 9.0).abs() < 1e-9);
        let d = p.parts(&sol.x).unwrap();
        let g = d.lagrangian_gradient(&sol.lambda);
        for (i, &xi) in sol.x.iter().enumerate() {
            assert!(
                xi == 0.0 && g[i] >= -1e-8 || g[i].abs() < 1e-8,
                "{i}: {xi} {g:?}"
            );
        }
        // the second multiplier prescribed at the value just found: the same state
        let eqs = [
            Equality::Target { value: 5.0, tol },
            Equality::Load(sol.lambda[1]),
        ];
        let again =
            solve_equalities_observed(&p, &[1.0; 4], &[0.0; 2], &eqs, &s, &TrObservers::new())
                .unwrap();
        for (a, b) in sol.x.iter().zip(&again.x) {
            assert!((a - b).abs() < 1e-7, "{:?} {:?}", sol.x, again.x);
        }
        assert!((again.lambda[0] - sol.lambda[0]).abs() < 1e-7);
        assert_eq!(again.lambda[1], sol.lambda[1]);
        // an unreachable target (Σx ≤ 40) fails: the violation stays or the growing
        // penalty stalls the inner solve
        let eqs = [
            Equality::Target { value: 50.0, tol },
            Equality::Target { value: 9.0, tol },
        ];
        let e = solve_equalities_observed(&p, &[1.0; 4], &[0.0; 2], &eqs, &s, &TrObservers::new())
            .unwrap_err();
        assert!(
            matches!(
                e,
                Status::ConstraintNotMet { .. } | Status::IterationLimit { .. }
            ),
            "{e:?}"
        );
        // a wrong number of equalities is refused
        let e =
            solve_equalities_observed(&p, &[1.0; 4], &[0.0; 2], &eqs[..1], &s, &TrObservers::new())
                .unwrap_err();
        assert!(e.to_string().contains("2 constraints, 1 equalities"), "{e}");
    }
}
