//! What the solver needs of a problem, and nothing about braids.
//!
//! $\min_x f(x)$ subject to $c(x) = c_\star$ and $l \le x \le u$, where the problem supplies
//! values, gradients, and the Hessian of the Lagrangian part $\nabla^2 f - \nu\nabla^2 c$
//! as a banded matrix.

use crate::solver::linalg::SymBanded;

/// Values and derivatives at a point.
#[derive(Clone, Debug)]
pub struct Derivatives {
    pub f: f64,
    pub c: f64,
    pub grad_f: Vec<f64>,
    pub grad_c: Vec<f64>,
    /// $\nabla^2 f - \nu \nabla^2 c$ for the requested $\nu$.
    pub hess: SymBanded,
}

/// A smooth bound-constrained problem with one equality constraint.
pub trait ConstrainedProblem {
    /// Number of unknowns.
    fn dim(&self) -> usize;
    /// Lower and upper bounds (±∞ where unbounded).
    fn bounds(&self) -> (&[f64], &[f64]);
    /// $(f(x), c(x))$, or `None` where $x$ is outside the domain (the solver rejects it).
    fn eval(&self, x: &[f64]) -> Option<(f64, f64)>;
    /// Values, gradients and $\nabla^2 f - \nu\nabla^2 c$; `None` outside the domain.
    fn derivatives(&self, x: &[f64], nu: f64) -> Option<Derivatives>;
}
