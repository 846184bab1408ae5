//! Tools on the solver: the closed loop (`sim`), the linearised model and its QP cross-check
//! (`qp`), and models given as text at run time (`runtime`).

#[cfg(feature = "qp")]
pub(crate) mod linearised;
#[cfg(feature = "qp")]
pub mod qp;
#[cfg(feature = "runtime")]
pub mod runtime;
#[cfg(feature = "sim")]
pub mod sim;
