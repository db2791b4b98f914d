//! Generic solvers: they minimize a [`problem::ConstrainedProblem`] and know nothing of braids.
//!
//! - [`trust_region`]: projected trust-region Newton on a box, as an argmin solver, with
//!   per-iteration key-value pairs for argmin's observers ([`StderrTrace`] prints them);
//! - [`augmented_lagrangian`]: settings, statuses, the inner bound-constrained
//!   minimization, and one equality constraint ([`Solution`], [`Status`]) as the one loop
//!   with $m = 1$;
//! - [`equalities`]: the one augmented-Lagrangian loop, $m \ge 1$ equality constraints
//!   (targets or loads) with one multiplier each;
//! - [`memo`]: memoization of the last evaluation and assembly of any problem ([`Memo`]);
//! - [`kkt`]: the one bordered linear solver (banded $K$, borders, dense corner; Schur
//!   solve with a dense fallback, inertia, null vector);
//! - [`active_set`]: the one rule for "is this unknown at a bound";
//! - [`linalg`]: symmetric banded matrices and LDLᵀ.

pub mod active_set;
pub mod augmented_lagrangian;
pub mod equalities;
pub mod kkt;
pub mod linalg;
pub mod memo;
pub mod problem;
pub mod trust_region;

pub use augmented_lagrangian::{
    minimize_bounded, solve_constrained, solve_constrained_observed, solve_fixed_multiplier,
    solve_fixed_multiplier_observed, Minimum, Settings, Solution, Status, TrObservers,
};
pub use equalities::{solve_equalities_observed, Equality, MultiSolution};
pub use memo::Memo;
pub use problem::{
    ConstrainedProblem, ConstraintParts, Derivatives, MultiConstrainedProblem, MultiParts,
    OneConstraint, Parts, Selected,
};
pub use trust_region::StderrTrace;
