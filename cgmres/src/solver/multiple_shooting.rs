//! The multiple-shooting C/GMRES solver (Shimizu, Ohtsuka and Diehl 2009): the stage states and
//! costates are unknowns beside U, and are condensed out of the Krylov system.
//!
//! With stored trajectories X = (x₁..x_N) and Λ = (λ₁..λ_N), the optimality conditions are
//! F_U(t, x₀, U, X, Λ) = 0 (the same stage gradients as single shooting, at the stored states
//! and costates) and the defects
//!
//! ```text
//! dx_{i+1} = x_{i+1} − Φᵢ(xᵢ, uᵢ) = 0,   dλ_N = λ_N − φ_x(x_N) = 0,   dλᵢ = λᵢ − Ψᵢ(xᵢ, uᵢ, λᵢ₊₁) = 0,
//! ```
//!
//! Φ the prediction step and Ψ its exact discrete adjoint. Continuation asks every condition to
//! decay at the rate ζ. The defect conditions fix Ẋ and Λ̇ given U̇, by the forward and backward
//! recursions with offsets (1 − hζ)·d at (t + h, x₀ + h·ẋ₀); so GMRES solves for U̇ alone, on
//!
//! ```text
//! A·v = (G(U̇₀ + v) − G(U̇₀)) / h,   b = −ζ·F_U − (G(U̇₀) − F_U) / h,
//! G(v) = F_U(t + h, x₀ + h·ẋ₀, U + h·v) along those recursions,
//! ```
//!
//! at kmax + 2 evaluations as in single shooting. The expansion X ← X + Δt·Ẋ, Λ ← Λ + Δt·Λ̇
//! costs none: with U̇ = U̇₀ + Σⱼ yⱼ·vⱼ (vⱼ GMRES' Krylov vectors), Ẋ = (X(G(U̇₀)) − X)/h +
//! Σⱼ yⱼ·(X(G(U̇₀ + vⱼ)) − X(G(U̇₀)))/h from the trajectories each application already computed.
//!
//! With [`Dummies::ClosedForm`] the dummy inputs s and their multipliers μ are condensed the
//! same way: along G their rows, linearised at the current (s, μ), are held at (1 − hζ) times
//! their values at the base point, which fixes s and μ in closed form from the stage's z.
//! GMRES then sees only the inputs, the equality multipliers and the semi-smooth multipliers;
//! ṡ and μ̇ come from the expansion.

use alloc::{vec, vec::Vec};

use crate::continuation::precondition::DummyBlocks;
use crate::continuation::{estimated_error, rhs, At};
use crate::error::{check_len, Error};
use crate::linalg::gmres::{LinearOperator, MatrixFreeGmres};
use crate::linalg::vector::{advance, dot, expand, first_non_finite, gather, norm, scaled};
use crate::math;
use crate::model::inequality::S_MIN;
use crate::model::ocp::Ocp;
use crate::nlp::{Domain, Nlp, Trajectory};
use crate::safeguards::recovery::{recover, recovers, recovery_gmres, ENOUGH};
use crate::settings::Settings;
use crate::solver::core::{Core, Start, Times};
use crate::solver::update::{continuation_reserve, relaxing, Buffers, Recovered, Shooting};
use crate::solver::Solver;
use crate::status::{GmresInfo, UpdateInfo};

