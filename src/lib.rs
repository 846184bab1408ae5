//! Shared pieces of the examples, benchmarks and integration tests of `cgmres`: the flagship's
//! model and scenarios, reference problems (each also written once, generically, as a
//! [`cgmres_testkit::dual::Model`] for the dual-number oracle), figures and reports.
#![warn(missing_docs)]
// Index loops read like the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod haptic;
pub mod plot;
pub mod problems;
pub mod report;
pub mod stress;
