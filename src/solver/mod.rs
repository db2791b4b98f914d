//! Generic solvers: they minimize a [`problem::ConstrainedProblem`] and know nothing of braids.

pub mod augmented_lagrangian;
pub mod linalg;
pub mod problem;
pub mod trust_region;

pub use augmented_lagrangian::{
    solve_constrained, solve_fixed_multiplier, Failure, Settings, Solution,
};
pub use problem::{ConstrainedProblem, Derivatives};
