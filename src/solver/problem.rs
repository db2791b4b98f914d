//! What the solver needs of a problem, and nothing about braids.
//!
//! $\min_x f(x)$ subject to $c(x) = c_\star$ and $l \le x \le u$, where the problem supplies
//! values, gradients, and the Hessians $\nabla^2 f$ and $\nabla^2 c$ as banded matrices
//! ([`Parts`]); the Hessian of the Lagrangian part $\nabla^2 f - \nu\nabla^2 c$ for any ν is
//! then one banded update away ([`Parts::combine`]), which lets [`crate::solver::Memo`]
//! serve every multiplier from one assembly.

use crate::solver::linalg::SymBanded;

/// Values and derivatives at a point, with the Hessian of the Lagrangian part for one ν.
#[derive(Clone, Debug)]
pub struct Derivatives {
    /// Objective $f(x)$.
    pub f: f64,
    /// Constraint function $c(x)$.
    pub c: f64,
    /// $\nabla f$.
    pub grad_f: Vec<f64>,
    /// $\nabla c$.
    pub grad_c: Vec<f64>,
    /// $\nabla^2 f - \nu \nabla^2 c$ for the requested $\nu$.
    pub hess: SymBanded,
}

/// Values, gradients and Hessians of the objective and the constraint, kept apart.
#[derive(Clone, Debug)]
pub struct Parts {
    /// Objective $f(x)$.
    pub f: f64,
    /// Constraint function $c(x)$.
    pub c: f64,
    /// $\nabla f$.
    pub grad_f: Vec<f64>,
    /// $\nabla c$.
    pub grad_c: Vec<f64>,
    /// $\nabla^2 f$.
    pub hess_f: SymBanded,
    /// $\nabla^2 c$ (same size and bandwidth as `hess_f`).
    pub hess_c: SymBanded,
}

impl Parts {
    /// $\nabla^2 f - \nu\nabla^2 c$.
    pub fn lagrangian_hessian(&self, nu: f64) -> SymBanded {
        let mut hess = self.hess_f.clone();
        hess.add_scaled(-nu, &self.hess_c);
        hess
    }
    /// The [`Derivatives`] for the multiplier ν.
    pub fn combine(&self, nu: f64) -> Derivatives {
        Derivatives {
            f: self.f,
            c: self.c,
            grad_f: self.grad_f.clone(),
            grad_c: self.grad_c.clone(),
            hess: self.lagrangian_hessian(nu),
        }
    }
}

/// A smooth bound-constrained problem with one equality constraint.
pub trait ConstrainedProblem {
    /// Number of unknowns.
    fn dim(&self) -> usize;
    /// Lower and upper bounds (±∞ where unbounded).
    fn bounds(&self) -> (&[f64], &[f64]);
    /// $(f(x), c(x))$, or `None` where $x$ is outside the domain (the solver rejects it).
    fn eval(&self, x: &[f64]) -> Option<(f64, f64)>;
    /// Values, gradients and both Hessians; `None` outside the domain.
    fn parts(&self, x: &[f64]) -> Option<Parts>;
    /// Values, gradients and $\nabla^2 f - \nu\nabla^2 c$; `None` outside the domain.
    fn derivatives(&self, x: &[f64], nu: f64) -> Option<Derivatives> {
        Some(self.parts(x)?.combine(nu))
    }
}

impl<P: ConstrainedProblem + ?Sized> ConstrainedProblem for &P {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn bounds(&self) -> (&[f64], &[f64]) {
        (**self).bounds()
    }
    fn eval(&self, x: &[f64]) -> Option<(f64, f64)> {
        (**self).eval(x)
    }
    fn parts(&self, x: &[f64]) -> Option<Parts> {
        (**self).parts(x)
    }
    fn derivatives(&self, x: &[f64], nu: f64) -> Option<Derivatives> {
        (**self).derivatives(x, nu)
    }
}

/// One equality-constraint function with its gradient and banded Hessian.
#[derive(Clone, Debug)]
pub struct ConstraintParts {
    /// $c_j(x)$.
    pub c: f64,
    /// $\nabla c_j$.
    pub grad: Vec<f64>,
    /// $\nabla^2 c_j$ (same size and bandwidth as the objective's Hessian).
    pub hess: SymBanded,
}

/// Values, gradients and Hessians of the objective and of several constraints.
#[derive(Clone, Debug)]
pub struct MultiParts {
    /// Objective $f(x)$.
    pub f: f64,
    /// $\nabla f$.
    pub grad_f: Vec<f64>,
    /// $\nabla^2 f$.
    pub hess_f: SymBanded,
    /// The constraints $c_j$, in the problem's order.
    pub constraints: Vec<ConstraintParts>,
}

