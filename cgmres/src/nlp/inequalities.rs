//! The problem's inequalities as the NLP evaluates them: each one's role (a cost term, a dummy
//! input, a semi-smooth row), the bounds and weights as last read, the rows built from them, and
//! the relaxation of every log barrier for one update (the relaxed rerun), undone after it.

use crate::error::Error;
use crate::model::inequality::{Inequality, Method, Role, Rows};
use crate::model::ocp::Ocp;
use alloc::vec::Vec;

/// The stage and terminal inequalities, read once where the NLP is built and again at each
/// refresh.
#[derive(Debug, Clone)]
pub(crate) struct Inequalities {
    /// How each stage inequality enters.
    roles: Vec<Role>,
    /// The stage inequalities as read at the last refresh (relaxed while [`relax`](Self::relax)
    /// is in force).
    specs: Vec<Inequality>,
    /// The terminal inequalities (cost-term methods), likewise.
    terminal: Vec<Inequality>,
    /// While relaxed, the specs as read; otherwise spare room.
    read_specs: Vec<Inequality>,
    read_terminal: Vec<Inequality>,
    relaxed: bool,
    /// The dummy and semi-smooth rows, and which inequality each stage loop reads.
    rows: Rows,
}

impl Inequalities {
    /// Reads and validates the model's inequalities and their methods.
    pub(crate) fn read<O: Ocp>(ocp: &O) -> Result<Self, Error> {
        let mut specs = Vec::with_capacity(ocp.dims().ni);
        let mut roles = Vec::with_capacity(ocp.dims().ni);
        let (mut nd, mut nf) = (0, 0);
        for i in 0..ocp.dims().ni {
            let spec = read_inequality(ocp, i)?;
            roles.push(match spec.method {
                Method::Barrier { .. } | Method::RelaxedBarrier { .. } | Method::Penalty { .. } => {
                    Role::Cost
                }
                Method::Dummy { .. } => {
                    nd += 1;
                    Role::Dummy(nd - 1)
                }
                Method::SemiSmooth { .. } => {
                    nf += 1;
                    Role::SemiSmooth(nf - 1)
                }
            });
            specs.push(spec);
        }
        if let Some(index) = O::STAGE_METHODS.and_then(|m| m.mismatch(&roles)) {
            return Err(Error::InvalidInequality {
                index,
                reason: "the methods the model declares for its stage inequalities \
                         (`Ocp::STAGE_METHODS`) differ from its inequalities' methods",
            });
        }
        let terminal = (0..ocp.dims().nti)
            .map(|i| read_terminal_inequality(ocp, i))
            .collect::<Result<Vec<_>, _>>()?;
        let mut rows = Rows::default();
        rows.read(&specs, &roles);
        Ok(Inequalities {
            roles,
            read_specs: specs.clone(),
            read_terminal: terminal.clone(),
            relaxed: false,
            specs,
            terminal,
            rows,
        })
    }

    /// How many stage inequalities are dummy inputs and how many semi-smooth rows.
    pub(crate) fn counts(&self) -> (usize, usize) {
        (self.rows.dummies.len(), self.rows.semismooth.len())
    }

    /// The stage inequalities as the NLP evaluates them.
    #[inline(always)]
    pub(crate) fn specs(&self) -> &[Inequality] {
        &self.specs
    }

    /// The terminal inequalities as the NLP evaluates them.
    #[inline(always)]
    pub(crate) fn terminal(&self) -> &[Inequality] {
        &self.terminal
    }

    /// The dummy and semi-smooth rows.
    #[inline(always)]
    pub(crate) fn rows(&self) -> &Rows {
        &self.rows
    }

    /// How stage inequality `i` enters.
    pub(crate) fn role(&self, i: usize) -> Role {
        self.roles[i]
    }

