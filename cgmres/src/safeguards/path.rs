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
    /// How far the anchor moved at the last update: the state's motion over a sample (0 where
    /// unknown). A measured state no farther than this from the anchor has not jumped there, and
    /// the update works at it without a path: where the solution lags behind its state, as in a
    /// swing-up converging slowly by design (ζΔt = 0.3), a path would plan for a state short of
    /// the measured one at every update. Measured on the pendubot with recovery on (1e-3, 50
    /// evaluations): it no longer swung up with the path engaging there, and swings up without;
    /// the stress suite's tuned runs all still meet their criteria.
    motion: f64,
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
            motion: 0.0,
        }
    }

    /// The solution is now made for `x`.
    pub(crate) fn anchor_at(&mut self, x: &[f64]) {
        self.motion = if self.anchored {
            distance(x, &self.anchor)
        } else {
            0.0
        };
        self.anchor.copy_from_slice(x);
        self.anchored = x.iter().all(|v| v.is_finite());
    }

    /// The solution was just made for `x` by an initialiser: the path starts afresh there, the
    /// next recovering update trying the whole way.
    pub(crate) fn restart(&mut self, x: &[f64]) {
        self.anchor_at(x);
        self.motion = 0.0;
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

    /// Starts an update at the measured state `x` with solution `u`: where it `recovers`, the
    /// path is known and `x` has jumped from the anchor (farther than the anchor's own last
    /// motion, see `motion`), keeps `u` for a retreat, sets the point, and returns the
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
        // Within the state's own motion over a sample of the anchor, the measured state has not
        // jumped: the path is for a jump (see `motion`).
        if distance(x, &self.anchor) <= self.motion {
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

    /// The fraction of the way the next recovering update tries.
    pub(crate) fn reach(&self) -> f64 {
        self.reach
    }

    /// Sets [`reach`](Self::reach) back to what an update left it at (see `update::relaxing`).
    pub(crate) fn set_reach(&mut self, reach: f64) {
        self.reach = reach;
    }

    /// The point the update works at.
    pub(crate) fn point(&self) -> &[f64] {
        &self.point
    }
}

/// At a path's start, the first step may raise ‖F‖ to this many times the error the solution
/// tracked with before the change (a change within that is taken at once).
const FIRST_LEVEL: f64 = 8.0;

/// The contraction a parameter step aims at: ‖F‖ after the step a tenth of ‖F‖ before it.
const CONTRACTION: f64 = 0.1;

/// The most a parameter step's level grows from one update to the next (doubling: the
/// continuation's contraction is not linear in ‖F‖ far out; measured on a planar quadrotor
/// after a 2 m setpoint step, ρ = 0.007 at ‖F‖ = 3, 0.06 at 29 and 1.4 at 97).
const GROWTH: f64 = 2.0;

/// The most a parameter step's level shrinks from one update to the next.
const SHRINK: f64 = 0.25;

/// The shortest fraction of the remaining way a parameter step takes (so that every path
/// ends).
const SHORTEST_STEP: f64 = 1.0 / 256.0;

/// The parameter path: a changed parameter (a setpoint, a weight, a bound set through
/// `ocp_mut` between updates) followed from the values the solution was made for to the
/// application's, over as many updates as the continuation needs to keep tracking.
///
/// A parameter that jumps makes F jump with it, and the continuation step, one Newton-like step
/// on a linear model of F, is then taken far from where that model holds: a planar quadrotor
/// whose setpoint moved 2 m at once saw ‖F‖ go from 1e-7 to 8e2 and was lost. Along the straight
/// path p(s) = p₀ + s·(p − p₀) the optimal solution moves continuously, as a rate-limited setpoint
/// would move it. Each update works at a point of the path where ‖F‖ is about a level L: F is
/// close to linear in the parameters and the solution's own error at p₀ about the last error
/// after e, so the fraction of the remaining way is (L − e)/‖F(p)‖, ‖F(p)‖ taken at the
/// application's values (one evaluation); where e alone exceeds L the path all but pauses (1/256
/// of the way) while the continuation catches up. After the step the level moves with the
/// contraction ρ = error after / error before the step achieved: a step with ρ ≤ 0.1 raises it to
/// the error before times 0.1/ρ (at most twice that error), one with a larger ρ lowers it by
/// that factor (at most to a quarter), so that steps grow while the continuation contracts F
/// well and shrink where it does not. A path starts at L = 8 times the error the solution
/// tracked with before the change, and a change within that level is taken at once.
#[derive(Debug, Clone)]
pub(crate) struct ParameterPath {
    /// The parameters the solution was made for.
    made: Vec<f64>,
    /// The application's parameters, read at the start of the update.
    target: Vec<f64>,
    /// The parameters this update works at.
    point: Vec<f64>,
    /// Whether `made` holds them (false before an initialiser, or after a solution set from
    /// outside).
    known: bool,
    /// Whether a path is under way (the last update worked short of the target).
    active: bool,
    /// The ‖F‖ a step may start from.
    level: f64,
    /// The error after of the last update (the error the solution tracks with).
    tracking: f64,
    /// The update's predicted next state, where the path measures the error after of an
    /// update that did not (`Settings::measure_error_after` off).
    pub(crate) next: Vec<f64>,
}

impl ParameterPath {
    /// A path for `np` parameters of a model of `nx` states, not yet known.
    pub(crate) fn new(np: usize, nx: usize) -> Self {
        ParameterPath {
            next: vec![0.0; nx],
            made: vec![0.0; np],
            target: vec![0.0; np],
            point: vec![0.0; np],
            known: false,
            active: false,
            level: 0.0,
            tracking: 0.0,
        }
    }

    /// The solution was just made for the parameters `p` (an initialiser).
    pub(crate) fn restart(&mut self, p: impl FnOnce(&mut [f64])) {
        p(&mut self.made);
        self.known = self.made.iter().all(|v| v.is_finite());
        self.active = false;
        self.tracking = 0.0;
    }

    /// The solution was set from outside: the next update takes the parameters as they are.
    pub(crate) fn forget(&mut self) {
        self.known = false;
        self.active = false;
    }

    /// Reads the application's parameters (`p` writes them) at the start of an update. Returns
    /// whether they differ from those the solution was made for (and are known): the update
    /// then follows the path ([`place`](Self::place)).
    pub(crate) fn read(&mut self, p: impl FnOnce(&mut [f64])) -> bool {
        p(&mut self.target);
        if !self.known {
            self.made.copy_from_slice(&self.target);
            self.known = true;
            self.active = false;
            return false;
        }
        if self.made == self.target {
            self.active = false;
            return false;
        }
        true
    }

    /// Places the update's point on the path, given ‖F‖ at the application's parameters
    /// (`error`, NaN or infinite where F could not be evaluated there), and returns the
    /// fraction of the remaining way it lies at (1: the application's parameters).
    pub(crate) fn place(&mut self, error: f64) -> f64 {
        if !self.active {
            self.level = FIRST_LEVEL * self.tracking;
            self.active = true;
        }
        let room = self.level - self.tracking;
        let s = if error <= self.level {
            1.0
        } else if error.is_finite() && room > 0.0 {
            (room / error).clamp(SHORTEST_STEP, 1.0)
        } else {
            SHORTEST_STEP
        };
        for ((p, m), t) in self.point.iter_mut().zip(&self.made).zip(&self.target) {
            *p = if s >= 1.0 { *t } else { m + s * (t - m) };
        }
        s
    }

    /// The point the update works at.
    pub(crate) fn point(&self) -> &[f64] {
        &self.point
    }

    /// The application's parameters.
    pub(crate) fn target(&self) -> &[f64] {
        &self.target
    }

    /// An update succeeded with errors `before` and `after` its step (`after` `None` where not
    /// measured). Where it followed the path, the solution is now made for its point, and the
    /// level moves with the contraction ρ = after/before (see [`ParameterPath`]).
    pub(crate) fn done(&mut self, followed: bool, before: f64, after: Option<f64>) {
        let after = after.unwrap_or(before);
        if followed {
            self.made.copy_from_slice(&self.point);
            let rho = if before > 0.0 { after / before } else { 0.0 };
            // A step that contracted enough took `before` in its stride: the next may go
            // further. One that did not lowers the level (not `before`, which may hold the
            // solution's own error from a step that failed before).
            self.level = if rho <= CONTRACTION {
                before * (CONTRACTION / rho).min(GROWTH)
            } else if rho.is_nan() {
                self.level * SHRINK
            } else {
                before.min(self.level) * (CONTRACTION / rho).max(SHRINK)
            };
            self.active = self.made != self.target;
        }
        if after.is_finite() {
            self.tracking = after;
        }
    }
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    crate::math::sqrt(a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_changed_parameter_is_followed_in_steps_that_grow_while_they_contract() {
        let mut path = ParameterPath::new(2, 1);
        // Unknown: the first update takes the parameters as they are.
        assert!(!path.read(|p| p.copy_from_slice(&[1.0, 0.0])));
        assert!(!path.read(|p| p.copy_from_slice(&[1.0, 0.0])));
        path.done(false, 1e-3, Some(1e-3));
        // A change within 8 times the tracking error is taken at once.
        assert!(path.read(|p| p.copy_from_slice(&[1.0, 1.0])));
        assert_eq!(path.place(5e-3), 1.0);
        assert_eq!(path.point(), &[1.0, 1.0]);
        path.done(true, 5e-3, Some(1e-4));
        assert!(!path.read(|p| p.copy_from_slice(&[1.0, 1.0])));
        path.done(false, 1e-4, Some(1e-4));
        // A larger one: the fraction where ‖F‖ would be 8 times the tracking error (less the
        // solution's own error), ‖F‖ being linear in the parameters.
        assert!(path.read(|p| p.copy_from_slice(&[3.0, 1.0])));
        let s = path.place(0.1);
        assert!((s - 7e-4 / 0.1).abs() < 1e-15);
        assert!((path.point()[0] - (1.0 + 2.0 * s)).abs() < 1e-15);
        assert_eq!(path.target(), &[3.0, 1.0]);
        // It contracted a hundredfold: the level doubles (from ‖F‖ before the step).
        path.done(true, 8e-4, Some(8e-6));
        assert!(path.read(|p| p.copy_from_slice(&[3.0, 1.0])));
        let (made, s) = (path.point()[0], path.place(0.1));
        assert!((s - (1.6e-3 - 8e-6) / 0.1).abs() < 1e-12);
        assert!((path.point()[0] - (made + s * (3.0 - made))).abs() < 1e-15);
        // It made F worse: the level falls to a quarter, and with the solution's own error
        // above it the path all but pauses.
        path.done(true, 1.6e-3, Some(3e-3));
        assert!(path.read(|p| p.copy_from_slice(&[3.0, 1.0])));
        assert_eq!(path.place(0.1), SHORTEST_STEP);
        // A non-finite error at the target: the shortest step.
        path.done(true, 1e-3, Some(1e-6));
        assert!(path.read(|p| p.copy_from_slice(&[3.0, 1.0])));
        assert_eq!(path.place(f64::NAN), SHORTEST_STEP);
        // Within the level: the rest of the way at once, and the path ends there.
        path.done(true, 1e-3, Some(1e-6));
        assert!(path.read(|p| p.copy_from_slice(&[3.0, 1.0])));
        assert_eq!(path.place(1e-3), 1.0);
        path.done(true, 1e-3, Some(1e-6));
        assert!(!path.read(|p| p.copy_from_slice(&[3.0, 1.0])));
        // A solution set from outside: the parameters as they are.
        path.forget();
        assert!(!path.read(|p| p.copy_from_slice(&[5.0, 5.0])));
        // An initialiser's: made for them.
        path.restart(|p| p.copy_from_slice(&[0.0, 0.0]));
        assert!(path.read(|p| p.copy_from_slice(&[5.0, 5.0])));
    }

    #[test]
    fn a_measured_state_within_the_anchors_motion_has_not_jumped() {
        let mut path = StatePath::new(2, 1);
        let u = [0.0];
        path.restart(&[0.0, 0.0]);
        // The prediction moved the anchor by 0.5 at the last update.
        path.anchor_at(&[0.3, 0.4]);
        // Measured within 0.5 of it: no path; beyond: the path.
        assert_eq!(path.begin(&[0.6, 0.4], &u, true), None);
        assert_eq!(path.begin(&[0.3, 1.0], &u, true), Some(1.0));
        // After an initialiser the motion is unknown: any distance is a jump.
        path.restart(&[0.0, 0.0]);
        assert_eq!(path.begin(&[0.0, 1e-9], &u, true), Some(1.0));
    }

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