/// Multiple-shooting Continuation/GMRES for an [`Ocp`], condensed to the input-sized system.
///
/// The same problem, settings and initialisers as [`SingleShooting`](crate::SingleShooting)
/// (both implement [`Solver`]); in addition it carries the stage states and costates, which
/// need not satisfy the prediction exactly: their defects decay at the rate ζ. That keeps an
/// unstable plant's prediction bounded over a fixed horizon, where single shooting needs a
/// horizon that grows from zero.
///
/// Like single shooting, an update shortens its step where the new stored trajectory would
/// leave a barrier's domain (see [`UpdateInfo::step`]). Unlike it, its diagnostic
/// [`evaluate_residual`](Self::evaluate_residual) takes the trajectories too, and it has no
/// `evaluate_lagrangian`.
///
/// Dummy inputs and their multipliers are GMRES unknowns, or condensed in closed form too
/// ([`set_dummies`](Self::set_dummies)).
///
/// The initialisers set U; the states and costates are then simulated from U at the first
/// update (or given with [`set_trajectories`](Self::set_trajectories)). An update costs
/// kmax + 2 residual evaluations, as in single shooting, and allocates nothing.
///
/// ```
/// use cgmres::{Horizon, InitSettings, MultipleShooting, Ocp, Settings, Solver};
///
/// /// ẋ = x + u: unstable without control.
/// #[derive(Ocp)]
/// #[ocp(states(p), inputs(u), dynamics(p = p + u),
///       stage_cost = 0.5 * (p.powi(2) + u.powi(2)), terminal_cost = 0.5 * p.powi(2))]
/// struct Unstable {}
///
/// let settings = Settings { stages: 20, horizon: Horizon::fixed(1.0), ..Settings::default() };
/// let mut solver = MultipleShooting::new(Unstable {}, settings)?;
/// let mut x = [1.0];
/// solver.init_dense_newton(0.0, &x, &[0.0], &InitSettings::default())?;
/// for k in 0..2000 {
///     let info = solver.update(k as f64 * 1e-3, &x)?;
///     assert!(info.error_before < 1e-3);
///     x[0] += 1e-3 * (x[0] + solver.input()[0]);
/// }
/// assert!(x[0].abs() < 0.2, "{x:?}");
/// # Ok::<(), cgmres::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct MultipleShooting<O: Ocp> {
    core: Core<O>,
    /// The update's buffers; `res` holds F_U at the update's (t, x, U, X, Λ), `res_shift`
    /// G(U̇₀) at U + h·U̇₀, `gmres` works on the kept unknowns (without the dummies where they
    /// are in closed form).
    buffers: Buffers,
    /// X, (N + 1)·NX: slot 0 holds x₀ of the last update.
    xs: Vec<f64>,
    /// Λ, (N + 1)·NX: slot 0 unused.
    ls: Vec<f64>,
    /// Ẋ and Λ̇ of the last update.
    xs_dot: Vec<f64>,
    ls_dot: Vec<f64>,
    /// The candidate X and Λ of an update, swapped in when it succeeds.
    xs_new: Vec<f64>,
    ls_new: Vec<f64>,
    /// The defects of the last pinned evaluation (N + 1)·NX, slot 0 unused.
    defect_x: Vec<f64>,
    defect_l: Vec<f64>,
    /// The offsets the defect recursions hold along G: (1 − hζ) times the defects at the
    /// update's start.
    offset_x: Vec<f64>,
    offset_l: Vec<f64>,
    /// F over all of U at the condensed operator's trial point (its kept rows are the product).
    full: Vec<f64>,
    /// The dummies' row offsets (1 − hζ)·(2μs − r, ψ + s²), per stage `[e_s | e_ψ]`.
    dummy_offsets: Vec<f64>,
    /// Where each value of that per-stage `[s | μ]` order sits in U.
    dummy_slots: Vec<usize>,
    /// The expansion's work for the closed-form dummies, in that order: their stored values,
    /// then their rates.
    dummy_rates: Vec<f64>,
    /// GMRES' right-hand side, solution and warm start U̇₀ on the unknowns it sees.
    b_kept: Vec<f64>,
    delta_kept: Vec<f64>,
    udot0: Vec<f64>,
    /// How the dummies are treated.
    dummies: Dummies,
    /// The positions in U of the unknowns GMRES sees.
    kept: Vec<usize>,
    /// The trajectories at G(U̇₀), and each Krylov vector's response.
    base: Record,
    responses: Responses,
    /// Whether X and Λ hold trajectories (else they are simulated at the next update).
    trajectories: bool,
}

/// How [`MultipleShooting`] treats the dummy inputs and their multipliers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Dummies {
    /// As GMRES unknowns, like single shooting (the default).
    #[default]
    Unknowns,
    /// In closed form from their conditions, linearised at each stage's current (s, μ), with
    /// |s| kept ≥ 1e-3: GMRES sees only the inputs, equality multipliers and semi-smooth
    /// multipliers. As an active bound drives s to 0 the closed form divides by it.
    ///
    /// Choose it, or unknowns with
    /// [`Settings::precondition_dummies`](crate::Settings::precondition_dummies), where bounds
    /// become active while the loop may lose track: as plain unknowns, the dummies' (s, μ)
    /// rows, whose scale spreads as a bound nears activity, keep GMRES from converging. The
    /// stress suite (`examples/stress.rs`) runs every dummy-bounded problem in multiple shooting
    /// both ways.
    ClosedForm,
}

