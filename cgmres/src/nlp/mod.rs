//! The NLP both solvers share: the optimality residual F(U; t, x) of the discretised problem, by
//! a forward state recursion and a backward costate recursion, along simulated, offset or
//! pinned trajectories ([`Trajectory`]).
//!
//! The discretised problem on stages tᵢ = t + i·Δτ, Δτ = T/N, is
//!
//! ```text
//! J = φ(t_N, x_N) + Σᵢ Δτ·[ L(tᵢ, xᵢ, uᵢ) + μᵢᵀC(tᵢ, xᵢ, uᵢ) + Σ_barriers B(z) + Σ_dummies (μ(ψ(z) + s²) − r·s) ]
//! x_{i+1} = Φᵢ(xᵢ, uᵢ)   (Euler or RK4 with sub-steps)
//! ```
//!
//! and F = ∇_U J / Δτ, which for Euler is exactly Ohtsuka's H_u with λ_{i+1}.

use crate::discretisation::integrator::Stepper;
use crate::discretisation::layout::Layout;
use crate::error::Error;
use crate::linalg::vector::{first_non_finite, gather_quotient_blocks, quotient};
use crate::model::inequality::{
    cost_slope, inside, DummyRow, Inequality, Role, Rows, SemiSmoothRow,
};
use crate::model::ocp::{stored, Ocp};
use crate::settings::Integrator;
use alloc::{vec, vec::Vec};

pub(crate) mod inequalities;
pub(crate) mod signals;

use inequalities::Inequalities;
use signals::{Grid, Signals};

/// Up to this many states, the stage loop sums H_x in a local array (see `evaluate_unchecked`).
const LOCAL_GX: usize = 16;

/// Up to this many stage inequalities, the stage loop keeps z and its weights in local arrays.
const LOCAL_Z: usize = 16;

/// Where the stage states xᵢ and costates λᵢ of an evaluation come from.
///
/// Offsets and defects are stored like the states, (N + 1)·NX values with slot i for stage i
/// (slot 0 of each is unused).
#[derive(Debug)]
pub(crate) enum Trajectory<'a> {
    /// Single shooting: x by simulation from x0, λ by the adjoint recursion from φ_x.
    Simulated,
    /// Both recursions with an offset at every stage: x_{i+1} = Φᵢ(xᵢ) + dx_{i+1},
    /// λ_N = φ_x(x_N) + dλ_N and λᵢ = Ψᵢ(xᵢ, λᵢ₊₁) + dλᵢ (Ψ the discrete adjoint step).
    ///
    /// With `dummies`, the dummy inputs and their multipliers are not read from U but solved
    /// from their rows linearised at U's (s₀, μ₀), with offsets per stage `[e_s (ND) | e_ψ (ND)]`:
    /// ψ(z) + s₀² + 2s₀(s − s₀) = e_ψ and 2μ₀s₀ + 2s₀(μ − μ₀) + 2μ₀(s − s₀) − r = e_s; the values
    /// are kept ([`Nlp::dummy_values`]).
    Offset {
        x_offset: &'a [f64],
        l_offset: &'a [f64],
        dummies: Option<&'a [f64]>,
    },
    /// Stored trajectories X and Λ; writes their defects dx_{i+1} = X_{i+1} − Φᵢ(Xᵢ),
    /// dλ_N = Λ_N − φ_x(X_N) and dλᵢ = Λᵢ − Ψᵢ(Xᵢ, Λᵢ₊₁).
    Pinned {
        xs: &'a [f64],
        ls: &'a [f64],
        x_defect: &'a mut [f64],
        l_defect: &'a mut [f64],
    },
}

/// Where a candidate's prediction is, against the barriers' domains.
#[derive(Debug)]
pub(crate) enum Domain {
    /// Inside every barrier's domain.
    Inside,
    /// Outside one: the error names the first stage and inequality.
    Outside(Error),
}

/// The stage grid of a forward pass: stage i's time, states and signals.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StageGrid<'a> {
    t: f64,
    dtau: f64,
    nx: usize,
    nw: usize,
    stride: usize,
    /// The states, slot i for stage i ((N + 1)·NX values).
    xs: &'a [f64],
    w: &'a [f64],
}

impl StageGrid<'_> {
    /// Stage i's (tᵢ, xᵢ, wᵢ) (the terminal ones at i = N).
    #[inline(always)]
    pub(crate) fn at(&self, i: usize) -> (f64, &[f64], &[f64]) {
        let (nx, at) = (self.nx, i * self.stride);
        let ti = self.t + i as f64 * self.dtau;
        (
            ti,
            &self.xs[i * nx..(i + 1) * nx],
            &self.w[at..at + self.nw],
        )
    }
}

/// [`Nlp::stages`]: the grid of the last forward pass, the layout, the inequality set, and
/// scratch for a stage's inequality values (z, NI), their weights (NI), an H_x (NX) and the
/// terminal inequality values (NTI).
pub(crate) struct Stages<'a> {
    pub(crate) grid: StageGrid<'a>,
    pub(crate) layout: Layout,
    pub(crate) inequalities: &'a Inequalities,
    pub(crate) z: &'a mut [f64],
    pub(crate) z_weights: &'a mut [f64],
    pub(crate) gx: &'a mut [f64],
    pub(crate) zt: &'a mut [f64],
}

