//! The continuum model of the paper, §2: kinematics of the envelope ([`geometry`], Eq. 16),
//! rod strains ([`strains`], Eqs. 19, 24–28), energy densities ([`energy`]) and the closed
//! forms of the uniform helix ([`helix`]). Everything is written once, generic over
//! num-dual's `DualNum<f64>`.

pub(crate) mod energy;
pub(crate) mod geometry;
pub(crate) mod helix;
pub(crate) mod registry;
pub(crate) mod strains;
