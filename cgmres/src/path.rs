//! The state path of recovery: from the state the solution was made for to the measured one.
//!
//! A solution tracks the state it was made for: the last update's prediction of the next state
//! (or the initialiser's state, or, after an update that failed past its recovery, the state
//! recovery worked at). A disturbance, a fault or a mismatched plant can put the measured state
//! far from it, and Newton from that solution at the measured state can then stall or run to a
//! wrong root (the pushed cart-pole with dummy-input bounds: ‖F‖ 236 → 232 within a budget of 50
//! evaluations, and dense Newton to ‖F‖ = 188 in 48 iterations, with the force at the wrong
//! bound). Along the straight path x(s) = anchor + s·(x − anchor) the solution moves smoothly
//! (there, from s = 0 to 1 in thirds, each Newton in five iterations). So where the update
//! recovers and Newton at the point it tried does not at least halve ‖F‖, the point retreats
//! toward the anchor (a quarter of the way it tried), from the solution as it was; where it
//! succeeds the next update tries twice as far. At the measured state itself it retreats only
//! where the solution was at most half as far from optimal at the anchor: after a changed
//! parameter (a setpoint step) it is as far there, the state's jump is not what Newton could
//! not cross, and Newton's progress at the measured state is kept (on the stress suite, of the
//! setpoint and waypoint runs only the semi-smooth hexacopter in single shooting then follows a
//! path, for 25 samples). The update then works at that point: the plan
//! is made for a state between the one it could follow and the measured one, and a few updates
//! later for the measured one.

use alloc::{vec, vec::Vec};

/// Where a recovering update has halved ‖F‖ at its point (or reached the recovery's goal), the
/// point is kept; otherwise it retreats. (On the stress suite with a budget of 50 evaluations
/// for every problem, 114 of 117 runs meet every criterion with these constants; with
/// PROGRESS = 0.3, 111; with RETREAT = 0.5, 106: the pushed cart-pole's Newton from the
/// anchor's solution fails at half the way, as dense Newton does in halves and not in thirds.)
const PROGRESS: f64 = 0.5;

/// How far a failed point retreats: to this fraction of the way it tried.
const RETREAT: f64 = 0.25;

/// The shortest fraction of the way a point tries (then it stays there).
const SHORTEST: f64 = 1.0 / 64.0;

/// The path's state, kept between updates.
#[derive(Debug, Clone)]
pub(crate) struct StatePath {
    /// The state the solution was made for.
    anchor: Vec<f64>,
    /// Whether `anchor` holds it (false after a solution set from outside).
    anchored: bool,
    /// The fraction of the way to the measured state the next recovering update tries.
    reach: f64,
    /// The point this update works at.
    point: Vec<f64>,
    /// U before the update's recovery at a point, for a retreat.
    saved: Vec<f64>,
}

impl StatePath {
    /// A path for `nx` states and `dim` unknowns, not yet anchored.
    pub(crate) fn new(nx: usize, dim: usize) -> Self {
        StatePath {
            anchor: vec![0.0; nx],
            anchored: false,
            reach: 1.0,
            point: vec![0.0; nx],
            saved: vec![0.0; dim],
        }
    }

    /// The solution is now made for `x`.
    pub(crate) fn anchor_at(&mut self, x: &[f64]) {
        self.anchor.copy_from_slice(x);
        self.anchored = x.iter().all(|v| v.is_finite());
    }

    /// The solution was just made for `x` by an initialiser: the path starts afresh there, the
    /// next recovering update trying the whole way.
    pub(crate) fn restart(&mut self, x: &[f64]) {
        self.anchor_at(x);
        self.reach = 1.0;
    }

    /// Recovery has made the solution for the state it worked at: the path's point where it
    /// followed the path (`fraction`), the measured state `x` otherwise. Until an update's
    /// prediction moves it on, the anchor is that state (an update that fails after its
    /// recovery, or runs again relaxed, leaves the solution made for it, not for the anchor
    /// before).
    pub(crate) fn settle(&mut self, fraction: Option<f64>, x: &[f64]) {
        let at = if fraction.is_some() {
            &self.point[..]
        } else {
            x
        };
        self.anchor.copy_from_slice(at);
        self.anchored = self.anchor.iter().all(|v| v.is_finite());
    }

    /// The solution was set from outside: no state is known for it.
    pub(crate) fn forget(&mut self) {
        self.anchored = false;
        self.reach = 1.0;
    }

    /// Starts an update at the measured state `x` with solution `u`: where it `recovers` and the
    /// path is known and not empty, keeps `u` for a retreat, sets the point, and returns the
    /// fraction of the way it lies at (1: the measured state itself). `None` where the update
    /// works at `x` as it is. An update that does not recover tries the whole way next time.
    pub(crate) fn begin(&mut self, x: &[f64], u: &[f64], recovers: bool) -> Option<f64> {
        if !recovers {
            self.idle();
            return None;
        }
        if !self.anchored || self.anchor == x {
            return None;
        }
        self.saved.copy_from_slice(u);
        self.place(x);
        Some(self.reach)
    }

    /// An update that does not recover: the next one that does tries the whole way.
    pub(crate) fn idle(&mut self) {
        self.reach = 1.0;
    }

    /// Where an update works: the path's point where recovery followed the path (`fraction`
    /// from [`begin`](Self::begin) or [`judge`](Self::judge)), the measured state `x` otherwise.
    pub(crate) fn state<'a>(&'a self, fraction: Option<f64>, x: &'a [f64]) -> &'a [f64] {
        if fraction.is_some() {
            &self.point
        } else {
            x
        }
    }