impl<O: Ocp> MultipleShooting<O> {
    /// Validates the settings and the problem's inequalities, and allocates every work vector.
    pub fn new(ocp: O, settings: Settings) -> Result<Self, Error> {
        let d = ocp.dims();
        let mut core = Core::new(ocp, settings)?;
        let reserve = continuation_reserve(&settings);
        let n = (settings.stages + 1) * d.nx;
        let layout = core.layout();
        let dim = layout.dim();
        // The start kept where recovery runs: U, U̇, the predicted next state, the projected
        // inputs, X, Λ, Ẋ, Λ̇.
        core.start = Start::new(2 * dim + d.nx + 2 * d.nu + 4 * n, &settings);
        let nd = core.nlp.dummy_values().len();
        let v = vec![0.0; dim];
        // (Allocated in this order: moving a buffer moves the hot path's heap layout.)
        let (res, u_shift, res_shift) = (v.clone(), v.clone(), v.clone());
        let (b, direction, u_trial) = (v.clone(), v.clone(), v);
        let (x_shift, xdot) = (vec![0.0; d.nx], vec![0.0; d.nx]);
        let kept = layout.kept_indices(false);
        let base = Record::new(n, nd);
        let responses = Responses::new((settings.kmax + reserve).min(dim), n, nd);
        let (xs_new, ls_new) = (vec![0.0; n], vec![0.0; n]);
        let dummy_offsets = vec![0.0; 2 * layout.nd * layout.stages];
        let dummy_rates = vec![0.0; 4 * layout.nd * layout.stages];
        let dummy_slots = (0..layout.stages)
            .flat_map(|i| layout.dummy(i).chain(layout.mu_d(i)))
            .collect();
        let gmres = MatrixFreeGmres::new(dim, settings.kmax + reserve);
        let recovery_gmres = recovery_gmres(dim, &settings);
        let (b_kept, delta_kept, udot0) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
        let (xs, ls) = (vec![0.0; n], vec![0.0; n]);
        let (xs_dot, ls_dot) = (vec![0.0; n], vec![0.0; n]);
        let (defect_x, defect_l) = (vec![0.0; n], vec![0.0; n]);
        let buffers = Buffers::new(
            (gmres, recovery_gmres),
            (res, u_shift, res_shift),
            (b, direction, u_trial),
            (x_shift, xdot),
            &settings,
        );
        Ok(MultipleShooting {
            buffers,
            dummies: Dummies::Unknowns,
            kept,
            base,
            responses,
            xs_new,
            ls_new,
            dummy_offsets,
            dummy_rates,
            dummy_slots,
            b_kept,
            delta_kept,
            udot0,
            core,
            xs,
            ls,
            xs_dot,
            ls_dot,
            defect_x,
            defect_l,
            offset_x: vec![0.0; n],
            offset_l: vec![0.0; n],
            full: vec![0.0; dim],
            trajectories: false,
        })
    }

    /// Chooses how the dummy inputs and their multipliers are found (reallocates GMRES'
    /// workspace; call it before the updates). The closed form makes the GMRES system smaller,
    /// so a smaller kmax can suffice; as unknowns the dummies are more robust where a bound is
    /// active from the start or ζ is large (BENCHMARKS.md compares the two on the standard
    /// problems).
    pub fn set_dummies(&mut self, how: Dummies) {
        self.dummies = how;
        self.kept = self.core.layout().kept_indices(how == Dummies::ClosedForm);
        let kept = self.kept.len();
        let settings = &self.core.settings;
        let gmres = MatrixFreeGmres::new(kept, settings.kmax + continuation_reserve(settings));
        let (n, nd) = (self.xs.len(), self.core.nlp.dummy_values().len());
        self.responses = Responses::new(gmres.kmax(), n, nd);
        self.buffers.gmres = gmres;
        for v in [&mut self.b_kept, &mut self.delta_kept, &mut self.udot0] {
            v.clear();
            v.resize(kept, 0.0);
        }
    }

    /// How the dummy inputs and their multipliers are found.
    pub fn dummies(&self) -> Dummies {
        self.dummies
    }

    /// The stage states x₁..x_N, N·NX values, stage-major (empty until the first update or
    /// [`set_trajectories`](Self::set_trajectories)).
    pub fn states(&self) -> &[f64] {
        if self.trajectories {
            &self.xs[self.core.ocp.dims().nx..]
        } else {
            &[]
        }
    }

    /// The stage costates λ₁..λ_N, N·NX values (empty like [`states`](Self::states)).
    pub fn costates(&self) -> &[f64] {
        if self.trajectories {
            &self.ls[self.core.ocp.dims().nx..]
        } else {
            &[]
        }
    }

    /// Ẋ of the last update, N·NX values.
    pub fn state_direction(&self) -> &[f64] {
        &self.xs_dot[self.core.ocp.dims().nx..]
    }

    /// Λ̇ of the last update, N·NX values.
    pub fn costate_direction(&self) -> &[f64] {
        &self.ls_dot[self.core.ocp.dims().nx..]
    }

    /// Replaces the stage states x₁..x_N and costates λ₁..λ_N (N·NX values each).
    pub fn set_trajectories(&mut self, states: &[f64], costates: &[f64]) -> Result<(), Error> {
        let n = self.xs.len() - self.core.ocp.dims().nx;
        check_len("states", states.len(), n)?;
        check_len("costates", costates.len(), n)?;
        let mut values = states.iter().chain(costates).enumerate();
        if let Some((index, &value)) = values.find(|(_, v)| !v.is_finite()) {
            return Err(Error::NonFiniteTrajectory { index, value });
        }
        self.xs[self.core.ocp.dims().nx..].copy_from_slice(states);
        self.ls[self.core.ocp.dims().nx..].copy_from_slice(costates);
        self.xs_dot.fill(0.0);
        self.ls_dot.fill(0.0);
        self.trajectories = true;
        Ok(())
    }

