//! The expression DAG: hash-consed nodes, built by constructors that simplify as they go
//! (constant folding, identities, n-ary flattening, coefficient and power collection).
//!
//! Children are always created before their parents, so increasing ids are a topological order.

use std::collections::HashMap;

pub type Id = usize;

/// A leaf that stands for a runtime value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Sym {
    /// The time.
    T,
    /// State i.
    X(usize),
    /// Input i.
    U(usize),
    /// Signal i.
    W(usize),
    /// Costate i (λ).
    Lam(usize),
    /// Equality multiplier i (μ).
    Mu(usize),
    /// A seed vector's entry i (vector–Jacobian products).
    V(usize),
    /// A parameter: field index, and the element for an array field.
    Param(usize, Option<usize>),
}

/// A unary function.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Exp,
    Ln,
    Sqrt,
    Abs,
    Tanh,
    Signum,
    Sinh,
    Cosh,
    Asin,
    Acos,
    /// ln(1 + eᵃ), the smooth ramp.
    Softplus,
    /// 1/(1 + e⁻ᵃ), the softplus' derivative.
    Logistic,
}

impl Func {
    /// The function's value at `a`.
    pub fn eval(self, a: f64) -> f64 {
        match self {
            Func::Sin => a.sin(),
            Func::Cos => a.cos(),
            Func::Tan => a.tan(),
            Func::Exp => a.exp(),
            Func::Ln => a.ln(),
            Func::Sqrt => a.sqrt(),
            Func::Abs => a.abs(),
            Func::Tanh => a.tanh(),
            Func::Signum => a.signum(),
            Func::Sinh => a.sinh(),
            Func::Cosh => a.cosh(),
            Func::Asin => a.asin(),
            Func::Acos => a.acos(),
            Func::Softplus => softplus(a),
            Func::Logistic => logistic(a),
        }
    }

    /// The method name Rust gives it (`a.sin()`).
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Exp => "exp",
            Func::Ln => "ln",
            Func::Sqrt => "sqrt",
            Func::Abs => "abs",
            Func::Tanh => "tanh",
            Func::Signum => "signum",
            Func::Sinh => "sinh",
            Func::Cosh => "cosh",
            Func::Asin => "asin",
            Func::Acos => "acos",
            Func::Softplus => "softplus",
            Func::Logistic => "logistic",
        }
    }
}

/// ln(1 + eᵃ) without overflow or cancellation (the same formula as `cgmres::math::softplus`).
pub fn softplus(a: f64) -> f64 {
    if a > 0.0 {
        a + (-a).exp().ln_1p()
    } else {
        a.exp().ln_1p()
    }
}

/// 1/(1 + e⁻ᵃ) without overflow (the same formula as `cgmres::math::logistic`).
pub fn logistic(a: f64) -> f64 {
    if a >= 0.0 {
        1.0 / (1.0 + (-a).exp())
    } else {
        let e = a.exp();
        e / (1.0 + e)
    }
}

/// A node of the DAG.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Node {
    /// A constant, by its bits.
    Const(u64),
    Sym(Sym),
    /// A sum of at least two terms, sorted by id.
    Add(Vec<Id>),
    /// A product of at least two factors, sorted by id (a constant coefficient sorts first).
    Mul(Vec<Id>),
    /// An integer power (exponent ∉ {0, 1}).
    Powi(Id, i32),
    Powf(Id, Id),
    Func(Func, Id),
    /// atan2(y, x).
    Atan2(Id, Id),
}

/// The hash-consed graph.
#[derive(Debug, Default)]
pub struct Graph {
    nodes: Vec<Node>,
    index: HashMap<Node, Id>,
}

impl Graph {
    /// The number of nodes (ids run from 0).
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the graph has no node.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node `id`.
    pub fn node(&self, id: Id) -> &Node {
        &self.nodes[id]
    }

    fn intern(&mut self, node: Node) -> Id {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        let id = self.nodes.len();
        self.nodes.push(node.clone());
        self.index.insert(node, id);
        id
    }

    pub fn constant(&mut self, v: f64) -> Id {
        // One zero: −0 and 0 are the same constant.
        let v = if v == 0.0 { 0.0 } else { v };
        self.intern(Node::Const(v.to_bits()))
    }

    pub fn as_const(&self, id: Id) -> Option<f64> {
        match self.nodes[id] {
            Node::Const(b) => Some(f64::from_bits(b)),
            _ => None,
        }
    }

    pub fn sym(&mut self, s: Sym) -> Id {
        self.intern(Node::Sym(s))
    }

