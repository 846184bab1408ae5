//! The problem contract: what an optimal control problem provides to the solver.

/// How an inequality is imposed.
///
/// The method's kind is fixed when the solver is built (it decides the number of unknowns); its
/// weight may change between updates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Ohtsuka's dummy-input (slack) method: a dummy input `s` and a multiplier `μ` are added per
    /// inequality, with `ψ(z) + s² = 0` as an equality (ψ ≤ 0 is the feasible set, see
    /// [`Inequality`]) and the linear penalty `−weight·s` in the stage cost, which keeps `s` away
    /// from zero.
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
    /// The dummy penalty or barrier weight.
    pub fn weight(&self) -> f64 {
        match *self {
            Method::Dummy { weight }
            | Method::Barrier { weight }
            | Method::SemiSmooth { weight } => weight,
        }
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
        Ok(())
    }
}

/// An optimal control problem, as C/GMRES evaluates it:
///
/// ```text
/// minimise   φ(t+T, x(t+T)) + ∫ L(τ, x, u, w) dτ
/// subject to ẋ = f(τ, x, u, w),  C(τ, x, u, w) = 0,  lowerᵢ ≤ zᵢ(τ, x, u, w) ≤ upperᵢ
/// ```
///
/// where w(τ) are exogenous signals known over the horizon. The solver needs f, the gradients
/// of L and φ, and vector–Jacobian products of f, C and z; the costs themselves, dense
/// Jacobians and Hessians are only needed to linearise the problem ([`QuadraticModel`]). The
/// implementing struct's fields are the problem's parameters; the solver owns the problem and
/// lends it out between updates ([`Solver::ocp_mut`](crate::Solver::ocp_mut)), so parameters
/// can change live.
///
/// `#[derive(Ocp)]` generates this trait and [`QuadraticModel`] from the math; both can also be
/// written by hand (see the crate documentation's double integrator).
///
/// # Conventions
/// - Slices have the lengths of the constants: `x: NX`, `u: NU`, `w: NW`, `λ: NX`, `μ: NC`,
///   `ν: NI`. The solver guarantees them, so implementations may index without checks.
/// - Every gradient and vector–Jacobian product **adds** its result into its outputs (so H's
///   gradient can be accumulated from its parts without temporaries).
/// - Evaluators do not fail: non-finite results are caught by the solver.
///
/// The hidden items (`NCACHE`, `NTIME`, `time_values`, `f_cached`, `h_grad_cached`,
/// `operation_counts`) are the derive's interface to the solver's stage loop; their defaults
/// are right for a hand-written model.
pub trait Ocp {
    /// Number of states.
    const NX: usize;
    /// Number of control inputs.
    const NU: usize;
    /// Number of equality constraints C = 0.
    const NC: usize = 0;
    /// Number of inequalities (each with its own [`Method`]).
    const NI: usize = 0;
    /// Number of exogenous signals.
    const NW: usize = 0;

    /// Writes the exogenous signals w(t).
    fn signals(&self, _t: f64, _w: &mut [f64]) {}

