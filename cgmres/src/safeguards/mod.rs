//! What keeps a controller alive when the continuation alone would not: bounded recovery, the
//! state path it follows, and the safety filter on the applied input.

pub(crate) mod path;
pub(crate) mod recovery;
pub(crate) mod safety;
