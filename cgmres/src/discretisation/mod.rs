//! The discretisation: the stage integrators with their exact adjoints, the layout of the
//! unknowns over the stages, and the check that the stage map is stable for the model.

pub(crate) mod integrator;
pub(crate) mod layout;
pub(crate) mod stability;
