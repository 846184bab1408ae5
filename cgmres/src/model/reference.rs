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

use alloc::vec::Vec;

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

/// A reference given as samples (a planner's trajectory, a recorded manoeuvre): rows of values
/// at increasing times, read at any time by linear interpolation (held at the first and last
/// rows outside them). Keep one in a problem as a field marked `#[ocp(skip)]` and read it in the
/// problem's `signal_fn`, so the solver sees the reference over its whole horizon:
///
/// ```
/// use cgmres::{Ocp, Sampled};
///
/// #[derive(Ocp)]
/// #[ocp(states(p), inputs(v), signals(p_ref), signal_fn = reference_at)]
/// #[ocp(dynamics(p = v), stage_cost = (p - p_ref).powi(2) + 0.1 * v.powi(2))]
/// struct Follow {
///     #[ocp(skip)]
///     path: Sampled,
/// }
///
/// impl Follow {
///     fn reference_at(&self, t: f64, w: &mut [f64]) {
///         self.path.at(t, w);
///     }
/// }
///
/// let path = Sampled::new(vec![0.0, 1.0, 2.0], vec![0.0, 2.0, 2.0], 1).unwrap();
/// let m = Follow { path };
/// let mut w = [0.0];
/// m.signals(0.25, &mut w);
/// assert_eq!(w, [0.5]);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Sampled {
    times: Vec<f64>,
    values: Vec<f64>,
    width: usize,
}

impl Sampled {
    /// Rows of `width` values (`values`, row-major) at `times`, which must be finite and
    /// strictly increasing, with `values.len() == times.len() · width`, at least one row, and
    /// every value finite.
    pub fn new(times: Vec<f64>, values: Vec<f64>, width: usize) -> Result<Self, crate::Error> {
        crate::error::check_len("values", values.len(), times.len() * width)?;
        if times.is_empty() || width == 0 {
            return Err(crate::Error::InvalidSamples(
                "no rows, or rows of no values",
            ));
        }
        if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[1] <= w[0]) {
            return Err(crate::Error::InvalidSamples(
                "the times must be finite and strictly increasing",
            ));
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err(crate::Error::InvalidSamples("a value is NaN or infinite"));
        }
        Ok(Sampled {
            times,
            values,
            width,
        })
    }

    /// The number of values per row.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Writes the reference at `t` into `out` (its first `width` entries): the rows around t
    /// interpolated linearly, the first row before the first time, the last after the last.
    /// A binary search; allocates nothing. A NaN t gives the first row.
    pub fn at(&self, t: f64, out: &mut [f64]) {
        let w = self.width;
        let n = self.times.len();
        // The first row whose time exceeds t.
        let k = self.times.partition_point(|&s| s <= t);
        let row = |i: usize| &self.values[i * w..(i + 1) * w];
        if k == 0 || n == 1 {
            out[..w].copy_from_slice(row(0));
        } else if k == n {
            out[..w].copy_from_slice(row(n - 1));
        } else {
            let (t0, t1) = (self.times[k - 1], self.times[k]);
            let a = (t - t0) / (t1 - t0);
            for ((o, v0), v1) in out[..w].iter_mut().zip(row(k - 1)).zip(row(k)) {
                *o = v0 + a * (v1 - v0);
            }
        }
    }
}
