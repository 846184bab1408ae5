//! The symbolic engine behind `#[derive(Ocp)]`, usable on its own (for example by a model built
//! at run time): an expression DAG that simplifies as it is built ([`ir`]), reverse-mode
//! differentiation ([`diff`]), factoring of sums ([`simplify`]), and the schedule of shared
//! subexpressions ([`schedule`](mod@schedule), with the products' shared pairs of [`pairs`]) as a list of
//! steps that a back end renders (the derive prints Rust) or evaluates ([`schedule::Schedule::eval`]).
//!
//! Every pass preserves values: the property tests build random expressions from every
//! supported function and check derivatives against dual numbers, and factoring and the
//! schedule against the graph's own evaluation.

pub mod diff;
pub mod ir;
pub mod pairs;
pub mod schedule;
pub mod simplify;

pub use diff::gradient;
pub use ir::{Func, Graph, Id, Node, Sym};
pub use schedule::{schedule, schedule_given, Op, Schedule, Step, Value};
pub use simplify::factor;