    /// The name of a parameter that is NaN or infinite, if any.
    fn nonfinite_parameter(&self) -> Option<&'static str> {
        None
    }

    /// Writes ẋ = f(t, x, u, w).
    fn f(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], dx: &mut [f64]);

    /// Adds L_x to `out_x` and L_u to `out_u`.
    fn l_grad(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], out_x: &mut [f64], out_u: &mut [f64]);

    /// Adds φ_x.
    fn phi_x(&self, t: f64, x: &[f64], w: &[f64], out: &mut [f64]);

    /// Adds f_xᵀ·v to `out_x` and f_uᵀ·v to `out_u`.
    #[allow(clippy::too_many_arguments)]
    fn f_vjp(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        v: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    );

    /// Writes C(t, x, u, w).
    fn constraints(&self, _t: f64, _x: &[f64], _u: &[f64], _w: &[f64], _c: &mut [f64]) {}

    /// Adds C_xᵀ·μ to `out_x` and C_uᵀ·μ to `out_u`.
    #[allow(clippy::too_many_arguments)]
    fn c_vjp(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _w: &[f64],
        _mu: &[f64],
        _out_x: &mut [f64],
        _out_u: &mut [f64],
    ) {
    }

    /// The bounds and method of inequality `i` (`i < NI`). Every problem with `NI > 0` must
    /// declare each one; `None` is reported as [`Error::InvalidInequality`](crate::Error).
    fn inequality(&self, _i: usize) -> Option<Inequality> {
        None
    }

    /// Writes the constrained quantities z(t, x, u, w).
    fn inequalities(&self, _t: f64, _x: &[f64], _u: &[f64], _w: &[f64], _z: &mut [f64]) {}

    /// Adds z_xᵀ·ν to `out_x` and z_uᵀ·ν to `out_u`.
    #[allow(clippy::too_many_arguments)]
    fn inequalities_vjp(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _w: &[f64],
        _nu: &[f64],
        _out_x: &mut [f64],
        _out_u: &mut [f64],
    ) {
    }

    /// Adds H_x to `out_x` and H_u to `out_u`, H = L + λᵀf + μᵀC (fused; the default calls
    /// [`l_grad`](Ocp::l_grad), [`f_vjp`](Ocp::f_vjp) and [`c_vjp`](Ocp::c_vjp)).
    #[allow(clippy::too_many_arguments)]
    fn h_grad(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        lambda: &[f64],
        mu: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        self.l_grad(t, x, u, w, out_x, out_u);
        self.f_vjp(t, x, u, w, lambda, out_x, out_u);
        self.c_vjp(t, x, u, w, mu, out_x, out_u);
    }

    /// Values per stage that [`f_cached`](Ocp::f_cached) keeps for
    /// [`h_grad_cached`](Ocp::h_grad_cached) (0: none): the special functions and reciprocals
    /// both need.
    #[doc(hidden)]
    const NCACHE: usize = 0;

    /// Values per stage that depend on the time, the signals and the parameters only, which
    /// [`time_values`](Ocp::time_values) computes once per time grid and the cached pair reads
    /// (0: none).
    #[doc(hidden)]
    const NTIME: usize = 0;

    /// The arithmetic operations of each generated method (a call of a special function counts
    /// one); empty for hand-written models.
    #[doc(hidden)]
    fn operation_counts() -> &'static [(&'static str, usize)]
    where
        Self: Sized,
    {
        &[]
    }

    /// Writes the NTIME values at time t, with the signals `w` = w(t), that the cached pair
    /// reads as `time` (`out`: NTIME values).
    #[doc(hidden)]
    fn time_values(&self, _t: f64, _w: &[f64], _out: &mut [f64]) {}

    /// [`f`](Ocp::f), reading `time` (NTIME values from [`time_values`](Ocp::time_values) at
    /// the same t) and also writing into `cache` (NCACHE values) what
    /// [`h_grad_cached`](Ocp::h_grad_cached) reuses at the same (t, x, u, w). The solver calls
    /// the two in this order, at the same point.
    #[doc(hidden)]
    #[allow(clippy::too_many_arguments)]
    fn f_cached(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        time: &[f64],
        dx: &mut [f64],
        cache: &mut [f64],
    ) {
        let _ = (time, cache);
        self.f(t, x, u, w, dx);
    }

    /// [`h_grad`](Ocp::h_grad) at the (t, x, u, w) for which [`f_cached`](Ocp::f_cached)
    /// filled `cache`, with the same `time`.
    #[doc(hidden)]
    #[allow(clippy::too_many_arguments)]
    fn h_grad_cached(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        time: &[f64],
        lambda: &[f64],
        mu: &[f64],
        cache: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        let _ = (time, cache);
        self.h_grad(t, x, u, w, lambda, mu, out_x, out_u);
    }
}

/// What the problem's linear-quadratic model needs beyond [`Ocp`]: the costs, the dense
/// Jacobians of f and the Hessians of the costs, for [`Linearised`](crate::Linearised), the
/// Clarabel cross-check and the Lagrangian diagnostic. The solvers never call it.
///
/// Jacobians and Hessians **overwrite** their outputs, row-major.
pub trait QuadraticModel: Ocp {
    /// The stage cost L(t, x, u, w).
    fn stage_cost(&self, t: f64, x: &[f64], u: &[f64], w: &[f64]) -> f64;

    /// The terminal cost φ(t, x, w).
    fn terminal_cost(&self, t: f64, x: &[f64], w: &[f64]) -> f64;

    /// Writes the dense Jacobian f_x (NX × NX, row-major).
    fn f_x(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], out: &mut [f64]);

    /// Writes the dense Jacobian f_u (NX × NU, row-major).
    fn f_u(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], out: &mut [f64]);

    /// Writes the Hessian φ_xx (NX × NX, row-major).
    fn phi_xx(&self, t: f64, x: &[f64], w: &[f64], out: &mut [f64]);

    /// Writes the Hessians of L: `lxx` (NX × NX), `lxu` (NX × NU) and `luu` (NU × NU), row-major.
    #[allow(clippy::too_many_arguments)]
    fn l_hessians(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        lxx: &mut [f64],
        lxu: &mut [f64],
        luu: &mut [f64],
    );
}
