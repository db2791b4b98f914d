//! Applications built on the one pipeline ([`crate::run`]): plateau [`metrics`], parameter
//! [`sweep`]s, the plateau [`design`] search, and the accuracy [`study`].

pub mod design;
pub mod metrics;
pub mod study;
pub mod sweep;
