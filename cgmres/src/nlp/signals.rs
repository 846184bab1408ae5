//! The signal grid: the model's signals sampled at the stages of one time grid (t, Δτ) (with
//! RK4, also at each sub-step's midpoint and end), and the model's time values at the stages,
//! cached by (t, Δτ) in two slots, so that an update's evaluations at its two grids (t and
//! t + h) sample each once.

use crate::error::Error;
use crate::model::ocp::{Dims, Ocp};
use crate::settings::Integrator;
use alloc::{vec, vec::Vec};

/// Signals sampled over one time grid, and the model's time values at its stages (Euler).
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    t: f64,
    dtau: f64,
    valid: bool,
    w: Vec<f64>,
    /// NTIME values per stage, in blocks of `max(NTIME, 1)` (as the NLP's caches).
    time: Vec<f64>,
}

impl Grid {
    /// An empty grid for `stages` stages of `samples` signal samples each (and the end).
    pub(crate) fn new(dims: Dims, stages: usize, samples: usize) -> Self {
        Grid {
            t: f64::NAN,
            dtau: f64::NAN,
            valid: false,
            w: vec![0.0; (stages * samples + 1) * dims.nw],
            time: vec![0.0; stages * dims.ntime.max(1)],
        }
    }
}

/// The two cached grids and how they are sampled.
#[derive(Debug, Clone)]
pub(crate) struct Signals {
    grids: [Grid; 2],
    /// The slot the next sampling writes (the one not used last).
    next: usize,
    /// Signal samples per stage: 1 for Euler, 2m + 1 for RK4.
    samples: usize,
    stages: usize,
    integrator: Integrator,
}

impl Signals {
    /// Two grids like `grid` (a copy of it is made here) for the stage integrator.
    pub(crate) fn new(grid: Grid, stages: usize, samples: usize, integrator: Integrator) -> Self {
        Signals {
            grids: [grid.clone(), grid],
            next: 0,
            samples,
            stages,
            integrator,
        }
    }

    /// Signal samples per stage.
    #[inline(always)]
    pub(crate) fn samples(&self) -> usize {
        self.samples
    }

    /// Forgets both grids (the signals may depend on parameters that changed).
    pub(crate) fn forget(&mut self) {
        for g in &mut self.grids {
            g.valid = false;
        }
    }

    /// Samples the signals on the grid (t, Δτ), and the time values at its stages, unless
    /// cached; returns the grid's slot. The cached case, every evaluation's but the first of
    /// an update, inline; the sampling not.
    #[inline(always)]
    pub(crate) fn slot<O: Ocp>(&mut self, ocp: &O, t: f64, dtau: f64) -> Result<usize, Error> {
        if ocp.dims().nw == 0 && ocp.dims().ntime == 0 {
            return Ok(0);
        }
        for (slot, g) in self.grids.iter().enumerate() {
            if g.valid && g.t == t && g.dtau == dtau {
                return Ok(slot);
            }
        }
        self.sample(ocp, t, dtau)
    }

    /// The signals of slot `slot`: `samples` samples of NW values a stage, then the end's.
    #[inline(always)]
    pub(crate) fn w(&self, slot: usize) -> &[f64] {
        &self.grids[slot].w
    }

    /// The time values of slot `slot`, in blocks of `max(NTIME, 1)` a stage.
    #[inline(always)]
    pub(crate) fn time(&self, slot: usize) -> &[f64] {
        &self.grids[slot].time
    }

    /// The signals at time t (the first sample of the grid (t, Δτ)).
    pub(crate) fn now<O: Ocp>(&mut self, ocp: &O, t: f64, dtau: f64) -> Result<&[f64], Error> {
        let slot = self.slot(ocp, t, dtau)?;
        Ok(&self.grids[slot].w[..ocp.dims().nw])
    }

    /// The grid (t, Δτ) sampled into the slot not used last; returns the slot.
    #[inline(never)]
    fn sample<O: Ocp>(&mut self, ocp: &O, t: f64, dtau: f64) -> Result<usize, Error> {
        let slot = self.next;
        self.next = 1 - slot;
        let g = &mut self.grids[slot];
        let nw = ocp.dims().nw;
        let stages = self.stages;
        let m = self.integrator.substeps() as f64;
        let half = 0.5 * dtau / m;
        for (k, w) in g.w.chunks_exact_mut(nw.max(1)).enumerate() {
            let (stage, s) = (k / self.samples, k % self.samples);
            let time = if stage == stages {
                t + stages as f64 * dtau
            } else {
                t + stage as f64 * dtau + s as f64 * half
            };
            ocp.signals(time, w);
            if let Some(index) = w.iter().position(|v| !v.is_finite()) {
                g.valid = false;
                return Err(Error::NonFiniteSignal { index, time });
            }
        }
        // Only the cached pair, which Euler steps use, reads the time values.
        if ocp.dims().ntime > 0 && self.integrator == Integrator::Euler {
            let stride = self.samples * nw;
            for (i, time) in g.time.chunks_exact_mut(ocp.dims().ntime).enumerate() {
                let ti = t + i as f64 * dtau;
                ocp.time_values(ti, &g.w[i * stride..i * stride + nw], time);
            }
        }
        g.t = t;
        g.dtau = dtau;
        g.valid = true;
        Ok(slot)
    }
}