    /// The whole residual at given trajectories (a diagnostic; not real-time): F_U into `out_u`
    /// (as [`solution`](Self::solution)), the state defects dx₁..dx_N into `out_x` and the
    /// costate defects dλ₁..dλ_N into `out_l` (N·NX each).
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate_residual(
        &mut self,
        t: f64,
        x: &[f64],
        u: &[f64],
        states: &[f64],
        costates: &[f64],
        out_u: &mut [f64],
        out_x: &mut [f64],
        out_l: &mut [f64],
    ) -> Result<(), Error> {
        let nx = self.core.ocp.dims().nx;
        let n = self.xs.len() - nx;
        self.core.check_point(t, x)?;
        check_len("U", u.len(), self.core.u.len())?;
        check_len("states", states.len(), n)?;
        check_len("costates", costates.len(), n)?;
        check_len("out_u", out_u.len(), self.core.u.len())?;
        check_len("out_x", out_x.len(), n)?;
        check_len("out_l", out_l.len(), n)?;
        let mut xs = vec![0.0; n + nx];
        let mut ls = vec![0.0; n + nx];
        xs[nx..].copy_from_slice(states);
        ls[nx..].copy_from_slice(costates);
        let dtau = self.core.stage_length(t);
        let mut traj = Trajectory::Pinned {
            xs: &xs,
            ls: &ls,
            x_defect: &mut self.defect_x,
            l_defect: &mut self.defect_l,
        };
        self.core
            .nlp
            .evaluate(&self.core.ocp, t, dtau, x, u, &mut traj, out_u)?;
        out_x.copy_from_slice(&self.defect_x[nx..]);
        out_l.copy_from_slice(&self.defect_l[nx..]);
        Ok(())
    }

    /// Simulates X and Λ from U at (t, x) unless they are set.
    fn ensure_trajectories(&mut self, t: f64, dtau: f64, x: &[f64]) -> Result<(), Error> {
        if self.trajectories {
            return Ok(());
        }
        let c = &mut self.core;
        let rates = (&mut self.xs_dot[..], &mut self.ls_dot[..]);
        let (xs, ls) = (&mut self.xs[..], &mut self.ls[..]);
        simulate(
            &c.ocp,
            &mut c.nlp,
            (t, dtau, x),
            &c.u,
            &mut self.buffers.res,
            xs,
            ls,
            rates,
        )?;
        self.trajectories = true;
        Ok(())
    }

    /// The pinned error of U and the stored trajectories at (t, Δτ, x): F_U into `res`, the
    /// defects into `defect_x`, `defect_l`.
    fn pinned(&mut self, t: f64, dtau: f64, x: &[f64]) -> Result<f64, Error> {
        let c = &mut self.core;
        let at = At::fixed(t, dtau, x);
        let stored = (&c.u[..], &self.xs[..], &self.ls[..]);
        let defects = (&mut self.defect_x[..], &mut self.defect_l[..]);
        pinned_error(
            &c.ocp,
            &mut c.nlp,
            &at,
            stored,
            &mut self.buffers.res,
            defects,
        )
    }
}

impl<O: Ocp> MultipleShooting<O> {
    /// The bounded recovery of `Settings::recovery`, where the pinned error `error` exceeds its
    /// threshold: Newton–GMRES on the single-shooting residual from U (one evaluation for F,
    /// then the budget), and X, Λ simulated from the result (one evaluation), their defects zero
    /// and F_U pinned again (one more). It does not follow the state path: a jump of the
    /// measured state enters the first defect, which the continuation takes away at the rate ζ
    /// (on the stress suite, following the path after a push gave the cart-pole ‖F‖ 24 where the
    /// plain step gave 0.15, and the hexacopter 0.4 against 0.14). Returns the evaluations spent
    /// and ‖F‖ after.
    fn recover_pinned(
        &mut self,
        t: f64,
        dtau: f64,
        x: &[f64],
        error: f64,
    ) -> Result<(usize, Option<f64>), Error> {
        let Self { core, buffers, .. } = self;
        core.path.idle();
        if !recovers(&core.settings, error) {
            return Ok((0, None));
        }
        let r = core.settings.recovery;
        let evaluations = core.settings.recovery_evaluations();
        let h = core.settings.fd_step;
        let Core {
            ocp,
            nlp,
            u,
            udot,
            projected,
            path,
            start,
            ..
        } = core;
        let (xs, ls, xs_dot, ls_dot) = (&self.xs, &self.ls, &self.xs_dot, &self.ls_dot);
        let b = buffers;
        start.keep(&[u, udot, &b.x_next, projected, xs, ls, xs_dot, ls_dot]);
        // Recovery works on single shooting's F (its own buffer: `res` holds this solver's).
        // Where the rollout from x leaves a barrier's domain, the update is rerun with the
        // barriers relaxed (see `update::relaxing`), where recovery can start; another failing
        // residual leaves everything as it was: nothing to recover from.
        let (work, res) = b.recovery.with_residual();
        match nlp.residual(ocp, t, dtau, x, u, res) {
            Err(e @ Error::BarrierDomain { .. }) => return Err(e),
            Err(_) => return Ok((1, Some(error))),
            Ok(()) => {}
        }
        let mut at = At::fixed(t, dtau, x);
        let start = norm(res);
        let budget = (evaluations, ENOUGH * r.threshold, usize::MAX, 0.0);
        let (spent, _) = recover(ocp, nlp, work, &mut at, u, res, start, h, budget);
        // The solution is now made for x.
        path.settle(None, x);
        self.pin_recovered(t, dtau, x, error, spent)
    }

