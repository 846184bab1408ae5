//! Development-only helpers of the `cgmres` workspace's tests, benchmarks and examples: a
//! forward-mode dual-number oracle ([`dual`]) that turns a model written once, generically, into
//! an exact [`cgmres::Ocp`] independent of hand-written derivatives and of `#[derive(Ocp)]`;
//! shared fixtures ([`fixtures`], [`lq`]); and an allocation counter ([`alloc`]).
#![warn(missing_docs)]
// Index loops read like the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod alloc;
pub mod dual;
pub mod fixtures;
pub mod lq;
