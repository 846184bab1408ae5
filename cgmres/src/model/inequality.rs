//! Inequalities: how each is declared ([`Inequality`], [`Method`]) and the terms each method
//! adds to the residual: a cost term (the log barrier, the relaxed log barrier, the exterior
//! penalty), the dummy-input equality ψ(z) + s² = 0, or the semi-smooth Fischer–Burmeister
//! condition on a multiplier; grouped by method into the rows the NLP's stage loop reads
//! ([`Rows`]).

use alloc::vec::Vec;

use crate::math;

/// How an inequality is imposed.
///
/// The method's kind is fixed when the solver is built (it decides the number of unknowns); its
/// weight may change between updates.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Method {
    /// Ohtsuka's dummy-input (slack) method: a dummy input `s` and a multiplier `μ` are added per
    /// inequality, with `ψ(z) + s² = 0` as an equality (ψ ≤ 0 is the feasible set, see
    /// [`Inequality`]) and the linear penalty `−weight·s` in the stage cost, which keeps `s` away
    /// from zero. The bound holds where the optimality conditions do (F = 0): while C/GMRES
    /// tracks a sudden change, the inputs may leave the box by as much as ‖F‖ allows. Every
    /// update (and every recovery step) keeps positive `s` and `μ` positive, cutting a step's
    /// component that would take one below 0.5 % of its value: through zero they reach the
    /// mirror roots s < 0, μ < 0 of F, where the bound attracts the input instead of holding it.
    Dummy {
        /// The dummy penalty r (> 0).
        weight: f64,
    },
    /// A log barrier `−weight·[ln(z − lower) + ln(upper − z)]` (finite bounds only) added to the
    /// stage cost, with no extra unknowns. A prediction that leaves the barrier's domain is an
    /// error naming the stage.
    Barrier {
        /// The barrier weight ε (> 0).
        weight: f64,
    },
    /// The relaxed log barrier: the log barrier where each slack d (z − lower, upper − z) is
    /// above `delta`, and below it the quadratic that continues it with the same value, slope
    /// and curvature, `weight·(½[((d − 2δ)/δ)² − 1] − ln δ)`. Defined for every z (C²), so a
    /// prediction can never leave its domain; the bound holds only approximately (the cost
    /// rises steeply past it). No extra unknowns.
    RelaxedBarrier {
        /// The barrier weight ε (> 0).
        weight: f64,
        /// The slack δ (> 0) below which the barrier is quadratic.
        delta: f64,
    },
    /// A soft constraint: the exterior penalty `½·weight·v²` on the violation v (how far z is
    /// below `lower` or above `upper`), zero where the constraint holds. For constraints the
    /// plant may have to break; no extra unknowns.
    Penalty {
        /// The penalty weight ρ (> 0).
        weight: f64,
    },
    /// The semi-smooth Fischer–Burmeister method, for an inequality with exactly one finite
    /// bound: a multiplier ν is added (the term −ν·g in the stage cost, with g = z − lower or
    /// upper − z the constraint's slack), and its condition is the smoothed complementarity
    /// `ν + g − √(ν² + g² + ε) = 0`, which holds where ν > 0, g > 0 and 2νg = ε. Unlike the
    /// barrier it needs no feasible start, and unlike the dummy method no dummy input.
    SemiSmooth {
        /// The smoothing ε (> 0).
        weight: f64,
    },
}

impl Method {
    /// The dummy penalty, barrier weight, penalty weight or smoothing.
    pub fn weight(&self) -> f64 {
        match *self {
            Method::Dummy { weight }
            | Method::Barrier { weight }
            | Method::RelaxedBarrier { weight, .. }
            | Method::Penalty { weight }
            | Method::SemiSmooth { weight } => weight,
        }
    }

    /// Whether the method adds a term to the stage cost and no unknowns (the barriers and the
    /// penalty).
    pub fn is_cost(&self) -> bool {
        matches!(
            self,
            Method::Barrier { .. } | Method::RelaxedBarrier { .. } | Method::Penalty { .. }
        )
    }

    /// Whether this is the semi-smooth Fischer–Burmeister method.
    pub fn is_semismooth(&self) -> bool {
        matches!(self, Method::SemiSmooth { .. })
    }

    /// Whether this is the dummy-input method.
    pub fn is_dummy(&self) -> bool {
        matches!(self, Method::Dummy { .. })
    }
}