    /// After recovery's Newton steps (`spent` evaluations) from the pinned error `error`: X and
    /// Λ simulated at x (one evaluation), their defects zero and F_U pinned there (one more).
    /// Recovery lowered single shooting's residual; multiple shooting's own, with the defects,
    /// may not have fallen: a jump of the measured state sits in the first defect, which the
    /// continuation takes away, while Newton at the jumped state can go far (the pushed
    /// cart-pole: 1.0 before, 160–500 after). Then the start is put back, and F_U and the
    /// defects pinned there again (one more evaluation).
    fn pin_recovered(
        &mut self,
        t: f64,
        dtau: f64,
        x: &[f64],
        error: f64,
        spent: usize,
    ) -> Result<(usize, Option<f64>), Error> {
        self.trajectories = false;
        self.ensure_trajectories(t, dtau, x)?;
        let after = self.pinned(t, dtau, x)?;
        if after.is_nan() || after > error {
            self.exchange_start();
            self.core.start.clear();
            self.pinned(t, dtau, x)?;
            return Ok((spent + 4, None));
        }
        Ok((spent + 3, Some(after)))
    }
}

impl<O: Ocp> MultipleShooting<O> {
    /// The expansion: Ẋ, Λ̇ (and the closed-form dummies' rates) along U̇ = U̇₀ + Σⱼ yⱼ·vⱼ, from
    /// G(U̇₀) and the responses recorded for each Krylov vector vⱼ (GMRES' coefficients yⱼ), and
    /// the direction over all of U from GMRES' on the kept unknowns.
    fn expand_direction(&mut self) {
        let Core { ocp, nlp, u, .. } = &self.core;
        let (nx, h) = (ocp.dims().nx, self.core.settings.fd_step);
        let closed = self.dummies == Dummies::ClosedForm;
        let b = &mut self.buffers;
        let coefficients = b.gmres.coefficients();
        let (base, responses) = (&self.base, &self.responses);
        let of: [fn(&Record) -> &[f64]; 2] = [Record::states, Record::costates];
        let rates = [&mut self.xs_dot, &mut self.ls_dot];
        for ((rate, stored), of) in rates.into_iter().zip([&self.xs, &self.ls]).zip(of) {
            let (rate, stored, base) = (&mut rate[nx..], &stored[nx..], &of(base)[nx..]);
            expand(
                rate,
                stored,
                base,
                |j| &of(responses.get(j))[nx..],
                coefficients,
                h,
            );
        }
        let (kept, delta_kept) = (&self.kept[..], &self.delta_kept);
        let delta = &mut b.direction;
        delta.fill(0.0);
        nlp.stage_layout(ocp)
            .kept(kept, closed)
            .scatter_add(delta_kept, 1.0, delta);
        if closed {
            // The stored values, gathered from U, then their rates, scattered into it.
            let slots = &self.dummy_slots;
            let (stored, rates) = self.dummy_rates.split_at_mut(slots.len());
            gather(slots, u, stored);
            let d = |j| &responses.get(j).d[..];
            expand(rates, stored, &base.d, d, coefficients, h);
            for (&r, &slot) in rates.iter().zip(slots.iter()) {
                delta[slot] = r;
            }
        }
    }
}

impl<O: Ocp> Solver for MultipleShooting<O> {
    type Problem = O;

    fn core(&self) -> &Core<O> {
        &self.core
    }

    fn core_mut(&mut self) -> &mut Core<O> {
        &mut self.core
    }

    /// X and Λ are simulated again from the new U at the next update.
    fn solution_replaced(&mut self) {
        self.trajectories = false;
    }

    /// The stored states x₀..x_N (x₀ the state of the last update; empty before the first
    /// update or [`set_trajectories`](MultipleShooting::set_trajectories)).
    fn predicted_next_state(&self) -> &[f64] {
        &self.buffers.x_next
    }

    fn anchor_prediction(&mut self) {
        self.core.path.anchor_at(&self.buffers.x_next);
    }

    fn exchange_start(&mut self) -> bool {
        let rest = [
            &mut self.xs[..],
            &mut self.ls[..],
            &mut self.xs_dot[..],
            &mut self.ls_dot[..],
        ];
        let exchanged = self.core.exchange_start(&mut self.buffers.x_next, rest);
        // Both the start and a finished update hold trajectories.
        self.trajectories |= exchanged;
        exchanged
    }

