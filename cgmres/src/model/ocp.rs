//! The problem contract: what an optimal control problem provides to the solver.

use crate::model::inequality::{Inequality, StageMethods};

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
/// - Slices have the lengths [`dims`](Ocp::dims) gives (the constants by default): `x: NX`, `u: NU`, `w: NW`, `λ: NX`, `μ: NC`;
///   a vector–Jacobian product's seed `v` is as long as the function's value (`NX` for f, `NI`
///   for z). The solver guarantees them, so implementations may index without checks.
/// - Every gradient and vector–Jacobian product **adds** its result into its outputs (so H's
///   gradient can be accumulated from its parts without temporaries).
/// - Evaluators do not fail: non-finite results are caught by the solver.
///
/// The hidden items (`NCACHE`, `NTIME`, `STAGE_METHODS`, `OUT_OF_LINE`, `time_values`,
/// `f_cached`, `euler_cached`, `h_grad_cached`, `costate_euler_cached`, `operation_counts`) are
/// the interface of generated models (derived, or read at run time) to the solver's stage loop;
/// their defaults are right for a hand-written model.
pub trait Ocp {
    /// The problem's sizes, which the solver reads: by default the constants below. A model
    /// whose sizes are known only when it is built (a model read at run time) leaves the
    /// constants at 0 and returns its sizes here; for every other model the call folds to the
    /// constants, so that loops over them unroll as before.
    #[inline(always)]
    fn dims(&self) -> Dims {
        Dims {
            nx: Self::NX,
            nu: Self::NU,
            nc: Self::NC,
            ni: Self::NI,
            nw: Self::NW,
            ntc: Self::NTC,
            nti: Self::NTI,
            np: Self::NP,
            ncache: Self::NCACHE,
            ntime: Self::NTIME,
        }
    }

    /// Number of states.
    const NX: usize;
    /// Number of control inputs.
    const NU: usize;
    /// Number of equality constraints C = 0.
    const NC: usize = 0;
    /// Number of inequalities (each with its own [`Method`](crate::Method)).
    const NI: usize = 0;
    /// Number of exogenous signals.
    const NW: usize = 0;
    /// Number of terminal equality constraints Ψ(t + T, x(t + T), w) = 0.
    const NTC: usize = 0;
    /// Number of terminal inequalities on x(t + T), each by a cost-term [`Method`](crate::Method)
    /// (barrier, relaxed barrier or penalty).
    const NTI: usize = 0;

    /// Writes the exogenous signals w(t).
    fn signals(&self, _t: f64, _w: &mut [f64]) {}