/// One inequality `lower ≤ z(t, x, u, w) ≤ upper` on a scalar function z, with its method.
///
/// One bound may be infinite. For the dummy method the equality is
/// `(z − lower)(z − upper) + s² = 0` for a box, `lower − z + s² = 0` for a lower bound only and
/// `z − upper + s² = 0` for an upper bound only. The semi-smooth method takes one finite bound.
///
/// ```
/// use cgmres::{Inequality, Method};
/// let box_bound = Inequality::new(-15.0, 15.0, Method::Dummy { weight: 0.1 });
/// assert!(box_bound.validate().is_ok());
/// let positive = Inequality::at_least(0.0, Method::Barrier { weight: 1e-6 });
/// assert!(positive.validate().is_ok());
/// assert!(Inequality::new(1.0, -1.0, Method::Barrier { weight: 1.0 }).validate().is_err());
/// let outside = Inequality::at_least(0.25, Method::SemiSmooth { weight: 0.01 });
/// assert!(outside.validate().is_ok());
/// // The semi-smooth method pairs one multiplier with one bound.
/// assert!(Inequality::new(-1.0, 1.0, Method::SemiSmooth { weight: 0.01 }).validate().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Inequality {
    /// The lower bound (may be −∞).
    pub lower: f64,
    /// The upper bound (may be +∞).
    pub upper: f64,
    /// How the inequality is imposed.
    pub method: Method,
}

impl Inequality {
    /// `lower ≤ z ≤ upper`.
    pub fn new(lower: f64, upper: f64, method: Method) -> Self {
        Inequality {
            lower,
            upper,
            method,
        }
    }

    /// `z ≥ lower`.
    pub fn at_least(lower: f64, method: Method) -> Self {
        Self::new(lower, f64::INFINITY, method)
    }

    /// `z ≤ upper`.
    pub fn at_most(upper: f64, method: Method) -> Self {
        Self::new(f64::NEG_INFINITY, upper, method)
    }

    /// Checks the bounds and the weight; the solver calls this at every update.
    pub fn validate(&self) -> Result<(), &'static str> {
        let w = self.method.weight();
        if !(w.is_finite() && w > 0.0) {
            return Err("the weight must be finite and > 0");
        }
        if self.lower.is_nan() || self.upper.is_nan() {
            return Err("a bound is NaN");
        }
        if self.lower == f64::INFINITY || self.upper == f64::NEG_INFINITY {
            return Err("a bound is infinite on the wrong side");
        }
        if self.lower.is_infinite() && self.upper.is_infinite() {
            return Err("at least one bound must be finite");
        }
        if self.lower >= self.upper {
            return Err("the lower bound must be below the upper bound");
        }
        if self.method.is_semismooth() && self.lower.is_finite() && self.upper.is_finite() {
            return Err("the semi-smooth method takes one bound: write a box as two inequalities");
        }
        if let Method::RelaxedBarrier { delta, .. } = self.method {
            if !(delta.is_finite() && delta > 0.0) {
                return Err("the relaxed barrier's delta must be finite and > 0");
            }
        }
        Ok(())
    }
}

/// The stage inequalities each kind of method imposes, by index (ascending), where the model
/// fixes its methods at compile time: the derive's declaration (`Ocp::STAGE_METHODS`), with
/// which the stage loop's indices into z are constants. A solver checks it against
/// [`Ocp::inequality`](crate::Ocp::inequality) when it is built.
#[doc(hidden)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StageMethods {
    /// The cost-term inequalities (barrier, relaxed barrier, penalty).
    pub costs: &'static [usize],
    /// The dummy-input inequalities, in the order of their unknowns.
    pub dummies: &'static [usize],
    /// The semi-smooth inequalities, in the order of their multipliers.
    pub semismooth: &'static [usize],
}

impl StageMethods {
    /// The role inequality `j` has here, or `None` if it is in no list.
    pub(crate) fn role(&self, j: usize) -> Option<Role> {
        let at = |list: &[usize]| list.iter().position(|&i| i == j);
        match (at(self.costs), at(self.dummies), at(self.semismooth)) {
            (Some(_), None, None) => Some(Role::Cost),
            (None, Some(k), None) => Some(Role::Dummy(k)),
            (None, None, Some(k)) => Some(Role::SemiSmooth(k)),
            _ => None,
        }
    }