    fn predicted_states(&self) -> &[f64] {
        if self.trajectories {
            &self.xs
        } else {
            &[]
        }
    }

    /// √(‖F_U‖² + ‖dx‖² + ‖dλ‖²) of the current solution and trajectories.
    fn optimality_error(&mut self, t: f64, x: &[f64]) -> Result<f64, Error> {
        self.core.check_update(t, x)?;
        let dtau = self.core.stage_length(t);
        self.error_before(t, dtau, x)
    }

    /// U ← U + Δt·U̇, X ← X + Δt·Ẋ, Λ ← Λ + Δt·Λ̇; on `Err` the solution and trajectories are
    /// left as they were.
    fn update(&mut self, t: f64, x: &[f64]) -> Result<UpdateInfo, Error> {
        relaxing(self, t, x)
    }
}

/// F_U of U at `at` along the stored trajectories X, Λ into `res`, and their defects into
/// `defect_x`, `defect_l`; returns the full optimality error √(‖F_U‖² + ‖dx‖² + ‖dλ‖²).
fn pinned_error<O: Ocp>(
    ocp: &O,
    nlp: &mut Nlp,
    at: &At<'_>,
    (u, xs, ls): (&[f64], &[f64], &[f64]),
    res: &mut [f64],
    (defect_x, defect_l): (&mut [f64], &mut [f64]),
) -> Result<f64, Error> {
    let mut traj = Trajectory::Pinned {
        xs,
        ls,
        x_defect: &mut *defect_x,
        l_defect: &mut *defect_l,
    };
    nlp.evaluate(ocp, at.t, at.dtau, at.x, u, &mut traj, res)?;
    let nx = ocp.dims().nx;
    let sq = |v: &[f64]| dot(v, v);
    Ok(math::sqrt(
        sq(res) + sq(&defect_x[nx..]) + sq(&defect_l[nx..]),
    ))
}

/// The trajectories of one evaluation along the offset recursions: states and costates,
/// (N + 1)·NX each as the NLP keeps them (slot 0 not read), and the dummy values per stage
/// `[s | μ]` (written by closed-form evaluations only). Taken from the NLP by exchanging buffers,
/// not by copying.
#[derive(Debug, Clone)]
struct Record {
    x: Vec<f64>,
    l: Vec<f64>,
    d: Vec<f64>,
}

impl Record {
    fn new(n: usize, nd: usize) -> Self {
        Record {
            x: vec![0.0; n],
            l: vec![0.0; n],
            d: vec![0.0; nd],
        }
    }

    /// The states.
    fn states(&self) -> &[f64] {
        &self.x
    }

    /// The costates.
    fn costates(&self) -> &[f64] {
        &self.l
    }

    /// Takes the trajectories of the NLP's last evaluation, leaving it this record's old
    /// buffers to overwrite.
    fn take(&mut self, nlp: &mut Nlp) {
        nlp.exchange_trajectories(&mut self.x, &mut self.l, &mut self.d);
    }
}

/// The trajectories of each Krylov vector vⱼ's evaluation G(U̇₀ + vⱼ).
#[derive(Debug, Clone)]
struct Responses(Vec<Record>);

impl Responses {
    fn new(kmax: usize, n: usize, nd: usize) -> Self {
        Responses(vec![Record::new(n, nd); kmax])
    }

    fn get(&self, j: usize) -> &Record {
        &self.0[j]
    }

    /// Takes the NLP's last evaluation as vector j's.
    fn take(&mut self, j: usize, nlp: &mut Nlp) {
        self.0[j].take(nlp);
    }
}

/// `A·v = (G(U_s + h·v) − G(U_s))/h` on the unknowns GMRES sees, U_s = U + h·U̇₀ and G the
/// residual along the offset recursions; records each application's trajectory response.
struct Condensed<'a, O: Ocp> {
    ocp: &'a O,
    nlp: &'a mut Nlp,
    t: f64,
    dtau: f64,
    x: &'a [f64],
    u: &'a [f64],
    res_base: &'a [f64],
    u_trial: &'a mut [f64],
    y: &'a mut [f64],
    h: f64,
    offset_x: &'a [f64],
    offset_l: &'a [f64],
    dummies: Option<&'a [f64]>,
    kept: &'a [usize],
    responses: &'a mut Responses,
    applied: usize,
    /// The dummy rows' right preconditioner, where the dummies are unknowns.
    blocks: Option<&'a mut DummyBlocks>,
}

