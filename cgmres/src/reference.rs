//! Run-time references: shaping a value the application changes between updates.
//!
//! A problem's fields are values the application may set between updates through
//! [`Solver::ocp_mut`](crate::Solver::ocp_mut) (a setpoint, a weight, a mode); its signals are
//! functions of time the solver samples over the horizon ([`Ocp::signals`](crate::Ocp::signals):
//! a reference trajectory known in advance). C/GMRES tracks the solution of a problem that
//! changes continuously: a field that jumps makes F jump with it, and for the updates that follow
//! the solution is far from optimal (bounds by dummy inputs hold only approximately, a barrier's
//! prediction may leave its domain). Change a field through a [`RateLimited`] value, or write the
//! change as a signal that ramps, and F stays bounded through it.

/// A value that follows its target at a bounded rate.
///
/// ```
/// use cgmres::RateLimited;
/// let mut setpoint = RateLimited::new(0.0, 2.0); // at most 2 units per second
/// assert_eq!(setpoint.step(1.0, 0.1), 0.2);
/// assert_eq!(setpoint.step(1.0, 0.1), 0.4);
/// assert_eq!(setpoint.step(0.3, 0.1), 0.3); // within reach: there at once
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimited {
    value: f64,
    rate: f64,
}

impl RateLimited {
    /// Starts at `value`, moving at most `rate` (> 0, per unit of time) toward each target.
    pub fn new(value: f64, rate: f64) -> Self {
        RateLimited { value, rate }
    }

    /// The current value.
    pub fn value(&self) -> f64 {
        self.value
    }

    /// Moves toward `target` by at most `rate·dt` and returns the new value. A non-finite target
    /// or time step leaves the value where it is.
    pub fn step(&mut self, target: f64, dt: f64) -> f64 {
        let reach = self.rate * dt;
        if target.is_finite() && reach.is_finite() {
            self.value += (target - self.value).clamp(-reach.abs(), reach.abs());
        }
        self.value
    }
}