    /// The name of a parameter that is NaN or infinite, if any.
    fn nonfinite_parameter(&self) -> Option<&'static str> {
        None
    }

    /// Number of continuous parameters: the values an application may change between updates
    /// (a setpoint, a weight, a bound) that [`parameters`](Self::parameters) reads and
    /// [`set_parameters`](Self::set_parameters) writes. The derive counts every `f64` field and
    /// every element of an `[f64; N]` field the model reads; 0 by default (a hand-written model
    /// that declares none is never followed along a parameter path, see
    /// [`Settings::follow_parameters`](crate::Settings::follow_parameters)).
    const NP: usize = 0;

    /// Writes the `NP` parameters into `p`, in a fixed order.
    fn parameters(&self, _p: &mut [f64]) {}

    /// Sets the `NP` parameters from `p`, in the order [`parameters`](Self::parameters) writes
    /// them. The solver sets intermediate values while it follows a changed parameter, and puts
    /// the application's back before `update` returns.
    fn set_parameters(&mut self, _p: &[f64]) {}

    /// Writes ẋ = f(t, x, u, w).
    fn f(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], xdot: &mut [f64]);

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

    /// The box `(lower, upper)` input `k` (`k < NU`) must stay in when it is applied: the
    /// intersection of the hard inequalities on that input alone. The default is unbounded;
    /// `#[derive(Ocp)]` collects the inequalities whose quantity is a bare input (all methods
    /// but `Penalty`, a soft constraint). [`Solver::projected_input`](crate::Solver::projected_input)
    /// projects onto it.
    fn input_bounds(&self, _k: usize) -> (f64, f64) {
        (f64::NEG_INFINITY, f64::INFINITY)
    }

    /// Writes the constrained quantities z(t, x, u, w).
    fn inequalities(&self, _t: f64, _x: &[f64], _u: &[f64], _w: &[f64], _z: &mut [f64]) {}

    /// Adds z_xᵀ·v to `out_x` and z_uᵀ·v to `out_u` (`v`: NI values).
    #[allow(clippy::too_many_arguments)]
    fn inequalities_vjp(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _w: &[f64],
        _v: &[f64],
        _out_x: &mut [f64],
        _out_u: &mut [f64],
    ) {
    }

    /// Writes the terminal constraints Ψ(t, x, w) (NTC values).
    fn terminal_constraints(&self, _t: f64, _x: &[f64], _w: &[f64], _psi: &mut [f64]) {}

    /// Adds Ψ_xᵀ·v to `out` (`v`: NTC values).
    fn terminal_constraints_vjp(
        &self,
        _t: f64,
        _x: &[f64],
        _w: &[f64],
        _v: &[f64],
        _out: &mut [f64],
    ) {
    }

    /// The bounds and method of terminal inequality `i` (`i < NTI`); its method must be a cost
    /// term (barrier, relaxed barrier or penalty).
    fn terminal_inequality(&self, _i: usize) -> Option<Inequality> {
        None
    }

    /// Writes the terminally constrained quantities z_T(t, x, w) (NTI values).
    fn terminal_inequalities(&self, _t: f64, _x: &[f64], _w: &[f64], _z: &mut [f64]) {}

    /// Adds z_T,xᵀ·v to `out` (`v`: NTI values).
    fn terminal_inequalities_vjp(
        &self,
        _t: f64,
        _x: &[f64],
        _w: &[f64],
        _v: &[f64],
        _out: &mut [f64],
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

    /// The stage inequalities each kind of method imposes, by index, where the model fixes the
    /// methods at compile time (the derive does), or `None`. With them the stage loop knows each
    /// stage's layout and its indices into z as constants. A solver checks them against
    /// [`inequality`](Ocp::inequality) when it is built.
    #[doc(hidden)]
    const STAGE_METHODS: Option<StageMethods> = None;

    /// Whether the methods are calls the optimiser cannot see into (a model compiled at run
    /// time): their outputs are then in memory, stored one value at a time. The stage loop
    /// reads what it combines straight after such a call one value at a time as well, since a
    /// vector load of values stored singly waits for the stores to drain rather than taking
    /// them from the store buffer; and it takes [`euler_cached`](Ocp::euler_cached) and
    /// [`costate_euler_cached`](Ocp::costate_euler_cached), which such a model forms in its own
    /// code. False (the default) for a model the compiler inlines.
    #[doc(hidden)]
    const OUT_OF_LINE: bool = false;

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
        xdot: &mut [f64],
        cache: &mut [f64],
    ) {
        let _ = (time, cache);
        self.f(t, x, u, w, xdot);
    }

    /// The Euler step `x_next = x + dt·f` with [`f_cached`](Ocp::f_cached) (its `time` and
    /// `cache` as there). The stage loop takes it for a model whose methods are calls
    /// ([`OUT_OF_LINE`](Ocp::OUT_OF_LINE)), so that the step is formed in the model's code from
    /// f in registers rather than from f read back from memory; for any other model it writes
    /// f and forms the step itself. The sums are the same: x + (dt·f), entry by entry.
    #[doc(hidden)]
    #[allow(clippy::too_many_arguments)]
    fn euler_cached(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        time: &[f64],
        dt: f64,
        x_next: &mut [f64],
        cache: &mut [f64],
    ) {
        self.f_cached(t, x, u, w, time, x_next, cache);
        let nx = self.dims().nx;
        let (x, x_next) = (&x[..nx], &mut x_next[..nx]);
        for j in 0..nx {
            x_next[j] = x[j] + dt * stored::<Self>(&x_next[j]);
        }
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

    /// The Euler costate step at the point of [`h_grad_cached`](Ocp::h_grad_cached), with the
    /// inequalities' weights `nu`: sets `out_u` to H_u + z_uᵀν and
    /// `lambda = lambda_next + dtau·g` where g = H_x + z_xᵀν (each summed from zeros, the two
    /// methods in turn; g in `gx`). The stage loop takes it for an
    /// [`OUT_OF_LINE`](Ocp::OUT_OF_LINE) model, which forms the step in its own code without
    /// storing g; for any other model it is the two calls and the step.
    #[doc(hidden)]
    #[allow(clippy::too_many_arguments)]
    fn costate_euler_cached(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        time: &[f64],
        lambda_next: &[f64],
        mu: &[f64],
        cache: &[f64],
        nu: &[f64],
        dtau: f64,
        gx: &mut [f64],
        out_u: &mut [f64],
        lambda: &mut [f64],
    ) {
        let nx = self.dims().nx;
        let gx = &mut gx[..nx];
        gx.fill(0.0);
        out_u[..self.dims().nu].fill(0.0);
        self.h_grad_cached(t, x, u, w, time, lambda_next, mu, cache, gx, out_u);
        if self.dims().ni > 0 {
            self.inequalities_vjp(t, x, u, w, nu, gx, out_u);
        }
        for j in 0..nx {
            lambda[j] = lambda_next[j] + dtau * stored::<Self>(&gx[j]);
        }
    }
}

