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
