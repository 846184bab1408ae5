//! Where each stage's unknowns sit in the stacked vector U (only stride arithmetic lives here).

use alloc::vec::Vec;
use core::ops::Range;

use crate::linalg::vector::{Kept, KeptRows};

/// Per stage, U holds `[u (NU) | s (ND) | μ_C (NC) | μ_D (ND) | ν (NF)]`: inputs, dummy inputs,
/// the equality constraints' multipliers, the dummy constraints' multipliers and the
/// semi-smooth inequalities' multipliers. F has the same layout:
/// `[H_u | H_s | C | ψ + s² | ν + g − √(ν² + g² + ε)]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Inputs per stage.
    pub nu: usize,
    /// Dummy inputs per stage (one per inequality imposed by the dummy method).
    pub nd: usize,
    /// Equality constraints per stage.
    pub nc: usize,
    /// Semi-smooth (Fischer–Burmeister) multipliers per stage, one per such inequality.
    pub nf: usize,
    /// Number of stages.
    pub stages: usize,
    /// Terminal equality multipliers, after the stages (one per terminal equality).
    pub terminal: usize,
}

impl Layout {
    /// Unknowns per stage.
    #[inline(always)]
    pub fn stage_dim(&self) -> usize {
        self.nu + 2 * self.nd + self.nc + self.nf
    }

    /// Unknowns in all.
    pub fn dim(&self) -> usize {
        self.stage_dim() * self.stages + self.terminal
    }

    /// The terminal equality multipliers ν_T, after every stage. F has the terminal
    /// constraints Ψ(x_N) there.
    pub fn terminal(&self) -> Range<usize> {
        let b = self.stage_dim() * self.stages;
        b..b + self.terminal
    }

    /// All unknowns of stage `i`.
    pub fn stage(&self, i: usize) -> Range<usize> {
        let d = self.stage_dim();
        i * d..(i + 1) * d
    }

    /// The inputs of stage `i`.
    pub fn u(&self, i: usize) -> Range<usize> {
        let b = i * self.stage_dim();
        b..b + self.nu
    }

    /// The dummy inputs of stage `i`.
    pub fn dummy(&self, i: usize) -> Range<usize> {
        let b = i * self.stage_dim() + self.nu;
        b..b + self.nd
    }

    /// The equality multipliers of stage `i`.
    pub fn mu_c(&self, i: usize) -> Range<usize> {
        let b = i * self.stage_dim() + self.nu + self.nd;
        b..b + self.nc
    }

    /// The dummy multipliers of stage `i`.
    pub fn mu_d(&self, i: usize) -> Range<usize> {
        let b = i * self.stage_dim() + self.nu + self.nd + self.nc;
        b..b + self.nd
    }

    /// The semi-smooth multipliers of stage `i`.
    pub fn semismooth(&self, i: usize) -> Range<usize> {
        let b = i * self.stage_dim() + self.nu + 2 * self.nd + self.nc;
        b..b + self.nf
    }
}

/// The unknowns GMRES sees: all of them, or, with the dummy inputs and their multipliers
/// condensed out (`condensed`), `[u | μ_C | ν]` per stage.
impl Layout {
    /// The kept rows, with their blocks per stage (constants where this layout's sizes are).
    #[inline(always)]
    pub(crate) fn kept_rows<'a>(&self, index: &'a [usize], condensed: bool) -> KeptRows<'a> {
        KeptRows {
            index,
            blocks: self.kept_blocks(condensed),
            stride: self.stage_dim(),
            stages: self.stages,
        }
    }

    /// The kept rows `index`: by their blocks per stage where the dummies are condensed out
    /// (`condensed`), otherwise one by one.
    #[inline(always)]
    pub(crate) fn kept<'a>(&self, index: &'a [usize], condensed: bool) -> Kept<'a> {
        if condensed {
            Kept::Blocks(self.kept_rows(index, true))
        } else {
            Kept::Index(index)
        }
    }

    /// The kept blocks of a stage: (offset in the stage, length).
    #[inline(always)]
    fn kept_blocks(&self, condensed: bool) -> [(usize, usize); 3] {
        if condensed {
            [
                (0, self.nu),
                (self.nu + self.nd, self.nc),
                (self.nu + 2 * self.nd + self.nc, self.nf),
            ]
        } else {
            [(0, self.stage_dim()), (0, 0), (0, 0)]
        }
    }

    /// The positions in U of the unknowns GMRES sees, in order.
    pub(crate) fn kept_indices(&self, condensed: bool) -> Vec<usize> {
        (0..self.stages)
            .flat_map(|i| {
                let base = i * self.stage_dim();
                self.kept_blocks(condensed)
                    .into_iter()
                    .flat_map(move |(start, len)| base + start..base + start + len)
            })
            .chain(self.terminal())
            .collect()
    }
}