/// Workspace and fixed structure of the residual, allocated once.
#[derive(Debug, Clone)]
pub(crate) struct Nlp {
    pub(crate) layout: Layout,
    integrator: Integrator,
    /// The stage maps and their adjoints.
    stepper: Stepper,
    /// The model's caches of the Euler steps, `max(NCACHE, 1)` values a stage (at least one,
    /// so that the stage loops walk them as chunks), the first NCACHE of each used.
    caches: Vec<f64>,
    /// The inequalities as the stage loop reads them.
    inequalities: Inequalities,
    /// z_T and the weights of its gradient.
    zt: Vec<f64>,
    zt_weights: Vec<f64>,
    signals: Signals,
    xs: Vec<f64>,
    /// The costates of the last backward pass, slot i for λᵢ (slot 0 unused).
    ls: Vec<f64>,
    /// The dummy inputs and multipliers solved by the last condensed evaluation, per stage
    /// `[s (ND) | μ (ND)]`.
    dummy_values: Vec<f64>,
    gx: Vec<f64>,
    z: Vec<f64>,
    z_weights: Vec<f64>,
}

impl Nlp {
    /// The stage integrator (never `Auto`: resolved where the NLP is built).
    pub(crate) fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// Reads the problem's inequalities to fix the layout.
    pub(crate) fn new<O: Ocp>(
        ocp: &O,
        stages: usize,
        integrator: Integrator,
    ) -> Result<Self, Error> {
        let inequalities = Inequalities::read(ocp)?;
        let (nd, nf) = inequalities.counts();
        let layout = Layout {
            nu: ocp.dims().nu,
            nd,
            nc: ocp.dims().nc,
            nf,
            stages,
            terminal: ocp.dims().ntc,
        };
        let integrator = integrator.resolved();
        let stepper = Stepper::new(ocp.dims(), integrator, stages);
        let samples = stepper.samples();
        let grid = Grid::new(ocp.dims(), stages, samples);
        Ok(Nlp {
            layout,
            integrator,
            stepper,
            caches: vec![0.0; stages * ocp.dims().ncache.max(1)],
            inequalities,
            zt: vec![0.0; ocp.dims().nti],
            zt_weights: vec![0.0; ocp.dims().nti],
            signals: Signals::new(grid, stages, samples, integrator),
            xs: vec![0.0; (stages + 1) * ocp.dims().nx],
            ls: vec![0.0; (stages + 1) * ocp.dims().nx],
            dummy_values: vec![0.0; stages * 2 * nd],
            gx: vec![0.0; ocp.dims().nx],
            z: vec![0.0; ocp.dims().ni],
            z_weights: vec![0.0; ocp.dims().ni],
        })
    }

    /// Re-reads the inequalities (their bounds and weights may change between updates) and
    /// forgets the cached signals (they may depend on parameters).
    /// A relaxation in force is kept (recomputed from the new values).
    pub(crate) fn refresh<O: Ocp>(&mut self, ocp: &O) -> Result<(), Error> {
        self.inequalities.refresh(ocp)?;
        self.signals.forget();
        Ok(())
    }

    /// The layout with the stage sizes as constants where the model fixes them (NU, NC, and
    /// the methods' numbers of `Ocp::STAGE_METHODS`), so that loops over stages unroll.
    #[inline(always)]
    pub(crate) fn stage_layout<O: Ocp>(&self, ocp: &O) -> Layout {
        let (nd, nf) = O::STAGE_METHODS.map_or((self.layout.nd, self.layout.nf), |m| {
            (m.dummies.len(), m.semismooth.len())
        });
        Layout {
            nu: ocp.dims().nu,
            nc: ocp.dims().nc,
            nd,
            nf,
            ..self.layout
        }
    }

    /// The inequalities as the NLP evaluates them.
    pub(crate) fn inequalities(&self) -> &Inequalities {
        &self.inequalities
    }

    /// The inequalities, to relax or restore for an update.
    pub(crate) fn inequalities_mut(&mut self) -> &mut Inequalities {
        &mut self.inequalities
    }

    /// The predicted states of the last forward pass, (N + 1)·NX values.
    pub(crate) fn states(&self) -> &[f64] {
        &self.xs
    }

    /// The costates of the last backward pass, (N + 1)·NX values, slot i for λᵢ (slot 0 unused).
    pub(crate) fn costates(&self) -> &[f64] {
        &self.ls
    }

    /// Exchanges the trajectories of the last evaluation (states, costates, dummy values) with
    /// buffers of the same lengths, which the next evaluation overwrites.
    pub(crate) fn exchange_trajectories(
        &mut self,
        xs: &mut Vec<f64>,
        ls: &mut Vec<f64>,
        dummy_values: &mut Vec<f64>,
    ) {
        debug_assert_eq!(
            (xs.len(), ls.len(), dummy_values.len()),
            (self.xs.len(), self.ls.len(), self.dummy_values.len())
        );
        core::mem::swap(&mut self.xs, xs);
        core::mem::swap(&mut self.ls, ls);
        core::mem::swap(&mut self.dummy_values, dummy_values);
    }

