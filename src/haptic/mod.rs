//! The adaptive haptic shared steering problem (Izadi & Ghasemi), as specified in
//! `HAPTIC_SPEC.md`: the model, the driver's intent, the scenarios and their metrics. The
//! `haptic_steering` example and the integration tests run the same code.

pub mod intent;
pub mod metrics;
pub mod model;
pub mod plot;
pub mod scenario;