impl MultiParts {
    /// $\nabla^2 f - \sum_j \nu_j\nabla^2 c_j$.
    pub fn lagrangian_hessian(&self, nu: &[f64]) -> SymBanded {
        let mut hess = self.hess_f.clone();
        for (cj, nj) in self.constraints.iter().zip(nu) {
            if *nj != 0.0 {
                hess.add_scaled(-nj, &cj.hess);
            }
        }
        hess
    }
    /// $\nabla f - \sum_j \nu_j\nabla c_j$.
    pub fn lagrangian_gradient(&self, nu: &[f64]) -> Vec<f64> {
        let mut g = self.grad_f.clone();
        for (cj, nj) in self.constraints.iter().zip(nu) {
            for (gi, ci) in g.iter_mut().zip(&cj.grad) {
                *gi -= nj * ci;
            }
        }
        g
    }
    /// The constraint values $c_j$.
    pub fn values(&self) -> Vec<f64> {
        self.constraints.iter().map(|c| c.c).collect()
    }
}

/// A smooth bound-constrained problem with several equality constraints $c_j(x)$ (each
/// either prescribed, with an unknown multiplier, or loaded by a prescribed multiplier:
/// [`crate::solver::equalities::Equality`]).
pub trait MultiConstrainedProblem {
    /// Number of unknowns.
    fn dim(&self) -> usize;
    /// Lower and upper bounds (±∞ where unbounded).
    fn bounds(&self) -> (&[f64], &[f64]);
    /// Number of constraint functions.
    fn constraints(&self) -> usize;
    /// $(f(x), [c_j(x)])$, or `None` outside the domain.
    fn eval(&self, x: &[f64]) -> Option<(f64, Vec<f64>)>;
    /// Values, gradients and Hessians; `None` outside the domain.
    fn parts(&self, x: &[f64]) -> Option<MultiParts>;
}

impl<P: MultiConstrainedProblem + ?Sized> MultiConstrainedProblem for &P {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn bounds(&self) -> (&[f64], &[f64]) {
        (**self).bounds()
    }
    fn constraints(&self) -> usize {
        (**self).constraints()
    }
    fn eval(&self, x: &[f64]) -> Option<(f64, Vec<f64>)> {
        (**self).eval(x)
    }
    fn parts(&self, x: &[f64]) -> Option<MultiParts> {
        (**self).parts(x)
    }
}

/// One constraint $c_j$ of a [`MultiConstrainedProblem`] as the constraint of a
/// [`ConstrainedProblem`], the others carried as loads by prescribed multipliers: the
/// objective is $f - \sum_{k \ne j}\lambda_k c_k$ (`loads[k]` = $\lambda_k$; the entry of
/// $j$ is ignored).
#[derive(Clone, Debug)]
pub struct Selected<P> {
    /// The problem.
    pub problem: P,
    /// The constraint kept, $j$.
    pub constraint: usize,
    /// The multipliers $\lambda_k$ of the others.
    pub loads: Vec<f64>,
}

impl<P: MultiConstrainedProblem> Selected<P> {
    /// The loads with the kept constraint's entry zeroed.
    fn others(&self) -> Vec<f64> {
        let mut l = self.loads.clone();
        l[self.constraint] = 0.0;
        l
    }
}

impl<P: MultiConstrainedProblem> ConstrainedProblem for Selected<P> {
    fn dim(&self) -> usize {
        self.problem.dim()
    }
    fn bounds(&self) -> (&[f64], &[f64]) {
        self.problem.bounds()
    }
    fn eval(&self, x: &[f64]) -> Option<(f64, f64)> {
        let (f, c) = self.problem.eval(x)?;
        let l = self.others();
        let f = f - c.iter().zip(&l).map(|(ck, lk)| lk * ck).sum::<f64>();
        Some((f, c[self.constraint]))
    }
    fn parts(&self, x: &[f64]) -> Option<Parts> {
        let d = self.problem.parts(x)?;
        let l = self.others();
        let j = self.constraint;
        let f = d.f
            - d.values()
                .iter()
                .zip(&l)
                .map(|(ck, lk)| lk * ck)
                .sum::<f64>();
        let grad_f = d.lagrangian_gradient(&l);
        let hess_f = d.lagrangian_hessian(&l);
        let c = d.constraints.into_iter().nth(j)?;
        Some(Parts {
            f,
            c: c.c,
            grad_f,
            grad_c: c.grad,
            hess_f,
            hess_c: c.hess,
        })
    }
}