    /// The dummy inputs and multipliers of the last condensed evaluation, per stage
    /// `[s (ND) | μ (ND)]`.
    pub(crate) fn dummy_values(&self) -> &[f64] {
        &self.dummy_values
    }

    /// The signal grid.
    pub(crate) fn signals(&mut self) -> &mut Signals {
        &mut self.signals
    }

    /// The forward recursion: fills the predicted states from x0 with the inputs in `u`.
    pub(crate) fn forward<O: Ocp>(
        &mut self,
        ocp: &O,
        t: f64,
        dtau: f64,
        x0: &[f64],
        u: &[f64],
        traj: &mut Trajectory<'_>,
    ) -> Result<(), Error> {
        // One loop per kind of integrator and of trajectory, so that none tests either at
        // every stage.
        if self.stepper.is_euler() {
            self.forward_kinds::<O, true>(ocp, t, dtau, x0, u, traj)?;
        } else {
            self.forward_kinds::<O, false>(ocp, t, dtau, x0, u, traj)?;
        }
        Ok(())
    }

    /// [`forward`](Nlp::forward) with the integrator known to be Euler (`EULER`) or read at
    /// each stage: [`forward_stages`](Nlp::forward_stages), one loop per kind of trajectory.
    /// Returns the signal grid's slot.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn forward_kinds<O: Ocp, const EULER: bool>(
        &mut self,
        ocp: &O,
        t: f64,
        dtau: f64,
        x0: &[f64],
        u: &[f64],
        traj: &mut Trajectory<'_>,
    ) -> Result<usize, Error> {
        let slot = self.signals.slot(ocp, t, dtau)?;
        self.xs[..ocp.dims().nx].copy_from_slice(x0);
        match traj {
            Trajectory::Simulated => {
                self.forward_stages::<O, EULER>(ocp, t, dtau, u, slot, None, None)
            }
            Trajectory::Offset { x_offset, .. } => {
                self.forward_stages::<O, EULER>(ocp, t, dtau, u, slot, Some(x_offset), None)
            }
            Trajectory::Pinned { xs, x_defect, .. } => {
                let pinned = Some((&**xs, &mut **x_defect));
                self.forward_stages::<O, EULER>(ocp, t, dtau, u, slot, None, pinned)
            }
        }
        Ok(slot)
    }

    /// The forward recursion's stages from `xs[..NX]`, with the trajectory's state offsets, or
    /// pinned to stored states (writing their defects).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn forward_stages<O: Ocp, const EULER: bool>(
        &mut self,
        ocp: &O,
        t: f64,
        dtau: f64,
        u: &[f64],
        slot: usize,
        offsets: Option<&[f64]>,
        mut pinned: Option<(&[f64], &mut [f64])>,
    ) {
        let (nx, nw) = (ocp.dims().nx, ocp.dims().nw);
        let stride = self.signals.samples() * nw;
        let (w, time) = (self.signals.w(slot), self.signals.time(slot));
        let (sd, nu) = (self.stage_layout(ocp).stage_dim(), ocp.dims().nu);
        let Nlp {
            xs,
            stepper,
            caches,
            layout,
            ..
        } = self;
        // xᵢ and xᵢ₊₁ as consecutive chunks: no index arithmetic or checks on the recursion.
        let mut states = xs[..(layout.stages + 1) * nx].chunks_exact_mut(nx.max(1));
        let Some(mut xi) = states.next() else {
            return;
        };
        debug_assert!(u.len() >= layout.stages * sd);
        let inputs = u.chunks_exact(sd.max(1));
        // The time values and caches in blocks of at least one value a stage, so that these
        // chunks never end the walk.
        let times = time.chunks_exact(ocp.dims().ntime.max(1));
        let caches = caches.chunks_exact_mut(ocp.dims().ncache.max(1));
        let stages = states.zip(inputs).zip(times).zip(caches).enumerate();
        for (i, (((xn, ui), time), cache)) in stages {
            let ti = t + i as f64 * dtau;
            let ui = &ui[..nu];
            let wi = &w[i * stride..(i + 1) * stride];
            let time = &time[..ocp.dims().ntime];
            // Slices of the fixed length NX, so that these loops unroll.
            let next = (i + 1) * nx;
            let offset = offsets.map(|d| &d[next..][..nx]);
            stepper.forward::<O, EULER>(ocp, i, ti, dtau, xi, ui, wi, time, offset, cache, xn);
            if let Some((xs, x_defect)) = &mut pinned {
                pin::<O>(xn, &xs[next..][..nx], &mut x_defect[next..][..nx]);
            }
            xi = xn;
        }
    }

    /// F(U; t, x0) into `out`, single shooting.
    pub(crate) fn residual<O: Ocp>(
        &mut self,
        ocp: &O,
        t: f64,
        dtau: f64,
        x0: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), Error> {
        self.evaluate(ocp, t, dtau, x0, u, &mut Trajectory::Simulated, out)
    }

    /// The input part of the residual, F_U = ∂H/∂(u, s, μ) at every stage, along the states and
    /// costates that `traj` gives, into `out`; a non-finite value is an error naming its stage.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn evaluate<O: Ocp>(
        &mut self,
        ocp: &O,
        t: f64,
        dtau: f64,
        x0: &[f64],
        u: &[f64],
        traj: &mut Trajectory<'_>,
        out: &mut [f64],
    ) -> Result<(), Error> {
        self.evaluate_unchecked(ocp, t, dtau, x0, u, traj, out)?;
        match first_non_finite(out) {
            Some(p) => Err(self.non_finite(p)),
            None => Ok(()),
        }
    }

    /// The error for a non-finite residual entry at position `p`.
    fn non_finite(&self, p: usize) -> Error {
        Error::NonFiniteResidual {
            stage: p / self.layout.stage_dim(),
        }
    }

    /// `out = (F(U) − base)/h`, F as [`evaluate`](Nlp::evaluate) gives it along `traj`: a
    /// forward-difference product. F is checked for finiteness in the quotient's own pass (the
    /// same error, naming the stage).
    ///
    /// With `kept = Some((index, full))`, F goes to `full` and only its rows `index` are formed,
    /// `out[k]` from row `index[k]`: the condensed operator's product, whose rows are the stage
    /// layout's condensed blocks (copied whole). Only those rows are checked, by their quotients
    /// (so a quotient that overflows is the same error).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn difference_quotient<O: Ocp>(
        &mut self,
        ocp: &O,
        t: f64,
        dtau: f64,
        x0: &[f64],
        u: &[f64],
        traj: &mut Trajectory<'_>,
        base: &[f64],
        h: f64,
        kept: Option<(&[usize], &mut [f64])>,
        out: &mut [f64],
    ) -> Result<(), Error> {
        let bad = match kept {
            None => {
                self.evaluate_unchecked(ocp, t, dtau, x0, u, traj, out)?;
                quotient(out, base, h)
            }
            Some((index, full)) => {
                self.evaluate_unchecked(ocp, t, dtau, x0, u, traj, full)?;
                let rows = self.stage_layout(ocp).kept_rows(index, true);
                gather_quotient_blocks(rows, full, base, h, out)
            }
        };
        match bad {
            Some(p) => Err(self.non_finite(p)),
            None => Ok(()),
        }
    }

    /// [`evaluate`](Nlp::evaluate) without its check that `out` is finite.
    #[allow(clippy::too_many_arguments)]
    fn evaluate_unchecked<O: Ocp>(
        &mut self,
        ocp: &O,
        t: f64,
        dtau: f64,
        x0: &[f64],
        u: &[f64],
        traj: &mut Trajectory<'_>,
        out: &mut [f64],
    ) -> Result<(), Error> {
        // The stage loop compiled for Euler apart, so that it does not test the integrator at
        // every stage.
        if self.stepper.is_euler() {
            self.evaluate_stages::<O, true>(ocp, t, dtau, x0, u, traj, out)
        } else {
            self.evaluate_stages::<O, false>(ocp, t, dtau, x0, u, traj, out)
        }
    }

    /// [`evaluate_unchecked`](Nlp::evaluate_unchecked) with the integrator known to be Euler
    /// (`EULER`) or read at each stage.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn evaluate_stages<O: Ocp, const EULER: bool>(
        &mut self,
        ocp: &O,
        t: f64,
        dtau: f64,
        x0: &[f64],
        u: &[f64],
        traj: &mut Trajectory<'_>,
        out: &mut [f64],
    ) -> Result<(), Error> {
        // The forward recursion, already dispatched on the integrator.
        let slot = self.forward_kinds::<O, EULER>(ocp, t, dtau, x0, u, traj)?;
        let (nx, nw) = (ocp.dims().nx, ocp.dims().nw);
        let stride = self.signals.samples() * nw;
        let n = self.layout.stages;
        // The stage layout's sizes, constants where the model fixes its methods' numbers.
        let stage = self.stage_layout(ocp);
        let Nlp {
            layout,
            stepper,
            caches,
            inequalities,
            signals,
            xs,
            ls,
            dummy_values,
            gx,
            z,
            z_weights,
            zt,
            zt_weights,
            ..
        } = self;
        let (rows, specs) = (inequalities.rows(), inequalities.specs());
        let terminal_specs = inequalities.terminal();
        let (w, time) = (signals.w(slot), signals.time(slot));
        let tn = t + n as f64 * dtau;
        let mut outside = None;
        // The costates live in `ls`: stage i reads λᵢ₊₁ from slot i + 1 and writes slot i.
        let terminal = &mut ls[n * nx..];
        let (xn, wn) = (&xs[n * nx..], &w[n * stride..n * stride + nw]);
        let z_terminal = (terminal_specs, &mut zt[..], &mut zt_weights[..]);
        terminal_costate(
            ocp,
            (n, tn, xn, wn),
            layout,
            z_terminal,
            (u, out),
            terminal,
            &mut outside,
        );
        offset_costate::<O>(traj, n * nx, terminal);
        // The closed-form dummies' offsets, if this evaluation solves for them.
        let closed_offsets = match traj {
            Trajectory::Offset { dummies, .. } => *dummies,
            _ => None,
        };
        let context = Sweep {
            t,
            dtau,
            stage,
            w,
            stride,
            rows: StageRows::new::<O>(rows, specs, stage.nd, stage.nf),
            closed: closed_offsets,
        };
        let trajectories = (&xs[..], u, &mut *out, &mut ls[..], time, &caches[..]);
        let scratch = (
            &mut dummy_values[..],
            &mut z[..],
            &mut z_weights[..],
            &mut gx[..],
        );
        context.sweep::<O, EULER>(ocp, stepper, trajectories, scratch, traj, &mut outside);
        match outside {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The last forward pass, stage by stage, on the grid (t, Δτ): for a pass over the stages
    /// outside the evaluation (the preconditioner's slopes, recovery's re-seating, the
    /// barriers' domains, the Lagrangian). Fails only where the signals there are not finite.
    pub(crate) fn stages<O: Ocp>(
        &mut self,
        ocp: &O,
        t: f64,
        dtau: f64,
    ) -> Result<Stages<'_>, Error> {
        let slot = self.signals.slot(ocp, t, dtau)?;
        let nw = ocp.dims().nw;
        Ok(Stages {
            grid: StageGrid {
                t,
                dtau,
                nx: ocp.dims().nx,
                nw,
                stride: self.signals.samples() * nw,
                xs: &self.xs,
                w: self.signals.w(slot),
            },
            layout: self.layout,
            inequalities: &self.inequalities,
            z: &mut self.z,
            z_weights: &mut self.z_weights,
            gx: &mut self.gx,
            zt: &mut self.zt,
        })
    }

    /// The first stage at which the states with `u` leave a barrier's domain, on the grid
    /// (t, Δτ): [`Domain::Outside`] with the error that says where, else [`Domain::Inside`].
    /// The states are `xs` ((N + 1)·NX values, slot i for stage i: multiple shooting's stored
    /// trajectory), or with `None` those of the last forward pass.
    pub(crate) fn domain<O: Ocp>(
        &mut self,
        ocp: &O,
        t: f64,
        dtau: f64,
        xs: Option<&[f64]>,
        u: &[f64],
    ) -> Result<Domain, Error> {
        let Stages {
            grid,
            layout,
            inequalities,
            z,
            zt,
            ..
        } = self.stages(ocp, t, dtau)?;
        let grid = StageGrid {
            xs: xs.unwrap_or(grid.xs),
            ..grid
        };
        for i in 0..layout.stages {
            let (ti, xi, w0) = grid.at(i);
            ocp.inequalities(ti, xi, &u[layout.u(i)], w0, z);
            for (j, spec) in inequalities.specs().iter().enumerate() {
                if inequalities.role(j) == Role::Cost && !inside(spec, z[j]) {
                    return Ok(Domain::Outside(domain_error(spec, i, j, z[j])));
                }
            }
        }
        if ocp.dims().nti > 0 {
            let n = layout.stages;
            let (tn, xn, wn) = grid.at(n);
            ocp.terminal_inequalities(tn, xn, wn, zt);
            for (j, spec) in inequalities.terminal().iter().enumerate() {
                if !inside(spec, zt[j]) {
                    return Ok(Domain::Outside(domain_error(
                        spec,
                        n,
                        ocp.dims().ni + j,
                        zt[j],
                    )));
                }
            }
        }
        Ok(Domain::Inside)
    }
}

