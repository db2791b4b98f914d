//! Discretization of θ(v) and φ(v): cubic B-splines ([`bspline`]), Gauss–Legendre rules
//! ([`quadrature`]), and the map from coefficients to unknowns with the end conditions
//! ([`unknowns`]).

pub mod bspline;
pub mod quadrature;
pub mod unknowns;

pub use unknowns::{Discretization, Ends, FieldMap, PhiMode, QuadPoint};