impl<O: Ocp> LinearOperator for Condensed<'_, O> {
    fn dim(&self) -> usize {
        self.kept.len()
    }

    fn apply(&mut self, v: &[f64], out: &mut [f64]) -> Result<(), Error> {
        // Every unknown kept, or the closed-form dummies' rows condensed out: then the kept
        // rows by their blocks, constants where the model fixes its stage layout.
        let all = self.kept.len() == self.u.len();
        if let Some(p) = self.blocks.as_deref_mut() {
            p.step(self.u, v, self.h, self.u_trial);
        } else {
            let kept = self.nlp.stage_layout(self.ocp).kept(self.kept, !all);
            kept.step(self.u, v, self.h, self.u_trial);
        }
        let mut traj = Trajectory::Offset {
            x_offset: self.offset_x,
            l_offset: self.offset_l,
            dummies: self.dummies,
        };
        // Every unknown kept: the quotient goes straight to `out`; otherwise F goes to `y` and
        // only the kept rows are formed.
        let kept = (!all).then_some((self.kept, &mut *self.y));
        self.nlp.difference_quotient(
            self.ocp,
            self.t,
            self.dtau,
            self.x,
            self.u_trial,
            &mut traj,
            self.res_base,
            self.h,
            kept,
            out,
        )?;
        self.responses.take(self.applied, self.nlp);
        self.applied += 1;
        Ok(())
    }
}

/// Simulates X and Λ from U at `(t, Δτ, x)` into `xs`, `ls` (one residual evaluation, into
/// `res`), their rates zero.
#[allow(clippy::too_many_arguments)]
fn simulate<O: Ocp>(
    ocp: &O,
    nlp: &mut Nlp,
    (t, dtau, x): (f64, f64, &[f64]),
    u: &[f64],
    res: &mut [f64],
    xs: &mut [f64],
    ls: &mut [f64],
    (xs_dot, ls_dot): (&mut [f64], &mut [f64]),
) -> Result<(), Error> {
    nlp.residual(ocp, t, dtau, x, u, res)?;
    xs.copy_from_slice(nlp.states());
    ls.copy_from_slice(nlp.costates());
    xs_dot.fill(0.0);
    ls_dot.fill(0.0);
    Ok(())
}

impl<O: Ocp> Shooting for MultipleShooting<O> {
    const RELAX_WITHOUT_STEP: bool = true;
    const SHORTER_WITH_BARRIERS: bool = false;

    fn parts(&mut self) -> (&mut Core<O>, &mut Buffers) {
        (&mut self.core, &mut self.buffers)
    }

    /// X and Λ simulated from U where they are not set; the pinned error.
    fn error_before(&mut self, t: f64, dtau: f64, x: &[f64]) -> Result<f64, Error> {
        self.ensure_trajectories(t, dtau, x)?;
        self.pinned(t, dtau, x)
    }

    fn recover(&mut self, t: f64, dtau: f64, x: &[f64], error: f64) -> Result<Recovered, Error> {
        let (evaluations, error) = self.recover_pinned(t, dtau, x, error)?;
        Ok(Recovered {
            evaluations,
            error,
            fraction: None,
        })
    }

    /// The defects' offsets (1 − hζ) times them (and the closed-form dummies'), U + h·U̇₀ on the
    /// kept unknowns, G(U̇₀) there with its trajectories, and b = −ζF_U − (G(U̇₀) − F_U)/h on
    /// the kept rows.
    fn linearise(&mut self, times: &Times) -> Result<(), Error> {
        let s = self.core.settings;
        let h = s.fd_step;
        let decay = 1.0 - h * s.zeta();
        scaled(decay, &self.defect_x, &mut self.offset_x);
        scaled(decay, &self.defect_l, &mut self.offset_l);
        let closed = self.dummies == Dummies::ClosedForm;
        let b = &mut self.buffers;
        if closed {
            for (o, &slot) in self.dummy_offsets.iter_mut().zip(&self.dummy_slots) {
                *o = decay * b.res[slot];
            }
        }
        let Core {
            ocp, nlp, u, udot, ..
        } = &mut self.core;
        let kept: &[usize] = &self.kept;
        let mut traj = Trajectory::Offset {
            x_offset: &self.offset_x,
            l_offset: &self.offset_l,
            dummies: closed.then_some(&self.dummy_offsets[..]),
        };
        // With the closed-form dummies condensed out, the kept rows by their blocks (constants
        // where the model fixes its stage layout); otherwise every row is kept.
        let rows = nlp.stage_layout(ocp).kept(kept, closed);
        let udot0 = &mut self.udot0;
        rows.gather(udot, udot0);
        rows.step(u, udot0, h, &mut b.u_shift);
        let (ts, dtau_s) = (times.ts, times.dtau_s);
        nlp.evaluate(
            ocp,
            ts,
            dtau_s,
            &b.x_shift,
            &b.u_shift,
            &mut traj,
            &mut b.res_shift,
        )?;
        self.base.take(nlp);
        rhs(s.zeta(), h, &b.res, &b.res_shift, &mut b.b);
        rows.gather(&b.b, &mut self.b_kept);
        Ok(())
    }