/// What every stage of the backward sweep reads, bound once per evaluation.
struct Sweep<'a> {
    t: f64,
    dtau: f64,
    /// The stage layout's sizes, constants where the model fixes its methods' numbers.
    stage: Layout,
    /// The signals, `stride` values per stage.
    w: &'a [f64],
    stride: usize,
    rows: StageRows<'a>,
    /// The closed-form dummies' offsets, if this evaluation solves for them.
    closed: Option<&'a [f64]>,
}

impl Sweep<'_> {
    /// The backward sweep, last stage first: stage i's rows of F from λᵢ₊₁ (the slot the stage
    /// before wrote, at first the terminal one) and its costate λᵢ into slot i of `ls` (stage
    /// 0's slot is not written). `trajectories` are the states, U, F, the costates, the time
    /// values and the caches; `scratch` the dummy values, z, its weights and H_x.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn sweep<O: Ocp, const EULER: bool>(
        &self,
        ocp: &O,
        stepper: &mut Stepper,
        (xs, u, out, ls, time, caches): (&[f64], &[f64], &mut [f64], &mut [f64], &[f64], &[f64]),
        (dummy_values, z, z_weights, gx): (&mut [f64], &mut [f64], &mut [f64], &mut [f64]),
        traj: &mut Trajectory<'_>,
        outside: &mut Option<Error>,
    ) {
        let (t, dtau, stride) = (self.t, self.dtau, self.stride);
        let (nx, nw, n) = (ocp.dims().nx, ocp.dims().nw, self.stage.stages);
        // Each stage's unknowns and rows split once, in U's stage layout.
        let stage = self.stage;
        let (nu, nd, nc, sd) = (stage.nu, stage.nd, stage.nc, stage.stage_dim());
        // Up to LOCAL_Z inequalities, z and its weights in local arrays: with the indices into
        // them constants (a model that declares its methods), in registers once the model is
        // inlined, rather than stored and loaded at each stage.
        let (mut z_local, mut z_weights_local) = ([0.0; LOCAL_Z], [0.0; LOCAL_Z]);
        let z = local_or(&mut z_local, z, ocp.dims().ni);
        let z_weights = local_or(&mut z_weights_local, z_weights, ocp.dims().ni);
        // Up to LOCAL_GX states, H_x is summed in a local array (in registers once the model is
        // inlined) rather than in `gx` through memory: on the costate recursion's critical path,
        // each of its terms was a store and a load per stage.
        let mut gx_local = [0.0; LOCAL_GX];
        // The stages' states, inputs, rows and costate slots as chunks, last stage first: no
        // index arithmetic or checks per stage.
        let (lam_slots, lam_terminal) = ls[..(n + 1) * nx].split_at_mut(n * nx);
        let mut lam_next: &[f64] = lam_terminal;
        let (ntime, ncache) = (ocp.dims().ntime.max(1), ocp.dims().ncache.max(1));
        let stages = xs[..n * nx]
            .chunks_exact(nx.max(1))
            .zip(u[..n * sd].chunks_exact(sd.max(1)))
            .zip(out[..n * sd].chunks_exact_mut(sd.max(1)))
            .zip(lam_slots.chunks_exact_mut(nx.max(1)))
            .zip(time[..n * ntime].chunks_exact(ntime))
            .zip(caches[..n * ncache].chunks_exact(ncache))
            .enumerate()
            .rev();
        for (i, (((((xi, ui), fi), lam_here), time), cache)) in stages {
            let ti = t + i as f64 * dtau;
            let (xi, lam_here) = (&xi[..ocp.dims().nx], &mut lam_here[..ocp.dims().nx]);
            let (ui, rest) = ui.split_at(nu);
            let (s, rest) = rest.split_at(nd);
            let (mu_c, rest) = rest.split_at(nc);
            let (mu_d, nu_ss) = rest.split_at(nd);
            let wi = &self.w[i * stride..(i + 1) * stride];
            let w0 = &wi[..nw];
            let (f_u, rest) = fi.split_at_mut(nu);
            let (f_s, rest) = rest.split_at_mut(nd);
            let (f_c, rest) = rest.split_at_mut(nc);
            let (f_d, f_f) = rest.split_at_mut(nd);
            if ocp.dims().ni > 0 {
                let closed = self.closed.map(|e| {
                    let at = 2 * nd * i..2 * nd * (i + 1);
                    (&e[at.clone()], &mut dummy_values[at])
                });
                let (at, unknowns) = ((i, ti, xi, ui, w0), (s, mu_d, nu_ss));
                let rows = (&mut *f_s, &mut *f_d, &mut *f_f);
                let z = (&mut *z, &mut *z_weights);
                self.rows
                    .evaluate(ocp, at, z, unknowns, rows, closed, outside);
            }
            if ocp.dims().nc > 0 {
                ocp.constraints(ti, xi, ui, w0, f_c);
            }
            let gx = local_or(&mut gx_local, gx, ocp.dims().nx);
            let time = &time[..ocp.dims().ntime];
            if O::OUT_OF_LINE && EULER && i > 0 {
                // The costate step and F_u formed in the model's code, H_x never stored (the
                // sums below: see `Ocp::costate_euler_cached`), then the trajectory's offset.
                let cache = &cache[..ocp.dims().ncache];
                ocp.costate_euler_cached(
                    ti, xi, ui, w0, time, lam_next, mu_c, cache, z_weights, dtau, gx, f_u, lam_here,
                );
                offset_costate::<O>(traj, i * nx, lam_here);
                lam_next = lam_here;
                continue;
            }
            // Fixed lengths (NU, NX: constants for a compiled model) keep these tiny fills and
            // the costate loop below free of calls, and let the model's inlined stores reach
            // their loads through registers.
            f_u[..ocp.dims().nu].fill(0.0);
            gx.fill(0.0);
            // Euler: λᵢ = λᵢ₊₁ + Δτ·H_x. RK4: λᵢ = Φ_xᵀλᵢ₊₁ + Δτ·(L_x + C_xᵀμ + z_xᵀν).
            let base = stepper.adjoint::<O, EULER>(
                ocp, i, ti, dtau, xi, ui, wi, time, lam_next, mu_c, cache, gx, f_u,
            );
            if ocp.dims().ni > 0 {
                ocp.inequalities_vjp(ti, xi, ui, w0, z_weights, gx, f_u);
            }
            if i > 0 {
                costate_step::<O>(traj, i, dtau, (&base[..nx], &gx[..nx]), lam_here);
            }
            lam_next = lam_here;
        }
    }
}

