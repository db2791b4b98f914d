//! Dense-free linear algebra at the bottom of the crate: symmetric banded matrices, their
//! LDLᵀ factorization with inertia, and vector helpers ([`banded`]). It knows nothing of
//! braids or of optimization; the solver, the discretization and the path layer build on it.

pub(crate) mod banded;

pub(crate) use banded::{dot, norm};
pub(crate) use banded::{Ldlt, SymBanded};
