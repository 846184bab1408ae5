//! The prediction horizon's length as a function of time.

use crate::error::SettingsError;
use crate::error::{non_negative, positive};
use crate::math;

/// The horizon length T(t): fixed, or growing from zero as `T_f·(1 − e^(−α(t − t0)))`, where t0 is
/// the time the solver was initialised at.
///
/// ```
/// use cgmres::Horizon;
/// let h = Horizon::growing(2.0, 1.0);
/// assert_eq!(h.length(0.0, 0.0), 0.0);
/// assert!((h.length(1.0, 0.0) - 2.0 * (1.0 - (-1.0f64).exp())).abs() < 1e-15);
/// assert_eq!(Horizon::fixed(0.5).length(3.0, 0.0), 0.5);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct Horizon {
    /// T_f: the final (or fixed) length, in seconds (> 0). Default 1.
    pub final_length: f64,
    /// α: the growth rate, in 1/s (≥ 0; 0 means a fixed horizon). Default 0.
    pub rate: f64,
}

/// A fixed horizon of 1 s; in a configuration file a `horizon` table with one key takes the
/// other from here.
impl Default for Horizon {
    fn default() -> Self {
        Horizon::fixed(1.0)
    }
}

impl Horizon {
    /// A fixed horizon of `length` seconds.
    pub fn fixed(length: f64) -> Self {
        Horizon {
            final_length: length,
            rate: 0.0,
        }
    }

    /// A horizon that grows from zero to `final_length` at rate `rate`.
    pub fn growing(final_length: f64, rate: f64) -> Self {
        Horizon { final_length, rate }
    }

    /// The length at time `t`, for a solver initialised at `t0`.
    pub fn length(&self, t: f64, t0: f64) -> f64 {
        if self.rate > 0.0 {
            self.final_length * (1.0 - math::exp(-self.rate * (t - t0))).max(0.0)
        } else {
            self.final_length
        }
    }

    pub(crate) fn validate(&self) -> Result<(), SettingsError> {
        positive("horizon.final_length", self.final_length)?;
        non_negative("horizon.rate", self.rate)
    }
}