    /// Splits a term into (coefficient, rest): `c·a·b` → (c, a·b).
    fn split_coefficient(&mut self, id: Id) -> (f64, Option<Id>) {
        if let Some(c) = self.as_const(id) {
            return (c, None);
        }
        if let Node::Mul(fs) = &self.nodes[id] {
            if let Some(c) = self.as_const(fs[0]) {
                let rest = fs[1..].to_vec();
                let r = if rest.len() == 1 {
                    rest[0]
                } else {
                    self.intern(Node::Mul(rest))
                };
                return (c, Some(r));
            }
        }
        (1.0, Some(id))
    }

    pub fn add(&mut self, terms: &[Id]) -> Id {
        let mut flat = Vec::with_capacity(terms.len());
        for &t in terms {
            match &self.nodes[t] {
                Node::Add(ts) => flat.extend_from_slice(ts),
                _ => flat.push(t),
            }
        }
        let mut constant = 0.0;
        let mut coefs: Vec<(Id, f64)> = Vec::new();
        for t in flat {
            match self.split_coefficient(t) {
                (c, None) => constant += c,
                (c, Some(r)) => match coefs.iter_mut().find(|(b, _)| *b == r) {
                    Some(e) => e.1 += c,
                    None => coefs.push((r, c)),
                },
            }
        }
        let mut out: Vec<Id> = Vec::new();
        for (r, c) in coefs {
            if c != 0.0 {
                let k = self.constant(c);
                out.push(self.mul(&[k, r]));
            }
        }
        if constant != 0.0 || out.is_empty() {
            out.push(self.constant(constant));
        }
        if out.len() == 1 {
            return out[0];
        }
        out.sort_unstable();
        self.intern(Node::Add(out))
    }

    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        let nb = self.neg(b);
        self.add(&[a, nb])
    }

    pub fn neg(&mut self, a: Id) -> Id {
        let m1 = self.constant(-1.0);
        self.mul(&[m1, a])
    }

    pub fn mul(&mut self, factors: &[Id]) -> Id {
        let mut flat = Vec::with_capacity(factors.len());
        for &f in factors {
            match &self.nodes[f] {
                Node::Mul(fs) => flat.extend_from_slice(fs),
                _ => flat.push(f),
            }
        }
        let mut coef = 1.0;
        let mut powers: Vec<(Id, i32)> = Vec::new();
        for f in flat {
            if let Some(c) = self.as_const(f) {
                coef *= c;
                continue;
            }
            let (base, e) = match self.nodes[f] {
                Node::Powi(b, e) => (b, e),
                _ => (f, 1),
            };
            match powers.iter_mut().find(|(b, _)| *b == base) {
                Some(p) => p.1 += e,
                None => powers.push((base, e)),
            }
        }
        if coef == 0.0 {
            return self.constant(0.0);
        }
        let mut out: Vec<Id> = Vec::new();
        for (b, e) in powers {
            if e != 0 {
                out.push(self.powi(b, e));
            }
        }
        out.sort_unstable();
        if coef != 1.0 || out.is_empty() {
            out.insert(0, self.constant(coef));
        }
        if out.len() == 1 {
            return out[0];
        }
        self.intern(Node::Mul(out))
    }

    pub fn div(&mut self, a: Id, b: Id) -> Id {
        let inv = self.powi(b, -1);
        self.mul(&[a, inv])
    }

    pub fn powi(&mut self, a: Id, k: i32) -> Id {
        if k == 0 {
            return self.constant(1.0);
        }
        if k == 1 {
            return a;
        }
        if let Some(c) = self.as_const(a) {
            return self.constant(c.powi(k));
        }
        if let Node::Powi(b, j) = self.nodes[a] {
            if let Some(e) = j.checked_mul(k) {
                return self.powi(b, e);
            }
        }
        self.intern(Node::Powi(a, k))
    }

    pub fn powf(&mut self, a: Id, b: Id) -> Id {
        match (self.as_const(a), self.as_const(b)) {
            (Some(x), Some(y)) => self.constant(x.powf(y)),
            (_, Some(y)) if y == y.trunc() && y.abs() < 64.0 => self.powi(a, y as i32),
            (_, Some(0.5)) => self.func(Func::Sqrt, a),
            _ => self.intern(Node::Powf(a, b)),
        }
    }

    pub fn func(&mut self, f: Func, a: Id) -> Id {
        if let Some(c) = self.as_const(a) {
            return self.constant(f.eval(c));
        }
        self.intern(Node::Func(f, a))
    }

    pub fn atan2(&mut self, y: Id, x: Id) -> Id {
        match (self.as_const(y), self.as_const(x)) {
            (Some(a), Some(b)) => self.constant(a.atan2(b)),
            _ => self.intern(Node::Atan2(y, x)),
        }
    }

    /// The children of a node.
    pub fn children(&self, id: Id) -> Vec<Id> {
        match &self.nodes[id] {
            Node::Const(_) | Node::Sym(_) => vec![],
            Node::Add(v) | Node::Mul(v) => v.clone(),
            Node::Powi(a, _) | Node::Func(_, a) => vec![*a],
            Node::Powf(a, b) | Node::Atan2(a, b) => vec![*a, *b],
        }
    }

    /// Every node reachable from `roots`, in increasing (topological) order.
    pub fn reachable(&self, roots: &[Id]) -> Vec<Id> {
        self.reachable_until(roots, |_| false)
    }

    /// The nodes reachable from `roots` without passing below a node where `stop` holds (such
    /// a node is included, its children are not), in topological order.
    pub fn reachable_until(&self, roots: &[Id], stop: impl Fn(Id) -> bool) -> Vec<Id> {
        let mut seen = vec![false; self.nodes.len()];
        let mut stack: Vec<Id> = roots.to_vec();
        while let Some(n) = stack.pop() {
            if !seen[n] {
                seen[n] = true;
                if !stop(n) {
                    stack.extend(self.children(n));
                }
            }
        }
        (0..self.nodes.len()).filter(|&i| seen[i]).collect()
    }

    /// Whether any symbol matching `pred` is reachable from `root`.
    pub fn depends_on(&self, root: Id, pred: impl Fn(Sym) -> bool) -> bool {
        self.reachable(&[root])
            .into_iter()
            .any(|n| matches!(self.nodes[n], Node::Sym(s) if pred(s)))
    }

    /// Evaluates `root` with symbol values from `value` (a reference for the tests of the
    /// passes: what every rewrite must preserve).
    pub fn eval(&self, root: Id, value: &dyn Fn(Sym) -> f64) -> f64 {
        let order = self.reachable(&[root]);
        let mut vals: HashMap<Id, f64> = HashMap::new();
        for n in order {
            let get = |i: &Id| vals[i];
            let v = match &self.nodes[n] {
                Node::Const(b) => f64::from_bits(*b),
                Node::Sym(s) => value(*s),
                Node::Add(ts) => ts.iter().map(get).sum(),
                Node::Mul(fs) => fs.iter().map(get).product(),
                Node::Powi(a, k) => get(a).powi(*k),
                Node::Powf(a, b) => get(a).powf(get(b)),
                Node::Func(f, a) => f.eval(get(a)),
                Node::Atan2(y, x) => get(y).atan2(get(x)),
            };
            vals.insert(n, v);
        }
        vals[&root]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identities_and_folding() {
        let mut g = Graph::default();
        let x = g.sym(Sym::X(0));
        let zero = g.constant(0.0);
        let one = g.constant(1.0);
        let two = g.constant(2.0);
        assert_eq!(g.add(&[x, zero]), x);
        assert_eq!(g.mul(&[x, one]), x);
        assert_eq!(g.mul(&[x, zero]), zero);
        let s = g.add(&[two, two]);
        assert_eq!(g.as_const(s), Some(4.0));
        // x + x = 2x, x·x = x², x·x⁻¹ = 1, x − x = 0
        let xx = g.add(&[x, x]);
        assert_eq!(xx, g.mul(&[two, x]));
        let sq = g.mul(&[x, x]);
        assert_eq!(sq, g.powi(x, 2));
        let inv = g.powi(x, -1);
        assert_eq!(g.mul(&[x, inv]), one);
        assert_eq!(g.sub(x, x), zero);
        // flattening and ordering: (x + y) + z == x + (y + z)
        let y = g.sym(Sym::X(1));
        let z = g.sym(Sym::X(2));
        let a = g.add(&[x, y]);
        let a = g.add(&[a, z]);
        let b = g.add(&[y, z]);
        let b = g.add(&[x, b]);
        assert_eq!(a, b);
        // hash-consing shares structure
        let s1 = g.func(Func::Sin, x);
        let s2 = g.func(Func::Sin, x);
        assert_eq!(s1, s2);
        let e = g.powf(x, two);
        assert_eq!(e, sq);
    }

    #[test]
    fn simplified_graph_evaluates_like_the_expression() {
        let mut g = Graph::default();
        let x = g.sym(Sym::X(0));
        let y = g.sym(Sym::X(1));
        // (x + 2y)·(x + 2y) / x − 3·x·y + x·x
        let two = g.constant(2.0);
        let ty = g.mul(&[two, y]);
        let s = g.add(&[x, ty]);
        let p = g.mul(&[s, s]);
        let q = g.div(p, x);
        let three = g.constant(3.0);
        let r = g.mul(&[three, x, y]);
        let xx = g.mul(&[x, x]);
        let e = g.sub(q, r);
        let e = g.add(&[e, xx]);
        let (xv, yv) = (0.7, -1.3);
        let v = g.eval(e, &|s| if s == Sym::X(0) { xv } else { yv });
        let expect = (xv + 2.0 * yv) * (xv + 2.0 * yv) / xv - 3.0 * xv * yv + xv * xv;
        assert!((v - expect).abs() < 1e-12);
    }
}