/// λᵢ = base + Δτ·H_x (into `lam`, stage i's slot) with the trajectory's costate offset, in
/// the same pass, so that λᵢ (the next stage's λᵢ₊₁, on the recursion's critical path) is
/// stored once. (Zipped: see `integrator::euler_step`.)
#[inline(always)]
fn costate_step<O: Ocp>(
    traj: &mut Trajectory<'_>,
    i: usize,
    dtau: f64,
    (base, gx): (&[f64], &[f64]),
    lam: &mut [f64],
) {
    let nx = lam.len();
    let terms = lam.iter_mut().zip(base).zip(gx);
    if let Trajectory::Offset { l_offset, .. } = traj {
        for (((l, b), g), &d) in terms.zip(&l_offset[i * nx..][..nx]) {
            *l = stored::<O>(b) + dtau * stored::<O>(g) + d;
        }
    } else {
        for ((l, b), g) in terms {
            *l = stored::<O>(b) + dtau * stored::<O>(g);
        }
        offset_costate::<O>(traj, i * nx, lam);
    }
}

/// λ_N = φ_x + Ψ_xᵀν_T + z_T,xᵀ·(the terminal cost terms' slopes) into `lam`, and F_ν = Ψ(x_N)
/// into the terminal rows of `out`, at (t_N, x_N, w_N) of stage `n`, with ν_T from `u`'s
/// terminal rows; a terminal inequality outside its barrier's domain goes to `outside`. `zt`
/// holds its values and `zt_weights` their cost slopes.
#[inline(always)]
fn terminal_costate<O: Ocp>(
    ocp: &O,
    (n, tn, xn, wn): (usize, f64, &[f64], &[f64]),
    layout: &Layout,
    (specs, zt, zt_weights): (&[Inequality], &mut [f64], &mut [f64]),
    (u, out): (&[f64], &mut [f64]),
    lam: &mut [f64],
    outside: &mut Option<Error>,
) {
    lam.fill(0.0);
    ocp.phi_x(tn, xn, wn, lam);
    if ocp.dims().ntc > 0 {
        let nu_t = &u[layout.terminal()];
        ocp.terminal_constraints_vjp(tn, xn, wn, nu_t, lam);
        ocp.terminal_constraints(tn, xn, wn, &mut out[layout.terminal()]);
    }
    if ocp.dims().nti > 0 {
        ocp.terminal_inequalities(tn, xn, wn, zt);
        for (j, spec) in specs.iter().enumerate() {
            if !inside(spec, zt[j]) {
                *outside = Some(domain_error(spec, n, ocp.dims().ni + j, zt[j]));
            }
            zt_weights[j] = cost_slope(spec, zt[j]);
        }
        ocp.terminal_inequalities_vjp(tn, xn, wn, zt_weights, lam);
    }
}

