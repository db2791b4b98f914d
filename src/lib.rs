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

pub mod assembly;
pub mod bspline;
pub mod check;
pub mod continuation;
pub mod design;
pub mod discretization;
pub mod energy;
pub mod error;
pub mod geometry;
pub mod helix;
pub mod input_errors;
pub mod linalg;
pub mod locking;
pub mod metrics;
pub mod output;
pub mod quadrature;
pub mod reach;
pub mod report;
pub mod scene;
pub mod sensitivity;
pub mod simulation;
pub mod snap;
pub mod solver;
pub mod strains;
pub mod study;
pub mod sweep;
pub mod units;

pub use error::{Error, Result};