    /// The first inequality of `roles` whose role differs from this declaration's, else the
    /// last one if the declaration lists more than `roles` has; `None` where they agree.
    pub(crate) fn mismatch(&self, roles: &[Role]) -> Option<usize> {
        let listed = self.costs.len() + self.dummies.len() + self.semismooth.len();
        (0..roles.len())
            .find(|&j| self.role(j) != Some(roles[j]))
            .or((listed != roles.len()).then(|| roles.len().saturating_sub(1)))
    }
}

/// How one inequality enters the residual, with its index among its method's unknowns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Role {
    /// A term in the stage cost (barrier, relaxed barrier, penalty); no unknowns.
    Cost,
    /// The k-th dummy input and dummy multiplier.
    Dummy(usize),
    /// The k-th semi-smooth multiplier.
    SemiSmooth(usize),
}

/// The inequalities as the stage loop reads them: grouped by method, each with its bounds in a
/// branch-free form (read again at every refresh), and the indices of each group's inequalities
/// ([`indices`](Rows::indices)).
#[derive(Debug, Clone, Default)]
pub(crate) struct Rows {
    /// The indices of the cost-term inequalities.
    cost_index: Vec<usize>,
    /// The indices of the dummy-input inequalities, in the order of their unknowns.
    dummy_index: Vec<usize>,
    /// The indices of the semi-smooth inequalities, in the order of their multipliers.
    semismooth_index: Vec<usize>,
    /// The dummy-input inequalities' rows (row k is the k-th dummy's).
    pub(crate) dummies: Vec<DummyRow>,
    /// The semi-smooth inequalities' rows, likewise.
    pub(crate) semismooth: Vec<SemiSmoothRow>,
}

/// A dummy-input inequality's rows, of weight `r` (the k-th dummy's is `Rows::dummies[k]`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct DummyRow {
    psi: Psi,
    r: f64,
}

impl DummyRow {
    /// The rows `(2μs − r, ψ(z) + s²)` of F at (z, s, μ), and μ·ψ'(z), the weight of z's
    /// gradient in H.
    #[inline(always)]
    pub(crate) fn terms(&self, z: f64, s: f64, mu: f64) -> (f64, f64, f64) {
        (
            2.0 * mu * s - self.r,
            self.psi.value(z) + s * s,
            self.weight(z, mu),
        )
    }

    /// ψ'(z).
    #[inline(always)]
    pub(crate) fn slope(&self, z: f64) -> f64 {
        self.psi.slope(z)
    }

    /// μ·ψ'(z), the third of [`terms`](Self::terms) alone.
    #[inline(always)]
    pub(crate) fn weight(&self, z: f64, mu: f64) -> f64 {
        mu * self.psi.slope(z)
    }

    /// (s, μ) in closed form: one Newton step from (s₀, μ₀) on the rows offset by
    /// `[e_s | e_ψ]`, linear in z (see `Trajectory::Offset`).
    #[inline(always)]
    pub(crate) fn closed_form(&self, z: f64, s0: f64, m0: f64, e_s: f64, e_psi: f64) -> (f64, f64) {
        // One division for both rows (their Jacobian's pivot is 2s₀ in each).
        let inv = 0.5 / s0;
        let s = s0 + (e_psi - self.psi.value(z) - s0 * s0) * inv;
        let mu = m0 + (e_s + self.r - 2.0 * m0 * s) * inv;
        (s, mu)
    }
}

/// A semi-smooth inequality's row, of smoothing `eps` (the k-th one's is
/// `Rows::semismooth[k]`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SemiSmoothRow {
    slack: Slack,
    eps: f64,
}

impl SemiSmoothRow {
    /// The row `ν + g − √(ν² + g² + ε)` of F at (z, ν), and −ν·g'(z), the weight of z's
    /// gradient in H.
    #[inline(always)]
    pub(crate) fn terms(&self, z: f64, nu: f64) -> (f64, f64) {
        let (g, dg) = self.slack.at(z);
        (fischer_burmeister(nu, g, self.eps), -nu * dg)
    }
}

