//! Shared pieces of the examples, benchmarks and integration tests of `cgmres`:
//! hand-written reference problems and a forward-mode dual-number adapter that turns a model
//! written once, generically, into an exact [`cgmres::Ocp`] (an oracle independent of both the
//! hand-written derivatives and `#[derive(Ocp)]`).
#![warn(missing_docs)]
// Index loops read like the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod dual;
pub mod haptic;
pub mod plot;
pub mod problems;
pub mod report;
