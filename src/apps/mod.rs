//! Applications built on the one pipeline ([`crate::run`](mod@crate::run)): parameter [`sweep`]s, the plateau [`design`] search, and the accuracy [`study`].

pub(crate) mod design;
pub(crate) mod spec;
// The accuracy study is a command of the command line only.
#[cfg(feature = "cli")]
pub(crate) mod study;
pub(crate) mod sweep;
