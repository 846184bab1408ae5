//! The model contract: what a problem gives the solver (`Ocp`, `QuadraticModel`), its
//! inequalities and the methods that bound them, and the references a signal can follow.

pub(crate) mod inequality;
pub(crate) mod ocp;
pub(crate) mod reference;