    /// Re-reads the inequalities (their bounds and weights may change between updates); a
    /// changed method is an error. A relaxation in force is kept (recomputed from the new
    /// values).
    pub(crate) fn refresh<O: Ocp>(&mut self, ocp: &O) -> Result<(), Error> {
        let relaxed = self.relaxed;
        self.unrelax();
        for (i, spec) in self.specs.iter_mut().enumerate() {
            let new = read_inequality(ocp, i)?;
            if core::mem::discriminant(&new.method) != core::mem::discriminant(&spec.method) {
                return Err(Error::MethodChanged(i));
            }
            *spec = new;
        }
        for (i, spec) in self.terminal.iter_mut().enumerate() {
            let new = read_terminal_inequality(ocp, i)?;
            if core::mem::discriminant(&new.method) != core::mem::discriminant(&spec.method) {
                return Err(Error::MethodChanged(ocp.dims().ni + i));
            }
            *spec = new;
        }
        self.rows.read(&self.specs, &self.roles);
        if relaxed {
            self.relax();
        }
        Ok(())
    }

    /// Evaluates every log barrier as the relaxed log barrier with the same weight and a slack
    /// δ of 1 % of its bounds' scale (the box's width, or max(1, |bound|) for one bound), so that
    /// every prediction is inside its domain; the rest is unchanged. Returns false (and changes
    /// nothing) when there is no barrier or they are relaxed already. Allocates nothing.
    pub(crate) fn relax(&mut self) -> bool {
        if self.relaxed || !self.has_barriers() {
            return false;
        }
        let relaxed = |s: &Inequality| match s.method {
            Method::Barrier { weight } => {
                let scale = if s.lower.is_finite() && s.upper.is_finite() {
                    s.upper - s.lower
                } else {
                    s.lower.abs().min(s.upper.abs()).max(1.0)
                };
                Inequality {
                    method: Method::RelaxedBarrier {
                        weight,
                        delta: 0.01 * scale,
                    },
                    ..*s
                }
            }
            _ => *s,
        };
        for (r, s) in self.read_specs.iter_mut().zip(&self.specs) {
            *r = relaxed(s);
        }
        for (r, s) in self.read_terminal.iter_mut().zip(&self.terminal) {
            *r = relaxed(s);
        }
        core::mem::swap(&mut self.specs, &mut self.read_specs);
        core::mem::swap(&mut self.terminal, &mut self.read_terminal);
        self.relaxed = true;
        true
    }

    /// Undoes [`relax`](Self::relax), if it was in force.
    pub(crate) fn unrelax(&mut self) {
        if self.relaxed {
            core::mem::swap(&mut self.specs, &mut self.read_specs);
            core::mem::swap(&mut self.terminal, &mut self.read_terminal);
            self.relaxed = false;
        }
    }

    /// Whether the problem has exact barrier inequalities (none while they are relaxed for an
    /// update, see [`relax`](Self::relax)).
    pub(crate) fn has_barriers(&self) -> bool {
        self.specs
            .iter()
            .chain(&self.terminal)
            .any(|s| matches!(s.method, Method::Barrier { .. }))
    }
}

/// Terminal inequality `i`, validated: a cost-term method (errors name it as inequality NI + i).
fn read_terminal_inequality<O: Ocp>(ocp: &O, i: usize) -> Result<Inequality, Error> {
    let index = ocp.dims().ni + i;
    let spec = ocp.terminal_inequality(i).ok_or(Error::InvalidInequality {
        index,
        reason: "terminal inequality not declared (`Ocp::terminal_inequality` returned None)",
    })?;
    spec.validate()
        .map_err(|reason| Error::InvalidInequality { index, reason })?;
    if !spec.method.is_cost() {
        return Err(Error::InvalidInequality {
            index,
            reason: "a terminal inequality takes a barrier, relaxed barrier or penalty",
        });
    }
    Ok(spec)
}