impl Rows {
    /// Reads the bounds and weights, in place: after the first reading the rows have their
    /// capacity, so a refresh allocates nothing.
    pub(crate) fn read(&mut self, specs: &[Inequality], roles: &[Role]) {
        self.cost_index.clear();
        self.dummy_index.clear();
        self.semismooth_index.clear();
        self.dummies.clear();
        self.semismooth.clear();
        for (j, (spec, role)) in specs.iter().zip(roles).enumerate() {
            let weight = spec.method.weight();
            match *role {
                Role::Cost => self.cost_index.push(j),
                Role::Dummy(k) => {
                    debug_assert_eq!(k, self.dummies.len());
                    self.dummy_index.push(j);
                    self.dummies.push(DummyRow {
                        psi: Psi::of(spec),
                        r: weight,
                    })
                }
                Role::SemiSmooth(k) => {
                    debug_assert_eq!(k, self.semismooth.len());
                    self.semismooth_index.push(j);
                    self.semismooth.push(SemiSmoothRow {
                        slack: Slack::of(spec),
                        eps: weight,
                    })
                }
            }
        }
    }

    /// The indices of the cost-term, the dummy-input and the semi-smooth inequalities: the
    /// model's declared constants where it declares them (`declared`, its
    /// `Ocp::STAGE_METHODS`, checked equal to these when the solver was built), so that the
    /// stage loop's indices into z fold and z can live in registers; else the ones read.
    #[inline(always)]
    pub(crate) fn indices(&self, declared: Option<StageMethods>) -> (&[usize], &[usize], &[usize]) {
        match declared {
            Some(m) => (m.costs, m.dummies, m.semismooth),
            None => (&self.cost_index, &self.dummy_index, &self.semismooth_index),
        }
    }
}

/// The slacks of an inequality's finite bounds: `z − lower` and `upper − z`, `None` for an
/// infinite one.
#[inline(always)]
pub(crate) fn slacks(spec: &Inequality, z: f64) -> [Option<f64>; 2] {
    [
        spec.lower.is_finite().then_some(z - spec.lower),
        spec.upper.is_finite().then_some(spec.upper - z),
    ]
}

/// A cost-term inequality's term in the stage cost at z, or `None` outside a log barrier's
/// domain. Per finite bound with slack d: the log barrier `−ε·ln d`; the relaxed barrier, that
/// for d > δ and `ε·(½[((d − 2δ)/δ)² − 1] − ln δ)` below; the penalty `½ρ·min(d, 0)²`.
pub(crate) fn cost(spec: &Inequality, z: f64) -> Option<f64> {
    let mut total = 0.0;
    for d in slacks(spec, z).into_iter().flatten() {
        total += match spec.method {
            Method::Barrier { weight } => {
                if d.is_nan() || d <= 0.0 {
                    return None;
                }
                -weight * math::ln(d)
            }
            Method::RelaxedBarrier { weight, delta } => {
                if d > delta {
                    -weight * math::ln(d)
                } else {
                    let r = (d - 2.0 * delta) / delta;
                    weight * (0.5 * (r * r - 1.0) - math::ln(delta))
                }
            }
            Method::Penalty { weight } => 0.5 * weight * d.min(0.0) * d.min(0.0),
            _ => 0.0,
        };
    }
    Some(total)
}

/// Whether z is inside the domain of the inequality's cost term (always, but for the log
/// barrier).
#[inline(always)]
pub(crate) fn inside(spec: &Inequality, z: f64) -> bool {
    match spec.method {
        Method::Barrier { .. } => slacks(spec, z).into_iter().flatten().all(|d| d > 0.0),
        _ => true,
    }
}

/// d(cost)/dz, for z inside the domain: each bound's term's slope in its slack d, times
/// dd/dz = ±1.
#[inline(always)]
pub(crate) fn cost_slope(spec: &Inequality, z: f64) -> f64 {
    let slope = |d: f64| match spec.method {
        Method::Barrier { weight } => -weight / d,
        Method::RelaxedBarrier { weight, delta } => {
            if d > delta {
                -weight / d
            } else {
                weight * (d - 2.0 * delta) / (delta * delta)
            }
        }
        Method::Penalty { weight } => weight * d.min(0.0),
        _ => 0.0,
    };
    let [lo, hi] = slacks(spec, z);
    lo.map_or(0.0, slope) - hi.map_or(0.0, slope)
}