/// The stage loop's view of the inequalities, bound once per evaluation: the specs, the cost
/// terms' indices, and the dummy-input and semi-smooth rows with their inequalities' indices,
/// as slices of their fixed lengths (constants where the model declares its methods).
struct StageRows<'a> {
    specs: &'a [Inequality],
    costs: &'a [usize],
    dummies: &'a [DummyRow],
    dummy_index: &'a [usize],
    semismooth: &'a [SemiSmoothRow],
    semismooth_index: &'a [usize],
}

impl<'a> StageRows<'a> {
    /// `rows` and `specs` of a model with `nd` dummy rows and `nf` semi-smooth rows per stage.
    #[inline(always)]
    fn new<O: Ocp>(rows: &'a Rows, specs: &'a [Inequality], nd: usize, nf: usize) -> Self {
        let (costs, dummy_index, semismooth_index) = rows.indices(O::STAGE_METHODS);
        StageRows {
            specs,
            costs,
            dummies: &rows.dummies[..nd],
            dummy_index: &dummy_index[..nd],
            semismooth: &rows.semismooth[..nf],
            semismooth_index: &semismooth_index[..nf],
        }
    }

    /// Stage i's inequalities z at (tᵢ, xᵢ, uᵢ, w), and from them the weights of z's gradient
    /// in H (`z_weights`) and the rows of F of the dummy inputs (`f_s`, `f_d`) and of the
    /// semi-smooth multipliers (`f_f`), from the stage's unknowns (s, μ_d, ν). With `closed`
    /// (the closed-form dummies' offsets and where their values go), the dummies are solved
    /// rather than formed. A cost term outside its barrier's domain goes to `outside`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn evaluate<O: Ocp>(
        &self,
        ocp: &O,
        (i, ti, xi, ui, w0): (usize, f64, &[f64], &[f64], &[f64]),
        (z, z_weights): (&mut [f64], &mut [f64]),
        (s, mu_d, nu_ss): (&[f64], &[f64], &[f64]),
        (f_s, f_d, f_f): (&mut [f64], &mut [f64], &mut [f64]),
        closed: Option<(&[f64], &mut [f64])>,
        outside: &mut Option<Error>,
    ) {
        ocp.inequalities(ti, xi, ui, w0, z);
        for &j in self.costs {
            let spec = &self.specs[j];
            if !inside(spec, z[j]) {
                // Keep going down to report the earliest stage.
                *outside = Some(domain_error(spec, i, j, z[j]));
            }
            z_weights[j] = cost_slope(spec, z[j]);
        }
        let dummies = self.dummies.iter().zip(self.dummy_index);
        // Two loops rather than a branch per dummy: measured 2–3 % faster on the closed-form
        // hexacopter.
        match closed {
            // One Newton step from U's (s, μ), linear in z, on the offset rows `[e_s | e_ψ]`;
            // the values are kept per stage as `[s | μ]`. Their own rows are solved, not formed
            // (no caller reads them: the condensed product keeps the other rows): written as
            // zero.
            Some((e, values)) => {
                let (e_s, e_psi) = e.split_at(s.len());
                let (v_s, v_mu) = values.split_at_mut(s.len());
                for (k, (d, &j)) in dummies.enumerate() {
                    let (sk, mk) = d.closed_form(z[j], s[k], mu_d[k], e_s[k], e_psi[k]);
                    (v_s[k], v_mu[k]) = (sk, mk);
                    (f_s[k], f_d[k], z_weights[j]) = (0.0, 0.0, d.weight(z[j], mk));
                }
            }
            None => {
                for (k, (d, &j)) in dummies.enumerate() {
                    (f_s[k], f_d[k], z_weights[j]) = d.terms(z[j], s[k], mu_d[k]);
                }
            }
        }
        let semismooth = self.semismooth.iter().zip(self.semismooth_index);
        for (k, (f, &j)) in semismooth.enumerate() {
            (f_f[k], z_weights[j]) = f.terms(z[j], nu_ss[k]);
        }
    }
}

