//! The one pipeline: from a resolved scene to results in SI units.

pub mod report;
pub mod simulation;