/// d²(cost)/dz², for z inside the domain: the sum of each bound's term's curvature in its slack.
#[cfg(feature = "qp")]
pub(crate) fn cost_curvature(spec: &Inequality, z: f64) -> f64 {
    let curvature = |d: f64| match spec.method {
        Method::Barrier { weight } => weight / (d * d),
        Method::RelaxedBarrier { weight, delta } => {
            if d > delta {
                weight / (d * d)
            } else {
                weight / (delta * delta)
            }
        }
        Method::Penalty { weight } if d < 0.0 => weight,
        _ => 0.0,
    };
    slacks(spec, z).into_iter().flatten().map(curvature).sum()
}

/// ψ(z), non-positive exactly on the feasible set: `(z − lo)(z − hi)` for a box, `lo − z` or
/// `z − hi` for one bound.
pub(crate) fn psi(spec: &Inequality, z: f64) -> f64 {
    Psi::of(spec).value(z)
}

/// ψ in one branch-free form for the three kinds of bound, `ψ(z) = (z − p)·(q·z − r)`:
/// p = lo, q = 1, r = hi for a box; p = lo, q = 0, r = 1 for a lower bound (lo − z); p = hi,
/// q = 0, r = −1 for an upper one (z − hi). Each is exact: the stage loops read it without
/// asking which bounds are finite. Its slope ψ'(z) = 2q·z − (q·p + r) is kept as `a·z + b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Psi {
    p: f64,
    q: f64,
    r: f64,
    a: f64,
    b: f64,
}

impl Psi {
    pub(crate) fn of(spec: &Inequality) -> Self {
        let (p, q, r) = match (spec.lower.is_finite(), spec.upper.is_finite()) {
            (true, true) => (spec.lower, 1.0, spec.upper),
            (true, false) => (spec.lower, 0.0, 1.0),
            _ => (spec.upper, 0.0, -1.0),
        };
        Psi {
            p,
            q,
            r,
            a: 2.0 * q,
            b: -(q * p + r),
        }
    }

    #[inline(always)]
    pub(crate) fn value(self, z: f64) -> f64 {
        (z - self.p) * (self.q * z - self.r)
    }

    #[inline(always)]
    pub(crate) fn slope(self, z: f64) -> f64 {
        self.a * z + self.b
    }
}

/// The smallest magnitude a dummy input is given where its inequality is active or violated.
pub(crate) const S_MIN: f64 = 1e-3;

/// The consistent dummy input and multiplier for a given z: `s = √max(−ψ, s_min²)` and, from
/// ∂H/∂s = 2μs − r = 0, `μ = r / (2s)`.
pub(crate) fn consistent_dummy(spec: &Inequality, z: f64) -> (f64, f64) {
    let s = math::sqrt((-psi(spec, z)).max(S_MIN * S_MIN));
    (s, spec.method.weight() / (2.0 * s))
}

/// The slack g of a one-sided inequality (z − lower, or upper − z) and dg/dz (±1).
pub(crate) fn slack(spec: &Inequality, z: f64) -> (f64, f64) {
    Slack::of(spec).at(z)
}

/// The slack in one branch-free form, `g = σ·(z − bound)` with σ = ±1 (exact for both sides).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Slack {
    bound: f64,
    sign: f64,
}

impl Slack {
    pub(crate) fn of(spec: &Inequality) -> Self {
        if spec.lower.is_finite() {
            Slack {
                bound: spec.lower,
                sign: 1.0,
            }
        } else {
            Slack {
                bound: spec.upper,
                sign: -1.0,
            }
        }
    }

    /// g and dg/dz.
    #[inline(always)]
    pub(crate) fn at(self, z: f64) -> (f64, f64) {
        (self.sign * (z - self.bound), self.sign)
    }
}

/// The smoothed Fischer–Burmeister function `ν + g − √(ν² + g² + ε)`.
#[inline(always)]
pub(crate) fn fischer_burmeister(nu: f64, g: f64, eps: f64) -> f64 {
    nu + g - math::sqrt(nu * nu + g * g + eps)
}