/// Applies the trajectory's costate offset of slot `at` to the costate just computed there.
#[inline(always)]
fn offset_costate<O: Ocp>(traj: &mut Trajectory<'_>, at: usize, lam: &mut [f64]) {
    let n = lam.len();
    match traj {
        Trajectory::Simulated => {}
        Trajectory::Offset { l_offset, .. } => add_offset::<O>(lam, &l_offset[at..][..n]),
        Trajectory::Pinned { ls, l_defect, .. } => {
            pin::<O>(lam, &ls[at..][..n], &mut l_defect[at..][..n])
        }
    }
}

/// `v += offset`.
#[inline(always)]
fn add_offset<O: Ocp>(v: &mut [f64], offset: &[f64]) {
    for (a, d) in v.iter_mut().zip(offset) {
        *a = stored::<O>(a) + d;
    }
}

/// Writes the defect `kept − v` and replaces `v` by `kept`.
#[inline(always)]
fn pin<O: Ocp>(v: &mut [f64], kept: &[f64], defect: &mut [f64]) {
    for ((a, d), s) in v.iter_mut().zip(defect).zip(kept) {
        *d = s - stored::<O>(a);
        *a = *s;
    }
}

/// `local[..n]` where n values fit in it (the stage loop's buffers in registers once the model
/// is inlined), else the workspace's `heap[..n]`.
#[inline(always)]
fn local_or<'a, const L: usize>(
    local: &'a mut [f64; L],
    heap: &'a mut [f64],
    n: usize,
) -> &'a mut [f64] {
    if n <= L {
        &mut local[..n]
    } else {
        &mut heap[..n]
    }
}