fn read_inequality<O: Ocp>(ocp: &O, index: usize) -> Result<Inequality, Error> {
    let spec = ocp.inequality(index).ok_or(Error::InvalidInequality {
        index,
        reason: "not declared (`Ocp::inequality` returned None)",
    })?;
    spec.validate()
        .map_err(|reason| Error::InvalidInequality { index, reason })?;
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Unstable;

    /// [`Unstable`] with a barrier on u in [−1, upper] (its method given), a dummy-bounded x ≥ 0
    /// and a terminal barrier x ≤ 3.
    struct Bounded {
        upper: f64,
        first: Method,
    }

    impl Ocp for Bounded {
        const NX: usize = 1;
        const NU: usize = 1;
        const NI: usize = 2;
        const NTI: usize = 1;
        fn f(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], xdot: &mut [f64]) {
            Unstable.f(t, x, u, w, xdot);
        }
        fn l_grad(&self, t: f64, x: &[f64], u: &[f64], w: &[f64], ox: &mut [f64], ou: &mut [f64]) {
            Unstable.l_grad(t, x, u, w, ox, ou);
        }
        fn phi_x(&self, t: f64, x: &[f64], w: &[f64], out: &mut [f64]) {
            Unstable.phi_x(t, x, w, out);
        }
        #[allow(clippy::too_many_arguments)]
        fn f_vjp(
            &self,
            t: f64,
            x: &[f64],
            u: &[f64],
            w: &[f64],
            v: &[f64],
            ox: &mut [f64],
            ou: &mut [f64],
        ) {
            Unstable.f_vjp(t, x, u, w, v, ox, ou);
        }
        fn inequality(&self, i: usize) -> Option<Inequality> {
            match i {
                0 => Some(Inequality::new(-1.0, self.upper, self.first)),
                1 => Some(Inequality::new(
                    0.0,
                    f64::INFINITY,
                    Method::Dummy { weight: 0.1 },
                )),
                _ => None,
            }
        }
        fn terminal_inequality(&self, i: usize) -> Option<Inequality> {
            (i == 0)
                .then(|| Inequality::new(f64::NEG_INFINITY, 3.0, Method::Barrier { weight: 1.0 }))
        }
    }

    const BARRIER: Method = Method::Barrier { weight: 0.5 };

    #[test]
    fn the_barriers_relax_for_an_update_and_back_and_a_refresh_keeps_it() {
        let mut model = Bounded {
            upper: 2.0,
            first: BARRIER,
        };
        let mut set = Inequalities::read(&model).unwrap();
        assert_eq!((set.role(0), set.role(1)), (Role::Cost, Role::Dummy(0)));
        assert_eq!(set.counts(), (1, 0));
        assert!(set.has_barriers());
        // δ is 1 % of the box's width, or of max(1, |bound|) for one bound; the dummy is left.
        assert!(set.relax());
        let relaxed = |weight, delta| Method::RelaxedBarrier { weight, delta };
        assert_eq!(set.specs()[0].method, relaxed(0.5, 0.03));
        assert_eq!(set.specs()[1].method, Method::Dummy { weight: 0.1 });
        assert_eq!(set.terminal()[0].method, relaxed(1.0, 0.03));
        assert!(!set.has_barriers() && !set.relax(), "relaxed once only");
        set.unrelax();
        assert_eq!(set.specs()[0].method, BARRIER);
        assert_eq!(set.terminal()[0].method, Method::Barrier { weight: 1.0 });
        // A refresh reads the new bound, and a relaxation in force is recomputed from it.
        set.relax();
        model.upper = 4.0;
        set.refresh(&model).unwrap();
        assert_eq!(set.specs()[0].method, relaxed(0.5, 0.05));
        set.unrelax();
        assert_eq!(
            (set.specs()[0].upper, set.specs()[0].method),
            (4.0, BARRIER)
        );
    }

    #[test]
    fn a_changed_method_or_an_undeclared_inequality_is_refused() {
        let mut model = Bounded {
            upper: 2.0,
            first: BARRIER,
        };
        let mut set = Inequalities::read(&model).unwrap();
        model.first = Method::Penalty { weight: 0.5 };
        assert_eq!(set.refresh(&model), Err(Error::MethodChanged(0)));
        // An empty box is refused by name.
        let empty = Bounded {
            upper: -2.0,
            first: BARRIER,
        };
        assert!(matches!(
            Inequalities::read(&empty),
            Err(Error::InvalidInequality { index: 0, .. })
        ));
    }
}
