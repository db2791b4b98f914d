//! Discretization of θ(v) and φ(v): cubic B-splines ([`bspline`]), Gauss–Legendre rules
//! ([`quadrature`]), and the map from coefficients to unknowns with the end conditions
//! ([`unknowns`]), and the chain rule through the basis ([`chain`]).

pub(crate) mod bspline;
pub(crate) mod chain;
pub(crate) mod quadrature;
pub(crate) mod unknowns;

pub(crate) use unknowns::{Discretization, Ends, FieldMap, LockFront, PhiMode, QuadPoint};
