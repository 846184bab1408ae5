//! Reference problems, with hand-written derivatives, and the same problems as generic
//! [`Model`](cgmres_testkit::dual::Model)s for the dual-number oracle.

pub mod cartpole;
pub mod chain;
pub mod hexacopter;
pub mod mobile_robot;
pub mod pendubot;
pub mod text;