/// How much of a dummy input's (or its multiplier's) value one step may take away.
const KEEP: f64 = 0.995;

/// Keeps the dummy inputs and their multipliers positive along the step `scale·delta` from `u`:
/// each component of `delta` that would take a positive s or μ of `layout` below
/// (1 − 0.995) of its value (the interior-point rule) is cut to reach just that; the rest of
/// the step is left as it is. A dummy input and its multiplier that cross zero (μ = r/(2s) at
/// a solution) reach the mirror branch, s < 0 and μ < 0: roots of F where the bound attracts
/// the input instead of holding it (on the cart-pole pushed past upright, the force stayed at
/// its bound while the pole fell), which Newton does not leave. Returns how many components
/// were cut; nothing without dummies. Inlined, so that a layout with the model's constants
/// (`Nlp::stage_layout`) unrolls the stage loop.
#[inline(always)]
pub(crate) fn keep_dummies_positive(
    layout: &Layout,
    u: &[f64],
    delta: &mut [f64],
    scale: f64,
) -> usize {
    let mut cut = 0;
    let (nd, width) = (layout.nd, layout.stage_dim());
    if nd == 0 {
        return cut;
    }
    let (s0, m0) = (layout.nu, layout.nu + nd + layout.nc);
    let n = layout.stages * width;
    let floor = 1.0 - KEEP;
    for (us, ds) in u[..n]
        .chunks_exact(width)
        .zip(delta[..n].chunks_exact_mut(width))
    {
        for start in [s0, m0] {
            for (&v, d) in us[start..start + nd].iter().zip(&mut ds[start..start + nd]) {
                if v > 0.0 && v + scale * *d < floor * v {
                    *d = -KEEP * v / scale;
                    cut += 1;
                }
            }
        }
    }
    cut
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::vector::{gather, gather_quotient_blocks};

    /// Four stages with every kind of unknown, and `terminal` terminal multipliers.
    fn every_kind(terminal: usize) -> Layout {
        Layout {
            nu: 2,
            nd: 1,
            nc: 3,
            nf: 2,
            stages: 4,
            terminal,
        }
    }

    #[test]
    fn ranges_tile_each_stage() {
        let l = every_kind(0);
        assert_eq!(l.stage_dim(), 9);
        assert_eq!(l.dim(), 36);
        for i in 0..4 {
            let s = l.stage(i);
            assert_eq!(l.u(i).start, s.start);
            assert_eq!(l.u(i).end, l.dummy(i).start);
            assert_eq!(l.dummy(i).end, l.mu_c(i).start);
            assert_eq!(l.mu_c(i).end, l.mu_d(i).start);
            assert_eq!(l.mu_d(i).end, l.semismooth(i).start);
            assert_eq!(l.semismooth(i).end, s.end);
        }
        let full: Vec<f64> = (0..l.dim()).map(|v| v as f64).collect();
        let index = l.kept_indices(true);
        // Without the one dummy input and multiplier: 7 of 9 per stage.
        assert_eq!(index.len(), 28);
        let mut kept = vec![0.0; index.len()];
        gather(&index, &full, &mut kept);
        assert_eq!(&kept[..7], &[0.0, 1.0, 3.0, 4.0, 5.0, 7.0, 8.0]);
        let mut back = vec![0.0; l.dim()];
        Kept::Index(&index).scatter_add(&kept, 2.0, &mut back);
        assert_eq!(
            &back[..9],
            &[0.0, 2.0, 0.0, 6.0, 8.0, 10.0, 0.0, 14.0, 16.0]
        );
        let mut all = vec![0.0; l.dim()];
        gather(&l.kept_indices(false), &full, &mut all);
        assert_eq!(all, full);
        // A step: the identity in one pass, a subset as a copy and a scatter.
        let mut stepped = vec![0.0; l.dim()];
        Kept::Index(&index).step(&full, &kept, 2.0, &mut stepped);
        let expected: Vec<f64> = full.iter().zip(&back).map(|(f, b)| f + b).collect();
        assert_eq!(stepped, expected);
        Kept::Index(&l.kept_indices(false)).step(&full, &full, 0.5, &mut stepped);
        assert_eq!(stepped, full.iter().map(|f| 1.5 * f).collect::<Vec<_>>());
    }

    /// The block kernels of the condensed product give, row for row and bit for bit, what the
    /// index kernels give, terminal rows included.
    #[test]
    fn the_block_kernels_match_the_index_kernels() {
        let l = every_kind(2);
        let index = l.kept_indices(true);
        let rows = l.kept_rows(&index, true);
        let y: Vec<f64> = (0..l.dim()).map(|v| (v as f64 * 0.37).sin()).collect();
        let base: Vec<f64> = (0..l.dim()).map(|v| (v as f64 * 0.11).cos()).collect();
        let h = 1e-3;
        let mut by_blocks = vec![0.0; index.len()];
        assert_eq!(
            gather_quotient_blocks(rows, &y, &base, h, &mut by_blocks),
            None
        );
        let by_index: Vec<f64> = index
            .iter()
            .map(|&i| (y[i] - base[i]) * (1.0 / h))
            .collect();
        assert_eq!(by_blocks, by_index);
        let kept: Vec<f64> = (0..index.len()).map(|k| k as f64 - 3.5).collect();
        let (mut a, mut b) = (vec![0.0; l.dim()], vec![0.0; l.dim()]);
        let (blocks, one_by_one) = (Kept::Blocks(rows), Kept::Index(&index));
        blocks.step(&base, &kept, 0.25, &mut a);
        one_by_one.step(&base, &kept, 0.25, &mut b);
        assert_eq!(a, b);
        blocks.scatter_add(&kept, -0.5, &mut a);
        one_by_one.scatter_add(&kept, -0.5, &mut b);
        assert_eq!(a, b);
        let (mut a, mut b) = (vec![1.0; index.len()], vec![2.0; index.len()]);
        blocks.gather(&y, &mut a);
        one_by_one.gather(&y, &mut b);
        assert_eq!(a, b);
        // The first non-finite quotient names its row in U's layout: a terminal row here.
        let mut bad = y.clone();
        bad[l.dim() - 1] = f64::NAN;
        assert_eq!(
            gather_quotient_blocks(rows, &bad, &base, h, &mut by_blocks),
            Some(l.dim() - 1)
        );
    }

    #[test]
    fn a_step_through_zero_is_cut_to_keep_dummies_positive() {
        // One input, one dummy (s, μ), two stages: [u, s, μ] per stage.
        let layout = Layout {
            nu: 1,
            nd: 1,
            nc: 0,
            nf: 0,
            stages: 2,
            terminal: 0,
        };
        let u = [0.5, 0.2, 0.4, -0.5, 1.0, -0.1];
        // Stage 0: s would reach −0.3 and μ stays positive; stage 1: s stays positive and the
        // negative μ is not the guard's (recovery re-seats it).
        let mut delta = [-3.0, -5.0, -1.0, 2.0, -5.0, -1.0];
        let cut = keep_dummies_positive(&layout, &u, &mut delta, 0.1);
        assert_eq!(cut, 1);
        assert!((u[1] + 0.1 * delta[1] - (1.0 - KEEP) * u[1]).abs() < 1e-15);
        assert_eq!(
            [delta[0], delta[2], delta[3], delta[4], delta[5]],
            [-3.0, -1.0, 2.0, -5.0, -1.0]
        );
        // Without dummies nothing changes.
        let none = Layout { nd: 0, ..layout };
        let mut d = [-1e3; 6];
        assert_eq!(keep_dummies_positive(&none, &u, &mut d, 1.0), 0);
        assert_eq!(d, [-1e3; 6]);
    }
}