pub(crate) fn domain_error(
    spec: &Inequality,
    stage: usize,
    constraint: usize,
    value: f64,
) -> Error {
    Error::BarrierDomain {
        stage,
        constraint,
        value,
        lower: spec.lower,
        upper: spec.upper,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Unstable;

    /// F of three Euler stages written out by hand for ẋ = x + u, L = ½(x² + u²), φ = ½x²:
    /// xᵢ₊₁ = xᵢ + Δτ·(xᵢ + uᵢ), λ₃ = x₃, λᵢ = λᵢ₊₁ + Δτ·(xᵢ + λᵢ₊₁), Fᵢ = uᵢ + λᵢ₊₁.
    #[test]
    fn the_residual_is_the_hamiltonians_input_gradient_along_both_recursions() {
        let mut nlp = Nlp::new(&Unstable, 3, Integrator::Euler).unwrap();
        let (x0, dtau, u) = (0.7, 0.1, [0.3, -0.2, 0.5]);
        let mut f = [0.0; 3];
        nlp.residual(&Unstable, 0.0, dtau, &[x0], &u, &mut f)
            .unwrap();
        let mut x = [x0; 4];
        for i in 0..3 {
            x[i + 1] = x[i] + dtau * (x[i] + u[i]);
        }
        let mut lambda = [x[3]; 4];
        for i in (1..3).rev() {
            lambda[i] = lambda[i + 1] + dtau * (x[i] + lambda[i + 1]);
        }
        for i in 0..3 {
            let expected = u[i] + lambda[i + 1];
            assert!(
                (f[i] - expected).abs() < 1e-15,
                "stage {i}: {} against {expected}",
                f[i]
            );
            assert!((nlp.states()[i] - x[i]).abs() < 1e-15);
        }
        // A non-finite input is an error naming its stage, not a value.
        let bad = [0.3, f64::NAN, 0.5];
        let err = nlp.residual(&Unstable, 0.0, dtau, &[x0], &bad, &mut f);
        assert!(
            matches!(err, Err(Error::NonFiniteResidual { .. })),
            "{err:?}"
        );
    }
}
