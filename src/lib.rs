//! # braidmesh
//!
//! Mechanics of tubular meshes braided from elastic helical fibers, after the envelope
//! model of *Mechanics of tubular meshes formed by elastic helical fibers* (Sections 2–3).
//!
//! Layout, in the order of the model:
//! [`geometry`] (kinematics, Eq. 16) → [`strains`] (Eqs. 19, 24–28) → [`energy`] (W) →
//! [`bspline`], [`quadrature`], [`discretization`] → [`assembly`] (exact derivatives by
//! num-dual) → [`solver`] (bounds, augmented Lagrangian, trust-region Newton) →
//! [`continuation`] (load paths) → [`scene`], [`report`], [`output`] (input and results);
//! [`study`] (accuracy against cost).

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