    /// The point at `reach` of the way to `x` (exactly `x` for the whole way).
    fn place(&mut self, x: &[f64]) {
        let s = self.reach;
        for ((p, a), xi) in self.point.iter_mut().zip(&self.anchor).zip(x) {
            *p = if s >= 1.0 { *xi } else { a + s * (xi - a) };
        }
    }

    /// Judges the recovery at the point: ‖F‖ went from `start` to `end`, the recovery's goal
    /// being `goal`. Kept: the next update tries twice as far (returns `None`). Failed at the
    /// measured state itself: `at_anchor(anchor, u)` gives ‖F‖ at the anchor for U as it was
    /// (one evaluation); unless that is at most half of `start`, the state's jump is not what
    /// Newton could not cross (a changed parameter, a solution that had lost track before), and
    /// Newton's progress at the measured state is kept (`None`). Otherwise, or failed at a point
    /// short of it: `u` is restored, the point retreats, and the fraction it now lies at is
    /// returned (the caller evaluates F there).
    pub(crate) fn judge(
        &mut self,
        x: &[f64],
        (start, end, goal): (f64, f64, f64),
        u: &mut [f64],
        at_anchor: impl FnOnce(&[f64], &[f64]) -> Option<f64>,
    ) -> Option<f64> {
        if end <= goal || end <= PROGRESS * start {
            self.reach = (2.0 * self.reach).min(1.0);
            return None;
        }
        if self.reach <= SHORTEST {
            // As near the anchor as it goes: keep what Newton found there.
            return None;
        }
        if self.reach >= 1.0
            && !at_anchor(&self.anchor, &self.saved).is_some_and(|e| e <= PROGRESS * start)
        {
            return None;
        }
        u.copy_from_slice(&self.saved);
        self.reach = (RETREAT * self.reach).max(SHORTEST);
        self.place(x);
        Some(self.reach)
    }

    /// The point the update works at.
    pub(crate) fn point(&self) -> &[f64] {
        &self.point
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_point_retreats_and_a_kept_one_goes_further() {
        let mut path = StatePath::new(2, 3);
        let x = [4.0, -8.0];
        let mut u = [1.0, 2.0, 3.0];
        // ‖F‖ at the anchor for U as it was: small (a jump of the state) or not (a changed
        // parameter).
        let near = |_: &[f64], _: &[f64]| Some(0.0);
        let far = |_: &[f64], _: &[f64]| Some(6.0);
        // Not anchored, or not recovering: the measured state as it is.
        assert_eq!(path.begin(&x, &u, true), None);
        path.anchor_at(&[0.0, 0.0]);
        assert_eq!(path.begin(&x, &u, false), None);
        assert_eq!(path.begin(&[0.0, 0.0], &u, true), None);
        // The whole way first; where U was no nearer optimal at the anchor, Newton's progress
        // at the measured state is kept.
        assert_eq!(path.begin(&x, &u, true), Some(1.0));
        assert_eq!(path.point(), &x);
        u[0] = 9.0;
        assert_eq!(path.judge(&x, (10.0, 6.0, 1e-3), &mut u, far), None);
        assert_eq!(u[0], 9.0);
        // Where it was, a quarter of the way after a failure, from U as it was.
        u[0] = 1.0;
        assert_eq!(path.begin(&x, &u, true), Some(1.0));
        u[0] = 9.0;
        assert_eq!(path.judge(&x, (10.0, 6.0, 1e-3), &mut u, near), Some(0.25));
        assert_eq!(u, [1.0, 2.0, 3.0]);
        assert_eq!(path.point(), &[1.0, -2.0]);
        // Halved: kept, and the next update tries twice as far.
        assert_eq!(path.judge(&x, (10.0, 5.0, 1e-3), &mut u, near), None);
        assert_eq!(path.begin(&x, &u, true), Some(0.5));
        assert_eq!(path.point(), &[2.0, -4.0]);
        // Down to the shortest, where the point stays.
        for _ in 0..4 {
            path.judge(&x, (1.0, 1.0, 1e-3), &mut u, near);
        }
        assert_eq!(path.begin(&x, &u, true), Some(SHORTEST));
        assert_eq!(path.judge(&x, (1.0, 1.0, 1e-3), &mut u, near), None);
        // Settled where recovery worked (a quarter of the way, a failed update after it): the
        // next path starts there.
        path.restart(&[0.0, 0.0]);
        assert_eq!(path.begin(&x, &u, true), Some(1.0));
        assert_eq!(path.judge(&x, (10.0, 6.0, 1e-3), &mut u, near), Some(0.25));
        path.judge(&x, (10.0, 5.0, 1e-3), &mut u, near);
        path.settle(Some(0.25), &x);
        assert_eq!(path.begin(&[5.0, -10.0], &u, true), Some(0.5));
        assert_eq!(path.point(), &[3.0, -6.0]);
        path.settle(None, &x);
        assert_eq!(path.begin(&x, &u, true), None);
        // An initialiser's solution starts the path afresh: anchored where it was made, the
        // whole way next.
        path.restart(&[0.0, 0.0]);
        assert_eq!(path.begin(&x, &u, true), Some(1.0));
        assert_eq!(path.point(), &x);
        for _ in 0..4 {
            path.judge(&x, (1.0, 1.0, 1e-3), &mut u, near);
        }
        // An update that does not recover resets the reach; a solution from outside, the anchor.
        path.begin(&x, &u, false);
        assert_eq!(path.begin(&x, &u, true), Some(1.0));
        path.forget();
        assert_eq!(path.begin(&x, &u, true), None);
        // A non-finite anchor is none.
        path.anchor_at(&[f64::NAN, 0.0]);
        assert_eq!(path.begin(&x, &u, true), None);
    }
}
