//! Discretization of θ(v) and φ(v): cubic B-splines ([`bspline`]), Gauss–Legendre rules
//! ([`quadrature`]), and the map from coefficients to unknowns with the end conditions
//! ([`unknowns`]), and the chain rule through the basis ([`chain`]).

pub mod bspline;
pub mod chain;
pub mod quadrature;
pub mod unknowns;

pub use unknowns::{Discretization, Ends, FieldMap, LockFront, PhiMode, QuadPoint};