    /// GMRES on the condensed operator (A·P⁻¹ where the dummy rows are preconditioned unknowns,
    /// see `precondition`), then the direction and the trajectories' rates by the expansion
    /// (`expand_direction`).
    fn solve(&mut self, times: &Times, more: (usize, f64)) -> Result<GmresInfo, Error> {
        let s = self.core.settings;
        let h = s.fd_step;
        let closed = self.dummies == Dummies::ClosedForm;
        let Core {
            ocp, nlp, blocks, ..
        } = &mut self.core;
        let b = &mut self.buffers;
        let kept: &[usize] = &self.kept;
        let (ts, dtau_s) = (times.ts, times.dtau_s);
        let precondition = !closed && blocks.factor(ocp, nlp, ts, dtau_s, &b.u_shift);
        let delta_kept = &mut self.delta_kept;
        let mut op = Condensed {
            ocp,
            nlp,
            t: ts,
            dtau: dtau_s,
            x: &b.x_shift,
            u: &b.u_shift,
            res_base: &b.res_shift,
            u_trial: &mut b.u_trial,
            y: &mut self.full,
            h,
            offset_x: &self.offset_x,
            offset_l: &self.offset_l,
            dummies: closed.then_some(&self.dummy_offsets[..]),
            kept,
            responses: &mut self.responses,
            applied: 0,
            blocks: precondition.then_some(&mut *blocks),
        };
        let (kmax, tolerance) = (s.kmax, s.gmres_tolerance);
        let b_kept = &self.b_kept;
        let info = b
            .gmres
            .solve_within(&mut op, b_kept, delta_kept, tolerance, kmax, more)?;
        if precondition {
            // The step is P⁻¹ times GMRES' solution (the expansion's responses are of P⁻¹·vⱼ).
            blocks.apply_inverse(delta_kept);
        }
        for (d, ud) in delta_kept.iter_mut().zip(self.udot0.iter()) {
            *d += *ud;
        }
        self.expand_direction();
        let directions = [&self.buffers.direction, &self.xs_dot, &self.ls_dot];
        if directions.iter().any(|v| first_non_finite(v).is_some()) {
            return Err(Error::NonFiniteDirection);
        }
        Ok(info)
    }

    /// U + dt·U̇ (dummy inputs kept at |s| ≥ S_MIN where they are in closed form), X + dt·Ẋ with
    /// x₀ the measured state, Λ + dt·Λ̇, for dt the fraction of the sampling time.
    fn build(&mut self, fraction: f64, x: &[f64]) {
        let dt = fraction * self.core.settings.sampling_time;
        let b = &mut self.buffers;
        let u = &mut b.candidate;
        advance(&self.core.u, &b.direction, dt, u);
        // A dummy input through zero would make its closed form singular: keep |s| ≥ S_MIN
        // (the defect this leaves decays like any other).
        let layout = self.core.nlp.layout;
        let closed = self.dummies == Dummies::ClosedForm;
        for i in (0..layout.stages).filter(|_| closed) {
            for v in &mut u[layout.dummy(i)] {
                if v.abs() < S_MIN {
                    *v = S_MIN.copysign(*v);
                }
            }
        }
        advance(&self.xs, &self.xs_dot, dt, &mut self.xs_new);
        advance(&self.ls, &self.ls_dot, dt, &mut self.ls_new);
        self.xs_new[..x.len()].copy_from_slice(x);
    }

    /// The stored trajectory of the candidate.
    fn outside(&mut self, times: &Times) -> Result<Domain, Error> {
        let Core { ocp, nlp, .. } = &mut self.core;
        let (t, dtau) = (times.t_next, times.dtau_next);
        nlp.domain(ocp, t, dtau, Some(&self.xs_new), &self.buffers.candidate)
    }

    /// The defects and the closed-form rows decay exactly at ζ: the estimate's rest.
    fn estimate(&mut self, start: f64) -> Option<f64> {
        let s = &self.core.settings;
        let b = &mut self.buffers;
        let (kept, res) = (&self.kept, &b.res);
        let f = kept.iter().map(|&i| res[i]);
        let rest = || {
            let solved: f64 = kept.iter().map(|&i| res[i] * res[i]).sum();
            math::sqrt((start * start - solved).max(0.0))
        };
        let b_kept = &mut self.b_kept;
        estimated_error(s.zeta(), s.sampling_time, &b.gmres, f, rest, b_kept)
    }

    /// The pinned error of the candidate at the predicted next state.
    fn error_after(&mut self, times: &Times) -> Result<f64, Error> {
        let Core { ocp, nlp, .. } = &mut self.core;
        let b = &mut self.buffers;
        let at = At::fixed(times.t_next, times.dtau_next, &b.x_next);
        let candidate = (&b.candidate[..], &self.xs_new[..], &self.ls_new[..]);
        let defects = (&mut self.defect_x[..], &mut self.defect_l[..]);
        pinned_error(ocp, nlp, &at, candidate, &mut b.res_next, defects)
    }

    /// X and Λ become the candidate's.
    fn commit(&mut self) {
        core::mem::swap(&mut self.xs, &mut self.xs_new);
        core::mem::swap(&mut self.ls, &mut self.ls_new);
    }
}
