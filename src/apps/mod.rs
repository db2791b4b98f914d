//! Applications built on the one pipeline ([`crate::run`](mod@crate::run)): parameter [`sweep`]s, the plateau [`design`] search, and the accuracy [`study`].

pub mod design;
pub mod spec;
pub mod study;
pub mod sweep;