/// `*v`, a value a method of `O` has just written: for an [`OUT_OF_LINE`](Ocp::OUT_OF_LINE)
/// model, read by a load of its own, which the compiler does not merge into a vector load.
#[inline(always)]
pub(crate) fn stored<O: Ocp + ?Sized>(v: &f64) -> f64 {
    if O::OUT_OF_LINE {
        // SAFETY: `v` is a reference, so valid and aligned for a read.
        unsafe { core::ptr::read_volatile(v) }
    } else {
        *v
    }
}

/// A problem's sizes, as [`Ocp::dims`] gives them: each is the length of a slice the methods
/// read or write (see [`Ocp`]'s conventions).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Dims {
    /// States ([`Ocp::NX`]).
    pub nx: usize,
    /// Inputs ([`Ocp::NU`]).
    pub nu: usize,
    /// Equality constraints ([`Ocp::NC`]).
    pub nc: usize,
    /// Stage inequalities ([`Ocp::NI`]).
    pub ni: usize,
    /// Exogenous signals ([`Ocp::NW`]).
    pub nw: usize,
    /// Terminal equality constraints ([`Ocp::NTC`]).
    pub ntc: usize,
    /// Terminal inequalities ([`Ocp::NTI`]).
    pub nti: usize,
    /// Continuous parameters ([`Ocp::NP`]).
    pub np: usize,
    /// Values the cached pair keeps per stage (`Ocp::NCACHE`).
    pub ncache: usize,
    /// Time values per stage (`Ocp::NTIME`).
    pub ntime: usize,
}

/// What the problem's linear-quadratic model needs beyond [`Ocp`]: the costs, the dense
/// Jacobians of f and the Hessians of the costs, for `Linearised` (feature `qp`), the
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

/// The first inputs of `u`, each projected onto its box `Ocp::input_bounds` (max, then min: no
/// panic for a NaN or an empty box), into `out` (NU values).
#[inline]
pub(crate) fn project<O: Ocp>(ocp: &O, u: &[f64], out: &mut [f64]) {
    for (k, p) in out.iter_mut().enumerate() {
        let (lower, upper) = ocp.input_bounds(k);
        *p = u[k].max(lower).min(upper);
    }
}