/// The multiplier on the smoothed complementarity curve for slack g: ν = ε/(2g), with g floored
/// at √ε where the guess violates the constraint.
pub(crate) fn consistent_multiplier(spec: &Inequality, z: f64) -> f64 {
    let eps = spec.method.weight();
    let g = slack(spec, z).0.max(math::sqrt(eps));
    eps / (2.0 * g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::inequality::Method;

    fn slope_fd(f: impl Fn(f64) -> f64, z: f64) -> f64 {
        let h = 1e-6;
        (f(z + h) - f(z - h)) / (2.0 * h)
    }

    /// The curvature the QP cross-check models the cost terms with: against central differences
    /// of the slope, for every cost-term method on both sides of each kink and threshold.
    #[cfg(feature = "qp")]
    #[test]
    fn curvatures_match_finite_differences_of_the_slope() {
        let specs = [
            Inequality::new(-1.0, 2.0, Method::Barrier { weight: 0.3 }),
            Inequality::at_least(0.5, Method::Barrier { weight: 0.3 }),
            Inequality::new(
                -1.0,
                2.0,
                Method::RelaxedBarrier {
                    weight: 0.3,
                    delta: 0.2,
                },
            ),
            Inequality::at_most(
                0.5,
                Method::RelaxedBarrier {
                    weight: 0.3,
                    delta: 0.2,
                },
            ),
            Inequality::new(-1.0, 2.0, Method::Penalty { weight: 7.0 }),
        ];
        for spec in &specs {
            for z in [-2.0, -0.95, -0.7, 0.0, 0.28, 0.45, 0.6, 1.9, 2.5] {
                if !inside(spec, z) || cost(spec, z).is_none() {
                    continue;
                }
                let fd = slope_fd(|z| cost_slope(spec, z), z);
                let exact = cost_curvature(spec, z);
                assert!(
                    (fd - exact).abs() <= 1e-6 * (1.0 + exact.abs()),
                    "{spec:?} at {z}: {exact} vs {fd}"
                );
            }
        }
    }

    #[test]
    fn slopes_match_finite_differences() {
        let specs = [
            Inequality::new(-1.0, 2.0, Method::Barrier { weight: 0.3 }),
            Inequality::at_least(0.5, Method::Barrier { weight: 0.3 }),
            Inequality::at_most(0.5, Method::Barrier { weight: 0.3 }),
        ];
        for spec in specs {
            for z in [-0.4, 0.1, 0.3] {
                let fd = slope_fd(|z| cost(&spec, z).unwrap_or(f64::NAN), z);
                if fd.is_finite() {
                    assert!((fd - cost_slope(&spec, z)).abs() < 1e-6);
                }
                let fd = slope_fd(|z| psi(&spec, z), z);
                assert!((fd - Psi::of(&spec).slope(z)).abs() < 1e-8);
            }
        }
    }

    #[test]
    fn the_relaxed_barrier_continues_the_log_barrier_twice_differentiably() {
        let (eps, delta) = (0.2, 0.1);
        let m = Method::RelaxedBarrier { weight: eps, delta };
        let log = |d: f64| -eps * d.ln();
        for spec in [Inequality::at_least(1.0, m), Inequality::at_most(1.0, m)] {
            let d = |z: f64| {
                if spec.lower.is_finite() {
                    z - 1.0
                } else {
                    1.0 - z
                }
            };
            let z_of = |d: f64| {
                if spec.lower.is_finite() {
                    1.0 + d
                } else {
                    1.0 - d
                }
            };
            // The log barrier itself above δ, defined everywhere below it.
            for slack in [0.15, 0.5, 3.0] {
                let z = z_of(slack);
                assert!((cost(&spec, z).unwrap() - log(d(z))).abs() < 1e-14);
            }
            for slack in [0.05, 0.0, -1.0, -50.0] {
                assert!(inside(&spec, z_of(slack)) && cost(&spec, z_of(slack)).is_some());
            }
            // Value, slope and curvature meet at d = δ from both sides.
            let f = |slack: f64| cost(&spec, z_of(slack)).unwrap();
            let (below, above) = (delta - 1e-9, delta + 1e-9);
            assert!((f(below) - f(above)).abs() < 1e-7);
            assert!((f(delta) + eps * delta.ln()).abs() < 1e-15);
            let slope = |slack: f64| cost_slope(&spec, z_of(slack));
            assert!((slope(below) - slope(above)).abs() < 1e-6);
            let h = 1e-5;
            let curve = |s: f64| (slope(s + h) - slope(s - h)) / (2.0 * h);
            // The curvature: ε/δ² below δ, ε/d² above, equal at δ.
            for s in [delta - 1e-4, delta + 1e-4] {
                let sign = if spec.lower.is_finite() { 1.0 } else { -1.0 };
                let want = eps / (s.max(delta) * s.max(delta));
                assert!(
                    (sign * curve(s) - want).abs() < 1e-4 * want,
                    "{s}: {}",
                    curve(s)
                );
            }
            for slack in [-0.3, 0.02, 0.08, 0.12, 0.7] {
                let fd = slope_fd(|z| cost(&spec, z).unwrap(), z_of(slack));
                assert!(
                    (fd - cost_slope(&spec, z_of(slack))).abs() < 1e-6,
                    "{slack}"
                );
            }
        }
    }

    #[test]
    fn the_penalty_is_half_rho_times_the_violation_squared() {
        let spec = Inequality::new(-1.0, 2.0, Method::Penalty { weight: 4.0 });
        for (z, want) in [(0.0, 0.0), (2.0, 0.0), (2.5, 0.5), (-1.5, 0.5), (-3.0, 8.0)] {
            assert_eq!(cost(&spec, z), Some(want), "{z}");
        }
        for z in [-3.0, -0.2, 1.0, 2.7] {
            let fd = slope_fd(|z| cost(&spec, z).unwrap(), z);
            assert!((fd - cost_slope(&spec, z)).abs() < 1e-6, "{z}");
        }
        assert!(Method::Penalty { weight: 1.0 }.is_cost());
        let bad = Method::RelaxedBarrier {
            weight: 1.0,
            delta: 0.0,
        };
        assert!(Inequality::at_least(0.0, bad).validate().is_err());
    }

    #[test]
    fn the_branch_free_forms_are_the_bounds_own() {
        let m = Method::Dummy { weight: 0.1 };
        for z in [-3.25, -0.5, 0.0, 0.7, 2.0, 11.5] {
            assert_eq!(
                psi(&Inequality::new(-1.0, 2.0, m), z),
                (z + 1.0) * (z - 2.0)
            );
            assert_eq!(psi(&Inequality::at_least(0.5, m), z), 0.5 - z);
            assert_eq!(psi(&Inequality::at_most(0.5, m), z), z - 0.5);
            assert_eq!(
                Psi::of(&Inequality::new(-1.0, 2.0, m)).slope(z),
                2.0 * z + 1.0 - 2.0
            );
            assert_eq!(Psi::of(&Inequality::at_least(0.5, m)).slope(z), -1.0);
            assert_eq!(Psi::of(&Inequality::at_most(0.5, m)).slope(z), 1.0);
            assert_eq!(slack(&Inequality::at_least(0.5, m), z), (z - 0.5, 1.0));
            assert_eq!(slack(&Inequality::at_most(0.5, m), z), (0.5 - z, -1.0));
        }
    }

    #[test]
    fn barrier_domain_and_feasible_sign() {
        let barrier = Inequality::new(0.0, 1.0, Method::Barrier { weight: 0.1 });
        assert!(cost(&barrier, 0.0).is_none());
        assert!(cost(&barrier, 1.5).is_none());
        assert!(cost(&barrier, f64::NAN).is_none());
        assert!(!inside(&barrier, 0.0) && inside(&barrier, 0.5));
        let spec = Inequality::new(0.0, 1.0, Method::Dummy { weight: 0.1 });
        assert!(psi(&spec, 0.5) < 0.0 && psi(&spec, 1.5) > 0.0);
        let fb = Inequality::at_least(1.0, Method::SemiSmooth { weight: 0.01 });
        for z in [1.5, 3.0, 0.5] {
            let nu = consistent_multiplier(&fb, z);
            let g = slack(&fb, z).0;
            if g > 0.0 {
                assert!(fischer_burmeister(nu, g, 0.01).abs() < 1e-15);
            } else {
                assert!(nu > 0.0 && nu.is_finite());
            }
        }
        assert_eq!(
            slack(&Inequality::at_most(2.0, fb.method), 0.5),
            (1.5, -1.0)
        );
        let (s, mu) = consistent_dummy(&spec, 0.5);
        assert!((psi(&spec, 0.5) + s * s).abs() < 1e-15);
        assert!((2.0 * mu * s - 0.1).abs() < 1e-15);
    }
}
