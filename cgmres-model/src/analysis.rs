//! Everything the expansion decides, before anything is rendered: the derivatives of the
//! lowered model (reverse mode), their factored forms, the time values, the cached pair's plan,
//! and the schedule of every generated method, collected in one table of [`Method`]s that
//! `codegen` prints row by row.

use std::collections::{HashMap, HashSet};

use cgmres_symbolic::{factor, gradient, schedule, schedule_given, Graph, Id, Node, Schedule, Sym};

use crate::lower::Model;
use crate::parse::MethodKind;

/// The trait a generated method belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trait {
    /// The `cgmres::Ocp` trait.
    Ocp,
    /// The `cgmres::QuadraticModel` trait.
    QuadraticModel,
}

/// A slice argument of a generated method: its name, its length and whether it is written.
#[derive(Debug, Clone, Copy)]
pub struct Slice {
    /// The argument's name.
    pub name: &'static str,
    /// Its length.
    pub len: usize,
    /// Whether the method writes it.
    pub out: bool,
}

/// What a method writes: outputs `target[i] = e_i` (or `+=`, skipping zeros, when `add`), or
/// the value it returns.
pub enum Outputs {
    /// Slices the method writes: each slice's name, its values' nodes, and whether it adds (`+=`) rather than sets.
    Slices(Vec<(&'static str, Vec<Id>, bool)>),
    /// The node of the value it returns.
    Scalar(Id),
}

/// A value a method reads instead of computing it.
#[derive(Debug, Clone, Copy)]
pub enum Given {
    /// `time[k]`.
    Time(usize),
    /// `cache[k]`.
    Cache(usize),
}

/// One generated method: where it goes, its slices in signature order (after `&self, t: f64`),
/// what it writes, and its schedule.
pub struct Method {
    /// The method's name in its trait.
    pub name: &'static str,
    /// The trait it belongs to.
    pub of: Trait,
    /// `#[inline(always)]` rather than `#[inline]` (the solver's stage loop inlines them).
    pub always: bool,
    /// Its slice arguments.
    pub slices: Vec<Slice>,
    /// What it writes.
    pub outputs: Outputs,
    /// The values of `Given::*` indices in the schedule, in order.
    pub given: Vec<Given>,
    /// Its straight-line program.
    pub schedule: Schedule,
}

/// The analysed model: its graph, sizes and methods.
pub struct Plan {
    /// The expression graph every schedule refers to.
    pub g: Graph,
    /// Number of states.
    pub nx: usize,
    /// Number of inputs.
    pub nu: usize,
    /// Number of signals.
    pub nw: usize,
    /// Number of equality constraints.
    pub nc: usize,
    /// Number of inequalities.
    pub ni: usize,
    /// Number of time values (values of the time, the signals and the parameters only).
    pub ntime: usize,
    /// Number of values `f_cached` keeps for `h_grad_cached`.
    pub ncache: usize,
    /// Every generated method.
    pub methods: Vec<Method>,
    /// Each inequality's declaration.
    pub bounds: Vec<Bound>,
    /// Each terminal inequality's.
    pub terminal_bounds: Vec<Bound>,
    /// Number of terminal equality constraints.
    pub ntc: usize,
    /// Number of terminal inequalities.
    pub nti: usize,
    /// Per input, the inequalities on that input alone that bound it when applied (every
    /// method but the soft penalty).
    pub input_boxes: Vec<Vec<usize>>,
}

/// An inequality's bounds, weight and method, with their schedule (expressions of
/// parameters).
pub struct Bound {
    /// The lower bound's node, if any.
    pub lower: Option<Id>,
    /// The upper bound's node, if any.
    pub upper: Option<Id>,
    /// The weight's node.
    pub weight: Id,
    /// The relaxed barrier's δ, if any.
    pub delta: Option<Id>,
    /// How the inequality is imposed.
    pub method: MethodKind,
    /// The program that computes the bounds, the weight and δ.
    pub schedule: Schedule,
}

fn syms(n: usize, f: impl Fn(usize) -> Sym) -> Vec<Sym> {
    (0..n).map(f).collect()
}

/// Σ weights_i · exprs_i as one DAG node.
fn dot(g: &mut Graph, weights: &[Sym], exprs: &[Id]) -> Id {
    let terms: Vec<Id> = weights
        .iter()
        .zip(exprs)
        .map(|(w, e)| {
            let w = g.sym(*w);
            g.mul(&[w, *e])
        })
        .collect();
    g.add(&terms)
}

/// Splits a gradient over [x; u] into its parts.
fn split(v: Vec<Id>, nx: usize) -> (Vec<Id>, Vec<Id>) {
    let u = v[nx..].to_vec();
    let mut x = v;
    x.truncate(nx);
    (x, u)
}

/// Every expression the methods print: the model's own (f, L, φ, C, z) and its derivatives,
/// declared in the order of the methods, which is the order they are factored in.
struct Exprs {
    f: Vec<Id>,
    l: Vec<Id>,
    phi: Vec<Id>,
    lx: Vec<Id>,
    lu: Vec<Id>,
    phix: Vec<Id>,
    fxt: Vec<Id>,
    fut: Vec<Id>,
    c: Vec<Id>,
    cxt: Vec<Id>,
    cut: Vec<Id>,
    z: Vec<Id>,
    zxt: Vec<Id>,
    zut: Vec<Id>,
    hx: Vec<Id>,
    hu: Vec<Id>,
    fx: Vec<Id>,
    fu: Vec<Id>,
    phixx: Vec<Id>,
    lxx: Vec<Id>,
    lxu: Vec<Id>,
    luu: Vec<Id>,
    /// Ψ, Ψ_xᵀv, z_T and z_T,xᵀv (terminal, last so that models without them are unchanged).
    psi: Vec<Id>,
    psixt: Vec<Id>,
    zt: Vec<Id>,
    ztxt: Vec<Id>,
}

impl Exprs {
    /// Each list through `f`, in declaration order (so that factoring creates the nodes in the
    /// order of the methods: the ids fix the schedules' order).
    fn map(self, mut f: impl FnMut(Vec<Id>) -> Vec<Id>) -> Exprs {
        Exprs {
            f: f(self.f),
            l: f(self.l),
            phi: f(self.phi),
            lx: f(self.lx),
            lu: f(self.lu),
            phix: f(self.phix),
            fxt: f(self.fxt),
            fut: f(self.fut),
            c: f(self.c),
            cxt: f(self.cxt),
            cut: f(self.cut),
            z: f(self.z),
            zxt: f(self.zxt),
            zut: f(self.zut),
            hx: f(self.hx),
            hu: f(self.hu),
            fx: f(self.fx),
            fu: f(self.fu),
            phixx: f(self.phixx),
            lxx: f(self.lxx),
            lxu: f(self.lxu),
            luu: f(self.luu),
            psi: f(self.psi),
            psixt: f(self.psixt),
            zt: f(self.zt),
            ztxt: f(self.ztxt),
        }
    }
}

fn derivatives(g: &mut Graph, m: &Model) -> Exprs {
    let (nx, nu) = (m.nx, m.nu);
    let (nc, ni) = (m.c.len(), m.ineq.len());
    let xu: Vec<Sym> = syms(nx, Sym::X)
        .into_iter()
        .chain(syms(nu, Sym::U))
        .collect();
    let xs = syms(nx, Sym::X);
    let (lx, lu) = split(gradient(g, m.l, &xu), nx);
    let phix = gradient(g, m.phi, &xs);
    let vf = dot(g, &syms(nx, Sym::V), &m.f);
    let (fxt, fut) = split(gradient(g, vf, &xu), nx);
    let muc = dot(g, &syms(nc, Sym::Mu), &m.c);
    let (cxt, cut) = split(gradient(g, muc, &xu), nx);
    let zs: Vec<Id> = m.ineq.iter().map(|i| i.z).collect();
    let vz = dot(g, &syms(ni, Sym::V), &zs);
    let (zxt, zut) = split(gradient(g, vz, &xu), nx);
    let lamf = dot(g, &syms(nx, Sym::Lam), &m.f);
    let h = g.add(&[m.l, lamf, muc]);
    let (hx, hu) = split(gradient(g, h, &xu), nx);
    let (mut fx, mut fu) = (Vec::new(), Vec::new());
    for &fi in &m.f {
        let (a, b) = split(gradient(g, fi, &xu), nx);
        fx.extend(a);
        fu.extend(b);
    }
    let mut phixx = Vec::new();
    for &gk in &phix {
        phixx.extend(gradient(g, gk, &xs));
    }
    let (mut lxx, mut lxu, mut luu) = (Vec::new(), Vec::new(), Vec::new());
    for (k, &gk) in lx.iter().chain(&lu).enumerate() {
        let (a, b) = split(gradient(g, gk, &xu), nx);
        if k < nx {
            lxx.extend(a);
            lxu.extend(b);
        } else {
            luu.extend(b);
        }
    }
    let vpsi = dot(g, &syms(m.tc.len(), Sym::V), &m.tc);
    let psixt = gradient(g, vpsi, &xs);
    let zt: Vec<Id> = m.tineq.iter().map(|i| i.z).collect();
    let vzt = dot(g, &syms(zt.len(), Sym::V), &zt);
    let ztxt = gradient(g, vzt, &xs);
    Exprs {
        f: m.f.clone(),
        l: vec![m.l],
        phi: vec![m.phi],
        lx,
        lu,
        phix,
        fxt,
        fut,
        c: m.c.clone(),
        cxt,
        cut,
        z: zs,
        zxt,
        zut,
        hx,
        hu,
        fx,
        fu,
        phixx,
        lxx,
        lxu,
        luu,
        psi: m.tc.clone(),
        psixt,
        zt,
        ztxt,
    }
}

/// The largest subexpressions under `roots` that depend on the time or the signals and
/// otherwise on parameters only (no state, input, multiplier or seed), in topological order.
/// (Parameter-only ones stay in place: the same at every stage, a load would cost as much.)
fn time_only(g: &Graph, roots: &[Id]) -> Vec<Id> {
    let order = g.reachable(roots);
    // Per node: free of the stage's variables, and depending on the time or a signal.
    let mut kind: HashMap<Id, (bool, bool)> = HashMap::new();
    for &n in &order {
        let k = match g.node(n) {
            Node::Sym(s) => match s {
                Sym::T | Sym::W(_) => (true, true),
                Sym::Param(..) => (true, false),
                _ => (false, false),
            },
            Node::Const(_) => (true, false),
            _ => g
                .children(n)
                .iter()
                .fold((true, false), |(f, t), c| (f && kind[c].0, t || kind[c].1)),
        };
        kind.insert(n, k);
    }
    let leaf = |n: Id| matches!(g.node(n), Node::Sym(_) | Node::Const(_));
    let wanted = |n: &Id| kind[n] == (true, true) && !leaf(*n);
    let mut top: HashSet<Id> = roots.iter().copied().filter(wanted).collect();
    for &n in order.iter().filter(|n| !kind[n].0) {
        top.extend(g.children(n).into_iter().filter(wanted));
    }
    let mut top: Vec<Id> = top.into_iter().collect();
    top.sort_unstable();
    top
}

/// The special functions and reciprocals both f and H's gradient need (computed by `f_cached`
/// and kept for `h_grad_cached`), not below a time value.
fn shared(g: &Graph, f: &[Id], h: &[Id], timed: &HashSet<Id>) -> Vec<Id> {
    let stop = |n: Id| timed.contains(&n);
    let in_f: HashSet<Id> = g.reachable_until(f, stop).into_iter().collect();
    let expensive = |n: &Node| {
        matches!(
            n,
            Node::Func(..) | Node::Powf(..) | Node::Atan2(..) | Node::Powi(_, i32::MIN..=-1)
        )
    };
    g.reachable_until(h, stop)
        .into_iter()
        .filter(|n| in_f.contains(n) && !stop(*n) && expensive(g.node(*n)))
        .collect()
}

/// A method with no given values.
fn plain(g: &Graph, name: &'static str, of: Trait, slices: Vec<Slice>, outputs: Outputs) -> Method {
    let roots: Vec<Id> = match &outputs {
        Outputs::Slices(groups) => groups.iter().flat_map(|(_, e, _)| e.clone()).collect(),
        Outputs::Scalar(e) => vec![*e],
    };
    Method {
        name,
        of,
        always: false,
        slices,
        outputs,
        given: Vec::new(),
        schedule: schedule(g, &roots),
    }
}

/// Each inequality's bounds, weight and δ with their schedule.
fn declarations(g: &Graph, ineq: &[crate::lower::IneqIr]) -> Vec<Bound> {
    ineq.iter()
        .map(|q| {
            let roots: Vec<Id> = [q.lower, q.upper, Some(q.weight), q.delta]
                .into_iter()
                .flatten()
                .collect();
            Bound {
                lower: q.lower,
                upper: q.upper,
                weight: q.weight,
                delta: q.delta,
                method: q.method,
                schedule: schedule(g, &roots),
            }
        })
        .collect()
}

pub(crate) fn analyse(mut model: Model) -> Plan {
    let mut g = std::mem::take(&mut model.g);
    let m = &model;
    let (nx, nu, nw) = (m.nx, m.nu, m.nw);
    let (nc, ni) = (m.c.len(), m.ineq.len());
    // Every output in its factored form (one memo: a subexpression is factored once).
    let mut memo = HashMap::new();
    let d = derivatives(&mut g, m).map(|v| {
        v.into_iter()
            .map(|e| factor(&mut g, e, &mut memo))
            .collect()
    });
    let (f, c, z) = (d.f.clone(), d.c.clone(), d.z.clone());
    let (l, phi) = (d.l[0], d.phi[0]);

    // The cached pair: time values, then what f keeps for H's gradient.
    let hroots: Vec<Id> = d.hx.iter().chain(&d.hu).copied().collect();
    let all: Vec<Id> = f.iter().chain(&hroots).copied().collect();
    let timed = time_only(&g, &all);
    let timed_set: HashSet<Id> = timed.iter().copied().collect();
    let cache = shared(&g, &f, &hroots, &timed_set);
    let (ntime, ncache) = (timed.len(), cache.len());
    let time_given: HashMap<Id, usize> = timed.iter().enumerate().map(|(k, &n)| (n, k)).collect();
    let mut pair_given = time_given.clone();
    pair_given.extend(cache.iter().enumerate().map(|(k, &n)| (n, ntime + k)));
    let givens: Vec<Given> = (0..ntime)
        .map(Given::Time)
        .chain((0..ncache).map(Given::Cache))
        .collect();

    let s = |name, len| Slice {
        name,
        len,
        out: false,
    };
    let o = |name, len| Slice {
        name,
        len,
        out: true,
    };
    let (x, u, w) = (s("x", nx), s("u", nu), s("w", nw));
    let (lam, mu) = (s("lambda", nx), s("mu", nc));
    let (ox, ou) = (o("out_x", nx), o("out_u", nu));
    let set = |t, e: &[Id]| (t, e.to_vec(), false);
    let add = |t, e: &[Id]| (t, e.to_vec(), true);
    let ocp = Trait::Ocp;
    let qm = Trait::QuadraticModel;
    let sl = Outputs::Slices;
    let mut methods = vec![
        plain(
            &g,
            "f",
            ocp,
            vec![x, u, w, o("xdot", nx)],
            sl(vec![set("xdot", &f)]),
        ),
        plain(
            &g,
            "l_grad",
            ocp,
            vec![x, u, w, ox, ou],
            sl(vec![add("out_x", &d.lx), add("out_u", &d.lu)]),
        ),
        plain(
            &g,
            "phi_x",
            ocp,
            vec![x, w, o("out", nx)],
            sl(vec![add("out", &d.phix)]),
        ),
        // RK4's adjoint step calls it four times a step: always inlined there, however many
        // other callers it has.
        Method {
            always: true,
            ..plain(
                &g,
                "f_vjp",
                ocp,
                vec![x, u, w, s("v", nx), ox, ou],
                sl(vec![add("out_x", &d.fxt), add("out_u", &d.fut)]),
            )
        },
        plain(
            &g,
            "constraints",
            ocp,
            vec![x, u, w, o("c", nc)],
            sl(vec![set("c", &c)]),
        ),
        plain(
            &g,
            "c_vjp",
            ocp,
            vec![x, u, w, mu, ox, ou],
            sl(vec![add("out_x", &d.cxt), add("out_u", &d.cut)]),
        ),
        plain(
            &g,
            "inequalities",
            ocp,
            vec![x, u, w, o("z", ni)],
            sl(vec![set("z", &z)]),
        ),
        plain(
            &g,
            "inequalities_vjp",
            ocp,
            vec![x, u, w, s("v", ni), ox, ou],
            sl(vec![add("out_x", &d.zxt), add("out_u", &d.zut)]),
        ),
        plain(
            &g,
            "h_grad",
            ocp,
            vec![x, u, w, lam, mu, ox, ou],
            sl(vec![add("out_x", &d.hx), add("out_u", &d.hu)]),
        ),
        plain(
            &g,
            "time_values",
            ocp,
            vec![w, o("out", ntime)],
            sl(vec![set("out", &timed)]),
        ),
    ];
    let (ntc, nti) = (m.tc.len(), m.tineq.len());
    methods.extend([
        plain(
            &g,
            "terminal_constraints",
            ocp,
            vec![x, w, o("psi", ntc)],
            sl(vec![set("psi", &d.psi)]),
        ),
        plain(
            &g,
            "terminal_constraints_vjp",
            ocp,
            vec![x, w, s("v", ntc), o("out", nx)],
            sl(vec![add("out", &d.psixt)]),
        ),
        plain(
            &g,
            "terminal_inequalities",
            ocp,
            vec![x, w, o("z", nti)],
            sl(vec![set("z", &d.zt)]),
        ),
        plain(
            &g,
            "terminal_inequalities_vjp",
            ocp,
            vec![x, w, s("v", nti), o("out", nx)],
            sl(vec![add("out", &d.ztxt)]),
        ),
    ]);
    let fc_roots: Vec<Id> = f.iter().chain(&cache).copied().collect();
    methods.push(Method {
        name: "f_cached",
        of: ocp,
        always: true,
        slices: vec![x, u, w, s("time", ntime), o("xdot", nx), o("cache", ncache)],
        outputs: sl(vec![set("xdot", &f), set("cache", &cache)]),
        given: givens.clone(),
        schedule: schedule_given(&g, &fc_roots, &time_given),
    });
    methods.push(Method {
        name: "h_grad_cached",
        of: ocp,
        always: true,
        slices: vec![
            x,
            u,
            w,
            s("time", ntime),
            lam,
            mu,
            s("cache", ncache),
            ox,
            ou,
        ],
        outputs: sl(vec![add("out_x", &d.hx), add("out_u", &d.hu)]),
        given: givens,
        schedule: schedule_given(&g, &hroots, &pair_given),
    });
    methods.extend([
        plain(&g, "stage_cost", qm, vec![x, u, w], Outputs::Scalar(l)),
        plain(&g, "terminal_cost", qm, vec![x, w], Outputs::Scalar(phi)),
        plain(
            &g,
            "f_x",
            qm,
            vec![x, u, w, o("out", nx * nx)],
            sl(vec![set("out", &d.fx)]),
        ),
        plain(
            &g,
            "f_u",
            qm,
            vec![x, u, w, o("out", nx * nu)],
            sl(vec![set("out", &d.fu)]),
        ),
        plain(
            &g,
            "phi_xx",
            qm,
            vec![x, w, o("out", nx * nx)],
            sl(vec![set("out", &d.phixx)]),
        ),
        plain(
            &g,
            "l_hessians",
            qm,
            vec![
                x,
                u,
                w,
                o("lxx", nx * nx),
                o("lxu", nx * nu),
                o("luu", nu * nu),
            ],
            sl(vec![
                set("lxx", &d.lxx),
                set("lxu", &d.lxu),
                set("luu", &d.luu),
            ]),
        ),
    ]);
    let bounds = declarations(&g, &m.ineq);
    let terminal_bounds = declarations(&g, &m.tineq);
    let input_boxes = (0..nu)
        .map(|k| {
            m.ineq
                .iter()
                .enumerate()
                .filter(|(_, q)| {
                    q.method != MethodKind::Penalty && *g.node(q.z) == Node::Sym(Sym::U(k))
                })
                .map(|(i, _)| i)
                .collect()
        })
        .collect();
    Plan {
        terminal_bounds,
        ntc,
        nti,
        g,
        input_boxes,
        nx,
        nu,
        nw,
        nc,
        ni,
        ntime,
        ncache,
        methods,
        bounds,
    }
}
