//! Dense-free linear algebra at the bottom of the crate: symmetric banded matrices, their
//! LDLᵀ factorization with inertia, and vector helpers ([`banded`]). It knows nothing of
//! braids or of optimization; the solver, the discretization and the path layer build on it.

pub mod banded;

pub use banded::{dot, norm, Ldlt, SymBanded};
