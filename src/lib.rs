//! # braidmesh
//!
//! Mechanics of tubular meshes braided from elastic helical fibers, after the envelope
//! model of *Mechanics of tubular meshes formed by elastic helical fibers* (Sections 2–3).
//!
//! Layout, in the order of the model:
//! [`model::geometry`] (kinematics, Eq. 16) → [`model::strains`] (Eqs. 19, 24–28) →
//! [`model::energy`] (W) → [`discretization`] (B-splines, quadrature, unknowns) →
//! [`assembly`] (exact derivatives by num-dual) → [`solver`] (bounds, augmented Lagrangian,
//! trust-region Newton) → [`path`] (load paths) → [`io`] (scenes, output files), [`run`]
//! (simulation, report); [`apps`] (study, sweep, design, metrics).

pub mod apps;
pub mod assembly;
pub mod check;
pub mod discretization;
pub mod error;
pub mod io;
pub mod model;
pub mod path;
pub mod run;
pub mod solver;
pub mod units;

pub use error::{Error, Result};
